//! What every handler shares: the store, the engine, the model being served (its slot is
//! in [`super::served`]), the solve slots and the training jobs.

use super::config::ServiceConfig;
use super::engine::RouteEngine;
use super::jobs::JobRunner;
use super::served::ModelSlot;
use super::store::Store;
use metrics_exporter_prometheus::PrometheusHandle;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use tokio::sync::Semaphore;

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
