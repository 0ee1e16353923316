//! Starting tours for local search.

use super::{CostMatrix, Neighbors};

/// How the first tour is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Construction {
    /// Greedy matching on candidate arcs (cheapest arcs first, no vertex with two
    /// successors or predecessors, no early cycle), fragments then joined by nearest
    /// neighbour. Much better than nearest neighbour on asymmetric instances.
    #[default]
    Greedy,
    /// Nearest neighbour from node 0, O(n^2).
    NearestNeighbor,
}

/// Builds a tour (a permutation of 0..n starting at 0).
pub fn construct(kind: Construction, costs: &CostMatrix, nb: &Neighbors) -> Vec<usize> {
    match kind {
        Construction::Greedy => greedy(costs, nb),
        Construction::NearestNeighbor => nearest_neighbor(costs),
    }
}

/// Nearest neighbour from node 0.
pub fn nearest_neighbor(costs: &CostMatrix) -> Vec<usize> {
    let n = costs.n();
    let mut used = vec![false; n];
    let mut tour = Vec::with_capacity(n);
    let mut at = 0;
    for _ in 0..n {
        used[at] = true;
        tour.push(at);
        let next = (0..n)
            .filter(|&j| !used[j])
            .min_by(|&a, &b| costs.cost(at, a).total_cmp(&costs.cost(at, b)));
        match next {
            Some(j) => at = j,
            None => break,
        }
    }
    tour
}

const NONE: usize = usize::MAX;

/// Greedy arc matching over the candidate lists, then over all arcs between the
/// remaining fragment ends.
pub fn greedy(costs: &CostMatrix, nb: &Neighbors) -> Vec<usize> {
    let n = costs.n();
    if n <= 2 {
        return (0..n).collect();
    }
    let mut m = Matching::new(n);
    let candidates = (0..n).flat_map(|i| nb.succ(i).iter().map(move |&j| (i, j)));
    m.add_greedily(costs, candidates.collect());
    let tails: Vec<usize> = (0..n).filter(|&v| m.next[v] == NONE).collect();
    let heads: Vec<usize> = (0..n).filter(|&v| !m.has_pred[v]).collect();
    let ends = tails
        .iter()
        .flat_map(|&i| heads.iter().map(move |&j| (i, j)));
    m.add_greedily(costs, ends.collect());
    m.close();
    let mut tour = Vec::with_capacity(n);
    let mut at = 0;
    for _ in 0..n {
        tour.push(at);
        at = m.next[at];
    }
    tour
}

/// A set of vertex-disjoint paths (fragments) built arc by arc.
struct Matching {
    next: Vec<usize>,
    has_pred: Vec<bool>,
    /// For a fragment's endpoints: the other endpoint (a lone node is its own other end).
    other_end: Vec<usize>,
    fragments: usize,
}

impl Matching {
    fn new(n: usize) -> Self {
        Matching {
            next: vec![NONE; n],
            has_pred: vec![false; n],
            other_end: (0..n).collect(),
            fragments: n,
        }
    }

    /// Adds arcs cheapest first when i is a fragment tail and j the head of another.
    fn add_greedily(&mut self, costs: &CostMatrix, mut arcs: Vec<(usize, usize)>) {
        let key = |&(i, j): &(usize, usize)| (costs.cost(i, j), i, j);
        arcs.sort_unstable_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0).then((ka.1, ka.2).cmp(&(kb.1, kb.2)))
        });
        for (i, j) in arcs {
            if self.fragments == 1 {
                return;
            }
            if self.next[i] != NONE || self.has_pred[j] || self.other_end[i] == j {
                continue;
            }
            let (head, tail) = (self.other_end[i], self.other_end[j]);
            self.next[i] = j;
            self.has_pred[j] = true;
            self.other_end[head] = tail;
            self.other_end[tail] = head;
            self.fragments -= 1;
        }
    }

    /// Closes the single remaining path into a cycle.
    fn close(&mut self) {
        if let Some(tail) = (0..self.next.len()).find(|&v| self.next[v] == NONE) {
            self.next[tail] = self.other_end[tail];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tsp::is_valid_tour;

    fn random_matrix(n: usize, seed: u64) -> CostMatrix {
        use rand::Rng;
        let mut rng = crate::rng::seeded(seed);
        CostMatrix::from_fn(n, |_, _| rng.gen_range(1.0..100.0)).unwrap()
    }

    #[test]
    fn constructions_give_valid_tours() {
        for n in [1, 2, 3, 4, 10, 57] {
            let m = random_matrix(n, n as u64);
            for k in [1, 3, 10] {
                let nb = Neighbors::build(&m, k);
                assert!(is_valid_tour(&greedy(&m, &nb), n), "greedy n={n} k={k}");
            }
            assert!(is_valid_tour(&nearest_neighbor(&m), n));
        }
    }

    #[test]
    fn greedy_beats_nearest_neighbour_on_random_asymmetric() {
        let m = random_matrix(200, 7);
        let nb = Neighbors::build(&m, 10);
        assert!(m.tour_cost(&greedy(&m, &nb)) < m.tour_cost(&nearest_neighbor(&m)));
    }
}
