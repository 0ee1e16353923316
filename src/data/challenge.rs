//! The challenge's JSON files as typed records, read from any `Read` (plain or gzip, `NaN`
//! or `null` for missing values, missing keys allowed), a path, or a `serde_json::Value`.
//!
//! Records keep the file's content as it is (every field optional): judging it is the job
//! of [`crate::data::dataset`], which reports problems per route instead of failing.
//! `travel_times.json` has its own streaming reader in [`crate::data::travel`].

use super::error::DataError;
use super::input::{decompressed, open_path, NanToNull};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{BufReader, Read, Write};
use std::path::Path;

/// `route_data.json`: route id -> route.
pub type RouteData = BTreeMap<String, RouteRecord>;

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RouteRecord {
    #[serde(default)]
    pub station_code: Option<String>,
    #[serde(default, rename = "date_YYYY_MM_DD")]
    pub date: Option<String>,
    #[serde(default, rename = "departure_time_utc")]
    pub departure_time: Option<String>,
    #[serde(default, rename = "executor_capacity_cm3")]
    pub capacity_cm3: Option<f64>,
    /// `High`, `Medium` or `Low`; absent at apply time.
    #[serde(default)]
    pub route_score: Option<String>,
    #[serde(default)]
    pub stops: BTreeMap<String, StopRecord>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct StopRecord {
    #[serde(default)]
    pub lat: Option<f64>,
    #[serde(default)]
    pub lng: Option<f64>,
    /// `Station` or `Dropoff`.
    #[serde(default, rename = "type")]
    pub kind: Option<String>,
    #[serde(default)]
    pub zone_id: Option<String>,
}

impl StopRecord {
    pub fn is_station(&self) -> bool {
        self.kind.as_deref() == Some("Station")
    }
}

/// `package_data.json`: route id -> stop id -> package id -> package.
pub type PackageData = BTreeMap<String, BTreeMap<String, BTreeMap<String, PackageRecord>>>;

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PackageRecord {
    /// `DELIVERED`, `DELIVERY_ATTEMPTED` or `REJECTED`; absent at apply time.
    #[serde(default)]
    pub scan_status: Option<String>,
    #[serde(default)]
    pub time_window: Option<TimeWindowRecord>,
    #[serde(default)]
    pub planned_service_time_seconds: Option<f64>,
    #[serde(default)]
    pub dimensions: Option<Dimensions>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TimeWindowRecord {
    /// `YYYY-MM-DD hh:mm:ss` UTC.
    #[serde(default)]
    pub start_time_utc: Option<String>,
    #[serde(default)]
    pub end_time_utc: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Dimensions {
    #[serde(default)]
    pub depth_cm: Option<f64>,
    #[serde(default)]
    pub height_cm: Option<f64>,
    #[serde(default)]
    pub width_cm: Option<f64>,
}

/// `invalid_sequence_scores.json`: route id -> score of an invalid proposal.
pub type InvalidScores = BTreeMap<String, Option<f64>>;

/// Route id -> stop -> position, as in `actual_sequences.json` (key `actual`) and
/// `proposed_sequences.json` (key `proposed`). Positions may be missing (`None`).
pub type SequencePositions = BTreeMap<String, BTreeMap<String, Option<f64>>>;

/// Route id -> stop ids in position order (position 0, the station, first).
pub type Sequences = BTreeMap<String, Vec<String>>;

/// Why a route's positions are not the permutation 0..n of its stops.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
pub enum SequenceProblem {
    #[error("stop `{stop}` has no position")]
    MissingPosition { stop: String },
    #[error("stop `{stop}` has position {value}, not a whole number in 0..n")]
    BadPosition { stop: String, value: f64 },
    #[error("position {position} is given to both `{first}` and `{second}`")]
    DuplicatePosition {
        position: usize,
        first: String,
        second: String,
    },
}

/// Reads any of the files above through gzip detection and the `NaN` rewrite.
pub fn read_json<T: DeserializeOwned>(reader: impl Read, name: &str) -> Result<T, DataError> {
    let input = decompressed(reader).map_err(|e| DataError::io(name, e))?;
    parse_json(input).map_err(|e| DataError::json(name, e))
}

/// Reads a file (plain or gzip) with [`read_json`], errors naming the path.
pub fn read_json_file<T: DeserializeOwned>(path: &Path) -> Result<T, DataError> {
    let input = open_path(path)?;
    parse_json(input).map_err(|e| DataError::json(path.display(), e))
}

/// serde_json pulls single bytes from its reader: a `BufReader` on top of the `NaN`
/// rewrite makes each of those a slice index, not a call through the adapter.
fn parse_json<T: DeserializeOwned>(input: impl Read) -> Result<T, serde_json::Error> {
    serde_json::from_reader(BufReader::with_capacity(1 << 16, NanToNull::new(input)))
}

fn from_value<T: DeserializeOwned>(value: serde_json::Value, name: &str) -> Result<T, DataError> {
    serde_json::from_value(value).map_err(|e| DataError::json(name, e))
}

pub fn read_route_data(reader: impl Read) -> Result<RouteData, DataError> {
    read_json(reader, "route_data.json")
}

pub fn route_data_from_value(value: serde_json::Value) -> Result<RouteData, DataError> {
    from_value(value, "route_data")
}

pub fn read_package_data(reader: impl Read) -> Result<PackageData, DataError> {
    read_json(reader, "package_data.json")
}

pub fn package_data_from_value(value: serde_json::Value) -> Result<PackageData, DataError> {
    from_value(value, "package_data")
}

pub fn read_invalid_scores(reader: impl Read) -> Result<InvalidScores, DataError> {
    read_json(reader, "invalid_sequence_scores.json")
}

pub fn invalid_scores_from_value(value: serde_json::Value) -> Result<InvalidScores, DataError> {
    from_value(value, "invalid_sequence_scores")
}

#[derive(Deserialize)]
struct ActualEntry {
    #[serde(default)]
    actual: BTreeMap<String, Option<f64>>,
}

#[derive(Deserialize)]
struct ProposedEntry {
    #[serde(default)]
    proposed: BTreeMap<String, Option<f64>>,
}

fn actual_positions(entries: BTreeMap<String, ActualEntry>) -> SequencePositions {
    entries.into_iter().map(|(r, e)| (r, e.actual)).collect()
}

/// `actual_sequences.json` as positions (see [`order_by_position`] for the order).
pub fn read_actual_positions(reader: impl Read) -> Result<SequencePositions, DataError> {
    read_json(reader, "actual_sequences.json").map(actual_positions)
}

pub fn actual_positions_from_value(
    value: serde_json::Value,
) -> Result<SequencePositions, DataError> {
    from_value(value, "actual_sequences").map(actual_positions)
}

fn proposed_positions(entries: BTreeMap<String, ProposedEntry>) -> SequencePositions {
    entries.into_iter().map(|(r, e)| (r, e.proposed)).collect()
}

/// `proposed_sequences.json` as positions.
pub fn read_proposed_positions(reader: impl Read) -> Result<SequencePositions, DataError> {
    read_json(reader, "proposed_sequences.json").map(proposed_positions)
}

pub fn proposed_positions_from_value(
    value: serde_json::Value,
) -> Result<SequencePositions, DataError> {
    from_value(value, "proposed_sequences").map(proposed_positions)
}

/// Sequences whose positions are a permutation of 0..n, and the problem of each other route.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SequenceFile {
    pub sequences: Sequences,
    pub invalid: BTreeMap<String, SequenceProblem>,
}

impl SequenceFile {
    pub fn from_positions(positions: SequencePositions) -> Self {
        let mut file = SequenceFile::default();
        for (route, stops) in positions {
            match order_by_position(&stops) {
                Ok(order) => file.sequences.insert(route, order),
                Err(problem) => file.invalid.insert(route, problem).map(|_| Vec::new()),
            };
        }
        file
    }
}

/// `actual_sequences.json`: each route's stops in driven order.
pub fn read_actual_sequences(reader: impl Read) -> Result<SequenceFile, DataError> {
    read_actual_positions(reader).map(SequenceFile::from_positions)
}

/// `proposed_sequences.json`: each route's stops in proposed order.
pub fn read_proposed_sequences(reader: impl Read) -> Result<SequenceFile, DataError> {
    read_proposed_positions(reader).map(SequenceFile::from_positions)
}

/// Stop ids sorted by position; the positions must be exactly 0..n.
pub fn order_by_position(
    positions: &BTreeMap<String, Option<f64>>,
) -> Result<Vec<String>, SequenceProblem> {
    let n = positions.len();
    let mut slots: Vec<Option<&String>> = vec![None; n];
    for (stop, position) in positions {
        let value =
            position.ok_or_else(|| SequenceProblem::MissingPosition { stop: stop.clone() })?;
        let bad = || SequenceProblem::BadPosition {
            stop: stop.clone(),
            value,
        };
        if value.fract() != 0.0 || value < 0.0 || value >= n as f64 {
            return Err(bad());
        }
        let slot = &mut slots[value as usize];
        if let Some(first) = slot {
            return Err(SequenceProblem::DuplicatePosition {
                position: value as usize,
                first: (*first).clone(),
                second: stop.clone(),
            });
        }
        *slot = Some(stop);
    }
    // n distinct positions in 0..n: every slot is filled.
    Ok(slots.into_iter().flatten().cloned().collect())
}

/// Writes `proposed_sequences.json`: `{route: {"proposed": {stop: position}}}`, routes in
/// key order and each route's stops in position order (JSON ignores key order; people don't).
pub fn write_proposed_sequences(
    mut out: impl Write,
    sequences: &Sequences,
) -> Result<(), DataError> {
    let io = |e| DataError::io("proposed_sequences.json", e);
    let json = |e| DataError::json("proposed_sequences.json", e);
    out.write_all(b"{").map_err(io)?;
    for (r, (route, stops)) in sequences.iter().enumerate() {
        if r > 0 {
            out.write_all(b",").map_err(io)?;
        }
        serde_json::to_writer(&mut out, route).map_err(json)?;
        out.write_all(b":{\"proposed\":{").map_err(io)?;
        for (position, stop) in stops.iter().enumerate() {
            if position > 0 {
                out.write_all(b",").map_err(io)?;
            }
            serde_json::to_writer(&mut out, stop).map_err(json)?;
            write!(out, ":{position}").map_err(io)?;
        }
        out.write_all(b"}}").map_err(io)?;
    }
    out.write_all(b"}\n").map_err(io)?;
    out.flush().map_err(io)
}

/// Runs a reader-level function on a file (plain or gzip), errors naming the path.
fn on_file<T>(
    path: &Path,
    read: impl FnOnce(Box<dyn Read>) -> Result<T, DataError>,
) -> Result<T, DataError> {
    read(open_path(path)?).map_err(|e| e.named(path.display()))
}

pub fn read_route_data_file(path: &Path) -> Result<RouteData, DataError> {
    on_file(path, read_route_data)
}

pub fn read_actual_sequences_file(path: &Path) -> Result<SequenceFile, DataError> {
    on_file(path, read_actual_sequences)
}

pub fn read_actual_positions_file(path: &Path) -> Result<SequencePositions, DataError> {
    on_file(path, read_actual_positions)
}

pub fn read_proposed_sequences_file(path: &Path) -> Result<SequenceFile, DataError> {
    on_file(path, read_proposed_sequences)
}

pub fn read_package_data_file(path: &Path) -> Result<PackageData, DataError> {
    on_file(path, read_package_data)
}

pub fn read_invalid_scores_file(path: &Path) -> Result<InvalidScores, DataError> {
    on_file(path, read_invalid_scores)
}

/// [`write_proposed_sequences`] to a new file (plain JSON).
pub fn write_proposed_sequences_file(path: &Path, sequences: &Sequences) -> Result<(), DataError> {
    let file = std::fs::File::create(path).map_err(|e| DataError::io(path.display(), e))?;
    write_proposed_sequences(std::io::BufWriter::new(file), sequences)
        .map_err(|e| e.named(path.display()))
}

/// `YYYY-MM-DD hh:mm:ss` (UTC) -> seconds since the Unix epoch; `None` for anything else,
/// an impossible date (`2018-02-31`) included. The parser is the core's, shared with the
/// API's RFC 3339 timestamps.
pub fn parse_utc_timestamp(text: &str) -> Option<i64> {
    crate::domain::time::parse_challenge_timestamp(text).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    const ROUTE_DATA: &str = r#"{"R1":{"station_code":"DXX1","date_YYYY_MM_DD":"2018-07-27",
        "departure_time_utc":"15:42:12","executor_capacity_cm3":3313071.0,"route_score":"High",
        "stops":{"ST":{"lat":47.0,"lng":-122.0,"type":"Station","zone_id":NaN},
                 "NA":{"lat":47.1,"lng":-122.1,"type":"Dropoff","zone_id":"A-1.1A"},
                 "BB":{"lat":47.2,"lng":-122.2,"type":"Dropoff"}}},
        "R2":{"station_code":"DXX1","stops":{}}}"#;

    #[test]
    fn route_data_with_nan_missing_keys_and_the_na_stop() {
        let data = read_route_data(ROUTE_DATA.as_bytes()).unwrap();
        let r1 = &data["R1"];
        assert_eq!(r1.station_code.as_deref(), Some("DXX1"));
        assert_eq!(r1.date.as_deref(), Some("2018-07-27"));
        assert_eq!(r1.route_score.as_deref(), Some("High"));
        assert!(r1.stops["ST"].is_station());
        assert_eq!(r1.stops["ST"].zone_id, None);
        assert_eq!(r1.stops["NA"].zone_id.as_deref(), Some("A-1.1A"));
        assert_eq!(r1.stops["BB"].zone_id, None);
        assert_eq!(data["R2"].route_score, None);
        let value: serde_json::Value =
            serde_json::from_str(&ROUTE_DATA.replace("NaN", "null")).unwrap();
        assert_eq!(route_data_from_value(value).unwrap(), data);
    }

    #[test]
    fn syntax_errors_are_typed() {
        assert!(matches!(
            read_route_data(&b"{\"R\": {"[..]),
            Err(DataError::Json { .. })
        ));
    }

    #[test]
    fn sequences_in_position_order_and_bad_positions_reported() {
        let text = r#"{"R1":{"actual":{"ST":0,"NA":2,"BB":1}},
            "R2":{"actual":{"ST":0,"NA":0}},"R3":{"actual":{"ST":0,"NA":NaN}},
            "R4":{"actual":{"ST":0,"NA":2}}}"#;
        let file = read_actual_sequences(text.as_bytes()).unwrap();
        assert_eq!(file.sequences["R1"], vec!["ST", "BB", "NA"]);
        assert!(matches!(
            file.invalid["R2"],
            SequenceProblem::DuplicatePosition { position: 0, .. }
        ));
        assert_eq!(
            file.invalid["R3"],
            SequenceProblem::MissingPosition { stop: "NA".into() }
        );
        assert!(matches!(
            file.invalid["R4"],
            SequenceProblem::BadPosition { value: 2.0, .. }
        ));
    }

    #[test]
    fn proposed_sequences_round_trip() {
        let mut sequences = Sequences::new();
        sequences.insert("R1".into(), vec!["ST".into(), "NA".into(), "A\"B".into()]);
        sequences.insert("R2".into(), vec!["S2".into()]);
        let mut out = Vec::new();
        write_proposed_sequences(&mut out, &sequences).unwrap();
        let back = read_proposed_sequences(&out[..]).unwrap();
        assert_eq!(back.sequences, sequences);
        assert!(back.invalid.is_empty());
    }

    #[test]
    fn file_variants_read_gzip_and_name_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("route_data.json.gz");
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
        gz.write_all(ROUTE_DATA.as_bytes()).unwrap();
        std::fs::write(&path, gz.finish().unwrap()).unwrap();
        assert_eq!(
            read_route_data_file(&path).unwrap(),
            read_route_data(ROUTE_DATA.as_bytes()).unwrap()
        );
        let proposed = dir.path().join("proposed_sequences.json");
        let sequences: Sequences = [("R".to_string(), vec!["ST".to_string()])].into();
        write_proposed_sequences_file(&proposed, &sequences).unwrap();
        assert_eq!(
            read_proposed_sequences_file(&proposed).unwrap().sequences,
            sequences
        );
        std::fs::write(&proposed, "{\"R\":").unwrap();
        let err = read_proposed_sequences_file(&proposed).unwrap_err();
        assert!(
            err.to_string()
                .contains("proposed_sequences.json: invalid JSON"),
            "{err}"
        );
        let missing = read_invalid_scores_file(&dir.path().join("nope.json")).unwrap_err();
        assert!(matches!(missing, DataError::Io { .. }));
    }

    #[test]
    fn timestamps_are_unix_seconds() {
        assert_eq!(parse_utc_timestamp("1970-01-01 00:00:00"), Some(0));
        assert_eq!(
            parse_utc_timestamp("2018-07-27 15:42:12"),
            Some(1_532_706_132)
        );
        assert_eq!(parse_utc_timestamp("2018-13-01 00:00:00"), None);
        assert_eq!(parse_utc_timestamp("2018-02-31 00:00:00"), None);
        assert_eq!(parse_utc_timestamp("2019-02-29 12:00:00"), None);
        assert!(parse_utc_timestamp("2020-02-29 12:00:00").is_some());
        assert_eq!(parse_utc_timestamp("soon"), None);
    }
}
