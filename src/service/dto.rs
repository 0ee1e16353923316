//! Request and response bodies of the HTTP API, and their validation into domain types at
//! the edge: handlers get a valid [`RouteInstance`] or a problem naming the bad field.

use super::config::Limits;
use super::engine::Transitions;
use super::error::ApiError;
use super::extract::{named, whole_numbers, whole_u64};
use super::travel::TravelTimeSource;
use crate::domain::error::Place;
use crate::domain::time::{format_rfc3339, parse_rfc3339};
use crate::domain::{DomainError, RouteInstance, Station, Stop, TravelMatrix, ZoneId};
use crate::learn::bounds::check_lateness_weight;
use crate::learn::reference::ReferenceWeighting;
use crate::learn::{Backoff, MethodSpec, RouteOptions, SolveBudget, WindowMode, METHOD_ALIASES};
use crate::tsp::Visit;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

// ---------- POST /route ----------

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteRequest {
    /// Echoed in logs; `request` when absent.
    #[serde(default)]
    pub route_id: Option<String>,
    /// RFC 3339; needed when a stop has a time window.
    #[serde(default)]
    pub departure_time: Option<String>,
    pub station: StationDto,
    pub stops: Vec<StopDto>,
    /// A matrix in node order (station, then stops) or the challenge's map of maps.
    #[serde(default)]
    pub travel_times: Option<Value>,
    #[serde(default)]
    pub options: Option<RouteOptionsDto>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationDto {
    #[serde(default)]
    pub id: Option<String>,
    #[serde(default)]
    pub code: Option<String>,
    pub lat: f64,
    pub lng: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopDto {
    pub id: String,
    pub lat: f64,
    pub lng: f64,
    #[serde(default)]
    pub zone_id: Option<String>,
    #[serde(default)]
    pub service_time_s: Option<f64>,
    #[serde(default)]
    pub time_window: Option<TimeWindowDto>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeWindowDto {
    pub start: String,
    pub end: String,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RouteOptionsDto {
    #[serde(default)]
    pub method: Option<String>,
    #[serde(default, deserialize_with = "whole_u64")]
    pub iterations: Option<u64>,
    #[serde(default, deserialize_with = "whole_u64")]
    pub time_budget_ms: Option<u64>,
    #[serde(default, deserialize_with = "whole_u64")]
    pub seed: Option<u64>,
    #[serde(default)]
    pub time_windows: Option<String>,
    #[serde(default)]
    pub lateness_weight: Option<f64>,
    /// The road path of the planned order in the answer (`geometry`); off by default.
    #[serde(default)]
    pub geometry: Option<bool>,
}

/// Most solver iterations a request may ask for; the time cap bounds the work anyway, this
/// only rejects numbers that are surely mistakes.
pub const MAX_ITERATIONS: u64 = 1_000_000;

/// A route request checked against the domain rules and the server's limits.
#[derive(Debug, Clone)]
pub struct ValidRoute {
    pub instance: RouteInstance,
    /// The learning core's options: the method's stages, the budget (the request's
    /// iterations, its time budget as a per-call cap), the seed and the window mode.
    pub options: RouteOptions,
    /// The method's name as the request gave it (the answer echoes it).
    pub method: String,
    /// Adjustments the server made (e.g. a capped time budget).
    pub warnings: Vec<String>,
    /// `request` when the request has a matrix, else `great_circle` until an engine's
    /// times are added ([`crate::service::travel::source_times`]).
    pub travel_time_source: TravelTimeSource,
    /// `options.geometry`: add the engine's road path of the planned order to the answer.
    pub geometry: bool,
}

impl TryFrom<RouteRequest> for RouteInstance {
    type Error = ApiError;

    /// The domain constructors check the route (coordinates, ids, service times, windows,
    /// the matrix); this edge only reads what they cannot see (JSON types, the station's
    /// id/code defaults, timestamps, the two matrix forms, this server's limits) and names
    /// the field of whatever they refuse ([`field_of`]).
    fn try_from(request: RouteRequest) -> Result<Self, ApiError> {
        let (station_id, code) = station_names(&request.station)?;
        let ids: Vec<&str> = std::iter::once(station_id.as_str())
            .chain(request.stops.iter().map(|s| s.id.as_str()))
            .collect();
        let form = match &request.travel_times {
            Some(Value::Object(_)) => TravelForm::ByIds(&ids),
            _ => TravelForm::Matrix,
        };
        let refused = |err: DomainError| ApiError::invalid(field_of(&err, form), err.to_string());
        let station = Station::new(
            station_id.as_str(),
            code,
            request.station.lat,
            request.station.lng,
        )
        .map_err(|err| refused(err.at(Place::Station)))?;
        let stops = request
            .stops
            .iter()
            .enumerate()
            .map(|(i, dto)| stop(i, dto, &refused))
            .collect::<Result<Vec<_>, _>>()?;
        let travel = match &request.travel_times {
            Some(value) => {
                let rows = travel_rows(value, &ids)?;
                Some(TravelMatrix::from_rows_for(ids.len(), rows).map_err(refused)?)
            }
            None => None,
        };
        let departure = match &request.departure_time {
            Some(text) => Some(
                parse_rfc3339(text)
                    .map_err(|err| ApiError::invalid("departure_time", err.to_string()))?,
            ),
            None => None,
        };
        if departure.is_none() {
            if let Some(i) = stops.iter().position(|s| s.time_window().is_some()) {
                return Err(ApiError::invalid(
                    "departure_time",
                    format!("stops[{i}] has a time_window: the route needs a departure_time"),
                ));
            }
        }
        let route_id = request.route_id.clone().unwrap_or_else(|| "request".into());
        let mut instance = RouteInstance::new(route_id, station, stops, travel).map_err(refused)?;
        if let Some(unix) = departure {
            instance.set_departure(unix);
        }
        Ok(instance)
    }
}

impl RouteRequest {
    /// Validates the route and its options against `limits`.
    pub fn validate(self, limits: &Limits) -> Result<ValidRoute, ApiError> {
        if self.stops.is_empty() {
            return Err(ApiError::invalid(
                "stops",
                "a route needs at least one stop",
            ));
        }
        if self.stops.len() > limits.max_stops {
            return Err(ApiError::invalid(
                "stops",
                format!(
                    "{} stops exceed this server's limit of {}",
                    self.stops.len(),
                    limits.max_stops
                ),
            ));
        }
        let geometry = self
            .options
            .as_ref()
            .and_then(|o| o.geometry)
            .unwrap_or(false);
        let (method, options, warnings) =
            route_options(self.options.clone().unwrap_or_default(), limits)?;
        let instance = RouteInstance::try_from(self)?;
        let travel_time_source = if instance.travel().is_some() {
            TravelTimeSource::Request
        } else {
            TravelTimeSource::GreatCircle
        };
        Ok(ValidRoute {
            instance,
            options,
            method,
            warnings,
            travel_time_source,
            geometry,
        })
    }
}

/// How the request wrote `travel_times`, which decides how an entry is named: by position
/// in the matrix form, by node ids in the challenge's map of maps.
#[derive(Debug, Clone, Copy)]
enum TravelForm<'a> {
    Matrix,
    ByIds(&'a [&'a str]),
}

/// The request field a domain error is about: the one place that maps the domain's
/// refusals to request paths (`stops[3].lat`, `travel_times[2][5]`). Stop errors carry
/// their [`Place`] (see [`DomainError::at`]); route and matrix errors carry their indices.
fn field_of(err: &DomainError, travel: TravelForm<'_>) -> String {
    let (place, err) = match err {
        DomainError::At { place, error } => (Some(*place), error.as_ref()),
        other => (None, other),
    };
    let node = |field: &str| match place {
        Some(Place::Station) => format!("station.{field}"),
        Some(Place::Stop(i)) => format!("stops[{i}].{field}"),
        // A stop error the edge did not place: the nearest field that is surely right.
        None => "stops".to_owned(),
    };
    match err {
        DomainError::NonFiniteCoordinate { field, .. }
        | DomainError::CoordinateOutOfRange { field, .. } => node(field),
        DomainError::InvalidServiceTime { .. } => node("service_time_s"),
        // A start alone is always valid: the end is what comes before it.
        DomainError::InvalidTimeWindow { .. } => node("time_window.end"),
        DomainError::EmptyStationId => "station.id".to_owned(),
        DomainError::EmptyStopId { index } | DomainError::DuplicateStop { index, .. } => {
            format!("stops[{index}].id")
        }
        DomainError::MissingStation { .. } => "station".to_owned(),
        DomainError::MatrixSizeMismatch { .. } => "travel_times".to_owned(),
        DomainError::MatrixNotSquare { row, .. } => matrix_entry(travel, *row, None),
        DomainError::MatrixNonFinite { row, col, .. }
        | DomainError::MatrixNegative { row, col, .. } => matrix_entry(travel, *row, Some(*col)),
        // Not made from a route request: node 0 is built from the station, there is no
        // driven order, and `at` never nests places.
        DomainError::StationNodeMismatch { .. }
        | DomainError::OrderNotFromStation { .. }
        | DomainError::OrderDuplicate { .. }
        | DomainError::OrderMissing { .. }
        | DomainError::OrderUnknown { .. }
        | DomainError::At { .. } => "stops".to_owned(),
    }
}

/// `travel_times[row]` / `travel_times[row][col]`, or `travel_times.from` /
/// `travel_times.from.to` in the map form.
fn matrix_entry(travel: TravelForm<'_>, row: usize, col: Option<usize>) -> String {
    match travel {
        TravelForm::Matrix => match col {
            Some(col) => format!("travel_times[{row}][{col}]"),
            None => format!("travel_times[{row}]"),
        },
        TravelForm::ByIds(ids) => {
            // The matrix was built from these ids, so the indices are in range.
            let id = |k: usize| ids.get(k).copied().unwrap_or_default();
            match col {
                Some(col) => format!("travel_times.{}.{}", id(row), id(col)),
                None => format!("travel_times.{}", id(row)),
            }
        }
    }
}

/// The station's node id and code: each defaults to the other (a JSON shape rule the
/// domain's `Station` does not have; it only refuses an empty id).
fn station_names(dto: &StationDto) -> Result<(String, String), ApiError> {
    match (&dto.id, &dto.code) {
        (Some(id), Some(code)) => Ok((id.clone(), code.clone())),
        (Some(one), None) | (None, Some(one)) => Ok((one.clone(), one.clone())),
        (None, None) => Err(ApiError::invalid(
            "station.code",
            "the station needs a code (or an id)",
        )),
    }
}

/// Stop `i` of the request. Timestamps are read here (their format is the API's); every
/// other rule is [`Stop`]'s, refused through `refused` with the stop's place.
fn stop(
    i: usize,
    dto: &StopDto,
    refused: &impl Fn(DomainError) -> ApiError,
) -> Result<Stop, ApiError> {
    let placed = |err: DomainError| refused(err.at(Place::Stop(i)));
    let mut stop = Stop::new(
        dto.id.as_str(),
        dto.lat,
        dto.lng,
        dto.zone_id.clone().map(ZoneId::from),
    )
    .map_err(placed)?;
    if let Some(seconds) = dto.service_time_s {
        // This server's bound, as for travel times: larger ones are surely mistakes, and
        // sums of numbers near `f64::MAX` overflow the schedule.
        if seconds > MAX_TRAVEL_SECONDS {
            return Err(ApiError::invalid(
                format!("stops[{i}].service_time_s"),
                format!("at most {MAX_TRAVEL_SECONDS:e} seconds"),
            ));
        }
        stop = stop.with_service_time(seconds).map_err(placed)?;
    }
    if let Some(window) = &dto.time_window {
        let at = |field: &str| format!("stops[{i}].time_window.{field}");
        let start = parse_rfc3339(&window.start)
            .map_err(|err| ApiError::invalid(at("start"), err.to_string()))?;
        let end = parse_rfc3339(&window.end)
            .map_err(|err| ApiError::invalid(at("end"), err.to_string()))?;
        stop = stop.with_time_window(start, end).map_err(placed)?;
    }
    Ok(stop)
}

/// The rows of either matrix form, in node order. Only JSON types and this server's bound
/// are checked here; the matrix's shape and signs are [`TravelMatrix`]'s rules.
fn travel_rows(value: &Value, ids: &[&str]) -> Result<Vec<Vec<f64>>, ApiError> {
    match value {
        Value::Array(rows) => matrix_rows(rows),
        Value::Object(map) => map_rows(map, ids),
        _ => Err(ApiError::invalid(
            "travel_times",
            "expected a matrix (array of rows) or an object {from_id: {to_id: seconds}}",
        )),
    }
}

fn matrix_rows(rows: &[Value]) -> Result<Vec<Vec<f64>>, ApiError> {
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            let cells = row.as_array().ok_or_else(|| {
                ApiError::invalid(format!("travel_times[{i}]"), "expected an array of numbers")
            })?;
            cells
                .iter()
                .enumerate()
                .map(|(j, cell)| seconds(cell, i == j, || format!("travel_times[{i}][{j}]")))
                .collect()
        })
        .collect()
}

