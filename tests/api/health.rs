use crate::backend_tests;
use crate::helpers::{
    sample_history, spawn_app, spawn_with, test_config, Backend, TestDb, TestEngine,
};
use routelore::service::http::routes;
use std::sync::Arc;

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
    let integrity = match backend {
        Backend::Sqlite => "ok",
        Backend::Postgres => "not_checked",
    };
    assert_eq!(body["database_integrity"], integrity);
    app.stop().await;
}

/// A SQLite file with damaged data pages starts, but not ready, and `/readyz` names the
/// integrity problem. (SQLite only: `PRAGMA quick_check` is SQLite's.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_damaged_sqlite_file_is_not_ready() {
    let db = TestDb::new(Backend::Sqlite).await;
    let file = std::path::PathBuf::from(db.url.strip_prefix("sqlite://").unwrap());
    // The model comes from a file, so only the database's state decides readiness.
    let model = file.with_file_name("model.json");
    std::fs::write(&model, crate::helpers::counts_model_json()).unwrap();
    let config = || {
        let mut config = test_config(&db.url);
        config.model_file = Some(model.clone());
        config
    };
    let app = spawn_with(config(), Arc::new(TestEngine::default())).await;
    let ready = app.get("/readyz").await;
    assert_eq!(ready.status, 200, "{}", ready.text());
    assert_eq!(ready.assert_matches_spec()["database_integrity"], "ok");
    let stored = app.post_json("/history", &sample_history()).await;
    assert_eq!(stored.status, 200, "{}", stored.text());
    app.stop().await;

    // Everything in the main file (the last connection to close checkpoints the WAL, but
    // make sure), then garbage over pages in its middle: the stored routes' pages, far
    // from page 1 (the schema) and from the migrations' tables at the start.
    let pool = sqlx::SqlitePool::connect(&db.url).await.unwrap();
    sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
        .execute(&pool)
        .await
        .unwrap();
    let (page_size,): (i64,) = sqlx::query_as("PRAGMA page_size")
        .fetch_one(&pool)
        .await
        .unwrap();
    pool.close().await;
    let page_size = u64::try_from(page_size).unwrap();
    let pages = std::fs::metadata(&file).unwrap().len() / page_size;
    assert!(pages > 40, "only {pages} pages");
    {
        use std::io::{Seek, SeekFrom, Write};
        let mut f = std::fs::OpenOptions::new().write(true).open(&file).unwrap();
        for page in (pages / 3..2 * pages / 3).step_by(usize::try_from(pages / 30).unwrap()) {
            f.seek(SeekFrom::Start(page * page_size)).unwrap();
            f.write_all(&vec![0xA5; usize::try_from(page_size).unwrap()])
                .unwrap();
        }
    }

    let app = spawn_with(config(), Arc::new(TestEngine::default())).await;
    let r = app.get("/readyz").await;
    assert_eq!(r.status, 503, "{}", r.text());
    let body = r.assert_matches_spec();
    assert_eq!(body["ready"], false);
    assert_eq!(body["model_loaded"], true);
    let problem = body["database_integrity"].as_str().unwrap();
    assert!(problem != "ok" && !problem.is_empty(), "{body}");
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
    // The media type the spec declares for it (RFC 9512), which generators read as text.
    assert_eq!(spec.header("content-type"), Some("application/yaml"));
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
