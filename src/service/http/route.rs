//! `POST /route` and `POST /routes`: validation at the edge, a bounded number of solves on
//! the blocking pool, and the active model read once per request.

use crate::service::dto::{
    BatchEntry, BatchRequest, BatchResponse, LineString, RouteRequest, RouteResponse,
    ScheduleEntry, ValidRoute,
};
use crate::service::engine::{EngineError, RouteOutcome};
use crate::service::error::ApiError;
use crate::service::extract::{from_value, ApiJson};
use crate::service::served::ServedModel;
use crate::service::state::AppState;
use crate::service::telemetry::{
    SOLVES_ABANDONED, SOLVES_REJECTED, SOLVE_DURATION, TRAVEL_TIME_SOURCE,
};
use crate::service::travel::{source_geometry, source_times};
use axum::extract::State;
use axum::Json;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::OwnedSemaphorePermit;

/// The longest `Retry-After` a full queue answers: past a minute an estimate from recent
/// solves says little, and a client should rather look elsewhere.
const RETRY_AFTER_CAP_S: u32 = 60;

pub async fn route_one(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<RouteRequest>,
) -> Result<Json<RouteResponse>, ApiError> {
    let valid = request.validate(&state.config.limits)?;
    let served = served_model(&state)?;
    let valid = with_travel_times(&state, &served, valid).await?;
    // Counted while waiting and while solving, released however this future ends.
    let _queued = Place::take(&state.queue_depth);
    let permit = acquire_slot(&state).await?;
    solve(&state, served, valid, permit).await.map(Json)
}

/// A counter's unit held by a request: taken with an increment, given back by `Drop`. axum
/// drops a handler's future when its client hangs up, so a decrement written after an
/// `.await` would never run and the count would drift up for good.
struct Place<'a> {
    counter: &'a AtomicI64,
    /// The count before this place was taken.
    before: i64,
}

impl<'a> Place<'a> {
    fn take(counter: &'a AtomicI64) -> Self {
        let before = counter.fetch_add(1, Ordering::SeqCst);
        Place { counter, before }
    }
}

impl Drop for Place<'_> {
    fn drop(&mut self) {
        self.counter.fetch_sub(1, Ordering::SeqCst);
    }
}

/// A solve slot: at once when one is free, else after waiting in a bounded queue
/// (`max_waiting_solves`); a full queue answers 503 with `Retry-After` at once.
async fn acquire_slot(state: &AppState) -> Result<OwnedSemaphorePermit, ApiError> {
    if let Ok(permit) = state.solves.clone().try_acquire_owned() {
        return Ok(permit);
    }
    let limits = &state.config.limits;
    // Taken before looking, so two requests cannot both see the last free place.
    let waiting = Place::take(&state.waiting_solves);
    let permit = if usize::try_from(waiting.before).is_ok_and(|n| n < limits.max_waiting_solves) {
        state.solves.clone().acquire_owned().await.ok()
    } else {
        None
    };
    drop(waiting);
    permit.ok_or_else(|| {
        metrics::counter!(SOLVES_REJECTED).increment(1);
        ApiError::Overloaded {
            detail: format!(
                "all {} solve slots are busy and {} requests are waiting; retry shortly",
                limits.max_concurrent_solves, limits.max_waiting_solves
            ),
            retry_after_s: retry_after_s(state),
        }
    })
}

/// When a retry might find a place: the requests ahead of it (waiting plus solving) times
/// the recent mean solve time, shared among the slots; rounded up, 1 to 60 s.
fn retry_after_s(state: &AppState) -> u32 {
    let slots = state.config.limits.max_concurrent_solves.max(1) as f64;
    let ahead = state.waiting_solves.load(Ordering::SeqCst).max(0) as f64 + slots;
    let estimate = (ahead * state.mean_solve_s() / slots).ceil();
    if estimate.is_finite() {
        // In range after the clamp, so the cast neither truncates nor wraps.
        estimate.clamp(1.0, f64::from(RETRY_AFTER_CAP_S)) as u32
    } else {
        1
    }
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
    let mut tasks = AbortOnDrop(Vec::with_capacity(batch.routes.len()));
    for (i, value) in batch.routes.into_iter().enumerate() {
        let (state, served) = (state.clone(), served.clone());
        tasks.0.push(tokio::spawn(async move {
            batch_entry(&state, served, value)
                .await
                .map_err(|e| prefixed(e, i))
        }));
    }
    let mut results = Vec::with_capacity(tasks.0.len());
    for task in &mut tasks.0 {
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
    let valid = with_travel_times(state, &served, valid).await?;
    let _queued = Place::take(&state.queue_depth);
    let permit = state.solves.clone().acquire_owned().await;
    let permit = permit.map_err(|_| ApiError::Unavailable("the server is shutting down".into()))?;
    solve(state, served, valid, permit).await
}

/// A batch's entry tasks, aborted when the batch's handler is dropped (its client hung up):
/// spawned tasks outlive the handler otherwise, and would wait for and take solve slots
/// for an answer nobody reads. Aborting drops each entry's future, whose
/// [`CancelOnDrop`] then stops its solve.
struct AbortOnDrop(Vec<tokio::task::JoinHandle<Result<RouteResponse, ApiError>>>);

impl Drop for AbortOnDrop {
    fn drop(&mut self) {
        for task in &self.0 {
            task.abort();
        }
    }
}

/// Held by a solve's future while the engine runs on the blocking pool: if the future is
/// dropped first (the client hung up), sets the engine's cancel flag, so the solve stops
/// and frees its slot instead of running to its full budget, and counts it.
struct CancelOnDrop {
    cancel: Arc<AtomicBool>,
    finished: bool,
    /// The request's `route_id` (`request` when it had none), for the log.
    route_id: String,
}

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        if !self.finished {
            self.cancel.store(true, Ordering::SeqCst);
            metrics::counter!(SOLVES_ABANDONED).increment(1);
            tracing::info!(route_id = %self.route_id, "client hung up during a solve: solve cancelled");
        }
    }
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

