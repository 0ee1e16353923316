//! Joins the challenge's files into validated domain routes, reporting what does not fit.
//!
//! Node order of every instance: the station at node 0, then the drop-offs sorted by stop
//! id (byte order), independent of the files' key order; travel matrices are reordered to
//! match. Each problem becomes a [`DataIssue`] (route id, file, what) and the rest loads:
//! - a problem in `route_data` (no station, bad coordinates, ...) or in the driven order
//!   (not a permutation, other stops than `route_data`) drops the route;
//! - a problem in `travel_times` (other stops, not square, missing entries, negative) drops
//!   only the matrix; a problem in `package_data` drops only the affected stops' extras.

use super::challenge::{
    order_by_position, read_actual_positions_file, read_json_file, PackageData, PackageRecord,
    RouteData, RouteRecord, SequencePositions,
};
use super::error::DataError;
use super::input::{find_file, open_path};
use super::travel::{RouteTravelTimes, TravelTimesReader};
use crate::domain::time::{parse_time_of_day, Date};
use crate::domain::{
    DomainError, HistoricalRoute, Quality, RouteInstance, Station, Stop, TravelMatrix, ZoneId,
};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

/// The challenge file a problem was found in (or, for missing routes, the file lacking it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DataFile {
    RouteData,
    ActualSequences,
    TravelTimes,
    PackageData,
}

impl DataFile {
    pub fn file_name(self) -> &'static str {
        match self {
            DataFile::RouteData => "route_data.json",
            DataFile::ActualSequences => "actual_sequences.json",
            DataFile::TravelTimes => "travel_times.json",
            DataFile::PackageData => "package_data.json",
        }
    }
}

/// What is wrong with one route in one file.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Problem {
    #[error("route is missing from this file")]
    MissingRoute,
    #[error("route is not in route_data.json")]
    UnknownRoute,
    #[error("route appears more than once")]
    DuplicateRoute,
    #[error("stops differ from route_data.json: missing {missing:?}, extra {extra:?}")]
    StopSetDiffers {
        missing: Vec<String>,
        extra: Vec<String>,
    },
    #[error("matrix is not square: columns without a row {extra_columns:?}, repeated rows {duplicate_rows:?}")]
    MatrixNotSquare {
        extra_columns: Vec<String>,
        duplicate_rows: Vec<String>,
    },
    #[error("{count} off-diagonal travel times are missing or NaN (first {from} -> {to})")]
    MissingTravelTimes {
        count: usize,
        from: String,
        to: String,
    },
    #[error("invalid matrix: {message}")]
    InvalidMatrix { message: String },
    #[error("`{field}` is missing")]
    MissingField { field: &'static str },
    #[error("no stop has type Station")]
    NoStation,
    #[error("several stations: {stations:?}")]
    SeveralStations { stations: Vec<String> },
    #[error("stop `{stop}`: {message}")]
    InvalidStop { stop: String, message: String },
    #[error("unknown route_score `{value}`")]
    UnknownQuality { value: String },
    #[error("driven order is not a permutation of the stops: {message}")]
    InvalidOrder { message: String },
    #[error("stop `{stop}`: {message}")]
    InvalidPackage { stop: String, message: String },
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataIssue {
    pub route_id: String,
    pub file: DataFile,
    #[serde(flatten)]
    pub problem: Problem,
}

impl std::fmt::Display for DataIssue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} [{}]: {}",
            self.route_id,
            self.file.file_name(),
            self.problem
        )
    }
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoadOptions {
    /// Only routes of these station codes (all when `None`).
    pub stations: Option<Vec<String>>,
    /// Read `travel_times.json` (the slow part) when present.
    pub travel_times: bool,
    /// Read `package_data.json` when present.
    pub package_data: bool,
}

impl LoadOptions {
    /// Everything the directory has.
    pub fn all() -> Self {
        LoadOptions {
            stations: None,
            travel_times: true,
            package_data: true,
        }
    }

    fn wants_station(&self, code: Option<&str>) -> bool {
        match (&self.stations, code) {
            (None, _) => true,
            (Some(codes), Some(code)) => codes.iter().any(|c| c == code),
            (Some(_), None) => false,
        }
    }
}

/// Historical routes in route-id order, and every problem found.
#[derive(Debug, Clone, Default)]
pub struct Dataset {
    pub routes: Vec<HistoricalRoute>,
    pub issues: Vec<DataIssue>,
}

/// Route instances for model-apply (no driven order, no label), in route-id order.
#[derive(Debug, Clone, Default)]
pub struct Instances {
    pub instances: Vec<RouteInstance>,
    pub issues: Vec<DataIssue>,
}

