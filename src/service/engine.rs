//! The seam between the service and the learning core: routing one instance with a model,
//! and training a model from stored history. Handlers and the job runner call only this
//! trait, so plugging in the learning core changes this one file.
//!
//! Until `src/learn` provides the two-stage router and the perceptron trainer, the built-in
//! engine is [`NotBuiltIn`]: it refuses both with a clear 503 rather than route badly.

use crate::domain::{RouteInstance, ZoneId};
use crate::service::store::HistoryRecord;
use serde::{Deserialize, Serialize};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

/// A loaded model: the artifact JSON, parsed once when it is activated.
/// (Becomes the learning core's model artifact type when it lands.)
pub type Model = serde_json::Value;

/// Parses a stored or file artifact; errors say why it cannot be served.
pub fn parse_model(artifact_json: &str) -> Result<Model, EngineError> {
    serde_json::from_str(artifact_json).map_err(|err| EngineError::BadModel(err.to_string()))
}

/// How to route: the methods METHOD.md keeps selectable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    Sop,
    MarkovDistance,
    Markov,
    Distance,
    TravelTime,
}

impl Method {
    pub const ALL: [Method; 5] = [
        Method::Sop,
        Method::MarkovDistance,
        Method::Markov,
        Method::Distance,
        Method::TravelTime,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Method::Sop => "sop",
            Method::MarkovDistance => "markov_distance",
            Method::Markov => "markov",
            Method::Distance => "distance",
            Method::TravelTime => "travel_time",
        }
    }

    pub fn parse(text: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.as_str() == text)
    }
}

/// Validated options of one routing call.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteOptions {
    pub method: Method,
    pub time_budget: Duration,
    pub seed: u64,
    /// Metres per second for great-circle travel times when the route has no matrix.
    pub speed_m_per_s: f64,
}

/// Counts of each zone-transition class along the returned tour (METHOD.md, stage 2).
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
    pub warnings: Vec<String>,
}

/// What a training job asks for, as the engine sees it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrainSpec {
    /// The learning core's parameters, as the client sent them (`{}` for defaults).
    pub params: serde_json::Value,
    pub seed: u64,
}

/// Where a training run is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainProgress {
    pub phase: String,
    pub epoch: Option<u32>,
    pub done: u64,
    pub total: u64,
}

/// A trained model, ready to store.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainedModel {
    pub artifact_json: String,
    pub format_version: i64,
    /// JSON object (stations, zone counts, weights summary...).
    pub metadata: serde_json::Value,
    /// JSON object of training metrics.
    pub metrics: serde_json::Value,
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
/// `route` on the blocking pool and `train` on its own training threads.
pub trait RouteEngine: Send + Sync + 'static {
    fn route(
        &self,
        model: &Model,
        instance: &RouteInstance,
        options: &RouteOptions,
    ) -> Result<RouteOutcome, EngineError>;

    /// Trains on `history`; calls `progress` as it goes and stops soon after `cancel` is set.
    fn train(
        &self,
        history: &[HistoryRecord],
        spec: &TrainSpec,
        progress: &dyn Fn(TrainProgress),
        cancel: &AtomicBool,
    ) -> Result<TrainedModel, EngineError>;

    /// The mean LMRRC score of `model` on `routes` (lower is better); `if_better`
    /// activation compares the new model with the active one on the same holdout.
    fn score(&self, model: &Model, routes: &[HistoryRecord]) -> Result<f64, EngineError>;
}

/// The engine used until the learning core lands: refuses, never guesses.
#[derive(Debug, Clone, Copy, Default)]
pub struct NotBuiltIn;

const MISSING: &str =
    "routing and training are not built into this server yet (the learning core, src/learn, has no router or trainer)";

impl RouteEngine for NotBuiltIn {
    fn route(
        &self,
        _: &Model,
        _: &RouteInstance,
        _: &RouteOptions,
    ) -> Result<RouteOutcome, EngineError> {
        Err(EngineError::NotAvailable(MISSING.into()))
    }

    fn train(
        &self,
        _: &[HistoryRecord],
        _: &TrainSpec,
        _: &dyn Fn(TrainProgress),
        _: &AtomicBool,
    ) -> Result<TrainedModel, EngineError> {
        Err(EngineError::NotAvailable(MISSING.into()))
    }

    fn score(&self, _: &Model, _: &[HistoryRecord]) -> Result<f64, EngineError> {
        Err(EngineError::NotAvailable(MISSING.into()))
    }
}

/// The engine `routelore serve` runs with.
pub fn default_engine() -> Arc<dyn RouteEngine> {
    Arc::new(NotBuiltIn)
}
