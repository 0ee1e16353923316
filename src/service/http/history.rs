//! `POST /history` (driven routes, in the challenge's own file shapes) and its statistics.

use crate::domain::time::{parse_challenge_timestamp, TimeError};
use crate::service::dto::{HistoryRequest, HistoryResponse, HistoryStatsResponse, Rejected};
use crate::service::engine::historical_route;
use crate::service::error::ApiError;
use crate::service::extract::ApiJson;
use crate::service::state::AppState;
use crate::service::store::{HistoryRecord, PutOutcome};
use axum::extract::State;
use axum::Json;
use serde_json::{json, Map, Value};

pub async fn store(
    State(state): State<AppState>,
    ApiJson(request): ApiJson<HistoryRequest>,
) -> Result<Json<HistoryResponse>, ApiError> {
    // Reading every route as training will (travel matrices included) is CPU work.
    let (records, rejected) = tokio::task::spawn_blocking(move || split_routes(&request))
        .await
        .map_err(|err| ApiError::Internal(format!("history task: {err}")))?;
    let outcomes = state.store.put_history(&records).await?;
    let stored = outcomes
        .iter()
        .filter(|o| **o == PutOutcome::Stored)
        .count();
    Ok(Json(HistoryResponse {
        stored,
        unchanged: outcomes.len() - stored,
        rejected,
    }))
}

pub async fn stats(State(state): State<AppState>) -> Result<Json<HistoryStatsResponse>, ApiError> {
    let stations = state.store.history_stats().await?;
    let total_routes = stations.iter().map(|s| s.routes).sum();
    Ok(Json(HistoryStatsResponse {
        total_routes,
        stations,
    }))
}

/// One record per route, or the reason it cannot be stored. A route is stored as its own
/// slice of each file and only when the challenge's readers accept it as training will
/// read it back ([`historical_route`]): a route training would drop is rejected here, not
/// left to fail or shrink a later job.
pub(crate) fn split_routes(request: &HistoryRequest) -> (Vec<HistoryRecord>, Vec<Rejected>) {
    let mut records = Vec::new();
    let mut rejected = Vec::new();
    for (route_id, entry) in &request.route_data {
        match record(request, route_id, entry) {
            Ok(r) => records.push(r),
            Err(reason) => rejected.push(Rejected {
                route_id: route_id.clone(),
                reason,
            }),
        }
    }
    for route_id in request.actual_sequences.keys() {
        if !request.route_data.contains_key(route_id) {
            rejected.push(Rejected {
                route_id: route_id.clone(),
                reason: "has an actual sequence but no route_data entry".into(),
            });
        }
    }
    (records, rejected)
}

fn record(
    request: &HistoryRequest,
    route_id: &str,
    entry: &Value,
) -> Result<HistoryRecord, String> {
    let entry_map = entry
        .as_object()
        .ok_or("route_data entry is not an object")?;
    let station_code = entry_map
        .get("station_code")
        .and_then(Value::as_str)
        .filter(|s| !s.is_empty())
        .ok_or("route_data.station_code is missing")?;
    let date = optional_str(entry_map, "date_YYYY_MM_DD")?;
    // The readers keep these as text, so an impossible one would be stored, counted in
    // `/history/stats` and matched by date filters: check them with the core's parser.
    if let Some(date) = &date {
        check_date(date)?;
    }
    if let Some(time) = optional_str(entry_map, "departure_time_utc")? {
        check_departure_time(&time)?;
    }
    let label = optional_str(entry_map, "route_score")?;
    if let Some(label) = &label {
        label.parse::<crate::domain::Quality>()?;
    }
    let stops = entry_map
        .get("stops")
        .and_then(Value::as_object)
        .filter(|s| !s.is_empty())
        .ok_or("route_data.stops is missing or empty")?;
    let actual = request
        .actual_sequences
        .get(route_id)
        .ok_or("no actual_sequences entry (the driven order is needed for training)")?;
    let travel = request.travel_times.as_ref().and_then(|t| t.get(route_id));
    let packages = request.package_data.as_ref().and_then(|p| p.get(route_id));
    let mut content = json!({
        "route_data": {route_id: entry},
        "actual_sequences": {route_id: actual},
    });
    if let Some(travel) = travel {
        content["travel_times"] = json!({route_id: travel});
    }
    if let Some(packages) = packages {
        content["package_data"] = json!({route_id: packages});
    }
    let mut record = HistoryRecord {
        route_id: route_id.to_owned(),
        station_code: station_code.to_owned(),
        date,
        label,
        stop_count: i64::try_from(stops.len()).unwrap_or(i64::MAX),
        has_travel_times: false,
        content: content.to_string(),
    };
    let route = historical_route(&record)?;
    // A matrix the readers drop (e.g. other stops) leaves a route training uses without one.
    record.has_travel_times = route.instance.travel().is_some();
    Ok(record)
}