/// Loads a model-build directory: `route_data.json` and `actual_sequences.json` (required),
/// `travel_times.json` and `package_data.json` (optional); each plain or `.gz`.
pub fn load_dataset(dir: &Path, options: &LoadOptions) -> Result<Dataset, DataError> {
    let required = |name: &str| {
        find_file(dir, name).ok_or_else(|| DataError::MissingFile {
            path: dir.join(name).display().to_string(),
        })
    };
    let route_data: RouteData = read_json_file(&required("route_data.json")?)?;
    let actual = read_actual_positions_file(&required("actual_sequences.json")?)?;
    let packages = match find_file(dir, "package_data.json").filter(|_| options.package_data) {
        Some(path) => Some(read_json_file::<PackageData>(&path)?),
        None => None,
    };
    let mut issues = Vec::new();
    let instances = build_instances(&route_data, options, packages.as_ref(), &mut issues);
    drop(packages);
    let mut routes = attach_driven_orders(instances, &route_data, &actual, &mut issues);
    if let Some(path) = find_file(dir, "travel_times.json").filter(|_| options.travel_times) {
        let mut reader = TravelTimesReader::new(open_path(&path)?, path.display().to_string());
        let mut seen = BTreeSet::new();
        while let Some(route_id) = reader.next_route_id()? {
            let Some(route) = routes.get_mut(&route_id) else {
                reader.skip_route()?;
                if !route_data.contains_key(&route_id) {
                    issues.push(issue(
                        &route_id,
                        DataFile::TravelTimes,
                        Problem::UnknownRoute,
                    ));
                }
                continue;
            };
            let matrix = reader.read_route()?;
            attach_matrix(route, matrix, &mut seen, &mut issues);
        }
        report_unseen(routes.keys(), &seen, DataFile::TravelTimes, &mut issues);
    }
    issues.sort_by(|a, b| a.route_id.cmp(&b.route_id));
    Ok(Dataset {
        routes: routes.into_values().collect(),
        issues,
    })
}

/// [`load_dataset`] from values already in memory (e.g. an HTTP body or stored routes):
/// the same join, the same issues.
pub fn dataset_from_parts(
    route_data: &RouteData,
    actual: &SequencePositions,
    travel_times: Vec<RouteTravelTimes>,
    package_data: Option<&PackageData>,
) -> Dataset {
    let mut issues = Vec::new();
    let instances = build_instances(route_data, &LoadOptions::all(), package_data, &mut issues);
    let mut routes = attach_driven_orders(instances, route_data, actual, &mut issues);
    let mut seen = BTreeSet::new();
    for matrix in travel_times {
        if let Some(route) = routes.get_mut(&matrix.route_id) {
            attach_matrix(route, matrix, &mut seen, &mut issues);
        }
    }
    issues.sort_by(|a, b| a.route_id.cmp(&b.route_id));
    Dataset {
        routes: routes.into_values().collect(),
        issues,
    }
}

/// Apply-time instances from `new_route_data` (no `route_score`), optional travel times
/// (the streaming reader, or `travel_times_from_value(..).into_iter().map(Ok)`) and
/// optional package data (no `scan_status`).
pub fn load_instances(
    route_data: &RouteData,
    travel_times: Option<&mut dyn Iterator<Item = Result<RouteTravelTimes, DataError>>>,
    package_data: Option<&PackageData>,
) -> Result<Instances, DataError> {
    let mut issues = Vec::new();
    let mut instances = build_instances(route_data, &LoadOptions::all(), package_data, &mut issues);
    if let Some(travel_times) = travel_times {
        let mut seen = BTreeSet::new();
        for matrix in travel_times {
            let matrix = matrix?;
            match instances.get_mut(&matrix.route_id) {
                Some(route) => attach_matrix(route, matrix, &mut seen, &mut issues),
                None if !route_data.contains_key(&matrix.route_id) => issues.push(issue(
                    &matrix.route_id,
                    DataFile::TravelTimes,
                    Problem::UnknownRoute,
                )),
                None => {}
            }
        }
        report_unseen(instances.keys(), &seen, DataFile::TravelTimes, &mut issues);
    }
    issues.sort_by(|a, b| a.route_id.cmp(&b.route_id));
    Ok(Instances {
        instances: instances.into_values().collect(),
        issues,
    })
}

