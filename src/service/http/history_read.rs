//! `GET /history` (a page of stored routes) and `GET /history/{route_id}` (one route, as a
//! `POST /route` request with its driven order): what the web page picks routes from.

use super::history_cursor;
use crate::domain::time::{format_rfc3339, parse_date};
use crate::domain::{HistoricalRoute, RouteInstance, Stop};
use crate::service::error::ApiError;
use crate::service::state::AppState;
use crate::service::store::{HistoryQuery, HistoryRecord, HistorySummary};
use crate::service::time::format_rfc3339_ms;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::Json;
use serde::Serialize;
use serde_json::{json, Map, Value};

/// Routes per page when the request names no `limit`.
pub const DEFAULT_PAGE_ROUTES: usize = 50;
/// Most routes one page may ask for (`limit`, as `openapi.yaml` has it).
pub const MAX_PAGE_ROUTES: usize = 500;

#[derive(Debug, Serialize)]
pub struct HistoryPageResponse {
    routes: Vec<HistorySummary>,
    next_cursor: Option<String>,
}

pub async fn list(
    State(state): State<AppState>,
    query: Result<Query<Vec<(String, String)>>, QueryRejection>,
) -> Result<Json<HistoryPageResponse>, ApiError> {
    let Query(pairs) = query.map_err(|err| ApiError::invalid("query", err.body_text()))?;
    let query = page_query(&pairs)?;
    let page = state.store.history_page(&query).await?;
    Ok(Json(HistoryPageResponse {
        routes: page.routes,
        next_cursor: page.next_after.as_ref().map(history_cursor::encode),
    }))
}

/// The query string checked: each parameter known, given at most once, not empty, in range.
fn page_query(pairs: &[(String, String)]) -> Result<HistoryQuery, ApiError> {
    let mut query = HistoryQuery {
        limit: DEFAULT_PAGE_ROUTES,
        ..HistoryQuery::default()
    };
    let mut seen: Vec<&str> = Vec::new();
    for (name, value) in pairs {
        if seen.contains(&name.as_str()) {
            return Err(ApiError::invalid(name, "is given more than once"));
        }
        seen.push(name);
        if value.is_empty() {
            return Err(ApiError::invalid(name, "is empty"));
        }
        // No stored text holds one (PostgreSQL's text cannot), so none can match.
        if value.contains('\0') {
            return Err(ApiError::invalid(name, "contains a NUL character"));
        }
        match name.as_str() {
            "station" => query.station = Some(value.clone()),
            "from_date" => query.from_date = Some(date(name, value)?),
            "to_date" => query.to_date = Some(date(name, value)?),
            "cursor" => {
                let key = history_cursor::decode(value).map_err(|e| ApiError::invalid(name, e))?;
                query.after = Some(key);
            }
            "limit" => query.limit = limit(value)?,
            _ => return Err(ApiError::invalid(
                name,
                "is not a parameter of GET /history (station, from_date, to_date, limit, cursor)",
            )),
        }
    }
    if let (Some(from), Some(to)) = (&query.from_date, &query.to_date) {
        // Both are `YYYY-MM-DD`, so text order is date order.
        if to < from {
            return Err(ApiError::invalid(
                "to_date",
                format!("`{to}` is before from_date `{from}`"),
            ));
        }
    }
    Ok(query)
}

fn date(name: &str, value: &str) -> Result<String, ApiError> {
    parse_date(value)
        .map(|_| value.to_owned())
        .map_err(|err| ApiError::invalid(name, format!("`{value}`: {err}")))
}

fn limit(value: &str) -> Result<usize, ApiError> {
    let canonical = value.bytes().all(|b| b.is_ascii_digit()) && !value.starts_with('0');
    match value.parse::<usize>() {
        Ok(n) if canonical && (1..=MAX_PAGE_ROUTES).contains(&n) => Ok(n),
        _ => Err(ApiError::invalid(
            "limit",
            format!("`{value}` is not a whole number from 1 to {MAX_PAGE_ROUTES}"),
        )),
    }
}

