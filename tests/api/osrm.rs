//! Travel times from a real OSRM (`serve --osrm-url`) on the synthetic street grid of
//! scripts/tools/osm_grid.py: one-way streets, a river with one bridge, an island road.
//! Each test starts an engine of its own. SQLite only: the route path reads no history.
//! The engine's faults: osrm_faults.rs.

use crate::helpers::{
    at, grid_route, large_grid_route, route_on_grid as route, serve_with_osrm as serve, spawn_with,
    street_places, test_config, warnings, Backend, Osrm, TestDb, BRIDGE_X, ISLAND_X, LARGE_STATION,
    ONEWAY_STREET_Y, SPACING_M,
};
use routelore::service::default_engine;
use serde_json::{json, Value};
use std::time::{Duration, Instant};

fn arrival(answer: &Value, id: &str) -> f64 {
    let entry = answer["schedule"]
        .as_array()
        .and_then(|s| s.iter().find(|e| e["id"] == id))
        .unwrap_or_else(|| panic!("{id} in {answer}"));
    entry["arrival_s"].as_f64().unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_one_way_asymmetry_shows_in_the_schedule() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |_| {}).await;
    // The station and one stop on the one-way street: out with it, back around a block.
    let body = grid_route(
        (300.0, ONEWAY_STREET_Y),
        &[("EAST", 950.0, ONEWAY_STREET_Y)],
    );
    let table = osrm.table(&body).await;
    let (out, back) = (
        table["durations"][0][1].as_f64().unwrap(),
        table["durations"][1][0].as_f64().unwrap(),
    );
    assert!(back > out + 20.0, "one-way: out {out} s, back {back} s");
    let answer = route(&app, &body).await;
    assert_eq!(answer["travel_time_source"], "osrm");
    assert_eq!(arrival(&answer, "EAST"), out);
    assert!((answer["duration_s"].as_f64().unwrap() - (out + back)).abs() < 1e-6);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_a_stop_across_the_river_is_reached_over_the_bridge() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |_| {}).await;
    let body = grid_route((0.0, 0.0), &[("NORTH", 300.0, 1500.0)]);
    let table = osrm.table(&body).await;
    // Straight up avenue 3 would be 1.8 km; the only way over is the bridge at x = 1.5 km.
    let detour_m = BRIDGE_X + 1000.0 + (BRIDGE_X - 300.0) + 500.0;
    let road_m = table["distances"][0][1].as_f64().unwrap();
    assert!(
        road_m >= detour_m - SPACING_M,
        "{road_m} m, not over the bridge"
    );
    let answer = route(&app, &body).await;
    assert_eq!(answer["travel_time_source"], "osrm");
    assert_eq!(
        arrival(&answer, "NORTH"),
        table["durations"][0][1].as_f64().unwrap()
    );
    assert!(
        warnings(&answer).iter().all(|w| !w.contains("OSRM")),
        "{answer}"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_a_thousand_stop_route_is_fetched_in_blocks_and_solved() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |c| {
        c.max_table_size = 100;
        // 121 requests on one engine thread, on a machine shared with other builds.
        c.deadline = Duration::from_secs(60);
    })
    .await;
    // 1,000 distinct places on streets (20 m apart along streets 0-10, over the river for
    // the last ones), and the station between two of them: 1,001 locations.
    let mut body = large_grid_route(1000);
    body["options"] = json!({"iterations": 20, "time_budget_ms": 300});
    let started = Instant::now();
    let answer = route(&app, &body).await;
    assert_eq!(
        answer["travel_time_source"],
        "osrm",
        "{:?}",
        warnings(&answer)
    );
    assert_eq!(answer["sequence"].as_array().unwrap().len(), 1001);
    // 1,001 locations in blocks of at most 100 x 100: 11 x 11 requests.
    assert_eq!(osrm.table_requests(), 121);
    eprintln!(
        "1,000 stops: {:.2} s with the fetch and the solve",
        started.elapsed().as_secs_f64()
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_a_matrix_in_the_request_wins_and_batches_source_each_entry() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |_| {}).await;
    let mut with_matrix = grid_route((0.0, 0.0), &[("A", 500.0, 0.0)]);
    with_matrix["travel_times"] = json!([[0, 7], [9, 0]]);
    let answer = route(&app, &with_matrix).await;
    assert_eq!(answer["travel_time_source"], "request");
    assert_eq!(arrival(&answer, "A"), 7.0);
    assert_eq!(osrm.table_requests(), 0);
    let without = grid_route((0.0, 0.0), &[("B", 0.0, 700.0)]);
    let batch = app
        .post_json("/routes", &json!({"routes": [with_matrix, without]}))
        .await
        .assert_matches_spec();
    let sources: Vec<&Value> = batch["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| &r["route"]["travel_time_source"])
        .collect();
    assert_eq!(sources, [&json!("request"), &json!("osrm")], "{batch}");
    assert_eq!(osrm.table_requests(), 1);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_unreachable_pairs_and_far_stops_are_named_warnings() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |_| {}).await;
    let body = grid_route(
        (0.0, 0.0),
        &[
            ("NEAR", 400.0, 0.0),
            ("ISLAND", ISLAND_X + 50.0, 0.0),
            ("FAR", 1000.0, 6000.0),
        ],
    );
    let answer = route(&app, &body).await;
    assert_eq!(answer["travel_time_source"], "osrm");
    let warnings = warnings(&answer);
    let null = warnings
        .iter()
        .find(|w| w.contains("no road route"))
        .unwrap_or_else(|| panic!("{warnings:?}"));
    // Six pairs: the island to and from each of the other three.
    assert!(
        null.contains("for 6 node pairs") && null.contains("ST -> ISLAND"),
        "{null}"
    );
    assert!(!null.contains("NEAR -> FAR"), "{null}");
    let far = warnings
        .iter()
        .find(|w| w.contains("from the nearest road"))
        .unwrap_or_else(|| panic!("{warnings:?}"));
    assert!(far.contains("FAR (4") && !far.contains("NEAR"), "{far}");
    // Not a silent 0: the island is planned at great-circle time (about 4.9 km at 8 m/s).
    let (lat, lng) = at(ISLAND_X + 50.0, 0.0);
    assert!(lat.is_finite() && lng.is_finite());
    for entry in answer["schedule"].as_array().unwrap() {
        if entry["id"] == "ISLAND" {
            assert!(entry["arrival_s"].as_f64().unwrap() > 100.0, "{entry}");
        }
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_a_repeated_route_is_served_from_the_cache() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |_| {}).await;
    let stops = [("A", 200.0, 0.0), ("B", 200.0, 300.0), ("C", 700.0, 1200.0)];
    let body = grid_route((0.0, 0.0), &stops);
    let first = route(&app, &body).await;
    assert_eq!(osrm.table_requests(), 1);
    let again = route(&app, &body).await;
    // The same stops in another order are the same sorted locations: the same block.
    let reversed: Vec<_> = stops.iter().rev().copied().collect();
    let shuffled = route(&app, &grid_route((0.0, 0.0), &reversed)).await;
    assert_eq!(osrm.table_requests(), 1, "the engine was asked again");
    assert_eq!(first["schedule"], again["schedule"]);
    assert_eq!(shuffled["travel_time_source"], "osrm");
    assert_eq!(
        shuffled["total_travel_time_s"],
        first["total_travel_time_s"]
    );
    let metrics = app.get("/metrics").await.text();
    let hit = metrics
        .lines()
        .any(|l| l.starts_with("routelore_osrm_cache_total{result=\"hit\"}"));
    assert!(hit, "{metrics}");
    assert!(metrics.contains("routelore_travel_time_source_total{source=\"osrm\"}"));
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_stops_at_one_address_are_one_location() {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(&osrm.url, |_| {}).await;
    let body = grid_route((0.0, 0.0), &[("A", 600.0, 200.0), ("A2", 600.0, 200.0)]);
    let answer = route(&app, &body).await;
    assert_eq!(answer["travel_time_source"], "osrm");
    // One location in the engine's table, so 0 s between the two (and not a `null`).
    assert_eq!(arrival(&answer, "A"), arrival(&answer, "A2"));
    assert!(
        answer["warnings"]
            .to_string()
            .find("no road route")
            .is_none(),
        "{answer}"
    );
    assert_eq!(osrm.table_requests(), 1);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_an_engine_a_route_without_times_is_great_circle() {
    let db = TestDb::new(Backend::Sqlite).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    app.activate_counts_model().await;
    let answer = route(&app, &grid_route((0.0, 0.0), &[("A", 300.0, 0.0)])).await;
    assert_eq!(answer["travel_time_source"], "great_circle");
    assert!(warnings(&answer).iter().all(|w| !w.contains("OSRM")));
    app.stop().await;
}

/// BENCHMARKS.md's matrix fetch times (by hand: `cargo test --test api osrm_fetch_times --
/// --ignored --nocapture`): 50, 200 and 1,000 stops on the grid, in blocks of 100 (and
/// 1,000 stops in one block of 1,000), first from the engine and then again from the
/// cache; wall time and requests made.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a measurement, not a check"]
async fn osrm_fetch_times() {
    use routelore::domain::LatLng;
    use routelore::service::travel::{OsrmConfig, OsrmSource};
    let Some(osrm) = Osrm::start() else { return };
    println!("| stops | block | engine wall (s) | requests | cached wall (s) | requests |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (stops, block) in [(50usize, 100), (200, 100), (1000, 100), (1000, 1000)] {
        let mut config = OsrmConfig::new(&osrm.url);
        config.deadline = Duration::from_secs(120);
        config.max_table_size = block;
        let source = std::sync::Arc::new(OsrmSource::new(config));
        let points: Vec<LatLng> = std::iter::once(LARGE_STATION)
            .chain(street_places(stops))
            .map(|(x, y)| {
                let (lat, lng) = at(x, y);
                LatLng { lat, lng }
            })
            .collect();
        let started = Instant::now();
        let cold = source.matrix(&points).await.unwrap();
        let cold_s = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let warm = source.matrix(&points).await.unwrap();
        let warm_s = started.elapsed().as_secs_f64();
        assert_eq!(cold.durations, warm.durations);
        println!(
            "| {stops} | {block} | {cold_s:.3} | {} | {warm_s:.4} | {} |",
            cold.requests, warm.requests
        );
    }
}
