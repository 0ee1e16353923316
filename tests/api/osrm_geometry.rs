//! `options.geometry`: the road path of the planned order from a real OSRM's `/route` on
//! the street grid of scripts/tools/osm_grid.py (through every stop in order, over the
//! bridge), in chunks under `--osrm-max-viaroute-size`; and the answer without it, with a
//! warning, when there is no engine or the engine is down.

use crate::helpers::{
    assert_warned, grid_route, grid_xy, route_on_grid as route, serve_with_osrm as serve,
    spawn_with, test_config, warnings, Backend, Osrm, TestDb, BRIDGE_X, RIVER_MID_Y,
};
use routelore::service::default_engine;
use routelore::service::travel::EngineFallback;
use serde_json::{json, Value};

/// How far (m) the line may pass from a stop on a street: the engine's snapping, and its
/// GeoJSON's rounding of coordinates.
const NEAR_M: f64 = 5.0;

/// Stops on both sides of the river, so the tour crosses it out and back.
fn across_the_river() -> Value {
    let mut body = grid_route(
        (0.0, 0.0),
        &[
            ("A", 300.0, 0.0),
            ("B", 700.0, 400.0),
            ("N1", 1200.0, 1500.0),
            ("N2", 400.0, 1300.0),
        ],
    );
    body["options"] = json!({"geometry": true});
    body
}

fn line(answer: &Value) -> Vec<(f64, f64)> {
    assert_eq!(answer["geometry"]["type"], "LineString", "{answer}");
    answer["geometry"]["coordinates"]
        .as_array()
        .unwrap()
        .iter()
        .map(grid_xy)
        .collect()
}

fn node_xy(body: &Value, id: &str) -> (f64, f64) {
    let node = if body["station"]["id"] == id {
        &body["station"]
    } else {
        body["stops"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == id)
            .unwrap()
    };
    grid_xy(&json!([node["lng"], node["lat"]]))
}

