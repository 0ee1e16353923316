//! One TSP call as routing and training make it: a serialisable budget, the learning
//! code's conventions for tiny tours and warm starts.

use crate::tsp::{Budget, CostMatrix, SolveRequest, TimeWindows, TspError, TspSolver};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// The budget of one TSP call, in a serialisable form (a [`Budget`] holds an `Instant`).
/// With neither limit the solver stops at its own convergence criterion (deterministic).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveBudget {
    pub iterations: Option<u64>,
    pub millis: Option<u64>,
}

impl SolveBudget {
    /// The solver budget for one call starting now.
    pub fn to_budget(&self, cancel: Option<&Arc<AtomicBool>>) -> Budget {
        let mut budget = match self.millis {
            Some(ms) => Budget::millis(ms),
            None => Budget::default(),
        };
        budget.max_iterations = self.iterations;
        if let Some(flag) = cancel {
            budget = budget.with_cancel(flag.clone());
        }
        budget
    }
}

/// One TSP call with the learning code's conventions: tours of one or two nodes need no
/// solver, a warm start is passed through only when it fits the matrix, time windows (see
/// [`crate::tsp::windows`]) are kept when given.
pub(crate) fn solve_timed_tour(
    solver: &dyn TspSolver,
    costs: &CostMatrix,
    windows: Option<&TimeWindows>,
    budget: &SolveBudget,
    cancel: Option<&Arc<AtomicBool>>,
    seed: u64,
    warm: Option<&[usize]>,
) -> Result<Vec<usize>, TspError> {
    let n = costs.n();
    if n <= 2 {
        return Ok((0..n).collect());
    }
    let mut request = SolveRequest::new(costs, budget.to_budget(cancel), seed);
    if let Some(tour) = warm.filter(|t| crate::tsp::is_valid_tour(t, n)) {
        request = request.warm(tour);
    }
    if let Some(w) = windows {
        request = request.with_windows(w);
    }
    Ok(solver.solve(&request)?.tour)
}