fn map_rows(map: &Map<String, Value>, ids: &[&str]) -> Result<Vec<Vec<f64>>, ApiError> {
    ids.iter()
        .map(|&from| {
            let row = map.get(from).and_then(Value::as_object).ok_or_else(|| {
                ApiError::invalid(
                    format!("travel_times.{from}"),
                    "missing: every node needs a row",
                )
            })?;
            ids.iter()
                .map(|&to| match row.get(to) {
                    Some(cell) => seconds(cell, from == to, || format!("travel_times.{from}.{to}")),
                    None if from == to => Ok(0.0),
                    None => Err(ApiError::invalid(
                        format!("travel_times.{from}.{to}"),
                        "missing",
                    )),
                })
                .collect()
        })
        .collect()
}

/// Most seconds one travel time may be (about 31 years): larger ones are surely mistakes,
/// and the solver's weighted sums of numbers near `f64::MAX` overflow.
pub const MAX_TRAVEL_SECONDS: f64 = 1e9;

/// One cell: a number (a negative one is left to [`TravelMatrix`], which refuses it) at
/// most [`MAX_TRAVEL_SECONDS`], this server's bound.
fn seconds(cell: &Value, diagonal: bool, field: impl Fn() -> String) -> Result<f64, ApiError> {
    match cell.as_f64() {
        // A node's time to itself is never travelled: any number (or null) reads as 0.
        Some(_) if diagonal => Ok(0.0),
        Some(s) if s <= MAX_TRAVEL_SECONDS => Ok(s),
        None if diagonal && cell.is_null() => Ok(0.0),
        _ => Err(ApiError::invalid(
            field(),
            format!("expected a number of seconds in [0, {MAX_TRAVEL_SECONDS:e}]"),
        )),
    }
}

