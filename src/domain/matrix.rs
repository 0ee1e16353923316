//! Dense travel-time matrices.

use super::error::DomainError;
use serde::{Deserialize, Serialize};

/// A dense n x n matrix of travel times in seconds, row-major, `t[i][j]` from i to j.
///
/// Validated: square, every off-diagonal entry finite and non-negative. The diagonal is
/// ignored by routing (real matrices carry small non-zero diagonal entries); it is kept
/// as given when finite (the score's normalisation reads it) and set to 0 otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TravelMatrix {
    n: usize,
    data: Vec<f64>,
}

impl TravelMatrix {
    /// From rows; rejects a ragged, non-finite or negative matrix, naming the entry.
    pub fn from_rows(rows: Vec<Vec<f64>>) -> Result<Self, DomainError> {
        let n = rows.len();
        let mut data = Vec::with_capacity(n * n);
        for (row, values) in rows.into_iter().enumerate() {
            if values.len() != n {
                return Err(DomainError::MatrixNotSquare {
                    expected: n,
                    row,
                    found: values.len(),
                });
            }
            data.extend(values);
        }
        Self::from_flat(n, data)
    }

    /// From a row-major vector of n * n entries.
    pub fn from_flat(n: usize, mut data: Vec<f64>) -> Result<Self, DomainError> {
        if data.len() != n * n {
            return Err(DomainError::MatrixNotSquare {
                expected: n,
                row: data.len() / n.max(1),
                found: data.len() % n.max(1),
            });
        }
        for (k, value) in data.iter_mut().enumerate() {
            let (row, col) = (k / n, k % n);
            if row == col {
                if !value.is_finite() {
                    *value = 0.0;
                }
                continue;
            }
            if !value.is_finite() {
                return Err(DomainError::MatrixNonFinite {
                    row,
                    col,
                    value: *value,
                });
            }
            if *value < 0.0 {
                return Err(DomainError::MatrixNegative {
                    row,
                    col,
                    value: *value,
                });
            }
        }
        Ok(TravelMatrix { n, data })
    }

    /// Number of nodes (rows).
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Travel time from `i` to `j`. Panics on an index out of range (a programming error:
    /// indices come from the validated route that owns this matrix).
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.n + j]
    }

    /// The row-major entries, diagonal included.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// Mean of the off-diagonal entries (0 for fewer than two nodes).
    pub fn mean_off_diagonal(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        let total: f64 =
            self.data.iter().sum::<f64>() - (0..self.n).map(|i| self.get(i, i)).sum::<f64>();
        total / (self.n * (self.n - 1)) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_ragged_negative_and_nan_naming_the_entry() {
        assert_eq!(
            TravelMatrix::from_rows(vec![vec![0.0, 1.0], vec![1.0]]).unwrap_err(),
            DomainError::MatrixNotSquare {
                expected: 2,
                row: 1,
                found: 1
            }
        );
        assert!(matches!(
            TravelMatrix::from_rows(vec![vec![0.0, -1.0], vec![1.0, 0.0]]).unwrap_err(),
            DomainError::MatrixNegative { row: 0, col: 1, .. }
        ));
        assert!(matches!(
            TravelMatrix::from_rows(vec![vec![0.0, 1.0], vec![f64::NAN, 0.0]]).unwrap_err(),
            DomainError::MatrixNonFinite { row: 1, col: 0, .. }
        ));
    }

    #[test]
    fn diagonal_is_ignored_by_validation_and_the_mean() {
        let m = TravelMatrix::from_rows(vec![vec![3.0, 2.0], vec![4.0, f64::NAN]]).unwrap();
        assert_eq!(m.get(0, 0), 3.0);
        assert_eq!(m.get(1, 1), 0.0);
        assert_eq!(m.mean_off_diagonal(), 3.0);
    }
}
