//! `POST /history` routes without travel times get the road-routing engine's at upload
//! (docs/road-networks.md, "History without travel times"), against a real osrm-routed on
//! the street grid, on SQLite and PostgreSQL: stored with the engine's matrix, trained
//! without asking the engine again; the engine down under either fallback; no engine.

use crate::backend_tests;
use crate::helpers::{
    assert_engine_unavailable, grid_history, serve_with_osrm_on as serve, spawn_with, test_config,
    Backend, Client, Osrm, TestApp, TestDb, ISLAND_X,
};
use routelore::service::default_engine;
use routelore::service::travel::EngineFallback;
use serde_json::{json, Value};

backend_tests!(
    history_without_times_is_stored_with_the_engine_s_and_trained_without_asking_again,
    history_with_the_engine_down_is_stored_without_times_and_a_warning,
    history_with_the_engine_down_under_the_error_fallback_is_a_503_storing_nothing,
    history_without_an_engine_is_stored_as_sent,
);

/// `GET /metrics`' `/table` requests sent, by every outcome (this process's servers).
async fn table_requests_metric(app: &Client) -> f64 {
    let text = app.get("/metrics").await.text();
    text.lines()
        .filter(|l| {
            l.starts_with("routelore_osrm_requests_total{") && l.contains("service=\"table\"")
        })
        .filter_map(|l| l.rsplit(' ').next()?.parse::<f64>().ok())
        .sum()
}