pub async fn show(
    State(state): State<AppState>,
    Path(route_id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    let missing = || ApiError::NotFound(format!("no stored route `{}`", route_id.escape_debug()));
    // PostgreSQL's text holds no NUL, so no stored route id has one: not found, not a 500.
    if route_id.contains('\0') {
        return Err(missing());
    }
    let record = state
        .store
        .history_route(&route_id)
        .await?
        .ok_or_else(missing)?;
    // Reading a route (its travel matrix above all) is CPU work: off the async threads.
    let body = tokio::task::spawn_blocking(move || route_view(&record))
        .await
        .map_err(|err| ApiError::Internal(format!("history task: {err}")))??;
    Ok(Json(body))
}

/// The stored route as training reads it, written as a `POST /route` request.
fn route_view(record: &HistoryRecord) -> Result<Value, ApiError> {
    // It was checked with the same reader when it was stored, so a failure is corruption.
    let route = record.historical_route().map_err(|reason| {
        ApiError::Internal(format!("stored route `{}`: {reason}", record.route_id))
    })?;
    let nodes = route.instance().nodes();
    let actual: Vec<&str> = route
        .driven()
        .iter()
        .filter_map(|&i| nodes.get(i).map(|s| s.id()))
        .collect();
    Ok(json!({
        "route_id": record.route_id,
        "station_code": record.station_code,
        "date": record.date,
        "departure_time": route.instance().departure_time_of_day(),
        "label": record.label,
        "stop_count": record.stop_count,
        "has_travel_times": record.has_travel_times,
        "travel_time_source": record.travel_time_source,
        "request": route_request(&route),
        "actual_sequence": actual,
    }))
}

fn route_request(route: &HistoricalRoute) -> Value {
    let instance = route.instance();
    let station = &instance.station();
    // The departure as POST /route takes it (RFC 3339, UTC), which it needs to place time
    // windows; a route stored without a date and time keeps its stops, not their windows.
    let departure = instance.departure_unix().map(format_rfc3339);
    let with_windows = departure.is_some();
    let mut request = json!({
        "route_id": instance.route_id(),
        "station": {
            "id": station.id(),
            "code": station.code(),
            "lat": station.location().lat,
            "lng": station.location().lng,
        },
        "stops": instance.stops().iter().map(|s| stop(s, with_windows)).collect::<Vec<_>>(),
    });
    if let Some(departure) = departure {
        request["departure_time"] = json!(departure);
    }
    if let Some(rows) = travel_times_by_id(instance) {
        request["travel_times"] = rows;
    }
    request
}

/// The instance's matrix keyed by node ids, from id to id (the challenge's `travel_times`
/// shape for one route, which `POST /route` also takes), or `None` without one.
pub(super) fn travel_times_by_id(instance: &RouteInstance) -> Option<Value> {
    let travel = instance.travel()?;
    let nodes = instance.nodes();
    let rows: Map<String, Value> = nodes
        .iter()
        .enumerate()
        .map(|(i, from)| {
            let row: Map<String, Value> = nodes
                .iter()
                .enumerate()
                .map(|(j, to)| (to.id().to_owned(), json!(travel.get(i, j))))
                .collect();
            (from.id().to_owned(), Value::Object(row))
        })
        .collect();
    Some(Value::Object(rows))
}

fn stop(stop: &Stop, with_windows: bool) -> Value {
    let mut value = json!({
        "id": stop.id(),
        "lat": stop.location().lat,
        "lng": stop.location().lng,
        "zone_id": stop.zone(),
    });
    if let Some(seconds) = stop.service_time_s() {
        value["service_time_s"] = json!(seconds);
    }
    if let Some(window) = stop.time_window().filter(|_| with_windows) {
        let at = |s: i64| format_rfc3339_ms(s.saturating_mul(1000));
        value["time_window"] = json!({"start": at(window.start()), "end": at(window.end())});
    }
    value
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(list: &[(&str, &str)]) -> Vec<(String, String)> {
        list.iter()
            .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
            .collect()
    }

    fn field_of(list: &[(&str, &str)]) -> Option<String> {
        page_query(&pairs(list))
            .err()
            .and_then(|e| e.problem().field)
    }

    #[test]
    fn a_page_query_reads_every_parameter() {
        let q = page_query(&pairs(&[
            ("station", "DBO1"),
            ("from_date", "2018-07-01"),
            ("to_date", "2018-07-31"),
            ("limit", "20"),
            ("cursor", "n1.2018-07-02.52"),
        ]))
        .unwrap();
        assert_eq!(q.station.as_deref(), Some("DBO1"));
        assert_eq!(q.limit, 20);
        let after = q.after.unwrap();
        assert_eq!(after.date.as_deref(), Some("2018-07-02"));
        assert_eq!(after.route_id, "R");
        assert_eq!(page_query(&[]).unwrap().limit, DEFAULT_PAGE_ROUTES);
    }

    #[test]
    fn a_bad_parameter_is_named() {
        for (list, field) in [
            (vec![("limit", "0")], "limit"),
            (vec![("limit", "501")], "limit"),
            (vec![("limit", "01")], "limit"),
            (vec![("limit", "2.0")], "limit"),
            (vec![("limit", "-1")], "limit"),
            (vec![("from_date", "2018-02-30")], "from_date"),
            (vec![("to_date", "yesterday")], "to_date"),
            (vec![("station", "")], "station"),
            (vec![("cursor", "")], "cursor"),
            (vec![("cursor", "RouteID_x")], "cursor"),
            (vec![("station", "D\0")], "station"),
            (vec![("colour", "red")], "colour"),
            (vec![("station", "A"), ("station", "B")], "station"),
            (
                vec![("from_date", "2018-07-02"), ("to_date", "2018-07-01")],
                "to_date",
            ),
        ] {
            assert_eq!(field_of(&list).as_deref(), Some(field), "{list:?}");
        }
    }
}
