//! What every handler shares: the store, the engine, the model being served, the solve
//! slots and the training jobs.

use super::config::ServiceConfig;
use super::engine::{Model, RouteEngine};
use super::jobs::JobRunner;
use super::store::Store;
use super::telemetry::ACTIVE_MODEL_VERSION;
use arc_swap::ArcSwapOption;
use metrics_exporter_prometheus::PrometheusHandle;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use tokio::sync::Semaphore;

/// The model requests are routed with. Swapped whole (arc-swap): a request holds the
/// `Arc` it started with, so a swap never shows it a half-loaded model.
#[derive(Debug)]
pub struct ServedModel {
    /// The database version, `None` for a `--model` file.
    pub version: Option<i64>,
    pub model: Model,
}

pub type ModelSlot = Arc<ArcSwapOption<ServedModel>>;

/// Puts `model` into `slot` and publishes its version as a metric.
pub fn serve_model(slot: &ModelSlot, model: ServedModel) {
    let version = model.version.unwrap_or(0);
    slot.store(Some(Arc::new(model)));
    metrics::gauge!(ACTIVE_MODEL_VERSION).set(version as f64);
}

pub struct Inner {
    pub config: ServiceConfig,
    pub store: Store,
    pub engine: Arc<dyn RouteEngine>,
    pub model: ModelSlot,
    pub solves: Arc<Semaphore>,
    /// Routes being solved or waiting for a slot.
    pub queue_depth: AtomicI64,
    /// `POST /route` requests waiting for a solve slot (bounded by `max_waiting_solves`).
    pub waiting_solves: std::sync::atomic::AtomicUsize,
    pub jobs: JobRunner,
    pub draining: AtomicBool,
    pub metrics: PrometheusHandle,
}

/// Cheap to clone; axum hands one to every handler.
#[derive(Clone)]
pub struct AppState(pub Arc<Inner>);

impl std::ops::Deref for AppState {
    type Target = Inner;
    fn deref(&self) -> &Inner {
        &self.0
    }
}

impl AppState {
    pub fn is_draining(&self) -> bool {
        self.draining.load(Ordering::SeqCst)
    }
}