/// [`load_instances`] from files (each plain or `.gz`).
pub fn load_instances_from_files(
    route_data: &Path,
    travel_times: Option<&Path>,
    package_data: Option<&Path>,
) -> Result<Instances, DataError> {
    let routes: RouteData = read_json_file(route_data)?;
    let packages = package_data
        .map(read_json_file::<PackageData>)
        .transpose()?;
    match travel_times {
        Some(path) => {
            let mut reader = TravelTimesReader::new(open_path(path)?, path.display().to_string());
            load_instances(&routes, Some(&mut reader), packages.as_ref())
        }
        None => load_instances(&routes, None, packages.as_ref()),
    }
}

fn issue(route_id: &str, file: DataFile, problem: Problem) -> DataIssue {
    DataIssue {
        route_id: route_id.to_owned(),
        file,
        problem,
    }
}

fn report_unseen<'a>(
    routes: impl Iterator<Item = &'a String>,
    seen: &BTreeSet<String>,
    file: DataFile,
    issues: &mut Vec<DataIssue>,
) {
    for route_id in routes.filter(|r| !seen.contains(*r)) {
        issues.push(issue(route_id, file, Problem::MissingRoute));
    }
}

fn build_instances(
    route_data: &RouteData,
    options: &LoadOptions,
    packages: Option<&PackageData>,
    issues: &mut Vec<DataIssue>,
) -> BTreeMap<String, RouteInstance> {
    let mut out = BTreeMap::new();
    for (route_id, record) in route_data {
        if !options.wants_station(record.station_code.as_deref()) {
            continue;
        }
        let route_packages = packages.and_then(|p| p.get(route_id));
        if packages.is_some() && route_packages.is_none() {
            issues.push(issue(
                route_id,
                DataFile::PackageData,
                Problem::MissingRoute,
            ));
        }
        match build_instance(route_id, record, route_packages, issues) {
            Ok(instance) => {
                out.insert(route_id.clone(), instance);
            }
            Err(problem) => issues.push(issue(route_id, DataFile::RouteData, problem)),
        }
    }
    if let Some(packages) = packages {
        for route_id in packages.keys().filter(|r| !route_data.contains_key(*r)) {
            issues.push(issue(
                route_id,
                DataFile::PackageData,
                Problem::UnknownRoute,
            ));
        }
    }
    out
}

type StopPackages = BTreeMap<String, BTreeMap<String, PackageRecord>>;

fn build_instance(
    route_id: &str,
    record: &RouteRecord,
    packages: Option<&StopPackages>,
    issues: &mut Vec<DataIssue>,
) -> Result<RouteInstance, Problem> {
    let code = record
        .station_code
        .as_deref()
        .ok_or(Problem::MissingField {
            field: "station_code",
        })?;
    let stations: Vec<&String> = record
        .stops
        .iter()
        .filter(|(_, s)| s.is_station())
        .map(|(id, _)| id)
        .collect();
    let station_id = match stations.as_slice() {
        [] => return Err(Problem::NoStation),
        [one] => *one,
        _ => {
            return Err(Problem::SeveralStations {
                stations: stations.into_iter().cloned().collect(),
            })
        }
    };
    let invalid = |stop: &str, e: crate::domain::DomainError| Problem::InvalidStop {
        stop: stop.to_owned(),
        message: e.to_string(),
    };
    let coordinates = |id: &str| {
        let s = &record.stops[id];
        (s.lat.unwrap_or(f64::NAN), s.lng.unwrap_or(f64::NAN))
    };
    let (lat, lng) = coordinates(station_id);
    let station = Station::new(station_id, code, lat, lng).map_err(|e| invalid(station_id, e))?;
    if let Some(packages) = packages {
        check_package_stops(route_id, record, station_id, packages, issues);
    }
    let mut stops = Vec::with_capacity(record.stops.len().saturating_sub(1));
    for (id, stop) in record.stops.iter().filter(|(id, _)| *id != station_id) {
        let (lat, lng) = coordinates(id);
        let mut built = Stop::new(id, lat, lng, stop.zone_id.clone().map(ZoneId::from))
            .map_err(|e| invalid(id, e))?;
        if let Some(stop_packages) = packages.and_then(|p| p.get(id)) {
            let (with, problem) = with_packages(built, stop_packages);
            built = with;
            if let Some(message) = problem {
                let problem = Problem::InvalidPackage {
                    stop: id.clone(),
                    message,
                };
                issues.push(issue(route_id, DataFile::PackageData, problem));
            }
        }
        stops.push(built);
    }
    let mut instance =
        RouteInstance::new(route_id, station, stops, None).map_err(|e| Problem::InvalidStop {
            stop: String::new(),
            message: e.to_string(),
        })?;
    // A date or time the calendar does not have is as good as none (an upload refuses it).
    let date = record.date.as_deref().and_then(|d| Date::parse(d).ok());
    let time = record
        .departure_time
        .as_deref()
        .and_then(|t| parse_time_of_day(t).ok());
    instance.set_schedule(date, time);
    Ok(instance)
}

