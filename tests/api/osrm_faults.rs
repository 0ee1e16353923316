//! The road-routing engine's faults, against a real osrm-routed (stopped mid-run) and a
//! server that accepts connections and never answers (a stalled engine): the fallback and
//! its warning, the 503 of `--engine-fallback error`, the circuit breaker, the budget.

use crate::helpers::{
    assert_engine_unavailable, assert_warned, grid_route, route_on_grid as route,
    serve_with_osrm as serve, Osrm,
};
use routelore::service::travel::EngineFallback;
use serde_json::json;
use std::time::{Duration, Instant};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_a_stopped_engine_falls_back_with_a_warning_fast_once_the_breaker_opens() {
    let Some(mut osrm) = Osrm::start() else {
        return;
    };
    let (_db, app) = serve(&osrm.url, |c| c.cache_bytes = 0).await;
    let body = grid_route((0.0, 0.0), &[("A", 300.0, 0.0), ("B", 300.0, 400.0)]);
    assert_eq!(route(&app, &body).await["travel_time_source"], "osrm");
    osrm.stop();
    let down = route(&app, &body).await;
    assert_eq!(down["travel_time_source"], "great_circle");
    assert_warned(&down, "great-circle");
    let started = Instant::now();
    let open = route(&app, &body).await;
    let took = started.elapsed();
    assert!(
        took < Duration::from_secs(1),
        "{took:?} with the breaker open"
    );
    assert_eq!(open["travel_time_source"], "great_circle");
    assert_warned(&open, "circuit breaker");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_a_stopped_engine_is_a_503_with_retry_after_under_the_error_fallback() {
    let Some(mut osrm) = Osrm::start() else {
        return;
    };
    let (_db, app) = serve(&osrm.url, |c| c.fallback = EngineFallback::Error).await;
    osrm.stop();
    let body = grid_route((0.0, 0.0), &[("A", 300.0, 0.0)]);
    assert_engine_unavailable(&app.post_json("/route", &body).await);
    // A route with its own matrix does not need the engine.
    let mut own = body.clone();
    own["travel_times"] = json!([[0, 5], [5, 0]]);
    assert_eq!(route(&app, &own).await["travel_time_source"], "request");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn osrm_a_stalled_engine_costs_a_route_its_fetch_deadline_then_the_breaker_opens() {
    // Accepts every connection and never writes a byte: the engine hung mid-request.
    let stalled = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}", stalled.local_addr().unwrap());
    let held = std::thread::spawn(move || {
        let mut open = Vec::new();
        for stream in stalled.incoming().take(8) {
            open.push(stream);
        }
        std::thread::sleep(Duration::from_secs(10));
    });
    let (_db, app) = serve(&url, |c| {
        c.breaker_failures = 1;
        c.deadline = Duration::from_millis(300);
    })
    .await;
    let body = grid_route((0.0, 0.0), &[("A", 300.0, 0.0)]);
    let started = Instant::now();
    let first = route(&app, &body).await;
    let took = started.elapsed();
    // The fetch gave up at its deadline (the 2 s request timeout never came), then a solve.
    assert!(took < Duration::from_millis(1_500), "{took:?}");
    assert_eq!(first["travel_time_source"], "great_circle");
    assert_warned(&first, "no answer within");
    let started = Instant::now();
    let second = route(&app, &body).await;
    assert!(
        started.elapsed() < Duration::from_millis(250),
        "{:?}",
        started.elapsed()
    );
    assert_warned(&second, "circuit breaker");
    app.stop().await;
    drop(held);
}
