//! Splitting a table of `n` locations into blocks an engine accepts: OSRM refuses a `/table`
//! whose sources x destinations exceed `--max-table-size` squared, so each block has at
//! most `max` sources and at most `max` destinations.

use std::ops::Range;

/// One block of the table: these rows (sources) against these columns (destinations).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Block {
    pub rows: Range<usize>,
    pub cols: Range<usize>,
}

impl Block {
    /// A block on the diagonal has the same locations as sources and destinations, so
    /// its request sends them once; except a block of one location, since OSRM refuses a
    /// table of fewer than two coordinates (it is then sent as source and destination).
    pub fn is_diagonal(&self) -> bool {
        self.rows == self.cols && self.rows.len() > 1
    }
}

/// The blocks covering an `n` x `n` table, row-major, each side at most `max` (at least 1).
pub fn plan(n: usize, max: usize) -> Vec<Block> {
    let max = max.max(1);
    let groups: Vec<Range<usize>> = (0..n)
        .step_by(max)
        .map(|start| start..(start + max).min(n))
        .collect();
    groups
        .iter()
        .flat_map(|rows| {
            groups.iter().map(move |cols| Block {
                rows: rows.clone(),
                cols: cols.clone(),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_every_cell_once_within_the_limit() {
        for (n, max) in [
            (1, 100),
            (100, 100),
            (101, 100),
            (1001, 100),
            (7, 3),
            (5, 0),
        ] {
            let blocks = plan(n, max);
            let mut seen = vec![0u8; n * n];
            for b in &blocks {
                assert!(b.rows.len() <= max.max(1) && b.cols.len() <= max.max(1));
                for i in b.rows.clone() {
                    for j in b.cols.clone() {
                        seen[i * n + j] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "n={n} max={max}");
        }
        assert_eq!(plan(1001, 100).len(), 121);
        assert_eq!(
            plan(100, 100),
            vec![Block {
                rows: 0..100,
                cols: 0..100
            }]
        );
        assert!(plan(100, 100)[0].is_diagonal());
        let last = plan(101, 100).pop().unwrap();
        assert_eq!(
            last,
            Block {
                rows: 100..101,
                cols: 100..101
            }
        );
        assert!(
            !last.is_diagonal(),
            "one location goes as source and destination"
        );
    }
}