async fn upload(app: &Client, body: &Value) -> Value {
    let r = app.post_json("/history", body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    r.assert_matches_spec()
}

async fn stored(app: &Client, id: &str) -> Value {
    app.get(&format!("/history/{id}"))
        .await
        .assert_matches_spec()
}

/// Six grid routes without times, one (G5) with a matrix of its own, one stop of G1 on
/// the island (no road to it).
fn body() -> Value {
    let mut body = grid_history(6, 8);
    let (lat, lng) = crate::helpers::at(ISLAND_X + 50.0, 0.0);
    body["route_data"]["G1"]["stops"]["S07"]["lat"] = json!(lat);
    body["route_data"]["G1"]["stops"]["S07"]["lng"] = json!(lng);
    let ids: Vec<String> = std::iter::once("ST".to_owned())
        .chain((0..8).map(|k| format!("S{k:02}")))
        .collect();
    let own: serde_json::Map<String, Value> = ids
        .iter()
        .map(|from| {
            let row: serde_json::Map<String, Value> = ids
                .iter()
                .map(|to| (to.clone(), json!(if from == to { 0.0 } else { 111.0 })))
                .collect();
            (from.clone(), Value::Object(row))
        })
        .collect();
    body["travel_times"] = json!({"G5": own});
    body
}

async fn train(app: &TestApp) {
    let params = json!({"budget": {"iterations": 100}});
    let body = json!({"params": params, "holdout_fraction": 0.34, "seed": 3});
    app.train_to_success(&body).await;
}

async fn history_without_times_is_stored_with_the_engine_s_and_trained_without_asking_again(
    backend: Backend,
) {
    let Some(osrm) = Osrm::start() else { return };
    let (_db, app) = serve(backend, &osrm.url, |_| {}).await;
    let body = body();
    let answer = upload(&app, &body).await;
    assert_eq!(answer["stored"], 6, "{answer}");
    assert_eq!(answer["engine_travel_times"], 5, "{answer}");
    // Five routes, one /table request each (8 stops and the station are one block).
    assert_eq!(osrm.table_requests(), 5);
    let warnings: Vec<&str> = answer["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    assert!(
        warnings
            .iter()
            .any(|w| w.starts_with("route G1: no road route") && w.contains("ST -> S07")),
        "{warnings:?}"
    );
    assert_eq!(warnings.len(), 1, "{warnings:?}");

    // G0's stored matrix is the engine's /table over its nodes, by id.
    let g0 = stored(&app, "G0").await;
    assert_eq!(g0["travel_time_source"], "osrm");
    assert_eq!(g0["has_travel_times"], true);
    let table = osrm.table(&g0["request"]).await;
    let ids: Vec<&str> = std::iter::once(g0["request"]["station"]["id"].as_str().unwrap())
        .chain(
            g0["request"]["stops"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s["id"].as_str().unwrap()),
        )
        .collect();
    for (i, from) in ids.iter().enumerate() {
        for (j, to) in ids.iter().enumerate() {
            let want = if i == j {
                0.0
            } else {
                table["durations"][i][j].as_f64().unwrap()
            };
            assert_eq!(
                g0["request"]["travel_times"][from][to].as_f64(),
                Some(want),
                "{from} -> {to}"
            );
        }
    }
    // The island's pairs are timed, never null or 0.
    let g1 = stored(&app, "G1").await;
    assert_eq!(g1["travel_time_source"], "osrm");
    assert!(g1["request"]["travel_times"]["ST"]["S07"].as_f64().unwrap() > 100.0);
    // G5 keeps its own matrix.
    let g5 = stored(&app, "G5").await;
    assert_eq!(g5["travel_time_source"], "request");
    assert_eq!(g5["request"]["travel_times"]["ST"]["S03"], 111.0);
    let page = app
        .get("/history?station=DGRID")
        .await
        .assert_matches_spec();
    let sources: Vec<&Value> = page["routes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| &r["travel_time_source"])
        .collect();
    // Newest first: G5 (its own), then G4 .. G0.
    assert_eq!(sources[0], "request", "{page}");
    assert!(sources[1..].iter().all(|s| *s == "osrm"), "{page}");

    // Training, twice, asks the engine nothing: the times are stored. The engine's own log
    // says so; the service's request metric is the process's, shared by the tests running
    // beside this one, so it can only show the upload's requests were counted.
    assert!(table_requests_metric(&app).await >= 5.0);
    // The upload's 5, and this test's own /table above.
    let asked = osrm.table_requests();
    assert_eq!(asked, 6);
    train(&app).await;
    train(&app).await;
    assert_eq!(osrm.table_requests(), asked);

    // The same upload again: the same text (the engine's answer, from the cache), unchanged.
    let again = upload(&app, &body).await;
    assert_eq!(
        (
            &again["stored"],
            &again["unchanged"],
            &again["engine_travel_times"]
        ),
        (&json!(0), &json!(6), &json!(5)),
        "{again}"
    );
    assert_eq!(osrm.table_requests(), asked);
    app.stop().await;
}

async fn history_with_the_engine_down_is_stored_without_times_and_a_warning(backend: Backend) {
    let Some(mut osrm) = Osrm::start() else {
        return;
    };
    let (_db, app) = serve(backend, &osrm.url, |_| {}).await;
    osrm.stop();
    let answer = upload(&app, &grid_history(3, 5)).await;
    assert_eq!(answer["stored"], 3, "{answer}");
    assert_eq!(answer["engine_travel_times"], 0, "{answer}");
    let warning = answer["warnings"][0].as_str().unwrap();
    assert!(
        warning.contains("gave no travel times for 3 routes") && warning.ends_with("G0, G1, G2"),
        "{warning}"
    );
    let g0 = stored(&app, "G0").await;
    assert_eq!(g0["has_travel_times"], false);
    assert_eq!(g0["travel_time_source"], Value::Null);
    assert!(g0["request"].get("travel_times").is_none(), "{g0}");
    app.stop().await;
}

async fn history_with_the_engine_down_under_the_error_fallback_is_a_503_storing_nothing(
    backend: Backend,
) {
    let Some(mut osrm) = Osrm::start() else {
        return;
    };
    let (_db, app) = serve(backend, &osrm.url, |c| c.fallback = EngineFallback::Error).await;
    osrm.stop();
    assert_engine_unavailable(&app.post_json("/history", &body()).await);
    // Not even G5, which brought its own matrix: nothing of the request is stored.
    let stats = app.get("/history/stats").await.assert_matches_spec();
    assert_eq!(stats["total_routes"], 0, "{stats}");
    app.stop().await;
}

async fn history_without_an_engine_is_stored_as_sent(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    let body = body();
    let answer = upload(&app, &body).await;
    assert_eq!(
        answer,
        json!({"stored": 6, "unchanged": 0, "rejected": [], "engine_travel_times": 0, "warnings": []})
    );
    let g0 = stored(&app, "G0").await;
    assert_eq!(
        (&g0["has_travel_times"], &g0["travel_time_source"]),
        (&json!(false), &Value::Null)
    );
    let g5 = stored(&app, "G5").await;
    assert_eq!(g5["travel_time_source"], "request");
    // Exactly the text sent: the route's slices, as before.
    let record = app.store.history_route("G0").await.unwrap().unwrap();
    assert_eq!(
        record.content,
        json!({
            "route_data": {"G0": body["route_data"]["G0"]},
            "actual_sequences": {"G0": body["actual_sequences"]["G0"]},
        })
        .to_string()
    );
    train(&app).await;
    app.stop().await;
}

/// An upload whose routes without times have more node pairs than the body limit / 16 is
/// refused before the engine is asked (SQLite: the bound is no database's).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn history_beyond_the_engine_bound_is_refused_before_any_request() {
    let Some(osrm) = Osrm::start() else { return };
    let db = TestDb::new(Backend::Sqlite).await;
    let mut config = test_config(&db.url);
    // 40 stops: about 6 KB of body, 41 x 41 = 1,681 pairs over 8 KiB / 16 = 512.
    config.limits.max_body_bytes = 8 * 1024;
    config.osrm = Some(routelore::service::travel::OsrmConfig::new(&osrm.url));
    let app = spawn_with(config, default_engine()).await;
    let refused = app.post_json("/history", &grid_history(1, 40)).await;
    let problem = refused.assert_problem(422, Some("travel_times"));
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("1681 node pairs"),
        "{problem}"
    );
    assert_eq!(osrm.table_requests(), 0);
    let stats = app.get("/history/stats").await.assert_matches_spec();
    assert_eq!(stats["total_routes"], 0);
    app.stop().await;
}

/// Upload wall time of 100 routes of 15 stops without travel times, with the engine (cold
/// cache, then again from it) and without one: what the fetch adds to an upload
/// (BENCHMARKS.md). `cargo test --test api history_osrm_upload_times -- --ignored --nocapture`
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "a measurement, not a check"]
async fn history_osrm_upload_times() {
    let Some(osrm) = Osrm::start() else { return };
    let body = grid_history(100, 15);
    let (_db, app) = serve(Backend::Sqlite, &osrm.url, |_| {}).await;
    for pass in ["cold cache", "from the cache"] {
        let started = std::time::Instant::now();
        let answer = upload(&app, &body).await;
        assert_eq!(answer["engine_travel_times"], 100, "{answer}");
        eprintln!(
            "100 routes x 15 stops with OSRM, {pass}: {:.3} s, {} /table requests so far",
            started.elapsed().as_secs_f64(),
            osrm.table_requests()
        );
    }
    app.stop().await;
    let db = TestDb::new(Backend::Sqlite).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    let started = std::time::Instant::now();
    upload(&app, &body).await;
    eprintln!(
        "100 routes x 15 stops without an engine: {:.3} s",
        started.elapsed().as_secs_f64()
    );
    app.stop().await;
}
