//! Candidate lists: for every node, its k cheapest successors and its k cheapest
//! predecessors. Local search only tries new arcs from these lists, which turns O(n^2)
//! neighbourhoods into O(n k) ones while keeping almost all improving moves.

use super::CostMatrix;

/// The k cheapest successors and predecessors of each node, each list sorted by cost
/// (ties by node index, so the lists are deterministic).
#[derive(Debug, Clone)]
pub struct Neighbors {
    k: usize,
    succ: Vec<usize>,
    pred: Vec<usize>,
}

impl Neighbors {
    /// Builds lists of `k` entries (at most n - 1). O(n^2 log k) time.
    pub fn build(costs: &CostMatrix, k: usize) -> Self {
        let n = costs.n();
        let k = k.min(n.saturating_sub(1));
        let mut succ = Vec::with_capacity(n * k);
        let mut pred = Vec::with_capacity(n * k);
        let mut scratch: Vec<(f64, usize)> = Vec::with_capacity(n);
        for i in 0..n {
            cheapest(
                &mut scratch,
                k,
                (0..n).filter(|&j| j != i).map(|j| (costs.cost(i, j), j)),
            );
            succ.extend(scratch.iter().map(|&(_, j)| j));
            cheapest(
                &mut scratch,
                k,
                (0..n).filter(|&j| j != i).map(|j| (costs.cost(j, i), j)),
            );
            pred.extend(scratch.iter().map(|&(_, j)| j));
        }
        Neighbors { k, succ, pred }
    }

    /// Entries per list.
    pub fn k(&self) -> usize {
        self.k
    }

    /// The k nodes j with the cheapest arcs i -> j, cheapest first.
    #[inline]
    pub fn succ(&self, i: usize) -> &[usize] {
        &self.succ[i * self.k..(i + 1) * self.k]
    }

    /// The k nodes j with the cheapest arcs j -> i, cheapest first.
    #[inline]
    pub fn pred(&self, i: usize) -> &[usize] {
        &self.pred[i * self.k..(i + 1) * self.k]
    }
}

/// Leaves the k smallest (cost, node) pairs of `items` in `out`, sorted.
fn cheapest(out: &mut Vec<(f64, usize)>, k: usize, items: impl Iterator<Item = (f64, usize)>) {
    out.clear();
    out.extend(items);
    let by_cost = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    if k < out.len() {
        out.select_nth_unstable_by(k, by_cost);
        out.truncate(k);
    }
    out.sort_unstable_by(by_cost);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_hold_the_cheapest_arcs_in_order() {
        let m = CostMatrix::from_fn(5, |i, j| ((i * 7 + j * 3) % 11) as f64).unwrap();
        let nb = Neighbors::build(&m, 2);
        for i in 0..5 {
            let s = nb.succ(i);
            assert_eq!(s.len(), 2);
            assert!(!s.contains(&i));
            assert!(m.cost(i, s[0]) <= m.cost(i, s[1]));
            let worst_kept = m.cost(i, s[1]);
            for j in (0..5).filter(|j| *j != i && !s.contains(j)) {
                assert!(m.cost(i, j) >= worst_kept);
            }
            let p = nb.pred(i);
            assert!(m.cost(p[0], i) <= m.cost(p[1], i));
        }
    }

    #[test]
    fn k_is_capped_at_n_minus_one() {
        let m = CostMatrix::from_fn(3, |i, j| (i + j) as f64).unwrap();
        assert_eq!(Neighbors::build(&m, 10).k(), 2);
    }
}
