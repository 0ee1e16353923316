//! Liveness, readiness, metrics and the API description.

use crate::service::state::AppState;
use crate::service::store::{INTEGRITY_NOT_CHECKED, INTEGRITY_OK};
use crate::service::telemetry::{SOLVES_WAITING, SOLVE_QUEUE_DEPTH};
use axum::extract::State;
use axum::http::{header, StatusCode};
use axum::response::IntoResponse;
use axum::Json;
use serde_json::json;
use std::sync::atomic::Ordering;

/// The committed API description, served as is.
pub const OPENAPI_YAML: &str = include_str!("../../../openapi.yaml");

pub async fn healthz() -> impl IntoResponse {
    Json(json!({"status": "ok"}))
}

/// Ready when the database answers (and SQLite's start-up check found it intact), a model
/// is loaded, and the server is not draining. A replica still serving an older model
/// because the active one failed to load stays ready (it serves; it never serves nothing)
/// and says why in `model_error`.
pub async fn readyz(State(state): State<AppState>) -> impl IntoResponse {
    let database = state.store.ping().await;
    let model_loaded = state.model.load().is_some();
    let draining = state.is_draining();
    let intact = matches!(
        state.database_integrity.as_str(),
        INTEGRITY_OK | INTEGRITY_NOT_CHECKED
    );
    let ready = database && intact && model_loaded && !draining;
    let status = if ready {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    let sync = state.sync.status();
    let body = json!({
        "ready": ready,
        "database": database,
        "database_integrity": state.database_integrity,
        "model_loaded": model_loaded,
        "serving_version": state.sync.serving_version(),
        "active_version": sync.active_version,
        "model_error": sync.model_error,
        "model_notifications": sync.model_notifications,
        "draining": draining,
        "backend": state.store.backend(),
    });
    (status, Json(body))
}

pub async fn metrics(State(state): State<AppState>) -> impl IntoResponse {
    metrics::gauge!(SOLVE_QUEUE_DEPTH).set(state.queue_depth.load(Ordering::SeqCst) as f64);
    metrics::gauge!(SOLVES_WAITING).set(state.waiting_solves.load(Ordering::SeqCst) as f64);
    (
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        state.metrics.render(),
    )
}

pub async fn openapi() -> impl IntoResponse {
    ([(header::CONTENT_TYPE, "application/yaml")], OPENAPI_YAML)
}
