use crate::backend_tests;
use crate::helpers::{
    job_row as job, sample_history, spawn_app, spawn_with, test_config, Backend, TestDb, TestEngine,
};
use routelore::service::store::JobStatus;
use serde_json::json;
use std::sync::atomic::Ordering;
use std::sync::Arc;

backend_tests!(
    train_poll_cancel_and_succeed,
    idempotency_key_returns_the_first_job,
    restart_requeues_interrupted_jobs
);

async fn train_poll_cancel_and_succeed(backend: Backend) {
    let db = TestDb::new(backend).await;
    let engine = Arc::new(TestEngine::default());
    let app = spawn_with(test_config(&db.url), engine.clone()).await;
    assert_eq!(
        app.post_json("/history", &sample_history()).await.status,
        200
    );

    // A job that runs until cancelled.
    let r = app
        .post_json(
            "/train",
            &json!({"stations": ["DBO1"], "activate": "always"}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", r.text());
    let id = r.assert_matches_spec()["job_id"]
        .as_str()
        .unwrap()
        .to_owned();
    assert_eq!(r.header("location"), Some(format!("/train/{id}").as_str()));
    let running = app
        .poll(&format!("/train/{id}"), |j| {
            j["status"] == "running" && j["progress"]["done"].as_u64() > Some(0)
        })
        .await;
    assert_eq!(running["progress"]["phase"], "training DBO1: stage 1");
    // One training worker, busy: the next job waits, and is cancelled at once.
    let waiting = app.post_json("/train", &json!({"seed": 2})).await;
    let waiting = waiting.assert_matches_spec()["job_id"]
        .as_str()
        .unwrap()
        .to_owned();
    let queued = app.get(&format!("/train/{waiting}")).await;
    assert_eq!(queued.assert_matches_spec()["status"], "queued");
    let c = app.delete(&format!("/train/{waiting}")).await;
    assert_eq!(c.status, 200, "{}", c.text());
    assert_eq!(c.assert_matches_spec()["status"], "cancelled");
    let c = app.delete(&format!("/train/{id}")).await;
    assert!(c.status == 202 || c.status == 200, "{}", c.text());
    c.assert_matches_spec();
    let cancelled = app
        .poll(&format!("/train/{id}"), |j| j["status"] == "cancelled")
        .await;
    assert_eq!(cancelled["model_version"], serde_json::Value::Null);
    app.delete(&format!("/train/{id}")).await; // cancelling twice is harmless

    // A job that finishes: its model is stored, activated and served.
    engine.release_training.store(true, Ordering::SeqCst);
    let r = app
        .post_json(
            "/train",
            &json!({"activate": "always", "holdout_fraction": 0.4}),
        )
        .await;
    let id = r.json()["job_id"].as_str().unwrap().to_owned();
    let done = app
        .poll(&format!("/train/{id}"), |j| j["status"] == "succeeded")
        .await;
    let version = done["model_version"].as_i64().expect("a model version");
    assert_eq!(done["metrics"]["holdout_routes"], 2);
    assert_eq!(done["metrics"]["training_routes"], 3);
    assert_eq!(done["metrics"]["activated"], true);
    // The request as the job ran it names the default share, and so does the model.
    assert_eq!(done["request"]["straight_line_share"], 0.5);
    let model = app.get(&format!("/models/{version}")).await;
    let model = model.assert_matches_spec();
    assert_eq!(model["metadata"]["params"]["straight_line_share"], 0.5);
    // The replica that ran the job serves the model right after the job's end is stored,
    // so a poll can see `succeeded` a moment before `/models` shows it served.
    let models = app
        .poll("/models", |m| m["serving_version"] == version)
        .await;
    assert_eq!(models["active_version"], version);
    assert_eq!(app.get("/readyz").await.status, 200);
    app.delete(&format!("/train/{id}"))
        .await
        .assert_problem(409, None);

    // `never` stores without activating; a share of 0 is the paper's stage 2, kept by
    // the model.
    let r = app
        .post_json(
            "/train",
            &json!({"activate": "never", "straight_line_share": 0}),
        )
        .await;
    let id = r.json()["job_id"].as_str().unwrap().to_owned();
    let done = app
        .poll(&format!("/train/{id}"), |j| j["status"] == "succeeded")
        .await;
    assert_ne!(done["model_version"], version);
    assert_eq!(done["request"]["straight_line_share"], 0.0);
    let stored = app
        .get(&format!("/models/{}", done["model_version"]))
        .await
        .json();
    assert_eq!(stored["metadata"]["params"]["straight_line_share"], 0.0);
    assert_eq!(app.get("/models").await.json()["active_version"], version);

    // No matching history: the job fails and says why.
    let r = app
        .post_json("/train", &json!({"stations": ["NOPE"]}))
        .await;
    let id = r.json()["job_id"].as_str().unwrap().to_owned();
    let failed = app
        .poll(&format!("/train/{id}"), |j| j["status"] == "failed")
        .await;
    assert!(
        failed["error"]
            .as_str()
            .unwrap()
            .contains("no stored history"),
        "{failed}"
    );
    let metrics = app.get("/metrics").await.text();
    assert!(
        metrics.contains("routelore_training_jobs_finished_total"),
        "{metrics}"
    );
    app.stop().await;
}

async fn idempotency_key_returns_the_first_job(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_with(test_config(&db.url), Arc::new(TestEngine::released())).await;
    let key = [("idempotency-key", "nightly-2018-07-27")];
    let body = json!({"stations": ["DBO1"]});
    let first = app.post_with_headers("/train", &key, &body).await;
    let second = app.post_with_headers("/train", &key, &body).await;
    assert_eq!(first.status, 202);
    assert_eq!(second.status, 202);
    assert_eq!(
        first.assert_matches_spec()["job_id"],
        second.assert_matches_spec()["job_id"]
    );
    let other = app
        .post_with_headers("/train", &key, &json!({"stations": ["DLA3"]}))
        .await;
    other.assert_problem(422, Some("Idempotency-Key"));
    let twice = [("idempotency-key", "a-1"), ("idempotency-key", "a-2")];
    app.post_with_headers("/train", &twice, &body)
        .await
        .assert_problem(422, Some("Idempotency-Key"));
    let spaced = [("idempotency-key", "nightly 2018-07-27")];
    app.post_with_headers("/train", &spaced, &body)
        .await
        .assert_problem(422, Some("Idempotency-Key"));
    app.stop().await;
}

/// A process from before leases that died mid-job left it `running` without a lease: the
/// next start re-queues and runs it, or fails it once it has been interrupted too often.
async fn restart_requeues_interrupted_jobs(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    assert_eq!(
        app.post_json("/history", &sample_history()).await.status,
        200
    );
    app.store
        .insert_job_row(&job("interrupted", JobStatus::Running, 1))
        .await
        .unwrap();
    app.store
        .insert_job_row(&job("hopeless", JobStatus::Running, 3))
        .await
        .unwrap();
    app.stop().await;

    let app = spawn_with(test_config(&db.url), Arc::new(TestEngine::released())).await;
    let done = app
        .poll("/train/interrupted", |j| j["status"] == "succeeded")
        .await;
    assert_eq!(done["attempts"], 2);
    assert!(done["model_version"].is_i64());
    let failed = app.get("/train/hopeless").await.json();
    assert_eq!(failed["status"], "failed");
    assert!(
        failed["error"].as_str().unwrap().contains("interrupted"),
        "{failed}"
    );
    app.stop().await;
}