/// The method's name and the core's options of a request's `options`, and the warnings of
/// what the server adjusted.
fn route_options(
    dto: RouteOptionsDto,
    limits: &Limits,
) -> Result<(String, RouteOptions, Vec<String>), ApiError> {
    let mut warnings = Vec::new();
    let text = dto.method.as_deref().unwrap_or("sop");
    let method = MethodSpec::alias(text).ok_or_else(|| {
        let names: Vec<&str> = METHOD_ALIASES.iter().map(|(alias, _)| *alias).collect();
        ApiError::invalid(
            "options.method",
            format!(
                "unknown method `{text}` (expected one of {})",
                names.join(", ")
            ),
        )
    })?;
    let iterations = dto
        .iterations
        .unwrap_or(crate::learn::router::ROUTE_ITERATIONS);
    if !(1..=MAX_ITERATIONS).contains(&iterations) {
        return Err(ApiError::invalid(
            "options.iterations",
            format!("must be between 1 and {MAX_ITERATIONS}"),
        ));
    }
    let mut budget_ms = dto.time_budget_ms.unwrap_or(limits.default_time_budget_ms);
    if budget_ms == 0 {
        return Err(ApiError::invalid(
            "options.time_budget_ms",
            "must be at least 1",
        ));
    }
    if budget_ms > limits.max_time_budget_ms {
        warnings.push(format!(
            "time_budget_ms {budget_ms} capped to this server's maximum of {}",
            limits.max_time_budget_ms
        ));
        budget_ms = limits.max_time_budget_ms;
    }
    let options = RouteOptions {
        zones: method.zones.clone(),
        stops: method.stops.clone(),
        // Deterministic iterations; the time budget only caps each call.
        budget: SolveBudget {
            iterations: Some(iterations),
            millis: Some(budget_ms),
        },
        seed: dto.seed.unwrap_or(0),
        direction: RouteOptions::default().direction,
        time_windows: match dto.time_windows.as_deref() {
            None => WindowMode::default(),
            Some(name) => name
                .parse()
                .map_err(|e| ApiError::invalid("options.time_windows", e))?,
        },
        lateness_weight: match dto.lateness_weight {
            None => None,
            Some(weight) => {
                let field = "options.lateness_weight";
                check_lateness_weight(field, weight)
                    .map_err(|e| ApiError::invalid(field, e.into_reason()))?;
                Some(weight)
            }
        },
        ..RouteOptions::default()
    };
    Ok((method.name().to_owned(), options, warnings))
}

