//! The TSP oracle that both stages and all learning call.
//!
//! One trait, [`TspSolver`]: an asymmetric cost matrix, node 0 fixed as the start (the
//! station), a [`Budget`], a seed and an optional warm-start tour in; the best tour found
//! and its statistics out. Budgets, seeds and cancellation are passed in, never global.
//! This file holds that vocabulary; `default.rs` the solver routelore uses (the windows
//! search depends on the vocabulary, and the vocabulary's request carries the windows, so
//! both stay in the parent module rather than a sibling). The TSPLIB readers the CLI uses
//! live in [`crate::data::tsplib`].

mod construct;
mod default;
mod exact;
mod ils;
mod ils_driver;
mod local_search;
mod neighbors;
pub mod windows;

pub use construct::Construction;
pub use default::DefaultSolver;
pub use exact::{HeldKarp, HELD_KARP_MAX_N};
pub use ils::{IlsConfig, IteratedLocalSearch, DEFAULT_ITERATIONS};
pub use ils_driver::MAX_MARGIN_DOUBLINGS;
pub use local_search::MoveSet;
pub use neighbors::Neighbors;
pub use windows::{Schedule, TimeWindows, Visit, WindowSearch, WindowSearchConfig};

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use thiserror::Error;

/// A dense n x n asymmetric cost matrix, row-major: `cost(i, j)` is the cost of arc i -> j.
/// Finite entries only (checked by [`CostMatrix::new`]); the diagonal is never read.
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    n: usize,
    data: Vec<f64>,
}

impl CostMatrix {
    pub fn new(n: usize, data: Vec<f64>) -> Result<Self, TspError> {
        if data.len() != n * n {
            return Err(TspError::NotSquare { n, len: data.len() });
        }
        if let Some(k) = data
            .iter()
            .enumerate()
            .position(|(k, v)| k / n != k % n && !v.is_finite())
        {
            return Err(TspError::NonFinite {
                row: k / n,
                col: k % n,
            });
        }
        Ok(CostMatrix { n, data })
    }

    /// Builds the matrix from a function of (i, j); the diagonal is set to 0.
    pub fn from_fn(n: usize, mut f: impl FnMut(usize, usize) -> f64) -> Result<Self, TspError> {
        let mut data = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                data.push(if i == j { 0.0 } else { f(i, j) });
            }
        }
        Self::new(n, data)
    }

    #[inline]
    pub fn n(&self) -> usize {
        self.n
    }

    #[inline]
    pub fn cost(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.n + j]
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// Cost of the closed tour (back to its first node).
    pub fn tour_cost(&self, tour: &[usize]) -> f64 {
        if tour.len() < 2 {
            return 0.0;
        }
        let path: f64 = tour.windows(2).map(|w| self.cost(w[0], w[1])).sum();
        path + self.cost(tour[tour.len() - 1], tour[0])
    }
}

/// When the solver must stop. All limits are optional; with none, a solver stops at its
/// own convergence criterion. The same seed and iteration limit give the same tour; a
/// deadline makes the result depend on machine speed.
#[derive(Debug, Clone, Default)]
pub struct Budget {
    pub deadline: Option<Instant>,
    pub max_iterations: Option<u64>,
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Budget {
    /// A budget of `ms` milliseconds from now.
    pub fn millis(ms: u64) -> Self {
        Budget {
            deadline: Some(Instant::now() + Duration::from_millis(ms)),
            ..Budget::default()
        }
    }

    /// An iteration budget (deterministic).
    pub fn iterations(n: u64) -> Self {
        Budget {
            max_iterations: Some(n),
            ..Budget::default()
        }
    }

    pub fn with_cancel(mut self, flag: Arc<AtomicBool>) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// True once cancelled or past the deadline. Cheap enough to call in inner loops.
    #[inline]
    pub fn expired(&self) -> bool {
        if let Some(flag) = &self.cancel {
            if flag.load(Ordering::Relaxed) {
                return true;
            }
        }
        matches!(self.deadline, Some(d) if Instant::now() >= d)
    }

    pub fn is_cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    }
}

/// One call to the oracle.
#[derive(Debug, Clone)]
pub struct SolveRequest<'a> {
    pub costs: &'a CostMatrix,
    pub budget: Budget,
    pub seed: u64,
    /// A tour to start from (a permutation of 0..n starting at 0), e.g. last epoch's prediction.
    pub warm_start: Option<&'a [usize]>,
    /// Time windows to keep (first the tour's time warp, then its cost, is minimised).
    /// Solvers that know nothing of windows ignore them; [`DefaultSolver`] keeps them.
    pub windows: Option<&'a TimeWindows>,
}

