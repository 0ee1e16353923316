//! `POST /history` (driven routes, in the challenge's own file shapes) and its statistics.

use super::history_times::add_engine_times;
use crate::data::stored::read_stored_route;
use crate::domain::time::{parse_date, parse_time_of_day, TimeError};
use crate::domain::Quality;
use crate::service::dto::{
    HistoryRequest, HistoryResponse, HistoryStatsResponse, RawRoutes, Rejected,
};
use crate::service::error::ApiError;
use crate::service::extract::{parse_json, JsonBody};
use crate::service::state::AppState;
use crate::service::store::{HistoryRecord, PutOutcome, StoredTimes};
use axum::extract::{Request, State};
use axum::Json;
use serde_json::value::RawValue;
use serde_json::{json, Map, Value};

/// `Retry-After` of an upload refused because all upload slots are busy: about the time a
/// near-limit body takes to arrive and be checked.
const UPLOAD_RETRY_AFTER_S: u32 = 5;

pub async fn store(
    State(state): State<AppState>,
    req: Request,
) -> Result<Json<HistoryResponse>, ApiError> {
    // The header checks first (a wrong media type or a declared length over the limit is
    // the client's error whatever the load), then an upload slot, then the body: a body
    // takes about twice its size while it is split into routes, so the slots, not the body
    // limit alone, bound the memory of uploads. A refused upload has cost no read.
    let body = JsonBody::check(req)?;
    let slot = state.uploads.clone().try_acquire_owned().map_err(|_| {
        let limit = state.config.limits.max_concurrent_uploads;
        ApiError::Overloaded {
            detail: format!("{limit} history uploads are being read already; retry shortly"),
            retry_after_s: UPLOAD_RETRY_AFTER_S,
        }
    })?;
    let bytes = body.read().await?;
    // Reading every route as training will (travel matrices included) is CPU work.
    // The slot goes into the task and comes back with its records: a client that hangs up
    // drops this handler, not the task, so the slot is freed only with the task's memory.
    let checked = tokio::task::spawn_blocking(move || {
        let request = read_request(&bytes)?;
        // Each route's text is its own copy now: the body is no longer needed.
        drop(bytes);
        route_records(request).map(|records| (records, slot))
    });
    let ((mut records, rejected), _slot) = checked
        .await
        .map_err(|err| ApiError::Internal(format!("history task: {err}")))??;
    // Still holding the slot: at most `--max-concurrent-uploads` uploads ask the engine.
    let engine = add_engine_times(
        state.osrm.as_ref(),
        &mut records,
        state.config.limits.max_body_bytes,
    )
    .await?;
    let outcomes = state.store.put_history(&records).await?;
    let stored = outcomes
        .iter()
        .filter(|o| **o == PutOutcome::Stored)
        .count();
    Ok(Json(HistoryResponse {
        stored,
        unchanged: outcomes.len() - stored,
        rejected,
        engine_travel_times: engine.routes,
        warnings: engine.warnings,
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

/// The body's four files, each route's entries as their raw text.
fn read_request(bytes: &[u8]) -> Result<HistoryRequest, ApiError> {
    parse_json(bytes).map_err(|err| match err {
        ApiError::MalformedJson { .. } => syntax_error(bytes).unwrap_or(err),
        other => other,
    })
}

/// The syntax error of a broken body, its path as deep as a `Value` tree's would be: a
/// route's raw text is skipped without the keys inside it, so the first parse names only
/// the route. This walk keeps no value, so it costs time, not memory, and only on a broken
/// body. `None` if it finds no error (the first parse's then stands).
fn syntax_error(bytes: &[u8]) -> Option<ApiError> {
    parse_json::<Skip>(bytes).err()
}

/// Any JSON value, read through (keys included, so error paths name them) and kept not.
struct Skip;

impl<'de> serde::Deserialize<'de> for Skip {
    fn deserialize<D: serde::Deserializer<'de>>(de: D) -> Result<Self, D::Error> {
        de.deserialize_any(SkipVisitor)
    }
}

struct SkipVisitor;

impl<'de> serde::de::Visitor<'de> for SkipVisitor {
    type Value = Skip;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E>(self, _: bool) -> Result<Skip, E> {
        Ok(Skip)
    }
    fn visit_i64<E>(self, _: i64) -> Result<Skip, E> {
        Ok(Skip)
    }
    fn visit_u64<E>(self, _: u64) -> Result<Skip, E> {
        Ok(Skip)
    }
    fn visit_f64<E>(self, _: f64) -> Result<Skip, E> {
        Ok(Skip)
    }
    fn visit_str<E>(self, _: &str) -> Result<Skip, E> {
        Ok(Skip)
    }
    fn visit_unit<E>(self) -> Result<Skip, E> {
        Ok(Skip)
    }
    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Skip, A::Error> {
        while seq.next_element::<Skip>()?.is_some() {}
        Ok(Skip)
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Skip, A::Error> {
        while map.next_entry::<Skip, Skip>()?.is_some() {}
        Ok(Skip)
    }
}

/// One record per route, or the reason it cannot be stored. A route is stored as its own
/// slice of each file and only when the challenge's readers accept it as training will
/// read it back ([`read_stored_route`]): a route training would drop is rejected here, not
/// left to fail or shrink a later job. The request is consumed route by route, so each
/// route's text is freed as its record is made.
///
/// A route's text the whole body's parse would have refused (nested past serde_json's
/// limit, which skipping a raw value does not count) fails the request, as it did then.
pub(crate) fn route_records(
    request: HistoryRequest,
) -> Result<(Vec<HistoryRecord>, Vec<Rejected>), ApiError> {
    let HistoryRequest {
        route_data,
        mut actual_sequences,
        mut travel_times,
        mut package_data,
    } = request;
    let mut records = Vec::new();
    let mut rejected = Vec::new();
    for (route_id, entry) in route_data {
        // Taken out whether or not the route is stored: what is left of the driven orders
        // afterwards is exactly those without a route_data entry.
        let parts = RouteParts {
            entry,
            actual: actual_sequences.remove(&route_id),
            travel: take(&mut travel_times, &route_id),
            packages: take(&mut package_data, &route_id),
        };
        match record(&route_id, parts)? {
            Ok(r) => records.push(r),
            Err(reason) => rejected.push(Rejected { route_id, reason }),
        }
    }
    for route_id in actual_sequences.into_keys() {
        rejected.push(Rejected {
            route_id,
            reason: "has an actual sequence but no route_data entry".into(),
        });
    }
    Ok((records, rejected))
}

fn take(file: &mut Option<RawRoutes>, route_id: &str) -> Option<Box<RawValue>> {
    file.as_mut().and_then(|routes| routes.remove(route_id))
}

/// One route's entries of the four files, as sent.
struct RouteParts {
    entry: Box<RawValue>,
    actual: Option<Box<RawValue>>,
    travel: Option<Box<RawValue>>,
    packages: Option<Box<RawValue>>,
}

/// One route's entry as a `Value` (small: one route, not the body). It was read as JSON
/// already, so this fails only where skipping it checks less than parsing it (nesting
/// past serde_json's limit, a lone surrogate in a `\u` escape): a 400, as when the whole
/// body was parsed at once, naming the route.
fn tree(raw: &RawValue, file: &str, route_id: &str) -> Result<Value, ApiError> {
    // Without path tracking (it allocates per key); the path is found only on a failure.
    serde_json::from_str(raw.get()).map_err(|err| {
        // The path inside the route, as deep as the whole body's parse named it.
        let (inner, detail) = match syntax_error(raw.get().as_bytes()) {
            Some(ApiError::MalformedJson { field, detail }) => (field, detail),
            _ => (None, err.to_string()),
        };
        let route = format!("{file}.{route_id}");
        let field = match inner {
            Some(inner) => format!("{route}.{inner}"),
            None => route,
        };
        ApiError::MalformedJson {
            field: Some(field),
            detail,
        }
    })
}

/// A route's record, or why it is refused (`Ok(Err(reason))`); `Err` fails the request.
fn record(route_id: &str, parts: RouteParts) -> Result<Result<HistoryRecord, String>, ApiError> {
    let entry = tree(&parts.entry, "route_data", route_id)?;
    drop(parts.entry);
    let actual = match &parts.actual {
        Some(actual) => Some(tree(actual, "actual_sequences", route_id)?),
        None => None,
    };
    let travel = match &parts.travel {
        Some(travel) => Some(tree(travel, "travel_times", route_id)?),
        None => None,
    };
    let packages = match &parts.packages {
        Some(packages) => Some(tree(packages, "package_data", route_id)?),
        None => None,
    };
    // The route's text is a tree now: free it before the record's text is made.
    drop((parts.actual, parts.travel, parts.packages));
    Ok(checked_record(route_id, entry, actual, travel, packages))
}

/// The route's record: its entry checked, its slices stored as one text, and its columns
/// (station, date, label, stop count, travel flag) those of the route the core's reader
/// reads back from that text, as training will.
fn checked_record(
    route_id: &str,
    entry: Value,
    actual: Option<Value>,
    travel: Option<Value>,
    packages: Option<Value>,
) -> Result<HistoryRecord, String> {
    check_entry(&entry)?;
    let actual =
        actual.ok_or("no actual_sequences entry (the driven order is needed for training)")?;
    // The stored content is the same text as when the whole body was one `Value` (keys in
    // order, no whitespace), so a route sent again is `unchanged` whichever way it was read.
    let content = {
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
        content.to_string()
    };
    let route = read_stored_route(route_id, &content).map_err(|e| e.to_string())?;
    let instance = route.instance();
    Ok(HistoryRecord {
        route_id: route_id.to_owned(),
        station_code: instance.station().code().to_owned(),
        date: instance.date().map(|date| date.to_string()),
        label: route.label().map(|label| label.as_str().to_owned()),
        stop_count: i64::try_from(instance.len()).unwrap_or(i64::MAX),
        // A matrix the readers drop (e.g. other stops) leaves a route training uses without one.
        has_travel_times: instance.travel().is_some(),
        travel_time_source: instance.travel().map(|_| StoredTimes::Request),
        content,
    })
}

/// What the readers take but no stored route may have, refused in words that name the
/// field: an entry without a station or stops, and text fields the readers keep or drop
/// quietly (an impossible date would be stored without its day, and an impossible
/// departure without its time), checked with the core's parsers.
fn check_entry(entry: &Value) -> Result<(), String> {
    let entry = entry
        .as_object()
        .ok_or("route_data entry is not an object")?;
    entry
        .get("station_code")
        .and_then(Value::as_str)
        .filter(|s| !s.is_empty())
        .ok_or("route_data.station_code is missing")?;
    if let Some(date) = optional_str(entry, "date_YYYY_MM_DD")? {
        check_date(date)?;
    }
    if let Some(time) = optional_str(entry, "departure_time_utc")? {
        check_departure_time(time)?;
    }
    if let Some(label) = optional_str(entry, "route_score")? {
        label.parse::<Quality>()?;
    }
    entry
        .get("stops")
        .and_then(Value::as_object)
        .filter(|s| !s.is_empty())
        .ok_or("route_data.stops is missing or empty")?;
    Ok(())
}

/// `YYYY-MM-DD`, a day of the calendar: the date part of the core's challenge timestamp.
fn check_date(date: &str) -> Result<(), String> {
    match parse_date(date) {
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
    match parse_time_of_day(time) {
        Ok(_) => Ok(()),
        Err(TimeError::NoSuchTime { .. }) => Err(format!(
            "route_data.departure_time_utc `{time}` is not a time of day"
        )),
        Err(_) => Err(format!(
            "route_data.departure_time_utc `{time}` is not an hh:mm:ss time"
        )),
    }
}

fn optional_str<'a>(map: &'a Map<String, Value>, key: &str) -> Result<Option<&'a str>, String> {
    match map.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Ok(Some(s)),
        Some(_) => Err(format!("route_data.{key} is not a string")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let (records, rejected) = route_records(request(r#"{"ST":0,"AA":1}"#)).unwrap();
        assert!(rejected.is_empty(), "{rejected:?}");
        assert_eq!(records[0].station_code, "DXX1");
        assert_eq!(records[0].label.as_deref(), Some("High"));
        assert_eq!(records[0].stop_count, 2);
        assert!(records[0].content.contains("\"actual_sequences\""));
    }

    #[test]
    fn a_bad_driven_order_is_rejected_with_its_reason() {
        let (records, rejected) = route_records(request(r#"{"ST":0,"AA":0}"#)).unwrap();
        assert!(records.is_empty());
        assert!(
            rejected[0].reason.contains("position 0 is given to both"),
            "{rejected:?}"
        );
        let (_, rejected) = route_records(request(r#"{"ST":0}"#)).unwrap();
        assert!(
            rejected[0].reason.contains(r#"missing ["AA"]"#),
            "{rejected:?}"
        );
    }

    fn problem_of(json: &str) -> (u16, Option<String>) {
        let p = read_request(json.as_bytes()).unwrap_err().problem();
        (p.status, p.field)
    }

    /// The body as it was read before routes were kept as raw text: one `Value` tree.
    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct WholeTree {
        route_data: Map<String, Value>,
        actual_sequences: Map<String, Value>,
        #[serde(default)]
        travel_times: Option<Map<String, Value>>,
        #[serde(default)]
        package_data: Option<Map<String, Value>>,
    }

    #[test]
    fn errors_are_those_of_the_whole_tree_read() {
        for json in [
            r#"{"route_data":{}}"#,
            r#"{"route_data":{},"actual_sequences":{},"colour":1}"#,
            r#"{"route_data":null,"actual_sequences":{}}"#,
            r#"{"route_data":{"R1":{"stops":{"AA":{"lat":}}}},"actual_sequences":{}}"#,
            r#"{"route_data":{"R1":{"stops":[1,2,}}},"actual_sequences":{}}"#,
            r#"{"route_data":{"R1":{"a":"\ud800"}},"actual_sequences":{}}"#,
            r#"{"route_data":{"R1":{"a":1}},"actual_sequences":{"R1":{"actual":{"ST"#,
            r#"{"route_data":{},"actual_sequences":{},"travel_times":{"R":1},"route_data":{}}"#,
            r#"{"route_data":{},"actual_sequences":{}} x"#,
        ] {
            let old = parse_json::<WholeTree>(json.as_bytes())
                .unwrap_err()
                .problem();
            let new = read_request(json.as_bytes())
                .and_then(route_records)
                .unwrap_err()
                .problem();
            assert_eq!(
                (new.status, &new.field, &new.detail),
                (old.status, &old.field, &old.detail),
                "{json}"
            );
        }
    }

    #[test]
    fn the_body_s_errors_name_its_fields() {
        let invalid = |field: &str| (422, Some(field.to_owned()));
        assert_eq!(
            problem_of(r#"{"route_data":{}}"#),
            invalid("actual_sequences")
        );
        assert_eq!(
            problem_of(r#"{"actual_sequences":{}}"#),
            invalid("route_data")
        );
        assert_eq!(
            problem_of(r#"{"route_data":{},"actual_sequences":{},"colour":1}"#),
            invalid("colour")
        );
        assert_eq!(
            problem_of(r#"{"route_data":null,"actual_sequences":{}}"#),
            invalid("route_data")
        );
        assert_eq!(
            problem_of(r#"{"route_data":[],"actual_sequences":{}}"#),
            invalid("route_data")
        );
        assert_eq!(problem_of(r#"[{}, {}]"#).0, 422);
        // Broken JSON inside a route's entry is a syntax error naming the field in it.
        assert_eq!(
            problem_of(r#"{"route_data":{"R1":{"stops":}},"actual_sequences":{}}"#),
            (400, Some("route_data.R1.stops".into()))
        );
        assert_eq!(problem_of(r#"{"route_data":{"R1":{}}"#).0, 400);
        assert_eq!(
            problem_of(r#"{"route_data":{},"actual_sequences":{}} x"#).0,
            400
        );
        let nulls =
            r#"{"route_data":{},"actual_sequences":{},"travel_times":null,"package_data":null}"#;
        let read = read_request(nulls.as_bytes()).unwrap();
        assert!(read.travel_times.is_none() && read.package_data.is_none());
    }

    /// The stored text is what it was when the body was read as one `Value`: the same
    /// route sent again (spaced or ordered differently) is `unchanged`.
    #[test]
    fn a_route_s_content_is_the_compact_json_of_its_slices() {
        let json = r#"{"route_data":{"R1":{"stops":{"AA":{"lng":1.1,"lat":1,"type":"Dropoff","zone_id":"A-1.1A"},
            "ST":{"lat":1,"lng":1,"type":"Station","zone_id":null}},"station_code":"DXX1"}},
            "actual_sequences":{"R1":{"actual":{"ST":0,"AA":1}}, "R2": {"actual": {}}},
            "travel_times":{"R1":{"ST":{"ST":0,"AA":12.5},"AA":{"ST":10,"AA":0}}},
            "package_data":{"R1":{"AA":{}}, "R3": {}}}"#;
        let whole: Value = serde_json::from_str(json).unwrap();
        let expected = json!({
            "route_data": {"R1": whole["route_data"]["R1"]},
            "actual_sequences": {"R1": whole["actual_sequences"]["R1"]},
            "travel_times": {"R1": whole["travel_times"]["R1"]},
            "package_data": {"R1": whole["package_data"]["R1"]},
        })
        .to_string();
        let (records, rejected) = route_records(parse_json(json.as_bytes()).unwrap()).unwrap();
        assert_eq!(records.len(), 1, "{rejected:?}");
        assert_eq!(records[0].content, expected);
        assert!(records[0].has_travel_times);
        // R2's driven order has no route: rejected, as before; R3's packages are ignored.
        assert_eq!(
            rejected,
            vec![Rejected {
                route_id: "R2".into(),
                reason: "has an actual sequence but no route_data entry".into(),
            }]
        );
    }

    #[test]
    fn a_route_without_a_stored_reason_keeps_its_driven_order_out_of_the_orphans() {
        let json = r#"{"route_data":{"R1":[1,2],"R2":{"stops":{}}},
            "actual_sequences":{"R1":{"actual":{}},"R2":{"actual":{}}}}"#;
        let (records, rejected) = route_records(parse_json(json.as_bytes()).unwrap()).unwrap();
        assert!(records.is_empty());
        let reasons: Vec<(&str, &str)> = rejected
            .iter()
            .map(|r| (r.route_id.as_str(), r.reason.as_str()))
            .collect();
        assert_eq!(
            reasons,
            vec![
                ("R1", "route_data entry is not an object"),
                ("R2", "route_data.station_code is missing"),
            ]
        );
    }
}
