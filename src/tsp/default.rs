//! The solver routelore uses, dispatching by size and by whether time windows constrain.

use super::exact::{HeldKarp, HELD_KARP_MAX_N};
use super::ils::IteratedLocalSearch;
use super::windows::{TimeWindows, WindowSearch, WindowSearchConfig};
use super::{check_request, Solution, SolveRequest, TspError, TspSolver};

/// The solver routelore uses: n <= 3 trivially, n <= [`DefaultSolver::exact_max_n`] by
/// Held-Karp (proven optimal), larger n by [`IteratedLocalSearch`]; with time windows that
/// constrain something, [`WindowSearch`] over those.
#[derive(Debug, Clone)]
pub struct DefaultSolver {
    /// Largest n solved exactly (at most [`HELD_KARP_MAX_N`]); 12 by default (< 1 ms).
    pub exact_max_n: usize,
    pub ils: IteratedLocalSearch,
    pub windows: WindowSearchConfig,
}

impl Default for DefaultSolver {
    fn default() -> Self {
        DefaultSolver {
            exact_max_n: 12,
            ils: IteratedLocalSearch::default(),
            windows: WindowSearchConfig::default(),
        }
    }
}

impl TspSolver for DefaultSolver {
    fn solve(&self, request: &SolveRequest<'_>) -> Result<Solution, TspError> {
        let n = check_request(request)?;
        if request.windows.is_some_and(TimeWindows::constrains) {
            // The search calls `self` back without the windows for its first phase.
            let search = WindowSearch {
                base: self,
                config: self.windows.clone(),
            };
            return search.solve(request);
        }
        if n <= self.exact_max_n.min(HELD_KARP_MAX_N) {
            HeldKarp.solve(request)
        } else {
            self.ils.solve(request)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tsp::{is_valid_tour, Budget, CostMatrix, DEFAULT_ITERATIONS};

    #[test]
    fn dispatches_small_instances_to_the_exact_solver() {
        let costs = CostMatrix::from_fn(9, |i, j| ((i * 5 + j * 3) % 7) as f64 + 1.0).unwrap();
        let sol = DefaultSolver::default()
            .solve(&SolveRequest::new(&costs, Budget::default(), 0))
            .unwrap();
        assert!(sol.stats.proven_optimal);
        assert!(is_valid_tour(&sol.tour, 9));
    }

    #[test]
    fn large_instances_use_local_search_with_the_default_iteration_count() {
        let costs = CostMatrix::from_fn(40, |i, j| ((i * 37 + j * 11) % 29) as f64).unwrap();
        let sol = DefaultSolver::default()
            .solve(&SolveRequest::new(&costs, Budget::default(), 0))
            .unwrap();
        assert!(!sol.stats.proven_optimal);
        assert_eq!(sol.stats.iterations, DEFAULT_ITERATIONS);
        assert!(is_valid_tour(&sol.tour, 40));
    }

    #[test]
    fn trivial_sizes() {
        for n in 1..=3 {
            let costs = CostMatrix::from_fn(n, |i, j| (i * 3 + j) as f64).unwrap();
            let sol = DefaultSolver::default()
                .solve(&SolveRequest::new(&costs, Budget::default(), 0))
                .unwrap();
            assert!(is_valid_tour(&sol.tour, n));
        }
        let empty = CostMatrix::new(0, vec![]).unwrap();
        let err = DefaultSolver::default().solve(&SolveRequest::new(&empty, Budget::default(), 0));
        assert_eq!(err, Err(TspError::Empty));
    }
}
