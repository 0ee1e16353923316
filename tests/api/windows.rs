//! Schedules and time windows over HTTP, with the real engine: the schedule's arithmetic
//! against an independent recomputation from the request, `soft` keeping a window that
//! `ignore` breaks, and the 422 for a window without a departure.

use crate::backend_tests;
use crate::helpers::{spawn_with, test_config, Backend, TestApp, TestDb};
use routelore::service::default_engine;
use serde_json::{json, Value};

backend_tests!(
    soft_keeps_a_window_that_ignore_breaks,
    a_small_lateness_weight_keeps_the_cheaper_late_order,
    a_window_without_a_departure_is_refused_naming_it,
    batch_entries_carry_their_schedules
);

async fn app_with_model(backend: Backend) -> (TestDb, TestApp) {
    let db = TestDb::new(backend).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    app.activate_counts_model().await;
    (db, app)
}

/// Four nodes on a line (station, AA, BB, CC), one zone. Driving outwards is cheaper than
/// driving back (10 s vs 50 s on top of 100 s per step), so without windows the route is
/// ST, AA, BB, CC; CC's window closes 320 s after the departure, which only CC-first keeps.
fn line_route(departure: bool, window: bool) -> Value {
    let t = |i: i64, j: i64| {
        if i == j {
            0
        } else {
            100 * (i - j).abs() + if i < j { 10 } else { 50 }
        }
    };
    let matrix: Vec<Vec<i64>> = (0..4).map(|i| (0..4).map(|j| t(i, j)).collect()).collect();
    let stop = |id: &str, lat: f64| json!({"id": id, "lat": lat, "lng": -122.0, "zone_id": "A-1.1A", "service_time_s": 30});
    let mut cc = stop("CC", 47.03);
    if window {
        cc["time_window"] = json!({"start": "2018-07-27T15:00:00Z", "end": "2018-07-27T15:05:20Z"});
    }
    let mut body = json!({
        "station": {"id": "ST", "code": "DXX1", "lat": 47.0, "lng": -122.0},
        "stops": [stop("AA", 47.01), stop("BB", 47.02), cc],
        "travel_times": matrix,
    });
    if departure {
        body["departure_time"] = json!("2018-07-27T15:00:00Z");
    }
    body
}

/// The schedule of `sequence` recomputed from the request by the spec's rules.
fn recomputed(body: &Value, sequence: &[String]) -> Vec<(f64, f64, f64, f64)> {
    let ids: Vec<String> = std::iter::once("ST".to_string())
        .chain(
            body["stops"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s["id"].as_str().unwrap().to_string()),
        )
        .collect();
    let index = |id: &str| ids.iter().position(|x| x == id).unwrap();
    let t = |a: usize, b: usize| body["travel_times"][a][b].as_f64().unwrap();
    let stop = |k: usize| &body["stops"][k - 1];
    let departure = routelore::domain::time::parse_rfc3339(
        body["departure_time"]
            .as_str()
            .unwrap_or("1970-01-01T00:00:00Z"),
    )
    .unwrap();
    let mut out = Vec::new();
    let (mut clock, mut prev) = (0.0, None::<usize>);
    for id in sequence.iter().map(String::as_str).chain(["ST"]) {
        let v = index(id);
        let arrival = prev.map_or(0.0, |p| clock + t(p, v));
        let (mut wait, mut late, mut service) = (0.0, 0.0, 0.0);
        if v != 0 && out.len() < sequence.len() {
            service = stop(v)["service_time_s"].as_f64().unwrap_or(0.0);
            if let Some(w) = stop(v)["time_window"].as_object() {
                let at = |k: &str| {
                    (routelore::domain::time::parse_rfc3339(w[k].as_str().unwrap()).unwrap()
                        - departure) as f64
                };
                wait = (at("start") - arrival).max(0.0);
                late = (arrival - at("end")).max(0.0);
            }
        }
        clock = arrival + wait + service;
        out.push((arrival, wait, clock, late));
        prev = Some(v);
    }
    out
}

fn schedule_of(route: &Value) -> Vec<(f64, f64, f64, f64)> {
    route["schedule"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let f = |k: &str| e[k].as_f64().unwrap();
            (f("arrival_s"), f("wait_s"), f("departure_s"), f("late_s"))
        })
        .collect()
}

fn sequence_of(route: &Value) -> Vec<String> {
    serde_json::from_value(route["sequence"].clone()).unwrap()
}

