use crate::backend_tests;
use crate::helpers::{
    small_route, spawn_app, spawn_with, test_config, Backend, TestDb, TestEngine,
};
use routelore::service::store::NewModel;
use serde_json::json;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

backend_tests!(
    no_model_is_a_clear_503,
    saturation_gives_503_with_retry_after,
    a_bounded_queue_waits_before_refusing,
    batch_keeps_order_and_fails_only_bad_entries
);

fn test_model() -> NewModel {
    NewModel {
        format_version: 1,
        job_id: None,
        metadata: "{}".into(),
        metrics: "{}".into(),
        artifact: crate::helpers::counts_model_json(),
    }
}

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
    setup.store.insert_model(&test_model(), true).await.unwrap();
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
    let version = app.store.insert_model(&test_model(), false).await.unwrap();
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
    setup.store.insert_model(&test_model(), true).await.unwrap();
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
