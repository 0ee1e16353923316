//! The seam between the service and the learning core's CPU-heavy work: routing one
//! instance with a model, training one station, and scoring a model on a holdout. Handlers
//! and training tasks call these three only through the [`RouteEngine`] trait (so tests can
//! replace them with a controllable double); [`LearnEngine`] implements them with
//! `crate::learn` (the two-stage router, the structured perceptron) and `crate::score`.
//!
//! What the seam does not cover, the service calls in the core directly, as the CLI does:
//! reading stored routes back ([`crate::data::stored`]), the chronological holdout split,
//! the planned call counts, and assembling the station models into one model
//! (`crate::learn`).

use crate::domain::{HistoricalRoute, RouteInstance, ZoneId};
use crate::learn::{self, HeldOutRoute, ModelParams, Router, StationResult, TrainOptions};
use crate::tsp::{DefaultSolver, Schedule, Solution, SolveRequest, TspError, TspSolver};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// A loaded model: the learning core's versioned artifact, parsed once when activated.
pub type Model = learn::Model;

/// Parses a stored or file artifact; errors say why it cannot be served.
pub fn parse_model(artifact_json: &str) -> Result<Model, EngineError> {
    learn::Model::from_reader(artifact_json.as_bytes())
        .map_err(|err| EngineError::BadModel(err.to_string()))
}

/// The warning a route gets when the time cap, not the iteration budget, ended a solve.
pub const TIME_CAP_WARNING: &str =
    "the time budget stopped the solver before its iteration budget: this route may differ between runs";

/// Counts of each zone-transition class along the returned tour (docs/method.md, "Zone-order
/// classes").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Transitions {
    pub same: u32,
    pub next: u32,
    pub next2: u32,
    pub prev: u32,
    pub prev2: u32,
    pub far: u32,
}

/// The engine's answer for one route.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteOutcome {
    /// Node indices, station (0) first, each node once.
    pub sequence: Vec<usize>,
    pub zone_sequence: Vec<ZoneId>,
    pub total_travel_time_s: f64,
    pub transitions: Transitions,
    /// When each node of `sequence` is reached, and the return (see [`learn::RoutePlan`]).
    pub schedule: Schedule,
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EngineError {
    #[error("{0}")]
    NotAvailable(String),
    #[error("the model cannot be used: {0}")]
    BadModel(String),
    #[error("{0}")]
    BadInput(String),
    #[error("cancelled")]
    Cancelled,
    #[error("{0}")]
    Failed(String),
}

/// Routing and training. Implementations are synchronous and CPU-bound: the service calls
/// `route` on the blocking pool and `train_station` on its own training threads.
pub trait RouteEngine: Send + Sync + 'static {
    /// Routes one instance; stops soon after `cancel` is set (the client hung up) and then
    /// answers [`EngineError::Cancelled`], so the solve slot is not held for nobody.
    fn route(
        &self,
        model: &Model,
        instance: &RouteInstance,
        options: &learn::RouteOptions,
        cancel: &Arc<AtomicBool>,
    ) -> Result<RouteOutcome, EngineError>;

    /// Trains one station on its routes (the library's [`learn::train_station`]); reports
    /// the station's progress as it goes and stops soon after `cancel` is set.
    fn train_station(
        &self,
        routes: &[&HistoricalRoute],
        params: &ModelParams,
        options: &TrainOptions,
        progress: &dyn learn::Progress,
        cancel: &Arc<AtomicBool>,
    ) -> Result<StationResult, EngineError>;

    /// The mean LMRRC score of `model` on `routes` (lower is better); `if_better`
    /// activation compares the new model with the active one on the same holdout.
    /// Calls `progress(done, total)` with the routes scored so far of those it will score.
    fn score(
        &self,
        model: &Model,
        routes: &[&HistoricalRoute],
        progress: &dyn Fn(u64, u64),
    ) -> Result<f64, EngineError>;
}

/// The learning core behind the service.
#[derive(Debug, Clone, Default)]
pub struct LearnEngine {
    solver: DefaultSolver,
}

