//! `GET /models`, `GET /models/{version}`, `POST /models/{version}/activate`.

use super::path_number;
use crate::service::dto::{ModelResponse, ModelsResponse};
use crate::service::engine::parse_model;
use crate::service::error::ApiError;
use crate::service::state::AppState;
use crate::service::store::ModelRow;
use crate::service::time::format_rfc3339_ms;
use axum::extract::{Path, State};
use axum::Json;

fn response(row: ModelRow, serving: Option<i64>) -> ModelResponse {
    let json = |text: &str| serde_json::from_str(text).unwrap_or(serde_json::Value::Null);
    ModelResponse {
        version: row.version,
        created_at: format_rfc3339_ms(row.created_at_ms),
        format_version: row.format_version,
        job_id: row.job_id,
        active: row.active,
        serving: serving == Some(row.version),
        metadata: json(&row.metadata),
        metrics: json(&row.metrics),
    }
}

fn serving_version(state: &AppState) -> Option<i64> {
    state.model.load().as_ref().and_then(|m| m.version)
}

pub async fn list(State(state): State<AppState>) -> Result<Json<ModelsResponse>, ApiError> {
    let rows = state.store.list_models().await?;
    let serving = serving_version(&state);
    let active_version = rows.iter().find(|r| r.active).map(|r| r.version);
    Ok(Json(ModelsResponse {
        active_version,
        serving_version: serving,
        models: rows.into_iter().map(|r| response(r, serving)).collect(),
    }))
}

pub async fn show(
    State(state): State<AppState>,
    Path(version): Path<String>,
) -> Result<Json<ModelResponse>, ApiError> {
    let version = path_number("version", &version)?;
    let row = state
        .store
        .get_model(version)
        .await?
        .ok_or_else(|| ApiError::NotFound(format!("model version {version} does not exist")))?;
    Ok(Json(response(row, serving_version(&state))))
}

/// Rolls forward or back: the model is parsed before anything changes, so a model that
/// cannot be served is never made active.
pub async fn activate(
    State(state): State<AppState>,
    Path(version): Path<String>,
) -> Result<Json<ModelResponse>, ApiError> {
    let version = path_number("version", &version)?;
    let missing = || ApiError::NotFound(format!("model version {version} does not exist"));
    let artifact = state
        .store
        .model_artifact(version)
        .await?
        .ok_or_else(missing)?;
    let model = parse_model(&artifact).map_err(|err| {
        ApiError::Conflict(format!("model version {version} cannot be served: {err}"))
    })?;
    if !state.store.activate_model(version).await? {
        return Err(missing());
    }
    // Here at once; the other replicas hear of it from the database.
    state.sync.serve(version, model).await;
    tracing::info!(version, "model activated");
    let row = state.store.get_model(version).await?.ok_or_else(missing)?;
    Ok(Json(response(row, Some(version))))
}