#[derive(Debug, Clone, Serialize)]
pub struct RouteResponse {
    pub sequence: Vec<String>,
    pub zone_sequence: Vec<String>,
    pub total_travel_time_s: f64,
    pub transitions: Transitions,
    pub method: String,
    pub model_version: Option<i64>,
    pub solve_ms: f64,
    pub warnings: Vec<String>,
    pub schedule: Vec<ScheduleEntry>,
    pub duration_s: f64,
    pub late_stops: usize,
    pub total_late_s: f64,
    pub travel_time_source: TravelTimeSource,
    /// Only when `options.geometry` asked for it and the engine gave it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub geometry: Option<LineString>,
}

/// A GeoJSON `LineString` (openapi.yaml `LineString`): `[longitude, latitude]` pairs.
#[derive(Debug, Clone, Serialize)]
pub struct LineString {
    #[serde(rename = "type")]
    kind: &'static str,
    coordinates: Vec<[f64; 2]>,
}

impl LineString {
    pub fn new(coordinates: Vec<[f64; 2]>) -> Self {
        LineString {
            kind: "LineString",
            coordinates,
        }
    }
}

/// 9999-12-31T23:59:59Z, the last second RFC 3339 can write.
const LAST_RFC3339_SECOND: i64 = 253_402_300_799;

