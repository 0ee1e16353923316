use crate::backend_tests;
use crate::helpers::{spawn_app, Backend, TestDb};
use routelore::service::http::routes;

backend_tests!(
    health_and_request_ids,
    readiness_needs_a_model,
    metrics_and_spec_are_served,
    every_spec_operation_is_routed
);

async fn health_and_request_ids(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let r = app.get("/healthz").await;
    assert_eq!(r.status, 200);
    assert_eq!(r.assert_matches_spec()["status"], "ok");
    assert!(r.header("x-request-id").is_some_and(|id| !id.is_empty()));
    let mine = crate::helpers::request(
        app.addr,
        "GET",
        "/healthz",
        &[("x-request-id", "abc-123")],
        None,
    )
    .await;
    assert_eq!(mine.header("x-request-id"), Some("abc-123"));
    app.stop().await;
}

async fn readiness_needs_a_model(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let r = app.get("/readyz").await;
    assert_eq!(r.status, 503);
    let body = r.assert_matches_spec();
    assert_eq!(body["database"], true);
    assert_eq!(body["model_loaded"], false);
    assert_eq!(body["draining"], false);
    app.stop().await;
}

async fn metrics_and_spec_are_served(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    app.get("/healthz").await;
    let metrics = app.get("/metrics").await;
    assert_eq!(metrics.status, 200);
    let text = metrics.text();
    assert!(
        text.contains(
            "routelore_http_requests_total{endpoint=\"/healthz\",method=\"GET\",status=\"200\"}"
        ),
        "{text}"
    );
    assert!(
        text.contains("routelore_http_request_duration_seconds_bucket"),
        "{text}"
    );
    let spec = app.get("/openapi.yaml").await;
    assert_eq!(spec.status, 200);
    assert_eq!(spec.text(), include_str!("../../openapi.yaml"));
    app.stop().await;
}

/// The router answers every operation of its route table (so never with the 404 of an
/// unknown path), and a method outside it with a 405 problem.
async fn every_spec_operation_is_routed(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    for (path, methods, _) in routes() {
        let concrete = path.replace("{version}", "1").replace("{id}", "nojob");
        for method in ["GET", "POST", "DELETE", "PUT"] {
            let r = crate::helpers::request(
                app.addr,
                method,
                &concrete,
                &[("content-type", "application/json")],
                Some(b"{}"),
            )
            .await;
            if methods.contains(&method.to_ascii_lowercase().as_str()) {
                assert_ne!(r.status, 405, "{method} {path}: {}", r.text());
                if r.status == 404 {
                    assert!(
                        !r.json()["detail"]
                            .as_str()
                            .unwrap_or("")
                            .contains("no such endpoint"),
                        "{method} {path}"
                    );
                }
            } else {
                r.assert_problem(405, None);
            }
        }
    }
    app.get("/no/such/path").await.assert_problem(404, None);
    app.stop().await;
}
