//! The active model reaches every replica: a change on one replica (a job's publish, an
//! activation, a rollback) is served by the others within 2 s, by PostgreSQL
//! notification; a replica that does not hear it (notifications off, or its listening
//! connection closed) still follows at its periodic check; a version that cannot be
//! loaded leaves the previous one serving, and `/readyz` says so.

use crate::backend_tests;
use crate::helpers::{
    postgres_url, sample_history, small_route, spawn_with, test_config, Backend, Client, TestApp,
    TestDb, TestEngine,
};
use routelore::service::store::NewModel;
use routelore::service::ServiceConfig;
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::{Duration, Instant};

backend_tests!(a_model_that_cannot_be_loaded_leaves_the_previous_one_serving);

/// A replica whose periodic check is `check`, with notifications on or off.
fn replica(db: &TestDb, check: Duration, notifications: bool) -> ServiceConfig {
    let mut config = test_config(&db.url);
    config.model_sync.check_every = check;
    config.model_sync.notifications = notifications;
    config
}

/// Runs a training job on `app` to success; its model version.
async fn train(app: &TestApp) -> i64 {
    let r = app
        .post_json("/train", &json!({"activate": "always"}))
        .await;
    assert_eq!(r.status, 202, "{}", r.text());
    let path = format!("/train/{}", r.json()["job_id"].as_str().unwrap());
    let done = app.poll(&path, |j| j["status"] == "succeeded").await;
    done["model_version"].as_i64().unwrap()
}

/// How long until `POST /route` on `client` answers with model `version` (panics after 10 s).
async fn served_after(client: &Client, version: i64, since: Instant) -> Duration {
    loop {
        let r = client.post_json("/route", &small_route()).await;
        if r.status == 200 && r.json()["model_version"] == version {
            return since.elapsed();
        }
        assert!(
            since.elapsed() < Duration::from_secs(10),
            "version {version} not served: {} {}",
            r.status,
            r.text()
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

async fn readyz(client: &Client) -> Value {
    client.get("/readyz").await.assert_matches_spec()
}

const TWO_S: Duration = Duration::from_secs(2);

/// Three replicas on one PostgreSQL database. A and B never check by themselves (an
/// hour's period): only notifications can bring them a change within 2 s. C does not
/// listen and checks every second.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_active_model_reaches_every_replica_within_2_s() {
    if postgres_url().is_none() {
        return;
    }
    let db = TestDb::new(Backend::Postgres).await;
    let hour = Duration::from_secs(3_600);
    let engine = || Arc::new(TestEngine::released());
    let a = spawn_with(replica(&db, hour, true), engine()).await;
    let b = spawn_with(replica(&db, hour, true), engine()).await;
    let period = Duration::from_millis(1_000);
    let c = spawn_with(replica(&db, period, false), engine()).await;
    assert_eq!(readyz(&a).await["model_notifications"], "listening");
    assert_eq!(readyz(&c).await["model_notifications"], "off");
    assert_eq!(a.post_json("/history", &sample_history()).await.status, 200);

    // A job's publish on A reaches B.
    let v1 = train(&a).await;
    let delay = served_after(&b, v1, Instant::now()).await;
    assert!(
        delay < TWO_S,
        "B served v{v1} {delay:?} after the job ended on A"
    );
    let v2 = train(&a).await;
    let delay = served_after(&b, v2, Instant::now()).await;
    assert!(
        delay < TWO_S,
        "B served v{v2} {delay:?} after the job ended on A"
    );

    // A rollback on B reaches A.
    let asked = Instant::now();
    let r = b
        .post_json(&format!("/models/{v1}/activate"), &json!({}))
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let delay = served_after(&a, v1, asked).await;
    assert!(
        delay < TWO_S,
        "A served v{v1} {delay:?} after B activated it"
    );
    let models = a.get("/models").await.assert_matches_spec();
    assert_eq!(
        (
            models["active_version"].as_i64(),
            models["serving_version"].as_i64()
        ),
        (Some(v1), Some(v1))
    );

    // C hears nothing: its periodic check brings it within its period.
    let asked = Instant::now();
    let r = a
        .post_json(&format!("/models/{v2}/activate"), &json!({}))
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let delay = served_after(&c, v2, asked).await;
    assert!(
        delay < period + Duration::from_millis(500),
        "C (no notifications, checking every {period:?}) served v{v2} {delay:?} after"
    );

    // The listening connections are closed under the replicas (as a database restart or
    // a network cut would): they connect again, check what they missed, and follow.
    let admin = sqlx::PgPool::connect(&db.url).await.unwrap();
    let closed: Vec<(bool,)> = sqlx::query_as(
        "SELECT pg_terminate_backend(pid) FROM pg_stat_activity \
         WHERE application_name = 'routelore-listener' AND datname = current_database()",
    )
    .fetch_all(&admin)
    .await
    .unwrap();
    assert_eq!(closed.len(), 2, "A's and B's listening connections");
    admin.close().await;
    let asked = Instant::now();
    let r = a
        .post_json(&format!("/models/{v1}/activate"), &json!({}))
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let delay = served_after(&b, v1, asked).await;
    assert!(
        delay < TWO_S,
        "B served v{v1} {delay:?} after its listener was cut"
    );
    let deadline = Instant::now() + TWO_S;
    while readyz(&b).await["model_notifications"] != "listening" {
        assert!(Instant::now() < deadline, "{}", readyz(&b).await);
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    for app in [a, b, c] {
        app.stop().await;
    }
}

/// An active version this build cannot load (here: an artifact of an unknown format, as a
/// newer build's would be) leaves the previous model serving; `/readyz` names the problem
/// (and stays ready), a metric counts it, and a later check that finds a loadable active
/// version clears it.
async fn a_model_that_cannot_be_loaded_leaves_the_previous_one_serving(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_with(
        replica(&db, Duration::from_millis(100), true),
        Arc::new(TestEngine::released()),
    )
    .await;
    assert_eq!(
        app.post_json("/history", &sample_history()).await.status,
        200
    );
    let good = train(&app).await;
    let unreadable = NewModel {
        format_version: 999,
        job_id: None,
        metadata: "{}".into(),
        metrics: "{}".into(),
        artifact: r#"{"format_version":999}"#.into(),
    };
    let bad = app.store.insert_model(&unreadable, true).await.unwrap();
    let deadline = Instant::now() + Duration::from_secs(5);
    let ready = loop {
        let r = app.get("/readyz").await;
        let body = r.assert_matches_spec();
        if !body["model_error"].is_null() {
            assert_eq!(r.status, 200, "still ready: {body}");
            break body;
        }
        assert!(Instant::now() < deadline, "no model_error: {body}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    assert_eq!(ready["active_version"], bad, "{ready}");
    assert_eq!(ready["serving_version"], good, "{ready}");
    let error = ready["model_error"].as_str().unwrap();
    assert!(error.contains(&format!("version {bad}")), "{error}");
    let r = app.post_json("/route", &small_route()).await;
    assert_eq!(r.status, 200, "{}", r.text());
    assert_eq!(r.json()["model_version"], good);
    let metrics = app.get("/metrics").await.text();
    assert!(
        metrics.contains("routelore_model_load_failures_total"),
        "{metrics}"
    );
    assert!(metrics.contains("routelore_model_behind"), "{metrics}");

    // Rolled back to a loadable version: the error clears.
    let r = app
        .post_json(&format!("/models/{good}/activate"), &json!({}))
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let ready = readyz(&app).await;
    assert_eq!(ready["model_error"], Value::Null, "{ready}");
    assert_eq!(ready["active_version"], good, "{ready}");
    app.stop().await;
}