async fn soft_keeps_a_window_that_ignore_breaks(backend: Backend) {
    let (_db, app) = app_with_model(backend).await;
    let body = line_route(true, true);

    let mut ignore = body.clone();
    ignore["options"] = json!({"time_windows": "ignore"});
    let r = app.post_json("/route", &ignore).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let plain = r.assert_matches_spec();
    assert_eq!(sequence_of(&plain), ["ST", "AA", "BB", "CC"]);
    // CC: 110 + 30 + 110 + 30 + 110 = arrives at 390, 70 s after its window's end.
    assert_eq!(plain["late_stops"], 1);
    assert_eq!(plain["total_late_s"], 70.0);
    assert_eq!(schedule_of(&plain), recomputed(&body, &sequence_of(&plain)));
    let warnings = plain["warnings"].as_array().unwrap();
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().unwrap().contains("`CC` is reached 70 s after")),
        "{warnings:?}"
    );

    let r = app.post_json("/route", &body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let soft = r.assert_matches_spec();
    assert_eq!(sequence_of(&soft), ["ST", "CC", "BB", "AA"]);
    assert_eq!(
        (soft["late_stops"].clone(), soft["total_late_s"].clone()),
        (json!(0), json!(0.0))
    );
    let schedule = schedule_of(&soft);
    assert_eq!(schedule, recomputed(&body, &sequence_of(&soft)));
    // The station first at 0, then one entry per stop, then the return.
    assert_eq!(schedule.len(), 5);
    assert_eq!(schedule[0], (0.0, 0.0, 0.0, 0.0));
    assert_eq!(soft["duration_s"], schedule[4].0);
    let entries = soft["schedule"].as_array().unwrap();
    assert_eq!(entries[1]["id"], "CC");
    assert_eq!(entries[1]["arrival"], "2018-07-27T15:05:10Z");
    assert_eq!(entries[4]["id"], "ST");

    // `strict` puts lateness first: the same on-time order here.
    let mut strict = body.clone();
    strict["options"] = json!({"time_windows": "strict"});
    let r = app.post_json("/route", &strict).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let strict = r.assert_matches_spec();
    assert_eq!(sequence_of(&strict), ["ST", "CC", "BB", "AA"]);
    assert_eq!(strict["late_stops"], 0);
    assert_eq!(
        schedule_of(&strict),
        recomputed(&body, &sequence_of(&strict))
    );
    app.stop().await;
}

async fn a_small_lateness_weight_keeps_the_cheaper_late_order(backend: Backend) {
    let (_db, app) = app_with_model(backend).await;
    let with = |weight: Value| {
        let mut body = line_route(true, true);
        body["options"] = json!({"lateness_weight": weight});
        body
    };
    // 70 s late for CC at a millionth of a second of travel each is cheaper than the
    // 80 s longer on-time order: `soft` then keeps the outward order and reports CC late.
    let r = app.post_json("/route", &with(json!(1e-6))).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let route = r.assert_matches_spec();
    assert_eq!(sequence_of(&route), ["ST", "AA", "BB", "CC"]);
    assert_eq!(route["late_stops"], 1);
    // A heavy weight keeps the window, as the default does here.
    let r = app.post_json("/route", &with(json!(1000))).await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(
        sequence_of(&r.assert_matches_spec()),
        ["ST", "CC", "BB", "AA"]
    );
    for bad in [json!(0), json!(-1), json!(2e6), json!("1")] {
        app.post_json("/route", &with(bad))
            .await
            .assert_problem(422, Some("options.lateness_weight"));
    }
    app.stop().await;
}

async fn a_window_without_a_departure_is_refused_naming_it(backend: Backend) {
    let (_db, app) = app_with_model(backend).await;
    app.post_json("/route", &line_route(false, true))
        .await
        .assert_problem(422, Some("departure_time"));
    let mut bad = line_route(true, true);
    bad["departure_time"] = json!("2018-07-27 soon");
    app.post_json("/route", &bad)
        .await
        .assert_problem(422, Some("departure_time"));
    let mut mode = line_route(true, true);
    mode["options"] = json!({"time_windows": "hard"});
    app.post_json("/route", &mode)
        .await
        .assert_problem(422, Some("options.time_windows"));
    // Without windows no departure is needed; the schedule is still there, without clock times.
    let r = app.post_json("/route", &line_route(false, false)).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let route = r.assert_matches_spec();
    assert_eq!(route["schedule"].as_array().unwrap().len(), 5);
    assert!(route["schedule"][1].get("arrival").is_none());
    app.stop().await;
}

async fn batch_entries_carry_their_schedules(backend: Backend) {
    let (_db, app) = app_with_model(backend).await;
    let body = json!({"routes": [line_route(true, true), line_route(false, true)]});
    let r = app.post_json("/routes", &body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let results = r.assert_matches_spec()["results"].clone();
    assert_eq!(results[0]["route"]["late_stops"], 0);
    assert_eq!(results[0]["route"]["schedule"].as_array().unwrap().len(), 5);
    assert_eq!(results[1]["error"]["field"], "routes[1].departure_time");
    app.stop().await;
}
