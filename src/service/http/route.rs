//! `POST /route` and `POST /routes`: validation at the edge, a bounded number of solves on
//! the blocking pool, and the active model read once per request.

use crate::service::dto::{
    BatchEntry, BatchRequest, BatchResponse, RouteRequest, RouteResponse, ValidRoute,
};
use crate::service::engine::{EngineError, RouteOutcome};
use crate::service::error::ApiError;
use crate::service::extract::{from_value, ApiJson};
use crate::service::served::ServedModel;
use crate::service::state::AppState;
use crate::service::telemetry::{SOLVES_REJECTED, SOLVE_DURATION};
use axum::extract::State;
use axum::Json;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::OwnedSemaphorePermit;

pub async fn route_one(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<RouteRequest>,
) -> Result<Json<RouteResponse>, ApiError> {
    let valid = request.validate(&state.config.limits)?;
    let served = served_model(&state)?;
    let permit = acquire_slot(&state).await?;
    solve(&state, served, valid, permit).await.map(Json)
}

/// A solve slot: at once when one is free, else after waiting in a bounded queue
/// (`max_waiting_solves`); a full queue answers 503 with `Retry-After` at once.
async fn acquire_slot(state: &AppState) -> Result<OwnedSemaphorePermit, ApiError> {
    if let Ok(permit) = state.solves.clone().try_acquire_owned() {
        return Ok(permit);
    }
    let limits = &state.config.limits;
    let waiting = state.waiting_solves.fetch_add(1, Ordering::SeqCst);
    let permit = if waiting < limits.max_waiting_solves {
        state.solves.clone().acquire_owned().await.ok()
    } else {
        None
    };
    state.waiting_solves.fetch_sub(1, Ordering::SeqCst);
    permit.ok_or_else(|| {
        metrics::counter!(SOLVES_REJECTED).increment(1);
        ApiError::Overloaded {
            detail: format!(
                "all {} solve slots are busy and {} requests are waiting; retry shortly",
                limits.max_concurrent_solves, limits.max_waiting_solves
            ),
            retry_after_s: 1,
        }
    })
}

/// A batch: each entry validated and solved on its own, results in request order. Entries
/// wait for solve slots instead of failing, since the batch itself is bounded.
pub async fn route_batch(
    State(state): State<AppState>,
    ApiJson(batch): ApiJson<BatchRequest>,
) -> Result<Json<BatchResponse>, ApiError> {
    let limit = state.config.limits.max_batch_routes;
    if batch.routes.len() > limit {
        return Err(ApiError::invalid(
            "routes",
            format!(
                "{} routes exceed this server's batch limit of {limit}",
                batch.routes.len()
            ),
        ));
    }
    let served = served_model(&state)?;
    let tasks: Vec<_> = batch
        .routes
        .into_iter()
        .enumerate()
        .map(|(i, value)| {
            let (state, served) = (state.clone(), served.clone());
            tokio::spawn(async move {
                batch_entry(&state, served, value)
                    .await
                    .map_err(|e| prefixed(e, i))
            })
        })
        .collect();
    let mut results = Vec::with_capacity(tasks.len());
    for task in tasks {
        let entry = match task.await {
            Ok(Ok(route)) => BatchEntry::Route(route),
            Ok(Err(err)) => BatchEntry::Error(err.problem()),
            Err(join) => BatchEntry::Error(ApiError::Internal(join.to_string()).problem()),
        };
        results.push(entry);
    }
    Ok(Json(BatchResponse { results }))
}

async fn batch_entry(
    state: &AppState,
    served: Arc<ServedModel>,
    value: serde_json::Value,
) -> Result<RouteResponse, ApiError> {
    let request: RouteRequest = from_value(value)?;
    let valid = request.validate(&state.config.limits)?;
    state.queue_depth.fetch_add(1, Ordering::SeqCst);
    let permit = state.solves.clone().acquire_owned().await;
    state.queue_depth.fetch_sub(1, Ordering::SeqCst);
    let permit = permit.map_err(|_| ApiError::Unavailable("the server is shutting down".into()))?;
    solve(state, served, valid, permit).await
}

/// Names a batch entry's field as `routes[i].field`.
fn prefixed(err: ApiError, i: usize) -> ApiError {
    match err {
        ApiError::InvalidField { field, detail } => ApiError::InvalidField {
            field: format!("routes[{i}].{field}"),
            detail,
        },
        ApiError::MalformedJson { field, detail } => ApiError::MalformedJson {
            field: Some(match field {
                Some(f) => format!("routes[{i}].{f}"),
                None => format!("routes[{i}]"),
            }),
            detail,
        },
        other => other,
    }
}

fn served_model(state: &AppState) -> Result<Arc<ServedModel>, ApiError> {
    state.model.load_full().ok_or_else(|| {
        ApiError::Unavailable(
            "no model loaded: train one with POST /train, activate one with POST /models/{version}/activate, or start with --model FILE".into(),
        )
    })
}

async fn solve(
    state: &AppState,
    served: Arc<ServedModel>,
    valid: ValidRoute,
    permit: OwnedSemaphorePermit,
) -> Result<RouteResponse, ApiError> {
    let engine = state.engine.clone();
    state.queue_depth.fetch_add(1, Ordering::SeqCst);
    let ValidRoute {
        instance,
        options,
        warnings,
    } = valid;
    let version = served.version;
    let method = options.method;
    let joined = tokio::task::spawn_blocking(move || {
        let _permit = permit;
        let started = Instant::now();
        let outcome = engine.route(&served.model, &instance, &options);
        (outcome, started.elapsed(), instance)
    })
    .await;
    state.queue_depth.fetch_sub(1, Ordering::SeqCst);
    let (outcome, elapsed, instance) =
        joined.map_err(|err| ApiError::Internal(format!("solver task: {err}")))?;
    metrics::histogram!(SOLVE_DURATION).record(elapsed.as_secs_f64());
    let outcome: RouteOutcome = outcome.map_err(engine_error)?;
    let nodes = instance.nodes();
    let sequence = outcome
        .sequence
        .iter()
        .map(|&i| nodes.get(i).map(|s| s.id.clone()))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| ApiError::Internal("engine returned a node outside the route".into()))?;
    let mut all_warnings = warnings;
    all_warnings.extend(outcome.warnings);
    Ok(RouteResponse {
        sequence,
        zone_sequence: outcome.zone_sequence,
        total_travel_time_s: outcome.total_travel_time_s,
        transitions: outcome.transitions,
        method: method.as_str(),
        model_version: version,
        solve_ms: elapsed.as_secs_f64() * 1e3,
        warnings: all_warnings,
    })
}

fn engine_error(err: EngineError) -> ApiError {
    match err {
        EngineError::NotAvailable(detail) => ApiError::Unavailable(detail),
        EngineError::BadModel(detail) => {
            ApiError::Unavailable(format!("the served model cannot route: {detail}"))
        }
        EngineError::BadInput(detail) => ApiError::invalid("stops", detail),
        EngineError::Cancelled => ApiError::Unavailable("the solve was cancelled".into()),
        EngineError::Failed(detail) => ApiError::Internal(detail),
    }
}