/// One node's times (`openapi.yaml`, `ScheduleEntry`).
#[derive(Debug, Clone, Serialize)]
pub struct ScheduleEntry {
    pub id: String,
    pub arrival_s: f64,
    pub wait_s: f64,
    pub departure_s: f64,
    pub late_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arrival: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub departure: Option<String>,
}

impl ScheduleEntry {
    /// The entry of `visit` at node `id`; RFC 3339 times when the departure is known.
    pub fn new(id: String, visit: &Visit, departure_unix: Option<i64>) -> Self {
        // RFC 3339 has four-digit years: a time past 9999-12-31 (huge service times) has
        // its seconds only.
        let at = |s: f64| {
            let t = departure_unix?.checked_add((s.round() < 1e15).then_some(s.round() as i64)?)?;
            (t <= LAST_RFC3339_SECOND).then(|| format_rfc3339(t))
        };
        ScheduleEntry {
            id,
            arrival_s: visit.arrival_s,
            wait_s: visit.wait_s,
            departure_s: visit.departure_s,
            late_s: visit.late_s,
            arrival: at(visit.arrival_s),
            departure: at(visit.departure_s),
        }
    }
}

// ---------- POST /routes ----------

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatchRequest {
    /// Each entry is validated on its own, so one bad route fails only its entry.
    pub routes: Vec<Value>,
}

#[derive(Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BatchEntry {
    Route(RouteResponse),
    Error(super::error::Problem),
}

#[derive(Debug, Serialize)]
pub struct BatchResponse {
    pub results: Vec<BatchEntry>,
}

// ---------- POST /history ----------

