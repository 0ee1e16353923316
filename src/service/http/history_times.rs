//! `POST /history` routes that came without travel times, given the road-routing engine's
//! at upload (docs/road-networks.md, "History without travel times"). At upload, not at
//! training: the stored route then carries its matrix as if it had been sent with it, so
//! training stays pure (it reads stored routes and never waits on the network) and a
//! retrain asks the engine nothing. The same client as `POST /route` (one cache, one
//! breaker), one route at a time: each route's blocks go at most `--osrm-concurrency` at
//! once within its own `--osrm-deadline-ms`, as a `POST /route` does.

use super::history_read::travel_times_by_id;
use crate::data::stored::read_stored_route;
use crate::domain::RouteInstance;
use crate::learn::instance::DEFAULT_SPEED_MPS;
use crate::service::error::ApiError;
use crate::service::store::{HistoryRecord, StoredTimes};
use crate::service::travel::sourcing::{engine_times, unavailable};
use crate::service::travel::{EngineFallback, OsrmSource, SourceError};
use serde_json::{Map, Value};
use std::sync::Arc;

/// How many routes a warning names before it counts the rest.
const NAMED: usize = 10;
/// Most warnings one answer carries (the engine's per-route warnings add up over a large
/// upload); the rest are counted in a last one.
const MAX_WARNINGS: usize = 30;
/// Bytes of body limit per node pair the engine may be asked for in one upload: a pair's
/// duration takes about 12-16 bytes in the stored text (`"S123":1234.5,`), so the matrices
/// one upload fetches take about what a body at the limit that brought them would.
const BODY_BYTES_PER_PAIR: usize = 16;

/// What the engine gave an upload: how many routes got its times, and the warnings.
#[derive(Debug, Default)]
pub(crate) struct EngineTimes {
    pub routes: usize,
    pub warnings: Vec<String>,
}

/// Gives each record without travel times the engine's, when there is an engine. Under
/// `--engine-fallback great-circle` a route the engine gives nothing for is left as it
/// came (training times it with great-circle distances) and named in a warning; under
/// `error` the first such route fails the whole upload (nothing is stored yet).
pub(crate) async fn add_engine_times(
    engine: Option<&Arc<OsrmSource>>,
    records: &mut [HistoryRecord],
    max_body_bytes: usize,
) -> Result<EngineTimes, ApiError> {
    let mut out = EngineTimes::default();
    let Some(engine) = engine else {
        return Ok(out);
    };
    let todo: Vec<usize> = (0..records.len())
        .filter(|&i| !records[i].has_travel_times)
        .collect();
    check_bound(records, &todo, max_body_bytes / BODY_BYTES_PER_PAIR)?;
    let mut failed: Vec<String> = Vec::new();
    let mut first_error: Option<SourceError> = None;
    for &i in &todo {
        let instance = read_instance(&records[i]).await?;
        let mut warnings = Vec::new();
        match engine_times(engine, &instance, DEFAULT_SPEED_MPS, &mut warnings).await? {
            Ok(matrix) => {
                let mut instance = instance;
                instance.set_travel(matrix).map_err(internal)?;
                let record = records[i].clone();
                records[i] = tokio::task::spawn_blocking(move || with_matrix(record, &instance))
                    .await
                    .map_err(|err| ApiError::Internal(format!("history task: {err}")))??;
                out.routes += 1;
                let id = &records[i].route_id;
                out.warnings
                    .extend(warnings.into_iter().map(|w| format!("route {id}: {w}")));
            }
            Err(err) => match engine.config().fallback {
                EngineFallback::GreatCircle => {
                    failed.push(records[i].route_id.clone());
                    first_error.get_or_insert(err);
                }
                EngineFallback::Error => return Err(unavailable(engine, &err)),
            },
        }
    }
    if let Some(err) = first_error {
        out.warnings.insert(0, fallback_warning(&failed, &err));
    }
    cap(&mut out.warnings);
    Ok(out)
}

/// A bound on what one upload makes the service fetch and hold: its routes without travel
/// times have at most `max_pairs` node pairs in all, or it is refused (422) before any
/// request, as a body over the limit is. Sending fewer routes per upload passes.
fn check_bound(
    records: &[HistoryRecord],
    todo: &[usize],
    max_pairs: usize,
) -> Result<(), ApiError> {
    let pairs = todo
        .iter()
        .map(|&i| {
            let n = usize::try_from(records[i].stop_count).unwrap_or(usize::MAX);
            n.saturating_mul(n)
        })
        .fold(0usize, usize::saturating_add);
    if pairs > max_pairs {
        return Err(ApiError::InvalidField {
            field: "travel_times".into(),
            detail: format!(
                "{} routes came without travel times, {pairs} node pairs for the road-routing engine, over this server's bound of {max_pairs} per upload (the body limit / {BODY_BYTES_PER_PAIR}): send fewer routes per upload, or their travel_times",
                todo.len()
            ),
        });
    }
    Ok(())
}

/// The stored route's instance, read as training reads it (on the blocking pool: parsing).
async fn read_instance(record: &HistoryRecord) -> Result<RouteInstance, ApiError> {
    let (id, content) = (record.route_id.clone(), record.content.clone());
    tokio::task::spawn_blocking(move || {
        read_stored_route(&id, &content)
            .map(|route| route.instance().clone())
            // Checked by the same reader a moment ago: a failure is a bug.
            .map_err(|reason| ApiError::Internal(format!("route `{id}`: {reason}")))
    })
    .await
    .map_err(|err| ApiError::Internal(format!("history task: {err}")))?
}

/// The record with the engine's matrix in its content, in the challenge's `travel_times`
/// shape (as a client would have sent it), read back by the core's reader as training
/// will: the same text a client sending that matrix stores, so sending the route again
/// is `unchanged` while the engine answers the same.
fn with_matrix(
    mut record: HistoryRecord,
    instance: &RouteInstance,
) -> Result<HistoryRecord, ApiError> {
    let rows = travel_times_by_id(instance)
        .ok_or_else(|| ApiError::Internal("engine matrix missing".into()))?;
    let mut content: Value = serde_json::from_str(&record.content).map_err(internal)?;
    let mut file = Map::new();
    file.insert(record.route_id.clone(), rows);
    content["travel_times"] = Value::Object(file);
    let content = content.to_string();
    let read = read_stored_route(&record.route_id, &content)
        .map_err(|reason| ApiError::Internal(format!("engine matrix refused: {reason}")))?;
    if read.instance().travel().is_none() {
        return Err(ApiError::Internal(
            "engine matrix dropped by the reader".into(),
        ));
    }
    record.content = content;
    record.has_travel_times = true;
    record.travel_time_source = Some(StoredTimes::Osrm);
    Ok(record)
}

fn fallback_warning(failed: &[String], err: &SourceError) -> String {
    let named: Vec<&str> = failed.iter().take(NAMED).map(String::as_str).collect();
    let more = failed.len().saturating_sub(NAMED);
    format!(
        "the road-routing engine (OSRM) gave no travel times for {} routes ({err}): stored without them, so training times them with great-circle distances, as without an engine: {}{}",
        failed.len(),
        named.join(", "),
        if more > 0 { format!(" and {more} more") } else { String::new() }
    )
}

fn cap(warnings: &mut Vec<String>) {
    if warnings.len() > MAX_WARNINGS {
        let more = warnings.len() - (MAX_WARNINGS - 1);
        warnings.truncate(MAX_WARNINGS - 1);
        warnings.push(format!("and {more} more warnings"));
    }
}

fn internal(err: impl std::fmt::Display) -> ApiError {
    ApiError::Internal(format!("engine matrix: {err}"))
}
