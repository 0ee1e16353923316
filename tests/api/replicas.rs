//! Several replicas on one database: a job runs on the replica that took it, and any
//! replica shows its progress and cancels it. Replica A is `routelore serve` in a process
//! of its own; replica B runs in the test process.

use crate::backend_tests;
use crate::helpers::{spawn_with, test_config, Backend, ServerProcess, TestDb, TestEngine};
use std::sync::Arc;
use std::time::{Duration, Instant};

backend_tests!(a_job_on_one_replica_is_shown_and_cancelled_on_another);

async fn a_job_on_one_replica_is_shown_and_cancelled_on_another(backend: Backend) {
    let db = TestDb::new(backend).await;
    let a = ServerProcess::start(&db.url);
    // B never sweeps for queued work and does not listen for A's notifications (on
    // PostgreSQL a notice of new tasks would wake B's thread, which could then claim the
    // station's task before A's: a CI run saw that), so the job posted to A runs on A, as
    // this test needs.
    let mut config = test_config(&db.url);
    config.job_leases.sweep_every = Duration::from_secs(3_600);
    config.model_sync.notifications = false;
    let b = spawn_with(config, Arc::new(TestEngine::default())).await;
    let path = a.post_long_job().await;

    // B shows the progress A writes: a training phase, counting.
    let shown = b
        .poll(&path, |j| {
            j["status"] == "running" && j["progress"]["done"].as_u64() > Some(0)
        })
        .await;
    let phase = shown["progress"]["phase"].as_str().unwrap();
    assert!(phase.starts_with("training DBO1: "), "{shown}");
    let later = b
        .poll(&path, |j| {
            j["progress"]["done"].as_u64() > shown["progress"]["done"].as_u64()
        })
        .await;
    assert_eq!(later["status"], "running", "{later}");

    // B cancels; A, running the job, notices and stops it.
    let asked = Instant::now();
    let c = b.delete(&path).await;
    assert_eq!(c.status, 202, "{}", c.text());
    assert_eq!(c.json()["cancel_requested"], true);
    let on_b = b.poll(&path, |j| j["status"] == "cancelled").await;
    assert!(
        asked.elapsed() < Duration::from_secs(20),
        "took {:?}",
        asked.elapsed()
    );
    let on_a = a.get(&path).await.json();
    assert_eq!(on_a["status"], "cancelled", "{on_a}");
    assert_eq!(on_a["model_version"], serde_json::Value::Null);
    // Both show where it stopped, as A wrote it.
    assert_eq!(on_a["progress"], on_b["progress"]);
    assert!(
        on_b["progress"]["phase"]
            .as_str()
            .unwrap()
            .starts_with("training DBO1: "),
        "{on_b}"
    );
    assert_eq!(on_b["progress"]["eta_s"], serde_json::Value::Null);
    b.stop().await;
}