/// The four challenge files of a `POST /history` body, each route's entry kept as its own
/// JSON text. A `Value` tree of the whole body takes about ten times its size; a route's
/// text is read into a tree only when its record is built, one route at a time
/// (`http::history::route_records`). The derived visitor reads each map entry by entry, so
/// the errors (field paths, missing and unknown fields) are those of serde's derive, as
/// they were when the maps held `Value`s. Maps by route id in id order (`Map` without
/// `preserve_order` is one too); a route id given twice keeps its last value, as before.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryRequest {
    pub route_data: RawRoutes,
    pub actual_sequences: RawRoutes,
    #[serde(default)]
    pub travel_times: Option<RawRoutes>,
    #[serde(default)]
    pub package_data: Option<RawRoutes>,
}

/// One challenge file: route id to that route's entry as it was sent.
pub type RawRoutes = std::collections::BTreeMap<String, Box<serde_json::value::RawValue>>;

/// `POST /score`: the challenge's score files' contents.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScoreRequest {
    pub actual_sequences: Value,
    pub proposed_sequences: Value,
    pub travel_times: Value,
    #[serde(default)]
    pub invalid_sequence_scores: Option<Value>,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Rejected {
    pub route_id: String,
    pub reason: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct HistoryResponse {
    pub stored: usize,
    pub unchanged: usize,
    pub rejected: Vec<Rejected>,
    /// Routes given the road-routing engine's travel times at this upload.
    pub engine_travel_times: usize,
    pub warnings: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct HistoryStatsResponse {
    pub total_routes: i64,
    pub stations: Vec<crate::service::store::StationStats>,
}

// ---------- POST /train ----------

pub use super::training::spec::Activation;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stations: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub keep_other_stations: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_date: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to_date: Option<String>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "whole_numbers"
    )]
    pub params: Option<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holdout_fraction: Option<f64>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "named"
    )]
    pub activate: Option<Activation>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "whole_u64"
    )]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straight_line_share: Option<f64>,
    /// `--alpha`: the pseudo-count where validation does not choose one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "named"
    )]
    pub backoff: Option<Backoff>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label_weights: Option<LabelWeightsRequest>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "whole_u64"
    )]
    pub reference_routes: Option<u64>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "named"
    )]
    pub reference_weighting: Option<ReferenceWeighting>,
}

/// `TrainRequest.label_weights`: each label's weight in the zone counts; a label left out
/// weighs 1 (the core's default).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelWeightsRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub high: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub medium: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub low: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unlabeled: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct JobAccepted {
    pub job_id: String,
    pub status: crate::service::store::JobStatus,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ProgressDto {
    pub phase: String,
    pub epoch: Option<u32>,
    pub done: u64,
    pub total: u64,
    pub eta_s: Option<f64>,
}

/// One station's task of a planned job.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StationTaskDto {
    pub code: String,
    pub status: crate::service::store::JobStatus,
    pub phase: String,
    /// Training's TSP calls.
    pub done: u64,
    pub total: u64,
    pub attempts: i64,
    /// The replica that runs it, or ran it last.
    pub replica: Option<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct JobResponse {
    pub job_id: String,
    pub status: crate::service::store::JobStatus,
    pub progress: ProgressDto,
    pub stations: Vec<StationTaskDto>,
    pub metrics: Option<Value>,
    pub model_version: Option<i64>,
    pub error: Option<String>,
    pub cancel_requested: bool,
    pub attempts: i64,
    pub request: Value,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
}

// ---------- models ----------

#[derive(Debug, Clone, Serialize)]
pub struct ModelResponse {
    pub version: i64,
    pub created_at: String,
    pub format_version: i64,
    pub job_id: Option<String>,
    pub active: bool,
    pub serving: bool,
    pub metadata: Value,
    pub metrics: Value,
}

#[derive(Debug, Clone, Serialize)]
pub struct ModelsResponse {
    pub active_version: Option<i64>,
    pub serving_version: Option<i64>,
    pub models: Vec<ModelResponse>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::extract::parse_json;

    fn request(json: &str) -> RouteRequest {
        parse_json(json.as_bytes()).unwrap()
    }

