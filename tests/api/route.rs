use crate::backend_tests;
use crate::helpers::{
    counts_model, small_route, spawn_app, spawn_with, test_config, Backend, TestDb, TestEngine,
};
use serde_json::json;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;
use tokio::io::AsyncWriteExt;
use tokio::net::TcpStream;

backend_tests!(
    no_model_is_a_clear_503,
    saturation_gives_503_with_retry_after,
    a_bounded_queue_waits_before_refusing,
    batch_keeps_order_and_fails_only_bad_entries
);

async fn no_model_is_a_clear_503(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let p = app
        .post_json("/route", &small_route())
        .await
        .assert_problem(503, None);
    assert!(
        p["detail"].as_str().unwrap().contains("no model loaded"),
        "{p}"
    );
    app.stop().await;
}

async fn saturation_gives_503_with_retry_after(backend: Backend) {
    // Three at once against one slot and no queue: one solves (held), two are refused.
    saturate(backend, 0).await;
}

async fn a_bounded_queue_waits_before_refusing(backend: Backend) {
    // Three at once against one slot and a queue of one: one solves, one waits and then
    // solves, one is refused.
    saturate(backend, 1).await;
}

async fn saturate(backend: Backend, waiting: usize) {
    let refused = 2 - waiting;
    let db = TestDb::new(backend).await;
    let setup = spawn_app(&db).await;
    setup
        .store
        .insert_model(&counts_model(), true)
        .await
        .unwrap();
    setup.stop().await;

    let engine = Arc::new(TestEngine::default());
    engine.hold_routes.store(true, Ordering::SeqCst);
    let mut config = test_config(&db.url);
    config.limits.max_concurrent_solves = 1;
    config.limits.max_waiting_solves = waiting;
    let app = spawn_with(config, engine.clone()).await;
    let calls: Vec<_> = (0..3)
        .map(|_| {
            let (addr, body) = (app.addr, serde_json::to_vec(&small_route()).unwrap());
            tokio::spawn(async move {
                crate::helpers::request(
                    addr,
                    "POST",
                    "/route",
                    &[("content-type", "application/json")],
                    Some(&body),
                )
                .await
            })
        })
        .collect();
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while calls.iter().filter(|c| c.is_finished()).count() < refused {
        assert!(
            std::time::Instant::now() < deadline,
            "no request was refused"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    engine.hold_routes.store(false, Ordering::SeqCst);
    let mut solved = Vec::new();
    for call in calls {
        let r = call.await.unwrap();
        if r.status == 503 {
            let p = r.assert_problem(503, None);
            assert_eq!(p["type"], "urn:routelore:problem:overloaded");
            assert_eq!(r.header("retry-after"), Some("1"));
        } else {
            solved.push(r);
        }
    }
    assert_eq!(solved.len(), 1 + waiting);
    let route = solved[0].assert_matches_spec();
    assert_eq!(route["sequence"], json!(["ST", "AA", "BB", "CC"]));
    assert_eq!(route["model_version"], 1);
    assert_eq!(route["method"], "sop");
    app.stop().await;
}

async fn batch_keeps_order_and_fails_only_bad_entries(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let version = app
        .store
        .insert_model(&counts_model(), false)
        .await
        .unwrap();
    app.post_raw(
        &format!("/models/{version}/activate"),
        "application/json",
        b"",
    )
    .await;
    let mut bad = small_route();
    bad["stops"][1]["lng"] = json!(500);
    let mut second = small_route();
    second["stops"].as_array_mut().unwrap().reverse();
    let r = app
        .post_json("/routes", &json!({"routes": [small_route(), bad, second]}))
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    // The per-entry error is part of the body the spec describes.
    let results = r.assert_matches_spec()["results"].clone();
    assert_eq!(
        results[0]["route"]["sequence"],
        json!(["ST", "AA", "BB", "CC"])
    );
    assert_eq!(results[1]["error"]["field"], "routes[1].stops[1].lng");
    assert_eq!(results[1]["error"]["status"], 422);
    assert_eq!(
        results[2]["route"]["sequence"],
        json!(["ST", "CC", "BB", "AA"])
    );
    app.stop().await;
}

backend_tests!(shutdown_finishes_in_flight_requests);

/// A graceful stop waits for a solve in progress: its client still gets the answer.
async fn shutdown_finishes_in_flight_requests(backend: Backend) {
    let db = TestDb::new(backend).await;
    let setup = spawn_app(&db).await;
    setup
        .store
        .insert_model(&counts_model(), true)
        .await
        .unwrap();
    setup.stop().await;

    let engine = Arc::new(TestEngine::default());
    engine.hold_routes.store(true, Ordering::SeqCst);
    let app = spawn_with(test_config(&db.url), engine.clone()).await;
    let (addr, body) = (app.addr, serde_json::to_vec(&small_route()).unwrap());
    let in_flight = tokio::spawn(async move {
        crate::helpers::request(
            addr,
            "POST",
            "/route",
            &[("content-type", "application/json")],
            Some(&body),
        )
        .await
    });
    tokio::time::sleep(Duration::from_millis(200)).await;
    let stopping = tokio::spawn(app.stop());
    tokio::time::sleep(Duration::from_millis(200)).await;
    assert!(
        !stopping.is_finished(),
        "stop must wait for the request in flight"
    );
    engine.hold_routes.store(false, Ordering::SeqCst);
    let answer = in_flight.await.unwrap();
    assert_eq!(answer.status, 200, "{}", answer.text());
    stopping.await.unwrap();
}

backend_tests!(a_client_hanging_up_in_the_queue_gives_back_its_place);

/// Starts a server on `db` (with the test model active) with one solve slot, a queue of
/// one, and a held [`TestEngine`].
async fn one_slot_app(db: &TestDb) -> (crate::helpers::TestApp, Arc<TestEngine>) {
    let setup = spawn_app(db).await;
    setup
        .store
        .insert_model(&counts_model(), true)
        .await
        .unwrap();
    setup.stop().await;
    let engine = Arc::new(TestEngine::default());
    engine.hold_routes.store(true, Ordering::SeqCst);
    let mut config = test_config(&db.url);
    config.limits.max_concurrent_solves = 1;
    config.limits.max_waiting_solves = 1;
    (spawn_with(config, engine.clone()).await, engine)
}

/// `POST /route` with `body` on a task of its own.
fn spawn_route(
    addr: std::net::SocketAddr,
    body: &serde_json::Value,
) -> tokio::task::JoinHandle<crate::helpers::Response> {
    let body = serde_json::to_vec(body).unwrap();
    tokio::spawn(async move {
        crate::helpers::request(
            addr,
            "POST",
            path_of(&body),
            &[("content-type", "application/json")],
            Some(&body),
        )
        .await
    })
}

fn path_of(body: &[u8]) -> &'static str {
    if body.starts_with(b"{\"routes\"") {
        "/routes"
    } else {
        "/route"
    }
}

/// Sends a whole request on a connection kept open (no `connection: close`, so the server
/// keeps reading it and notices the hang-up); dropping the stream hangs up.
async fn send_and_keep(addr: std::net::SocketAddr, body: &serde_json::Value) -> TcpStream {
    let body = serde_json::to_vec(body).unwrap();
    let mut stream = TcpStream::connect(addr).await.unwrap();
    let head = format!(
        "POST {} HTTP/1.1\r\nhost: {addr}\r\ncontent-type: application/json\r\ncontent-length: {}\r\n\r\n",
        path_of(&body),
        body.len()
    );
    stream.write_all(head.as_bytes()).await.unwrap();
    stream.write_all(&body).await.unwrap();
    stream.flush().await.unwrap();
    stream
}

/// The value of an unlabelled series in `GET /metrics` (0 while it has no sample yet).
async fn metric(app: &crate::helpers::Client, name: &str) -> f64 {
    let text = app.get("/metrics").await.text();
    text.lines()
        .find_map(|line| line.strip_prefix(name)?.strip_prefix(' '))
        .map_or(0.0, |v| v.trim().parse().unwrap())
}

async fn wait_for(what: &str, done: impl Fn() -> bool) {
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while !done() {
        assert!(std::time::Instant::now() < deadline, "timed out: {what}");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// A client that hangs up while queued gives its waiting place back: afterwards the queue
/// still admits a request (which waits and is served) instead of refusing every one.
async fn a_client_hanging_up_in_the_queue_gives_back_its_place(backend: Backend) {
    let db = TestDb::new(backend).await;
    let (app, engine) = one_slot_app(&db).await;
    let first = spawn_route(app.addr, &small_route());
    wait_for("the first solve", || {
        engine.routes_started.load(Ordering::SeqCst) == 1
    })
    .await;
    let queued = send_and_keep(app.addr, &small_route()).await;
    // The gauges are process-wide (every test server sets them): poll, not one look.
    wait_for_metric(&app, "routelore_solves_waiting", 1.0).await;
    drop(queued);
    tokio::time::sleep(Duration::from_millis(300)).await;
    engine.hold_routes.store(false, Ordering::SeqCst);
    assert_eq!(first.await.unwrap().status, 200);
    assert_eq!(
        engine.routes_started.load(Ordering::SeqCst),
        1,
        "nobody waited for the hung-up request"
    );

    // The next pair: one takes the slot (held), the other has the queue's one place.
    engine.hold_routes.store(true, Ordering::SeqCst);
    let solving = spawn_route(app.addr, &small_route());
    wait_for("the second solve", || {
        engine.routes_started.load(Ordering::SeqCst) == 2
    })
    .await;
    let waiting = spawn_route(app.addr, &small_route());
    tokio::time::sleep(Duration::from_millis(300)).await;
    assert!(
        !waiting.is_finished(),
        "the queued request was answered at once: {:?}",
        waiting.await.unwrap().text()
    );
    engine.hold_routes.store(false, Ordering::SeqCst);
    assert_eq!(solving.await.unwrap().status, 200);
    let waited = waiting.await.unwrap();
    assert_eq!(waited.status, 200, "{}", waited.text());
    wait_for_metric(&app, "routelore_solves_waiting", 0.0).await;
    wait_for_metric(&app, "routelore_solve_queue_depth", 0.0).await;
    app.stop().await;
}

/// A route that keeps the real solver busy for its whole time cap (10 s): 200 stops and
/// the most iterations a request may ask for.
fn long_route() -> serde_json::Value {
    let stops: Vec<_> = (0..200)
        .map(|i| {
            let (row, col) = (f64::from(i / 20), f64::from(i % 20));
            json!({
                "id": format!("S{i}"),
                "lat": 47.0 + row * 0.003 + (col * 7.3).sin() * 0.001,
                "lng": -122.0 + col * 0.003 + (row * 3.1).cos() * 0.001,
                "zone_id": null
            })
        })
        .collect();
    json!({
        "station": {"id": "ST", "code": "DXX1", "lat": 47.0, "lng": -122.0},
        "stops": stops,
        "options": {"method": "travel_time", "iterations": 1_000_000, "time_budget_ms": 10_000}
    })
}

/// A solve whose client hung up is cancelled: the slot frees at once for the next request,
/// and `routelore_solves_abandoned_total` counts it; for `POST /route` and for a
/// `POST /routes` entry. (SQLite only: the database plays no part, and the counter is
/// process-wide, so the two backends' runs at once would count each other's.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hung_up_solve_is_cancelled_and_counted() {
    let db = TestDb::new(Backend::Sqlite).await;
    let setup = spawn_app(&db).await;
    setup
        .store
        .insert_model(&counts_model(), true)
        .await
        .unwrap();
    setup.stop().await;
    let mut config = test_config(&db.url);
    config.limits.max_concurrent_solves = 1;
    let app = spawn_with(config, routelore::service::engine::default_engine()).await;
    let abandoned = "routelore_solves_abandoned_total";
    let before = metric(&app, abandoned).await;
    for (n, body) in [long_route(), json!({"routes": [long_route()]})]
        .iter()
        .enumerate()
    {
        let hung = send_and_keep(app.addr, body).await;
        wait_for_metric(&app, "routelore_solve_queue_depth", 1.0).await;
        tokio::time::sleep(Duration::from_millis(200)).await;
        drop(hung);
        let started = std::time::Instant::now();
        let r = app.post_json("/route", &small_route()).await;
        assert_eq!(r.status, 200, "{}", r.text());
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "the next request waited {:?} for a solve nobody reads",
            started.elapsed()
        );
        assert_eq!(metric(&app, abandoned).await, before + n as f64 + 1.0);
    }
    app.stop().await;
}

async fn wait_for_metric(app: &crate::helpers::Client, name: &str, value: f64) {
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while metric(app, name).await != value {
        assert!(
            std::time::Instant::now() < deadline,
            "timed out: {name} {value}"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// `Retry-After` of a full queue follows the recent solve time: after a 2 s solve, with
/// one solving and one waiting on one slot, a retry is about 4 s away, not 1. (SQLite
/// only: the estimate is the server's, the database plays no part.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retry_after_grows_when_solves_are_slow() {
    let db = TestDb::new(Backend::Sqlite).await;
    let (app, engine) = one_slot_app(&db).await;
    let slow = spawn_route(app.addr, &small_route());
    wait_for("the slow solve", || {
        engine.routes_started.load(Ordering::SeqCst) == 1
    })
    .await;
    tokio::time::sleep(Duration::from_secs(2)).await;
    engine.hold_routes.store(false, Ordering::SeqCst);
    assert_eq!(slow.await.unwrap().status, 200);

    engine.hold_routes.store(true, Ordering::SeqCst);
    let solving = spawn_route(app.addr, &small_route());
    wait_for("the second solve", || {
        engine.routes_started.load(Ordering::SeqCst) == 2
    })
    .await;
    let waiting = spawn_route(app.addr, &small_route());
    wait_for_metric(&app, "routelore_solves_waiting", 1.0).await;
    let refused = app.post_json("/route", &small_route()).await;
    refused.assert_problem(503, None);
    let retry: u64 = refused.header("retry-after").unwrap().parse().unwrap();
    assert!((4..=60).contains(&retry), "Retry-After {retry}");
    engine.hold_routes.store(false, Ordering::SeqCst);
    assert_eq!(solving.await.unwrap().status, 200);
    assert_eq!(waiting.await.unwrap().status, 200);
    app.stop().await;
}

/// The spec says a request's `route_id` is echoed in the log: the real binary's JSON log
/// has it on the solve's line.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_route_id_is_in_the_log() {
    let db = TestDb::new(Backend::Sqlite).await;
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model.json");
    std::fs::write(&model, crate::helpers::counts_model_json()).unwrap();
    let server =
        crate::helpers::ServerProcess::start_with(&db.url, &["--model", model.to_str().unwrap()]);
    let mut body = small_route();
    body["route_id"] = json!("R-log-42");
    let r = server.post_json("/route", &body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let line = server
        .wait_for_log(|log| log["fields"]["route_id"] == "R-log-42")
        .await
        .expect("a log line with the request's route_id");
    assert_eq!(line["fields"]["message"], "route solved", "{line}");
}