fn check_package_stops(
    route_id: &str,
    record: &RouteRecord,
    station_id: &str,
    packages: &StopPackages,
    issues: &mut Vec<DataIssue>,
) {
    // The station may be absent (it has no packages); every drop-off should be listed.
    let missing: Vec<String> = record
        .stops
        .keys()
        .filter(|id| *id != station_id && !packages.contains_key(*id))
        .cloned()
        .collect();
    let extra: Vec<String> = packages
        .keys()
        .filter(|id| !record.stops.contains_key(*id))
        .cloned()
        .collect();
    if !missing.is_empty() || !extra.is_empty() {
        let problem = Problem::StopSetDiffers { missing, extra };
        issues.push(issue(route_id, DataFile::PackageData, problem));
    }
}

/// A stop's service time is the sum of its packages' planned service times; its time window
/// is the intersection of its packages' windows (all are delivered in one visit). What does
/// not validate is left out and described in the returned message.
fn with_packages(
    mut stop: Stop,
    packages: &BTreeMap<String, PackageRecord>,
) -> (Stop, Option<String>) {
    let service: Vec<f64> = packages
        .values()
        .filter_map(|p| p.planned_service_time_seconds)
        .collect();
    if !service.is_empty() {
        match stop.clone().with_service_time(service.iter().sum()) {
            Ok(with_service) => stop = with_service,
            Err(e) => return (stop, Some(e.to_string())),
        }
    }
    let window = match package_window(packages) {
        Ok(Some(window)) => window,
        Ok(None) => return (stop, None),
        Err(message) => return (stop, Some(message)),
    };
    match stop.clone().with_time_window(window.0, window.1) {
        Ok(with_window) => (with_window, None),
        Err(e) => (stop, Some(format!("packages' time windows: {e}"))),
    }
}

/// The intersection of the packages' complete time windows (`None` when none has one).
fn package_window(
    packages: &BTreeMap<String, PackageRecord>,
) -> Result<Option<(i64, i64)>, String> {
    let mut window: Option<(i64, i64)> = None;
    for (package_id, package) in packages {
        let Some(tw) = &package.time_window else {
            continue;
        };
        let (Some(start), Some(end)) = (&tw.start_time_utc, &tw.end_time_utc) else {
            continue;
        };
        let parse = |t: &str| super::challenge::parse_utc_timestamp(t);
        let (Some(start), Some(end)) = (parse(start), parse(end)) else {
            return Err(format!("package {package_id}: unreadable time window"));
        };
        window = Some(match window {
            None => (start, end),
            Some((s, e)) => (s.max(start), e.min(end)),
        });
    }
    Ok(window)
}

fn attach_driven_orders(
    instances: BTreeMap<String, RouteInstance>,
    route_data: &RouteData,
    actual: &SequencePositions,
    issues: &mut Vec<DataIssue>,
) -> BTreeMap<String, HistoricalRoute> {
    for route_id in actual.keys().filter(|r| !route_data.contains_key(*r)) {
        issues.push(issue(
            route_id,
            DataFile::ActualSequences,
            Problem::UnknownRoute,
        ));
    }
    let mut routes = BTreeMap::new();
    for (route_id, instance) in instances {
        let Some(positions) = actual.get(&route_id) else {
            issues.push(issue(
                &route_id,
                DataFile::ActualSequences,
                Problem::MissingRoute,
            ));
            continue;
        };
        let label = match route_data[&route_id].route_score.as_deref() {
            None => None,
            Some(text) => match text.parse::<Quality>() {
                Ok(q) => Some(q),
                Err(_) => {
                    let problem = Problem::UnknownQuality {
                        value: text.to_owned(),
                    };
                    issues.push(issue(&route_id, DataFile::RouteData, problem));
                    None
                }
            },
        };
        match driven_route(instance, positions, label) {
            Ok(route) => {
                routes.insert(route_id, route);
            }
            Err(problem) => issues.push(issue(&route_id, DataFile::ActualSequences, problem)),
        }
    }
    routes
}

fn driven_route(
    instance: RouteInstance,
    positions: &BTreeMap<String, Option<f64>>,
    label: Option<Quality>,
) -> Result<HistoricalRoute, Problem> {
    let node_of: HashMap<&str, usize> = node_index(&instance);
    let (missing, extra) = stop_set_difference(&node_of, positions.keys().map(String::as_str));
    if !missing.is_empty() || !extra.is_empty() {
        return Err(Problem::StopSetDiffers { missing, extra });
    }
    let order = order_by_position(positions).map_err(|e| Problem::InvalidOrder {
        message: e.to_string(),
    })?;
    let driven = order.iter().map(|id| node_of[id.as_str()]).collect();
    drop(node_of);
    HistoricalRoute::new(instance, driven, label).map_err(|e| Problem::InvalidOrder {
        message: e.to_string(),
    })
}

