//! Dense travel-time matrices.

use super::error::DomainError;
use serde::{Deserialize, Serialize};

/// A dense n x n matrix of travel times in seconds, row-major, `t[i][j]` from i to j.
///
/// Validated: square, every off-diagonal entry finite and non-negative. The diagonal is
/// ignored by routing (real matrices carry small non-zero diagonal entries); it is kept
/// as given when finite (the score's normalisation reads it) and set to 0 otherwise.
///
/// Deserializing goes through [`TravelMatrix::from_flat`] too, so no path builds one that
/// breaks these rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawMatrix")]
pub struct TravelMatrix {
    n: usize,
    data: Vec<f64>,
}

/// The serialized shape of a [`TravelMatrix`], unchecked; only [`TravelMatrix::from_flat`]
/// turns it into one.
#[derive(Deserialize)]
struct RawMatrix {
    n: usize,
    data: Vec<f64>,
}

impl TryFrom<RawMatrix> for TravelMatrix {
    type Error = DomainError;

    fn try_from(raw: RawMatrix) -> Result<Self, DomainError> {
        TravelMatrix::from_flat(raw.n, raw.data)
    }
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

    /// From rows for a route of `nodes` nodes: a wrong number of rows is named as such
    /// before the rows' lengths are looked at (a matrix of the wrong size is not "ragged").
    pub fn from_rows_for(nodes: usize, rows: Vec<Vec<f64>>) -> Result<Self, DomainError> {
        if rows.len() != nodes {
            return Err(DomainError::MatrixSizeMismatch {
                expected: nodes,
                found: rows.len(),
            });
        }
        Self::from_rows(rows)
    }

    /// From a row-major vector of n * n entries.
    pub fn from_flat(n: usize, mut data: Vec<f64>) -> Result<Self, DomainError> {
        // Checked: `n` may come from a file, and an overflowing n * n must not wrap around
        // to a length that matches.
        if n.checked_mul(n) != Some(data.len()) {
            // Names the first row that is short or the first entry too many.
            let (row, found) = match n {
                0 => (0, data.len()),
                _ => (data.len() / n, data.len() % n),
            };
            return Err(DomainError::MatrixNotSquare {
                expected: n,
                row,
                found,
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
    fn a_wrong_number_of_rows_is_a_size_mismatch() {
        let rows = vec![vec![0.0, 1.0, 2.0], vec![1.0, 0.0, 2.0]];
        assert_eq!(
            TravelMatrix::from_rows_for(3, rows).unwrap_err(),
            DomainError::MatrixSizeMismatch {
                expected: 3,
                found: 2
            }
        );
    }

    #[test]
    fn deserializing_checks_like_the_constructors() {
        let m = TravelMatrix::from_rows(vec![vec![0.5, 2.0], vec![4.0, 0.0]]).unwrap();
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(json, r#"{"n":2,"data":[0.5,2.0,4.0,0.0]}"#);
        assert_eq!(serde_json::from_str::<TravelMatrix>(&json).unwrap(), m);
        for bad in [
            r#"{"n":3,"data":[1.0]}"#,
            r#"{"n":2,"data":[0.0,-1.0,1.0,0.0]}"#,
            r#"{"n":0,"data":[1.0]}"#,
            // n * n overflows: must not wrap around to a matching length.
            r#"{"n":4294967296,"data":[]}"#,
        ] {
            assert!(serde_json::from_str::<TravelMatrix>(bad).is_err(), "{bad}");
        }
        let err = serde_json::from_str::<TravelMatrix>(r#"{"n":3,"data":[1.0]}"#).unwrap_err();
        assert!(err.to_string().contains("must be square"), "{err}");
    }

    #[test]
    fn diagonal_is_ignored_by_validation_and_the_mean() {
        let m = TravelMatrix::from_rows(vec![vec![3.0, 2.0], vec![4.0, f64::NAN]]).unwrap();
        assert_eq!(m.get(0, 0), 3.0);
        assert_eq!(m.get(1, 1), 0.0);
        assert_eq!(m.mean_off_diagonal(), 3.0);
    }
}