impl<'a> SolveRequest<'a> {
    pub fn new(costs: &'a CostMatrix, budget: Budget, seed: u64) -> Self {
        SolveRequest {
            costs,
            budget,
            seed,
            warm_start: None,
            windows: None,
        }
    }

    pub fn warm(mut self, tour: &'a [usize]) -> Self {
        self.warm_start = Some(tour);
        self
    }

    pub fn with_windows(mut self, windows: &'a TimeWindows) -> Self {
        self.windows = Some(windows);
        self
    }
}

#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolveStats {
    pub iterations: u64,
    pub elapsed: Duration,
    /// True when the deadline, iteration limit or cancellation ended the search.
    pub stopped_by_budget: bool,
    /// True when the tour is proven optimal (exact DP, or n <= 3).
    pub proven_optimal: bool,
}

/// The oracle's answer: a cycle starting at node 0, and its cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    pub tour: Vec<usize>,
    pub cost: f64,
    pub stats: SolveStats,
}

#[derive(Debug, Clone, PartialEq, Error)]
pub enum TspError {
    #[error("cost matrix must be n x n: n = {n}, {len} entries")]
    NotSquare { n: usize, len: usize },
    #[error("cost ({row}, {col}) is not finite")]
    NonFinite { row: usize, col: usize },
    #[error("warm-start tour is not a permutation of 0..{n} starting at 0")]
    BadWarmStart { n: usize },
    #[error("cost matrix is empty")]
    Empty,
    #[error("exact solver takes at most {max} nodes, got {n}")]
    TooLargeForExact { n: usize, max: usize },
    #[error("time windows for {n} nodes need {n} service times and windows, got {service} and {windows}")]
    WindowsShape {
        n: usize,
        service: usize,
        windows: usize,
    },
    #[error("node {node}: service time or time window is not a valid interval")]
    BadWindow { node: usize },
    #[error("travel times must be non-negative")]
    NegativeTime,
    #[error("the lateness weight must be finite and positive, got {weight}")]
    BadLatenessWeight { weight: f64 },
}

/// The one solver interface the rest of routelore calls. Implementations are pure
/// (no global state) and deterministic for a given request without a deadline.
pub trait TspSolver: Send + Sync {
    fn solve(&self, request: &SolveRequest<'_>) -> Result<Solution, TspError>;
}

/// Validates the request (non-empty matrix, warm start a tour of it); returns n.
pub(crate) fn check_request(request: &SolveRequest<'_>) -> Result<usize, TspError> {
    let n = request.costs.n();
    if n == 0 {
        return Err(TspError::Empty);
    }
    match request.warm_start {
        Some(tour) if !is_valid_tour(tour, n) => Err(TspError::BadWarmStart { n }),
        _ => Ok(n),
    }
}

/// The optimal tour for n <= 3 (for n = 3, the cheaper of the two directions).
pub(crate) fn trivial_solution(costs: &CostMatrix, started: Instant) -> Solution {
    let n = costs.n();
    let mut tour: Vec<usize> = (0..n).collect();
    if n == 3 && costs.tour_cost(&[0, 2, 1]) < costs.tour_cost(&tour) {
        tour = vec![0, 2, 1];
    }
    Solution {
        cost: costs.tour_cost(&tour),
        tour,
        stats: SolveStats {
            iterations: 0,
            elapsed: started.elapsed(),
            stopped_by_budget: false,
            proven_optimal: true,
        },
    }
}

/// Checks that `tour` is a permutation of 0..n starting at 0.
pub fn is_valid_tour(tour: &[usize], n: usize) -> bool {
    if tour.len() != n || tour.first() != Some(&0) {
        return false;
    }
    let mut seen = vec![false; n];
    tour.iter()
        .all(|&v| v < n && !std::mem::replace(&mut seen[v], true))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tour_cost_closes_the_cycle() {
        let m = CostMatrix::from_fn(3, |i, j| (i * 10 + j) as f64).unwrap();
        assert_eq!(m.tour_cost(&[0, 1, 2]), 1.0 + 12.0 + 20.0);
    }

    #[test]
    fn tour_validity() {
        assert!(is_valid_tour(&[0, 2, 1], 3));
        assert!(!is_valid_tour(&[1, 0, 2], 3));
        assert!(!is_valid_tour(&[0, 1, 1], 3));
        assert!(!is_valid_tour(&[0, 1], 3));
    }

    #[test]
    fn cancelled_budget_expires() {
        let flag = Arc::new(AtomicBool::new(false));
        let b = Budget::default().with_cancel(flag.clone());
        assert!(!b.expired());
        flag.store(true, Ordering::Relaxed);
        assert!(b.expired());
    }
}