    fn field(json: &str) -> Option<String> {
        request(json)
            .validate(&Limits::default())
            .unwrap_err()
            .problem()
            .field
    }

    const STATION: &str = r#""station":{"id":"ST","code":"DXX1","lat":47.0,"lng":-122.0}"#;

    #[test]
    fn valid_request_becomes_an_instance_with_the_station_first() {
        let json = format!(
            r#"{{{STATION},"departure_time":"2018-07-27T14:30:00+02:00","stops":[{{"id":"AA","lat":47.01,"lng":-122.0,"zone_id":"A-1.1A"}},
            {{"id":"BB","lat":47.02,"lng":-122.0,"time_window":{{"start":"2018-07-27T15:00:00Z","end":"2018-07-27T16:00:00Z"}}}}],
            "travel_times":[[0,1,2],[1,1e308,3],[2,3,0]],"options":{{"method":"markov","seed":7.0}}}}"#
        );
        let valid = request(&json).validate(&Limits::default()).unwrap();
        assert_eq!(valid.instance.nodes()[0].id(), "ST");
        let diagonal = valid.instance.travel().unwrap();
        assert_eq!((diagonal.get(0, 0), diagonal.get(1, 1)), (0.0, 0.0));
        assert_eq!(valid.instance.len(), 3);
        assert_eq!(valid.instance.travel().unwrap().get(2, 1), 3.0);
        assert_eq!(valid.method, "markov");
        assert_eq!(valid.options.zones, crate::learn::ZoneMethod::Markov);
        assert_eq!(valid.options.seed, 7);
        // The departure is kept as the challenge keeps it: a UTC date and time of day.
        let date = valid.instance.date().map(|d| d.to_string());
        let time = valid.instance.departure_time_of_day();
        assert_eq!(date.as_deref(), Some("2018-07-27"));
        assert_eq!(time.as_deref(), Some("12:30:00"));
        assert_eq!(valid.options.time_windows, crate::learn::WindowMode::Soft);
        assert_eq!(
            valid.options.budget.iterations,
            Some(crate::learn::router::ROUTE_ITERATIONS)
        );
    }

    #[test]
    fn service_times_are_bounded_and_far_times_have_no_rfc3339_form() {
        let long =
            format!(r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1,"service_time_s":2e9}}]}}"#);
        assert_eq!(field(&long).as_deref(), Some("stops[0].service_time_s"));
        let visit = |s: f64| Visit {
            node: 1,
            arrival_s: s,
            wait_s: 0.0,
            departure_s: s,
            late_s: 0.0,
        };
        let t0 = Some(1_532_703_600);
        let near = ScheduleEntry::new("A".into(), &visit(60.0), t0);
        assert_eq!(near.arrival.as_deref(), Some("2018-07-27T15:01:00Z"));
        // Past 9999-12-31 (and past i64 seconds): the seconds only, no panic.
        for far in [3e11, 1e300, f64::INFINITY] {
            let entry = ScheduleEntry::new("A".into(), &visit(far), t0);
            assert_eq!((entry.arrival, entry.departure), (None, None));
        }
        assert_eq!(
            ScheduleEntry::new("A".into(), &visit(60.0), None).arrival,
            None
        );
    }

    #[test]
    fn bad_values_name_their_field() {
        let bad_lat = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}},{{"id":"B","lat":91,"lng":1}}]}}"#
        );
        assert_eq!(field(&bad_lat).as_deref(), Some("stops[1].lat"));
        let dup = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}},{{"id":"A","lat":1,"lng":1}}]}}"#
        );
        assert_eq!(field(&dup).as_deref(), Some("stops[1].id"));
        let window = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1,"time_window":{{"start":"2018-07-27T16:00:00Z","end":"2018-07-27T15:00:00Z"}}}}]}}"#
        );
        assert_eq!(field(&window).as_deref(), Some("stops[0].time_window.end"));
        let method = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}}],"options":{{"method":"fastest"}}}}"#
        );
        assert_eq!(field(&method).as_deref(), Some("options.method"));
        let iterations = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}}],"options":{{"iterations":0}}}}"#
        );
        assert_eq!(field(&iterations).as_deref(), Some("options.iterations"));
        let matrix = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}}],"travel_times":[[0,1],[-1,0]]}}"#
        );
        assert_eq!(field(&matrix).as_deref(), Some("travel_times[1][0]"));
        // Near f64::MAX the solver's weighted sums overflow (a 500 once): refused at the edge.
        let huge = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}}],"travel_times":[[0,1],[1.6e308,0]]}}"#
        );
        assert_eq!(field(&huge).as_deref(), Some("travel_times[1][0]"));
        let map = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}}],"travel_times":{{"ST":{{"A":1}},"A":{{}}}}}}"#
        );
        assert_eq!(field(&map).as_deref(), Some("travel_times.A.ST"));
        let empty = format!(r#"{{{STATION},"stops":[]}}"#);
        assert_eq!(field(&empty).as_deref(), Some("stops"));
    }

    #[test]
    fn domain_refusals_are_named_by_their_request_field() {
        let one_stop =
            |stop: &str| format!(r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}},{stop}]}}"#);
        let cases = [
            (
                r#"{"station":{"id":"ST","lat":1,"lng":-181},"stops":[{"id":"A","lat":1,"lng":1}]}"#
                    .to_owned(),
                "station.lng",
            ),
            (
                r#"{"station":{"code":"","lat":1,"lng":1},"stops":[{"id":"A","lat":1,"lng":1}]}"#
                    .to_owned(),
                "station.id",
            ),
            (one_stop(r#"{"id":"","lat":1,"lng":1}"#), "stops[1].id"),
            (one_stop(r#"{"id":"ST","lat":1,"lng":1}"#), "stops[1].id"),
            (
                one_stop(r#"{"id":"B","lat":1,"lng":1,"service_time_s":-5}"#),
                "stops[1].service_time_s",
            ),
            (
                one_stop(r#"{"id":"B","lat":-90.5,"lng":1}"#),
                "stops[1].lat",
            ),
        ];
        for (json, expected) in cases {
            assert_eq!(field(&json).as_deref(), Some(expected), "{json}");
        }
        let with_matrix = |matrix: &str| {
            format!(
                r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}}],"travel_times":{matrix}}}"#
            )
        };
        for (matrix, expected) in [
            // Too few rows (each of the right length) is the route's size, not raggedness.
            ("[[0,1]]", "travel_times"),
            ("[[0,1,2],[1,0,2],[1,2,0]]", "travel_times"),
            ("[[0,1],[1]]", "travel_times[1]"),
            ("[[0,1],5]", "travel_times[1]"),
            ("[[0,-1],[1,0]]", "travel_times[0][1]"),
            (r#"{"ST":{"A":1},"A":{"ST":-1}}"#, "travel_times.A.ST"),
            (r#"{"ST":{"A":"x"},"A":{"ST":1}}"#, "travel_times.ST.A"),
        ] {
            assert_eq!(
                field(&with_matrix(matrix)).as_deref(),
                Some(expected),
                "{matrix}"
            );
        }
        // The detail is the domain's message, which names the stop.
        let err = request(&one_stop(
            r#"{"id":"B","lat":1,"lng":1,"service_time_s":-5}"#,
        ))
        .validate(&Limits::default())
        .unwrap_err();
        assert!(err.problem().detail.contains("stop `B`"), "{err}");
    }

    #[test]
    fn time_budget_is_capped_with_a_warning() {
        let json = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}}],"options":{{"time_budget_ms":999999}}}}"#
        );
        let limits = Limits::default();
        let valid = request(&json).validate(&limits).unwrap();
        assert_eq!(valid.options.budget.millis, Some(limits.max_time_budget_ms));
        assert_eq!(valid.warnings.len(), 1);
    }

    #[test]
    fn too_many_stops_is_refused() {
        let json = format!(
            r#"{{{STATION},"stops":[{{"id":"A","lat":1,"lng":1}},{{"id":"B","lat":1,"lng":1}}]}}"#
        );
        let limits = Limits {
            max_stops: 1,
            ..Limits::default()
        };
        let err = request(&json).validate(&limits).unwrap_err();
        assert_eq!(err.problem().field.as_deref(), Some("stops"));
    }
}
