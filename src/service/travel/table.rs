//! OSRM's `/table` service on the wire: the path of one block's request and the reading of
//! its answer (durations in seconds, row = source, `null` for no route; each waypoint's
//! `distance`, metres from the input coordinate to where it snapped onto a road).

use crate::domain::LatLng;
use serde::Deserialize;

/// A location as OSRM reads it: micro-degrees (its own fixed-point precision), so equal
/// coordinates are one location and a cache key compares exactly.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Coord {
    pub lon_e6: i32,
    pub lat_e6: i32,
}

impl From<LatLng> for Coord {
    fn from(p: LatLng) -> Self {
        // Validated coordinates are within ±180°, so micro-degrees fit an i32.
        Coord {
            lon_e6: (p.lng * 1e6).round() as i32,
            lat_e6: (p.lat * 1e6).round() as i32,
        }
    }
}

impl std::fmt::Display for Coord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let part = |v: i32| {
            let sign = if v < 0 { "-" } else { "" };
            let v = v.unsigned_abs();
            format!("{sign}{}.{:06}", v / 1_000_000, v % 1_000_000)
        };
        write!(f, "{},{}", part(self.lon_e6), part(self.lat_e6))
    }
}

/// One block's answer: `durations` row-major (sources x destinations).
#[derive(Debug, Clone, PartialEq)]
pub struct TableBlock {
    pub durations: Vec<Option<f64>>,
    pub source_snap_m: Vec<f64>,
    pub dest_snap_m: Vec<f64>,
}

/// The request path (and query) of a block: sources then destinations, or the sources
/// alone for a block on the diagonal (both sides the same locations).
pub fn path(profile: &str, sources: &[Coord], destinations: &[Coord], diagonal: bool) -> String {
    let mut coords: Vec<String> = sources.iter().map(ToString::to_string).collect();
    let mut query = "annotations=duration".to_owned();
    if !diagonal {
        coords.extend(destinations.iter().map(ToString::to_string));
        let list =
            |r: std::ops::Range<usize>| r.map(|k| k.to_string()).collect::<Vec<_>>().join(";");
        let (s, d) = (sources.len(), destinations.len());
        query = format!(
            "{query}&sources={}&destinations={}",
            list(0..s),
            list(s..s + d)
        );
    }
    format!("/table/v1/{profile}/{}?{query}", coords.join(";"))
}

#[derive(Debug, Deserialize)]
struct Answer {
    code: String,
    #[serde(default)]
    message: Option<String>,
    #[serde(default)]
    durations: Option<Vec<Vec<Option<f64>>>>,
    #[serde(default)]
    sources: Option<Vec<Waypoint>>,
    #[serde(default)]
    destinations: Option<Vec<Waypoint>>,
}

#[derive(Debug, Deserialize)]
struct Waypoint {
    #[serde(default)]
    distance: Option<f64>,
}

/// Every OSRM answer's `code` (with a `message` when it is not `Ok`): anything but `Ok` is
/// the engine's refusal, said with its words.
pub fn answered_ok(service: &str, code: &str, message: Option<&str>) -> Result<(), String> {
    if code == "Ok" {
        return Ok(());
    }
    Err(format!(
        "/{service} answered {code}: {}",
        message.unwrap_or_default()
    ))
}

/// Reads a `/table` answer of `rows` x `cols`; the error says what was wrong with it.
pub fn parse(body: &[u8], rows: usize, cols: usize) -> Result<TableBlock, String> {
    let answer: Answer =
        serde_json::from_slice(body).map_err(|e| format!("unreadable /table answer: {e}"))?;
    answered_ok("table", &answer.code, answer.message.as_deref())?;
    let table = answer.durations.ok_or("/table answer without durations")?;
    if table.len() != rows || table.iter().any(|r| r.len() != cols) {
        return Err(format!("/table answer is not {rows} x {cols}"));
    }
    let durations: Vec<Option<f64>> = table.into_iter().flatten().collect();
    if durations
        .iter()
        .flatten()
        .any(|s| !s.is_finite() || *s < 0.0)
    {
        return Err("/table answer has a negative or non-finite duration".into());
    }
    let snaps = |w: Option<Vec<Waypoint>>, n: usize| -> Result<Vec<f64>, String> {
        let w = w.unwrap_or_default();
        if w.len() != n {
            return Err(format!("/table answer has {} waypoints for {n}", w.len()));
        }
        Ok(w.iter().map(|p| p.distance.unwrap_or(0.0)).collect())
    };
    Ok(TableBlock {
        durations,
        source_snap_m: snaps(answer.sources, rows)?,
        dest_snap_m: snaps(answer.destinations, cols)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinates_are_written_lon_first_to_the_micro_degree() {
        let c = Coord::from(LatLng {
            lat: 34.05,
            lng: -118.2500004,
        });
        assert_eq!(c.to_string(), "-118.250000,34.050000");
        let small = Coord {
            lon_e6: -5,
            lat_e6: 7,
        };
        assert_eq!(small.to_string(), "-0.000005,0.000007");
        let a = Coord {
            lon_e6: 1_000_000,
            lat_e6: 2_000_000,
        };
        assert_eq!(
            path("driving", &[a], &[a, a], false),
            "/table/v1/driving/1.000000,2.000000;1.000000,2.000000;1.000000,2.000000?annotations=duration&sources=0&destinations=1;2"
        );
        assert_eq!(
            path("car", &[a], &[a], true),
            "/table/v1/car/1.000000,2.000000?annotations=duration"
        );
    }

    #[test]
    fn answers_are_checked() {
        let ok = br#"{"code":"Ok","durations":[[0,null],[2.5,0]],"sources":[{"distance":1},{"distance":5000}],"destinations":[{"distance":1},{}]}"#;
        let block = parse(ok, 2, 2).unwrap();
        assert_eq!(block.durations, vec![Some(0.0), None, Some(2.5), Some(0.0)]);
        assert_eq!(block.source_snap_m, vec![1.0, 5000.0]);
        assert!(parse(ok, 2, 3).unwrap_err().contains("2 x 3"));
        let refused = br#"{"code":"TooBig","message":"Too many table coordinates"}"#;
        assert!(parse(refused, 1, 1).unwrap_err().contains("TooBig"));
        assert!(parse(b"<html>", 1, 1).is_err());
        let negative = br#"{"code":"Ok","durations":[[-1]],"sources":[{}],"destinations":[{}]}"#;
        assert!(parse(negative, 1, 1).is_err());
    }
}
