//! Held-Karp dynamic programming: proven-optimal tours for small n (zone-level tours are
//! often this small). O(2^n n^2) time, O(2^n n) memory.

use super::{
    check_request, trivial_solution, Budget, CostMatrix, Solution, SolveRequest, SolveStats,
    TspError, TspSolver,
};
use std::time::Instant;

/// The largest n Held-Karp accepts (2^15 * 15 states, about 4 MB, ~10 ms).
pub const HELD_KARP_MAX_N: usize = 16;

/// Exact solver for n <= [`HELD_KARP_MAX_N`]. Larger matrices are rejected with
/// [`TspError::TooLargeForExact`]. If the budget expires mid-way (only possible near the
/// size limit) it returns the warm start or the identity tour, not marked optimal.
#[derive(Debug, Clone, Copy, Default)]
pub struct HeldKarp;

impl TspSolver for HeldKarp {
    fn solve(&self, request: &SolveRequest<'_>) -> Result<Solution, TspError> {
        let started = Instant::now();
        let costs = request.costs;
        let n = check_request(request)?;
        if n > HELD_KARP_MAX_N {
            return Err(TspError::TooLargeForExact {
                n,
                max: HELD_KARP_MAX_N,
            });
        }
        if n <= 3 {
            return Ok(trivial_solution(costs, started));
        }
        match held_karp(costs, &request.budget) {
            Some(tour) => Ok(Solution {
                cost: costs.tour_cost(&tour),
                tour,
                stats: SolveStats {
                    iterations: 1,
                    elapsed: started.elapsed(),
                    stopped_by_budget: false,
                    proven_optimal: true,
                },
            }),
            None => {
                let tour = request
                    .warm_start
                    .map_or_else(|| (0..n).collect(), <[usize]>::to_vec);
                Ok(Solution {
                    cost: costs.tour_cost(&tour),
                    tour,
                    stats: SolveStats {
                        iterations: 0,
                        elapsed: started.elapsed(),
                        stopped_by_budget: true,
                        proven_optimal: false,
                    },
                })
            }
        }
    }
}

/// The optimal tour from node 0 (4 <= n <= HELD_KARP_MAX_N), or None if the budget expired.
fn held_karp(costs: &CostMatrix, budget: &Budget) -> Option<Vec<usize>> {
    let n = costs.n();
    let m = n - 1; // nodes 1..n are bits 0..m
    let full = (1usize << m) - 1;
    // best[mask * m + j]: cheapest path 0 -> (all of mask) ending at node j + 1 (j in mask).
    let mut best = vec![f64::INFINITY; (full + 1) * m];
    let mut parent = vec![u8::MAX; (full + 1) * m];
    for j in 0..m {
        best[(1 << j) * m + j] = costs.cost(0, j + 1);
    }
    for mask in 1..=full {
        if mask % 256 == 0 && budget.expired() {
            return None;
        }
        for j in (0..m).filter(|j| mask & (1 << j) != 0) {
            let here = best[mask * m + j];
            if !here.is_finite() {
                continue;
            }
            for k in (0..m).filter(|k| mask & (1 << k) == 0) {
                let next = (mask | (1 << k)) * m + k;
                let via = here + costs.cost(j + 1, k + 1);
                if via < best[next] {
                    best[next] = via;
                    parent[next] = j as u8;
                }
            }
        }
    }
    let last = (0..m)
        .map(|j| (best[full * m + j] + costs.cost(j + 1, 0), j))
        .min_by(|a, b| a.0.total_cmp(&b.0))?
        .1;
    Some(unwind(&parent, m, full, last))
}

/// Follows parent links back from (full set, last node) to the tour from 0.
fn unwind(parent: &[u8], m: usize, full: usize, last: usize) -> Vec<usize> {
    let mut rev = Vec::with_capacity(m + 1);
    let (mut mask, mut j) = (full, last);
    for _ in 0..m {
        rev.push(j + 1);
        let p = parent[mask * m + j];
        mask &= !(1 << j);
        j = p as usize;
    }
    rev.push(0);
    rev.reverse();
    rev
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tsp::is_valid_tour;
    use proptest::prelude::*;

    /// Cheapest tour by trying every permutation of 1..n.
    fn brute_force(costs: &CostMatrix) -> f64 {
        fn go(costs: &CostMatrix, tour: &mut Vec<usize>, used: &mut [bool], best: &mut f64) {
            let n = costs.n();
            if tour.len() == n {
                *best = best.min(costs.tour_cost(tour));
                return;
            }
            for v in 1..n {
                if !used[v] {
                    used[v] = true;
                    tour.push(v);
                    go(costs, tour, used, best);
                    tour.pop();
                    used[v] = false;
                }
            }
        }
        let mut best = f64::INFINITY;
        let mut used = vec![false; costs.n()];
        used[0] = true;
        go(costs, &mut vec![0], &mut used, &mut best);
        best
    }

    fn matrix(n: usize) -> impl Strategy<Value = CostMatrix> {
        proptest::collection::vec(0.0f64..100.0, n * n)
            .prop_map(move |data| CostMatrix::from_fn(n, |i, j| data[i * n + j]).unwrap())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(40))]
        #[test]
        fn equals_brute_force(costs in (1usize..=8).prop_flat_map(matrix)) {
            let sol = HeldKarp.solve(&SolveRequest::new(&costs, Budget::default(), 0)).unwrap();
            prop_assert!(is_valid_tour(&sol.tour, costs.n()));
            prop_assert!((sol.cost - costs.tour_cost(&sol.tour)).abs() < 1e-9);
            prop_assert!((sol.cost - brute_force(&costs)).abs() < 1e-9);
            prop_assert!(sol.stats.proven_optimal);
        }
    }

    #[test]
    fn equals_brute_force_at_nine_nodes() {
        let costs = CostMatrix::from_fn(9, |i, j| ((i * 31 + j * 17) % 23) as f64).unwrap();
        let sol = HeldKarp
            .solve(&SolveRequest::new(&costs, Budget::default(), 0))
            .unwrap();
        assert_eq!(sol.cost, brute_force(&costs));
    }

    #[test]
    fn rejects_too_large() {
        let costs = CostMatrix::from_fn(HELD_KARP_MAX_N + 1, |_, _| 1.0).unwrap();
        let err = HeldKarp.solve(&SolveRequest::new(&costs, Budget::default(), 0));
        assert!(matches!(err, Err(TspError::TooLargeForExact { .. })));
    }
}
