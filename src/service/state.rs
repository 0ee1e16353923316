//! What every handler shares: the store, the engine, the model being served (its slot is
//! in [`super::served`]), the solve slots and the training jobs.

use super::config::ServiceConfig;
use super::engine::RouteEngine;
use super::model_sync::ModelSync;
use super::served::ModelSlot;
use super::store::Store;
use super::training::JobRunner;
use super::travel::OsrmSource;
use metrics_exporter_prometheus::PrometheusHandle;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, Ordering};
use std::sync::Arc;
use tokio::sync::Semaphore;

pub struct Inner {
    pub config: ServiceConfig,
    pub store: Store,
    pub engine: Arc<dyn RouteEngine>,
    pub model: ModelSlot,
    /// Keeps `model` the database's active one.
    pub sync: Arc<ModelSync>,
    pub solves: Arc<Semaphore>,
    /// `POST /history` bodies being read and split (`max_concurrent_uploads`).
    pub uploads: Arc<Semaphore>,
    /// Routes being solved or waiting for a slot.
    pub queue_depth: AtomicI64,
    /// `POST /route` requests waiting for a solve slot (bounded by `max_waiting_solves`).
    pub waiting_solves: AtomicI64,
    /// Recent mean solve time in seconds (an exponential moving average, as `f64` bits; 0
    /// before the first solve): what `Retry-After` of a full queue is derived from.
    pub mean_solve_s: AtomicU64,
    /// `ok`, or the first problem SQLite's `PRAGMA quick_check` found at start-up
    /// (`not_checked` on PostgreSQL); not ready unless `ok` or `not_checked`.
    pub database_integrity: String,
    pub jobs: JobRunner,
    pub draining: AtomicBool,
    pub metrics: PrometheusHandle,
    /// The road-routing engine's client (`--osrm-url`), shared by every request.
    pub osrm: Option<Arc<OsrmSource>>,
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

    /// The recent mean solve time in seconds (0 before any solve).
    pub fn mean_solve_s(&self) -> f64 {
        f64::from_bits(self.mean_solve_s.load(Ordering::Relaxed))
    }

    /// Folds one solve's duration into the recent mean (weight 1/5, so a change in load
    /// shows within a few solves; the first solve sets it). A lost update between two
    /// concurrent solves only skips one sample, which an estimate can afford.
    pub fn record_solve_s(&self, seconds: f64) {
        let old = self.mean_solve_s();
        let new = if old > 0.0 {
            old + (seconds - old) / 5.0
        } else {
            seconds
        };
        self.mean_solve_s.store(new.to_bits(), Ordering::Relaxed);
    }
}
