//! The model being served: one slot, swapped whole. Its own module (not part of `state`)
//! because both `state` (which owns the slot and the job runner) and `jobs` (which activates
//! a trained model) need it; living in `state` made `jobs` and `state` import each other.

use super::engine::Model;
use super::telemetry::ACTIVE_MODEL_VERSION;
use arc_swap::ArcSwapOption;
use std::sync::Arc;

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