fn distance(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

/// Fails unless `path` starts and ends at the station and passes every node of the
/// answer's sequence in that order.
fn assert_passes_in_order(body: &Value, answer: &Value, path: &[(f64, f64)]) {
    let station = node_xy(body, "ST");
    assert!(
        distance(path[0], station) < NEAR_M,
        "starts at {:?}",
        path[0]
    );
    let last = path[path.len() - 1];
    assert!(distance(last, station) < NEAR_M, "ends at {last:?}");
    let mut from = 0;
    for id in answer["sequence"].as_array().unwrap() {
        let stop = node_xy(body, id.as_str().unwrap());
        let k = path[from..]
            .iter()
            .position(|&p| distance(p, stop) < NEAR_M)
            .unwrap_or_else(|| panic!("{id} at {stop:?} is not on the line after vertex {from}"));
        from += k;
    }
}

/// The places (x) where `path` crosses the river's middle line.
fn river_crossings(path: &[(f64, f64)]) -> Vec<f64> {
    path.windows(2)
        .filter(|w| (w[0].1 - RIVER_MID_Y) * (w[1].1 - RIVER_MID_Y) < 0.0)
        .map(|w| {
            let t = (RIVER_MID_Y - w[0].1) / (w[1].1 - w[0].1);
            w[0].0 + t * (w[1].0 - w[0].0)
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_geometry_follows_the_roads_through_the_planned_order_over_the_bridge() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |_| {}).await;
    let body = across_the_river();
    let answer = route(&app, &body).await;
    assert_eq!(answer["travel_time_source"], "osrm");
    let path = line(&answer);
    assert_passes_in_order(&body, &answer, &path);
    let crossings = river_crossings(&path);
    assert!(
        crossings.len() >= 2 && crossings.len() % 2 == 0,
        "out and back: {crossings:?}"
    );
    for x in crossings {
        assert!(
            (x - BRIDGE_X).abs() < NEAR_M,
            "crosses the river at x = {x} m"
        );
    }
    // Along the streets: every segment of the line runs east-west or north-south.
    for w in path.windows(2) {
        let (dx, dy) = ((w[1].0 - w[0].0).abs(), (w[1].1 - w[0].1).abs());
        // (GeoJSON's coordinates are rounded to about a metre.)
        assert!(dx.min(dy) < 2.0, "a diagonal segment {w:?}");
    }
    assert_eq!(osrm.route_requests(), 1);
    assert!(
        warnings(&answer).iter().all(|w| !w.contains("geometry")),
        "{answer}"
    );
    // Off by default: no geometry, no /route request, no warning.
    let mut plain = body.clone();
    plain["options"] = json!({});
    let without = route(&app, &plain).await;
    assert!(without.get("geometry").is_none(), "{without}");
    assert_eq!(osrm.route_requests(), 1);
    // Each batch entry asks for its own.
    let batch = app
        .post_json("/routes", &json!({"routes": [body, plain]}))
        .await
        .assert_matches_spec();
    let results = batch["results"].as_array().unwrap();
    assert_eq!(results[0]["route"]["geometry"], answer["geometry"]);
    assert!(results[1]["route"].get("geometry").is_none(), "{batch}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_geometry_of_a_long_order_comes_in_chunks_that_join_into_the_same_line() {
    let Some(osrm) = Osrm::start() else { return };
    let body = across_the_river();
    let (_db, whole) = serve(&osrm.url, |_| {}).await;
    let one = route(&whole, &body).await;
    whole.stop().await;
    assert_eq!(osrm.route_requests(), 1);
    // Six waypoints (the station, four stops, the station) in chunks of three that share
    // their ends: 0-2, 2-4, 4-5.
    let (_db2, chunked) = serve(&osrm.url, |c| c.max_viaroute_size = 3).await;
    let three = route(&chunked, &body).await;
    assert_eq!(osrm.route_requests(), 1 + 3);
    assert_eq!(three["sequence"], one["sequence"]);
    assert_eq!(three["geometry"], one["geometry"]);
    assert_passes_in_order(&body, &three, &line(&three));
    chunked.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_an_engine_geometry_is_a_warning_and_no_line() {
    let db = TestDb::new(Backend::Sqlite).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    app.activate_counts_model().await;
    let answer = route(&app, &across_the_river()).await;
    assert_eq!(answer["travel_time_source"], "great_circle");
    assert!(answer.get("geometry").is_none(), "{answer}");
    assert_warned(
        &answer,
        "no geometry: this server has no road-routing engine",
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_geometry_of_a_stopped_engine_is_a_warning_and_the_route_still_answers() {
    let Some(mut osrm) = Osrm::start() else {
        return;
    };
    // Even under the error fallback: a missing path alone is never a 5xx.
    let (_db, app) = serve(&osrm.url, |c| c.fallback = EngineFallback::Error).await;
    let body = across_the_river();
    let mut plain = body.clone();
    plain["options"] = json!({});
    // The matrix is fetched (and cached) while the engine runs...
    assert_eq!(route(&app, &plain).await["travel_time_source"], "osrm");
    osrm.stop();
    // ...so the route is planned on the engine's times, and only its path is missing.
    let answer = route(&app, &body).await;
    assert_eq!(answer["travel_time_source"], "osrm");
    assert!(answer.get("geometry").is_none(), "{answer}");
    assert_warned(
        &answer,
        "no geometry: the road-routing engine (OSRM) gave no road path",
    );
    assert_eq!(answer["sequence"].as_array().unwrap().len(), 5);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_geometry_to_a_stop_without_a_road_route_is_a_warning() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |_| {}).await;
    let mut body = grid_route(
        (0.0, 0.0),
        &[
            ("A", 300.0, 0.0),
            ("ISLAND", crate::helpers::ISLAND_X + 50.0, 0.0),
        ],
    );
    body["options"] = json!({"geometry": true});
    let answer = route(&app, &body).await;
    assert!(answer.get("geometry").is_none(), "{answer}");
    assert_warned(&answer, "NoRoute");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_geometry_of_a_thousand_stops_comes_in_chunks_the_engine_accepts() {
    let Some(osrm) = Osrm::start() else { return };
    // The 1,000-stop test's places on streets; osrm-routed keeps its default
    // --max-viaroute-size of 500, the client's default too.
    let mut body = crate::helpers::large_grid_route(1000);
    body["options"] = json!({"geometry": true, "iterations": 20, "time_budget_ms": 300});
    // The matrix in 4 requests (one of 1,000 x 1,000, about 1.5 s on one engine thread,
    // more beside the other tests): request timeouts long enough for it.
    let wide = |c: &mut routelore::service::travel::OsrmConfig| {
        c.max_table_size = 1000;
        c.timeout = std::time::Duration::from_secs(30);
        c.deadline = std::time::Duration::from_secs(60);
    };
    let (_db, app) = serve(&osrm.url, wide).await;
    let answer = route(&app, &body).await;
    // 1,002 waypoints (the station at both ends): 0-499, 499-998, 998-1001.
    assert_eq!(osrm.route_requests(), 3, "{:?}", warnings(&answer));
    assert_passes_in_order(&body, &answer, &line(&answer));
    app.stop().await;
    // One request of all 1,002 is what the engine refuses, and the answer says so.
    let (_db2, unchunked) = serve(&osrm.url, |c| {
        wide(c);
        c.max_viaroute_size = 2000;
    })
    .await;
    let refused = route(&unchunked, &body).await;
    assert!(refused.get("geometry").is_none());
    assert_warned(&refused, "TooBig");
    unchunked.stop().await;
}

/// BENCHMARKS.md's road-path fetch times (by hand: `cargo test --test api
/// osrm_geometry_fetch_times -- --ignored --nocapture`): tours of 50, 200 and 1,000 stops
/// on the grid (the fetch-time test's places, in that order), in chunks of the default 500
/// waypoints and of 100; wall time, requests and the line's positions.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a measurement, not a check"]
async fn osrm_geometry_fetch_times() {
    use crate::helpers::{at, street_places, LARGE_STATION};
    use routelore::domain::LatLng;
    use routelore::service::travel::{OsrmConfig, OsrmSource};
    use std::time::Instant;
    let Some(osrm) = Osrm::start() else { return };
    println!("| stops | chunk | wall (s) | requests | positions |");
    println!("| --- | --- | --- | --- | --- |");
    for (stops, chunk) in [(50usize, 500), (200, 500), (1000, 500), (1000, 100)] {
        let mut config = OsrmConfig::new(&osrm.url);
        config.max_viaroute_size = chunk;
        config.deadline = std::time::Duration::from_secs(120);
        let source = std::sync::Arc::new(OsrmSource::new(config));
        let place = |(x, y): (f64, f64)| {
            let (lat, lng) = at(x, y);
            LatLng { lat, lng }
        };
        let station = place(LARGE_STATION);
        let tour: Vec<LatLng> = std::iter::once(station)
            .chain(street_places(stops).into_iter().map(place))
            .chain(std::iter::once(station))
            .collect();
        let started = Instant::now();
        let path = source.route_geometry(&tour).await.unwrap();
        println!(
            "| {stops} | {chunk} | {:.3} | {} | {} |",
            started.elapsed().as_secs_f64(),
            path.requests,
            path.line.len()
        );
    }
}
