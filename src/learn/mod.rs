//! The zone model, the two-stage router and the structured perceptron (METHOD.md).
//!
//! - [`zone_model`]: label-weighted zone transition counts per station, smoothed
//!   probabilities with optional backoff through the zone-id hierarchy, leave-one-out;
//! - [`instance`]: a route's zones interned to small integers, centroids, travel times;
//! - [`stage1`]: the zone order (distance, markov, markov+distance, sop) and its features;
//! - [`stage2`]: the stop order with zone-order penalties and its features;
//! - [`router`]: both stages for one route instance;
//! - [`perceptron`], [`train`]: the structured perceptron for both stages;
//! - [`model`]: the versioned JSON model artifact;
//! - [`split`], [`protocol`]: the evaluation protocol (train/test split, method names, scoring).
//!
//! Training and routing take the TSP oracle as `&dyn TspSolver`: the method treats it as
//! a black box.

pub mod instance;
pub mod model;
pub mod perceptron;
pub mod protocol;
pub mod router;
pub mod split;
pub mod stage1;
pub mod stage2;
pub mod train;
pub mod zone_model;

#[cfg(test)]
pub(crate) mod testutil;

pub use instance::{InstanceZones, TravelTimes};
pub use model::{Model, ModelError, ModelParams, StationModel, TrainingSummary, Weights};
pub use protocol::{HeldOutRoute, MethodSpec, TrainingLabels};
pub use router::{RouteOptions, RoutePlan, RouteWarning, Router, StopMethod, ZoneDirection};
pub use split::{split_routes, Split, SplitSpec};
pub use stage1::ZoneMethod;
pub use stage2::{ArcClass, ClassCounts};
pub use train::{
    train, NoProgress, Progress, Stage1Setting, Stage2Setting, TrainOptions, TrainProgress,
    Validation,
};
pub use zone_model::{Backoff, LabelWeights, ZoneModel, ZoneModelParams};

use crate::tsp::{Budget, CostMatrix, SolveRequest, TspError, TspSolver};
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use thiserror::Error;

/// Why routing or training failed.
#[derive(Debug, Error)]
pub enum LearnError {
    #[error("TSP solver failed: {0}")]
    Tsp(#[from] TspError),
    #[error("cancelled")]
    Cancelled,
    #[error("no training routes")]
    NoRoutes,
    #[error("invalid option `{field}`: {reason}")]
    InvalidOption { field: &'static str, reason: String },
}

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
/// solver, a warm start is passed through only when it fits the matrix.
pub(crate) fn solve_tour(
    solver: &dyn TspSolver,
    costs: &CostMatrix,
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
    Ok(solver.solve(&request)?.tour)
}