/// `YYYY-MM-DD`, a day of the calendar: the date part of the core's challenge timestamp.
fn check_date(date: &str) -> Result<(), String> {
    match parse_challenge_timestamp(&format!("{date} 00:00:00")) {
        Ok(_) => Ok(()),
        Err(TimeError::NoSuchDate { .. }) => Err(format!(
            "route_data.date_YYYY_MM_DD `{date}` is not a day of the calendar"
        )),
        Err(_) => Err(format!(
            "route_data.date_YYYY_MM_DD `{date}` is not a YYYY-MM-DD date"
        )),
    }
}

/// `hh:mm:ss`, a time of day: the time part of the core's challenge timestamp.
fn check_departure_time(time: &str) -> Result<(), String> {
    match parse_challenge_timestamp(&format!("1970-01-01 {time}")) {
        Ok(_) => Ok(()),
        Err(TimeError::NoSuchTime { .. }) => Err(format!(
            "route_data.departure_time_utc `{time}` is not a time of day"
        )),
        Err(_) => Err(format!(
            "route_data.departure_time_utc `{time}` is not an hh:mm:ss time"
        )),
    }
}

fn optional_str(map: &Map<String, Value>, key: &str) -> Result<Option<String>, String> {
    match map.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Ok(Some(s.clone())),
        Some(_) => Err(format!("route_data.{key} is not a string")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::extract::parse_json;

    fn request(actual: &str) -> HistoryRequest {
        let json = format!(
            r#"{{"route_data":{{"R1":{{"station_code":"DXX1","date_YYYY_MM_DD":"2018-07-27","route_score":"High",
            "stops":{{"ST":{{"lat":1,"lng":1,"type":"Station","zone_id":null}},"AA":{{"lat":1,"lng":1.1,"type":"Dropoff","zone_id":"A-1.1A"}}}}}}}},
            "actual_sequences":{{"R1":{{"actual":{actual}}}}}}}"#
        );
        parse_json(json.as_bytes()).unwrap()
    }

    #[test]
    fn a_complete_route_becomes_one_record() {
        let (records, rejected) = split_routes(&request(r#"{"ST":0,"AA":1}"#));
        assert!(rejected.is_empty(), "{rejected:?}");
        assert_eq!(records[0].station_code, "DXX1");
        assert_eq!(records[0].label.as_deref(), Some("High"));
        assert_eq!(records[0].stop_count, 2);
        assert!(records[0].content.contains("\"actual_sequences\""));
    }

    #[test]
    fn a_bad_driven_order_is_rejected_with_its_reason() {
        let (records, rejected) = split_routes(&request(r#"{"ST":0,"AA":0}"#));
        assert!(records.is_empty());
        assert!(
            rejected[0].reason.contains("position 0 is given to both"),
            "{rejected:?}"
        );
        let (_, rejected) = split_routes(&request(r#"{"ST":0}"#));
        assert!(
            rejected[0].reason.contains(r#"missing ["AA"]"#),
            "{rejected:?}"
        );
    }
}