fn node_index(instance: &RouteInstance) -> HashMap<&str, usize> {
    instance
        .nodes()
        .iter()
        .enumerate()
        .map(|(i, s)| (s.id(), i))
        .collect()
}

/// Nodes of the route the other file lacks, and ids the other file has beyond them (sorted).
fn stop_set_difference<'a>(
    nodes: &HashMap<&str, usize>,
    other: impl Iterator<Item = &'a str>,
) -> (Vec<String>, Vec<String>) {
    let other: BTreeSet<&str> = other.collect();
    let mut missing: Vec<String> = nodes
        .keys()
        .filter(|id| !other.contains(*id))
        .map(|id| id.to_string())
        .collect();
    missing.sort();
    let extra = other
        .iter()
        .filter(|id| !nodes.contains_key(*id))
        .map(|id| id.to_string())
        .collect();
    (missing, extra)
}

/// What a matrix attaches to: an instance, or a driven route (whose nodes stay as they are,
/// so its driven order stays valid).
trait WithTravel {
    fn instance(&self) -> &RouteInstance;
    fn set_travel(&mut self, travel: TravelMatrix) -> Result<(), DomainError>;
}

impl WithTravel for RouteInstance {
    fn instance(&self) -> &RouteInstance {
        self
    }
    fn set_travel(&mut self, travel: TravelMatrix) -> Result<(), DomainError> {
        RouteInstance::set_travel(self, travel)
    }
}

impl WithTravel for HistoricalRoute {
    fn instance(&self) -> &RouteInstance {
        HistoricalRoute::instance(self)
    }
    fn set_travel(&mut self, travel: TravelMatrix) -> Result<(), DomainError> {
        HistoricalRoute::set_travel(self, travel)
    }
}

fn attach_matrix(
    route: &mut impl WithTravel,
    matrix: RouteTravelTimes,
    seen: &mut BTreeSet<String>,
    issues: &mut Vec<DataIssue>,
) {
    if !seen.insert(matrix.route_id.clone()) {
        issues.push(issue(
            &matrix.route_id,
            DataFile::TravelTimes,
            Problem::DuplicateRoute,
        ));
        return;
    }
    let route_id = matrix.route_id.clone();
    if let Err(problem) = node_order_matrix(route.instance(), matrix).and_then(|m| {
        route.set_travel(m).map_err(|e| Problem::InvalidMatrix {
            message: e.to_string(),
        })
    }) {
        issues.push(issue(&route_id, DataFile::TravelTimes, problem));
    }
}

/// The file's matrix checked against the instance's stops and permuted into node order.
fn node_order_matrix(
    instance: &RouteInstance,
    matrix: RouteTravelTimes,
) -> Result<TravelMatrix, Problem> {
    if !matrix.is_square() {
        return Err(Problem::MatrixNotSquare {
            extra_columns: matrix.extra_columns,
            duplicate_rows: matrix.duplicate_rows,
        });
    }
    let node_of = node_index(instance);
    let (missing, extra) = stop_set_difference(&node_of, matrix.stops.iter().map(String::as_str));
    if !missing.is_empty() || !extra.is_empty() {
        return Err(Problem::StopSetDiffers { missing, extra });
    }
    if let (count @ 1.., Some((i, j))) = matrix.missing_off_diagonal() {
        return Err(Problem::MissingTravelTimes {
            count,
            from: matrix.stops[i].clone(),
            to: matrix.stops[j].clone(),
        });
    }
    // file index of each node (the sets are equal, so every node has one)
    let n = matrix.len();
    let file_of: Vec<usize> = {
        let mut file_of = vec![0; n];
        for (k, id) in matrix.stops.iter().enumerate() {
            file_of[node_of[id.as_str()]] = k;
        }
        file_of
    };
    let times = if file_of.iter().enumerate().all(|(i, &k)| i == k) {
        matrix.times
    } else {
        let mut times = Vec::with_capacity(n * n);
        for &from in &file_of {
            let row = &matrix.times[from * n..(from + 1) * n];
            times.extend(file_of.iter().map(|&to| row[to]));
        }
        times
    };
    TravelMatrix::from_flat(n, times).map_err(|e| Problem::InvalidMatrix {
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests;
