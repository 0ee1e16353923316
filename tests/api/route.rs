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
    let db = TestDb::new(backend).await;
    let setup = spawn_app(&db).await;
    setup.store.insert_model(&test_model(), true).await.unwrap();
    setup.stop().await;

    let engine = Arc::new(TestEngine::default());
    engine.hold_routes.store(true, Ordering::SeqCst);
    let mut config = test_config(&db.url);
    config.limits.max_concurrent_solves = 1;
    let app = spawn_with(config, engine.clone()).await;
    // Three at once against one slot: one solves (held), two are refused at once.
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
    while calls.iter().filter(|c| c.is_finished()).count() < 2 {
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
    assert_eq!(solved.len(), 1);
    let route = solved[0].json();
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
    let results = r.json()["results"].clone();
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