/// The engine's travel times for a route that brought none, fetched before a solve slot is
/// taken (waiting on the network holds no core).
async fn with_travel_times(
    state: &AppState,
    served: &ServedModel,
    mut valid: ValidRoute,
) -> Result<ValidRoute, ApiError> {
    valid.travel_time_source = source_times(
        state.osrm.as_ref(),
        &mut valid.instance,
        served.model.params().speed_mps,
        &mut valid.warnings,
    )
    .await?;
    Ok(valid)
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
    let mut abandon = CancelOnDrop {
        cancel: Arc::new(AtomicBool::new(false)),
        finished: false,
        route_id: valid.instance.route_id().to_owned(),
    };
    let cancel = abandon.cancel.clone();
    let ValidRoute {
        instance,
        options,
        method,
        warnings,
        travel_time_source,
        geometry,
    } = valid;
    let version = served.version;
    let joined = tokio::task::spawn_blocking(move || {
        // Owned by the blocking task: the slot is free the moment the engine returns,
        // also when the request was dropped and the engine stopped on `cancel`.
        let _permit = permit;
        let started = Instant::now();
        let outcome = engine.route(&served.model, &instance, &options, &cancel);
        (outcome, started.elapsed(), instance)
    })
    .await;
    abandon.finished = true;
    let (outcome, elapsed, instance) =
        joined.map_err(|err| ApiError::Internal(format!("solver task: {err}")))?;
    metrics::histogram!(SOLVE_DURATION).record(elapsed.as_secs_f64());
    state.record_solve_s(elapsed.as_secs_f64());
    // The `route_id` the spec promises in the log, so a dispatcher's route can be found.
    tracing::info!(
        route_id = %instance.route_id(),
        stops = instance.len().saturating_sub(1),
        solve_ms = elapsed.as_secs_f64() * 1e3,
        ok = outcome.is_ok(),
        travel_time_source = travel_time_source.as_str(),
        "route solved"
    );
    let outcome: RouteOutcome = outcome.map_err(engine_error)?;
    metrics::counter!(TRAVEL_TIME_SOURCE, "source" => travel_time_source.as_str()).increment(1);
    let nodes = instance.nodes();
    let sequence = outcome
        .sequence
        .iter()
        .map(|&i| nodes.get(i).map(|s| s.id().to_owned()))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| ApiError::Internal("engine returned a node outside the route".into()))?;
    let mut all_warnings = warnings;
    all_warnings.extend(outcome.warnings);
    let departure = instance.departure_unix();
    let plan = &outcome.schedule;
    let schedule = plan
        .visits
        .iter()
        .chain([&plan.back])
        .map(|v| {
            nodes
                .get(v.node)
                .map(|s| ScheduleEntry::new(s.id().to_owned(), v, departure))
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| ApiError::Internal("schedule names a node outside the route".into()))?;
    // After the solve, outside its slot, like the matrix fetch: the path of the order found,
    // out from the station and back to it.
    let geometry = if geometry {
        let tour: Vec<_> = outcome
            .sequence
            .iter()
            .chain(outcome.sequence.first())
            .filter_map(|&i| nodes.get(i).map(|s| s.location()))
            .collect();
        source_geometry(state.osrm.as_ref(), &tour, &mut all_warnings)
            .await
            .map(LineString::new)
    } else {
        None
    };
    Ok(RouteResponse {
        schedule,
        duration_s: plan.duration_s,
        late_stops: plan.late_stops,
        total_late_s: plan.total_late_s,
        sequence,
        zone_sequence: outcome
            .zone_sequence
            .into_iter()
            .map(String::from)
            .collect(),
        total_travel_time_s: outcome.total_travel_time_s,
        transitions: outcome.transitions,
        method,
        model_version: version,
        solve_ms: elapsed.as_secs_f64() * 1e3,
        warnings: all_warnings,
        travel_time_source,
        geometry,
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
