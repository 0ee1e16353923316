//! OSRM's `/route` service on the wire, for the road path of a planned order
//! (`options.geometry`): the waypoints cut into chunks the engine accepts, one chunk's
//! request path, its answer's GeoJSON line read, and the chunks' lines joined into one.

use super::table::{answered_ok, Coord};
use serde::Deserialize;
use std::ops::Range;

/// A GeoJSON position: `[longitude, latitude]`.
pub type Position = [f64; 2];

/// The chunks of `n` waypoints, each of at most `max` (at least 2): OSRM refuses a
/// `/route` of more coordinates than its `--max-viaroute-size`. Each chunk starts at the
/// previous one's last waypoint, so every leg between two consecutive waypoints is in
/// exactly one chunk and the joined path passes every waypoint.
pub fn chunks(n: usize, max: usize) -> Vec<Range<usize>> {
    let max = max.max(2);
    let mut out = Vec::new();
    let mut start = 0;
    while start + 1 < n {
        let end = (start + max).min(n);
        out.push(start..end);
        start = end - 1;
    }
    out
}

/// The request path of one chunk. `continue_straight=false`: each leg is the engine's
/// fastest path between its two waypoints, free to turn around at a stop, as the `/table`
/// durations the route was planned on are; so the line is the path those times were timed
/// on, and cutting the order into chunks does not change it.
pub fn path(profile: &str, waypoints: &[Coord]) -> String {
    let coords: Vec<String> = waypoints.iter().map(ToString::to_string).collect();
    format!(
        "/route/v1/{profile}/{}?overview=full&geometries=geojson&continue_straight=false",
        coords.join(";")
    )
}

#[derive(Debug, Deserialize)]
struct Answer {
    code: String,
    #[serde(default)]
    message: Option<String>,
    #[serde(default)]
    routes: Vec<Route>,
}

#[derive(Debug, Deserialize)]
struct Route {
    geometry: Line,
}

#[derive(Debug, Deserialize)]
struct Line {
    #[serde(rename = "type")]
    kind: String,
    coordinates: Vec<Vec<f64>>,
}

/// Reads a `/route` answer's first route's line; the error says what was wrong with it.
pub fn parse(body: &[u8]) -> Result<Vec<Position>, String> {
    let answer: Answer =
        serde_json::from_slice(body).map_err(|e| format!("unreadable /route answer: {e}"))?;
    answered_ok("route", &answer.code, answer.message.as_deref())?;
    let line = answer
        .routes
        .into_iter()
        .next()
        .ok_or("/route answer without a route")?
        .geometry;
    if line.kind != "LineString" {
        return Err(format!(
            "/route geometry is a {}, not a LineString",
            line.kind
        ));
    }
    let positions = line
        .coordinates
        .iter()
        .map(|p| match p.as_slice() {
            &[lon, lat] if (-180.0..=180.0).contains(&lon) && (-90.0..=90.0).contains(&lat) => {
                Some([lon, lat])
            }
            _ => None,
        })
        .collect::<Option<Vec<Position>>>()
        .ok_or("/route geometry has a position that is not a [longitude, latitude] pair")?;
    // GeoJSON's rule for a LineString; OSRM writes two even for a leg of length 0.
    if positions.len() < 2 {
        return Err("/route geometry has fewer than two positions".into());
    }
    Ok(positions)
}

/// The chunks' lines as one: where a chunk starts at the position the previous one ended
/// on (their shared waypoint, snapped alike), that position is kept once.
pub fn join(parts: Vec<Vec<Position>>) -> Vec<Position> {
    let mut line: Vec<Position> = Vec::new();
    for part in parts {
        let skip = usize::from(line.last().is_some() && line.last() == part.first());
        line.extend(part.into_iter().skip(skip));
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_every_leg_once_within_the_limit() {
        assert_eq!(chunks(3, 500), vec![0..3]);
        assert_eq!(chunks(7, 3), vec![0..3, 2..5, 4..7]);
        assert_eq!(chunks(6, 3), vec![0..3, 2..5, 4..6]);
        assert_eq!(chunks(4, 0), vec![0..2, 1..3, 2..4], "at least two a chunk");
        assert!(chunks(1, 5).is_empty() && chunks(0, 5).is_empty());
        for (n, max) in [(2, 2), (1002, 500), (1002, 2), (501, 500)] {
            let all = chunks(n, max);
            let legs: usize = all.iter().map(|c| c.len() - 1).sum();
            assert_eq!(legs, n - 1, "n={n} max={max}");
            assert!(all.iter().all(|c| c.len() <= max && c.len() >= 2));
            assert!(all.windows(2).all(|w| w[0].end - 1 == w[1].start));
        }
    }

    #[test]
    fn the_path_asks_for_the_full_geojson_line() {
        let a = Coord {
            lon_e6: 1_000_000,
            lat_e6: 2_000_000,
        };
        assert_eq!(
            path("driving", &[a, a]),
            "/route/v1/driving/1.000000,2.000000;1.000000,2.000000?overview=full&geometries=geojson&continue_straight=false"
        );
    }

    #[test]
    fn answers_are_checked_and_chunks_joined() {
        let ok = br#"{"code":"Ok","routes":[{"geometry":{"type":"LineString","coordinates":[[1.5,2.5],[1.6,2.5]]},"distance":9}],"waypoints":[]}"#;
        assert_eq!(parse(ok), Ok(vec![[1.5, 2.5], [1.6, 2.5]]));
        let refused = br#"{"code":"NoRoute","message":"Impossible route between points"}"#;
        assert!(parse(refused).unwrap_err().contains("NoRoute"));
        let short =
            br#"{"code":"Ok","routes":[{"geometry":{"type":"LineString","coordinates":[[1,2]]}}]}"#;
        assert!(parse(short).is_err());
        let odd = br#"{"code":"Ok","routes":[{"geometry":{"type":"LineString","coordinates":[[1,2,3],[1,2]]}}]}"#;
        assert!(parse(odd).is_err());
        let off = br#"{"code":"Ok","routes":[{"geometry":{"type":"LineString","coordinates":[[1,200],[1,2]]}}]}"#;
        assert!(parse(off).is_err());
        assert!(parse(br#"{"code":"Ok","routes":[]}"#).is_err());
        assert!(parse(b"<html>").is_err());
        let joined = join(vec![
            vec![[0.0, 0.0], [1.0, 0.0]],
            vec![[1.0, 0.0], [1.0, 1.0]],
            vec![[1.0, 1.5], [2.0, 2.0]],
        ]);
        assert_eq!(
            joined,
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.5], [2.0, 2.0]]
        );
    }
}