/// Wraps the solver to notice when a call's deadline (not its iteration budget) ended it:
/// the one case in which a seeded route is not reproducible.
struct CapWatch<'a> {
    inner: &'a dyn TspSolver,
    capped: AtomicBool,
}

impl TspSolver for CapWatch<'_> {
    fn solve(&self, request: &SolveRequest<'_>) -> Result<Solution, TspError> {
        let solution = self.inner.solve(request)?;
        let ran_out = solution.stats.stopped_by_budget
            && request.budget.deadline.is_some_and(|d| Instant::now() >= d);
        if ran_out {
            self.capped.store(true, Ordering::Relaxed);
        }
        Ok(solution)
    }
}

impl RouteEngine for LearnEngine {
    fn route(
        &self,
        model: &Model,
        instance: &RouteInstance,
        options: &learn::RouteOptions,
        cancel: &Arc<AtomicBool>,
    ) -> Result<RouteOutcome, EngineError> {
        let watch = CapWatch {
            inner: &self.solver,
            capped: AtomicBool::new(false),
        };
        let plan = Router::new(model, &watch)
            .route(instance, options, Some(cancel))
            .map_err(|e| EngineError::Failed(e.to_string()))?;
        // A cancelled TSP call returns its best tour so far, not an error: nobody waits for
        // this route, so it is not passed off as an answer.
        if cancel.load(Ordering::SeqCst) {
            return Err(EngineError::Cancelled);
        }
        let mut warnings: Vec<String> = plan.warnings.iter().map(ToString::to_string).collect();
        if watch.capped.load(Ordering::Relaxed) {
            warnings.push(TIME_CAP_WARNING.to_owned());
        }
        let counts = plan.class_counts.unwrap_or_default();
        let count = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
        Ok(RouteOutcome {
            sequence: plan.order,
            schedule: plan.schedule,
            zone_sequence: plan.zone_sequence,
            total_travel_time_s: plan.travel_time_s,
            transitions: Transitions {
                same: count(counts.same),
                next: count(counts.next),
                next2: count(counts.next2),
                prev: count(counts.prev),
                prev2: count(counts.prev2),
                far: count(counts.far),
            },
            warnings,
        })
    }

    fn train_station(
        &self,
        routes: &[&HistoricalRoute],
        params: &ModelParams,
        options: &TrainOptions,
        progress: &dyn learn::Progress,
        cancel: &Arc<AtomicBool>,
    ) -> Result<StationResult, EngineError> {
        learn::train_station(
            routes,
            params,
            options,
            &self.solver,
            progress,
            Some(cancel),
        )
        .map_err(|e| match e {
            learn::LearnError::Cancelled => EngineError::Cancelled,
            other => EngineError::Failed(other.to_string()),
        })
    }

    /// Mean LMRRC route score (sop, default budget) over the holdout routes that have travel
    /// times (the score needs them).
    fn score(
        &self,
        model: &Model,
        routes: &[&HistoricalRoute],
        progress: &dyn Fn(u64, u64),
    ) -> Result<f64, EngineError> {
        let router = Router::new(model, &self.solver);
        let options = learn::RouteOptions::default();
        // The CLI's scorer: a route without a travel matrix cannot be scored.
        let held: Vec<HeldOutRoute> = routes.iter().filter_map(|r| HeldOutRoute::new(r)).collect();
        let total = held.len() as u64;
        progress(0, total);
        let mut scores = Vec::new();
        for route in &held {
            let plan = router
                .route(route.route.instance(), &options, None)
                .map_err(|e| EngineError::Failed(e.to_string()))?;
            scores.push(route.stop_score(&plan.order));
            progress(scores.len() as u64, total);
        }
        if scores.is_empty() {
            return Err(EngineError::BadInput(
                "no holdout route has travel times to score".into(),
            ));
        }
        Ok(scores.iter().sum::<f64>() / scores.len() as f64)
    }
}

/// The engine `routelore serve` runs with.
pub fn default_engine() -> Arc<dyn RouteEngine> {
    Arc::new(LearnEngine::default())
}
