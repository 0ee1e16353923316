//! Job leases: a replica running a job holds a lease on it, renewed while it runs. A job
//! whose lease is live is left to its replica; one whose lease ran out (its replica is
//! gone) is recovered by any replica's sweep; a stale claim writes nothing.

use crate::backend_tests;
use crate::helpers::{
    job_row, leased_job_row, sample_history, short_leases_config, spawn_with, Backend,
    ServerProcess, TestApp, TestDb, TestEngine,
};
use routelore::service::store::{JobEnd, JobStatus, NewModel, INITIAL_PROGRESS};
use routelore::service::time::now_ms;
use routelore::service::{Application, StartupError, Store};
use serde_json::json;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

backend_tests!(
    a_graceful_requeue_gives_the_attempt_back,
    a_replica_restarted_on_its_address_takes_its_job_back_at_once,
    a_replica_restarted_under_its_id_takes_its_job_back_at_once,
    a_live_lease_is_left_alone_and_an_expired_one_recovered,
    a_queued_job_nobody_woke_for_is_swept_up,
    a_killed_replicas_job_is_taken_over,
    a_stale_claim_writes_nothing,
    a_runner_that_lost_its_claim_stops_quietly
);

/// A server with short leases and the sample history, training with `engine`.
async fn spawn_with_history(db: &TestDb, engine: Arc<TestEngine>) -> TestApp {
    let app = spawn_with(short_leases_config(&db.url), engine).await;
    assert_eq!(
        app.post_json("/history", &sample_history()).await.status,
        200
    );
    app
}

/// Stores the sample history through a server that is then stopped, and returns the
/// store for the test to write job rows into before the next server starts.
async fn history_only(db: &TestDb) -> Store {
    spawn_with_history(db, Arc::new(TestEngine::released()))
        .await
        .stop()
        .await;
    Store::connect(&db.url).await.unwrap()
}

async fn a_live_lease_is_left_alone_and_an_expired_one_recovered(backend: Backend) {
    let db = TestDb::new(backend).await;
    let store = history_only(&db).await;
    let far = now_ms() + 3_600_000;
    let rows = [
        leased_job_row("live", 1, "replica-elsewhere", far),
        leased_job_row("expired", 1, "replica-gone", now_ms() - 1_000),
        leased_job_row("spent", 3, "replica-gone", now_ms() - 1_000),
    ];
    for row in &rows {
        store.insert_job_row(row).await.unwrap();
    }
    store.close().await;

    let app = spawn_with(
        short_leases_config(&db.url),
        Arc::new(TestEngine::released()),
    )
    .await;
    let done = app
        .poll("/train/expired", |j| j["status"] == "succeeded")
        .await;
    assert_eq!(done["attempts"], 2);
    assert!(done["model_version"].is_i64(), "{done}");
    let failed = app.get("/train/spent").await.json();
    assert_eq!(failed["status"], "failed", "{failed}");
    let error = failed["error"].as_str().unwrap();
    assert!(
        error.contains("interrupted on attempt 3, the last allowed"),
        "{failed}"
    );

    // Several sweeps later, the job on a live lease is still its replica's, untouched.
    tokio::time::sleep(Duration::from_millis(600)).await;
    let live = app.store.get_job("live").await.unwrap().unwrap();
    assert_eq!(live.status, JobStatus::Running);
    assert_eq!(live.attempts, 1);
    assert_eq!(live.lease_owner.as_deref(), Some("replica-elsewhere"));
    assert_eq!(live.lease_expires_at_ms, Some(far));
    assert_eq!(live.progress, INITIAL_PROGRESS);
    assert_eq!(
        app.get("/train/live").await.assert_matches_spec()["status"],
        "running"
    );
    app.stop().await;
}

/// A job queued on a replica that died before starting it: no replica is woken for it, and
/// a live replica's sweep runs it.
async fn a_queued_job_nobody_woke_for_is_swept_up(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_with_history(&db, Arc::new(TestEngine::released())).await;
    let orphan = job_row("orphan", JobStatus::Queued, 0);
    app.store.insert_job_row(&orphan).await.unwrap();
    let done = app
        .poll("/train/orphan", |j| j["status"] == "succeeded")
        .await;
    assert_eq!(done["attempts"], 1);
    let row = app.store.get_job("orphan").await.unwrap().unwrap();
    assert_eq!((row.lease_owner, row.lease_expires_at_ms), (None, None));
    app.stop().await;
}

/// Replica A (a process of its own) runs a long job and is killed: once its lease runs
/// out, replica B takes the job over and finishes it.
async fn a_killed_replicas_job_is_taken_over(backend: Backend) {
    let db = TestDb::new(backend).await;
    let flags = [
        "--job-lease-ms",
        "1000",
        "--job-lease-renew-ms",
        "200",
        "--job-sweep-ms",
        "100",
    ];
    let a = ServerProcess::start_with(&db.url, &flags);
    let path = a.post_long_job().await;
    a.poll(&path, |j| {
        j["status"] == "running" && j["progress"]["done"].as_u64() > Some(0)
    })
    .await;
    drop(a); // killed: no shutdown, the job stays `running` on A's lease

    let b = spawn_with(
        short_leases_config(&db.url),
        Arc::new(TestEngine::released()),
    )
    .await;
    let done = b.poll(&path, |j| j["status"] == "succeeded").await;
    assert_eq!(done["attempts"], 2, "{done}");
    assert!(done["model_version"].is_i64(), "{done}");
    b.stop().await;
}

/// After a claim's lease runs out and another claim replaces it, the first claim's
/// progress, lease renewal, end and model writes all change nothing; the new claim's do.
async fn a_stale_claim_writes_nothing(backend: Backend) {
    let db = TestDb::new(backend).await;
    let store = Store::connect(&db.url).await.unwrap();
    store.create_job("j", "{}", None).await.unwrap();
    let lease = Duration::from_secs(60);
    // A zero lease has run out as soon as it is taken.
    let stale = store.claim_job("j", "replica-a", Duration::ZERO).await;
    let stale = stale.unwrap().expect("a queued job is claimed");
    let again = store.claim_job("j", "replica-b", lease).await.unwrap();
    assert!(again.is_none(), "a running job cannot be claimed twice");
    let recovery = store.recover_jobs(3).await.unwrap();
    assert_eq!(recovery.requeued, ["j"]);
    let fresh = store.claim_job("j", "replica-b", lease).await.unwrap();
    let fresh = fresh.expect("the re-queued job is claimed");
    assert_eq!((stale.attempt, fresh.attempt), (1, 2));
    assert!(store.recover_jobs(3).await.unwrap().requeued.is_empty());

    assert!(!store.update_job_progress(&stale, "{}").await.unwrap());
    assert!(!store.renew_lease(&stale, lease).await.unwrap());
    let end = JobEnd {
        status: JobStatus::Failed,
        error: Some("stale".into()),
        metrics: None,
        progress: "{}".into(),
    };
    assert!(!store.end_job(&stale, &end).await.unwrap());
    let model = NewModel {
        format_version: 1,
        job_id: Some("j".into()),
        metadata: "{}".into(),
        metrics: "{}".into(),
        artifact: "{}".into(),
    };
    let published = store.finish_job_with_model(&stale, &model, true, "{}", "{}");
    assert_eq!(published.await.unwrap(), None);
    assert!(store.list_models().await.unwrap().is_empty());
    let row = store.get_job("j").await.unwrap().unwrap();
    assert_eq!(row.status, JobStatus::Running);
    assert_eq!(row.lease_owner.as_deref(), Some("replica-b"));
    assert_eq!((row.attempts, row.error), (2, None));
    assert_eq!(row.progress, INITIAL_PROGRESS);

    assert!(store.renew_lease(&fresh, lease).await.unwrap());
    assert!(store.update_job_progress(&fresh, "{}").await.unwrap());
    let published = store.finish_job_with_model(&fresh, &model, true, "{}", "{}");
    let version = published.await.unwrap().expect("the live claim publishes");
    assert_eq!(store.active_model_version().await.unwrap(), Some(version));
    let row = store.get_job("j").await.unwrap().unwrap();
    assert_eq!(row.status, JobStatus::Succeeded);
    assert_eq!((row.lease_owner, row.lease_expires_at_ms), (None, None));
    // The job has ended: its claim holds nothing any more.
    assert!(!store.renew_lease(&fresh, lease).await.unwrap());
    store.close().await;
}

/// Lease periods that cannot work stop the server at startup, saying why.
#[tokio::test]
async fn a_renewal_no_sooner_than_the_lease_is_refused_at_startup() {
    let db = TestDb::new(Backend::Sqlite).await;
    let mut config = short_leases_config(&db.url);
    config.job_leases.renew_every = config.job_leases.lease;
    let built = Application::build_with_engine(config, Arc::new(TestEngine::released())).await;
    let Err(err) = built else {
        panic!("a server started with a renewal period equal to its lease");
    };
    assert!(matches!(err, StartupError::JobLeases(_)), "{err}");
    assert!(err.to_string().contains("shorter than the lease"), "{err}");
}

/// Replaces the claim on the running task of job `id` behind its runner's back, as a
/// replica that recovered it after its lease ran out would: a later attempt, another
/// owner, a live lease.
async fn take_over(db: &TestDb, backend: Backend, id: &str) {
    const SQL: &str = "UPDATE training_tasks SET attempts = attempts + 1, \
         lease_owner = 'replica-thief', replica = 'replica-thief', lease_expires_at_ms = $2 \
         WHERE job_id = $1 AND status = 'running'";
    let far = now_ms() + 3_600_000;
    // The same statement through either backend's pool.
    macro_rules! run_on {
        ($pool:ty) => {{
            let pool = <$pool>::connect(&db.url).await.unwrap();
            sqlx::query(SQL)
                .bind(id)
                .bind(far)
                .execute(&pool)
                .await
                .unwrap();
            pool.close().await;
        }};
    }
    match backend {
        Backend::Sqlite => run_on!(sqlx::SqlitePool),
        Backend::Postgres => run_on!(sqlx::PgPool),
    }
}

/// A runner whose task claim was replaced stops the task at its next write and leaves the
/// rows to the new claim: no progress, end or model of its own, and its thread is free
/// again.
async fn a_runner_that_lost_its_claim_stops_quietly(backend: Backend) {
    let db = TestDb::new(backend).await;
    let engine = Arc::new(TestEngine::default());
    let app = spawn_with_history(&db, engine.clone()).await;
    let r = app
        .post_json("/train", &json!({"activate": "always"}))
        .await;
    let id = r.json()["job_id"].as_str().unwrap().to_owned();
    let path = format!("/train/{id}");
    app.poll(&path, |j| j["stations"][0]["status"] == "running")
        .await;
    take_over(&db, backend, &id).await;
    let taken = app.store.get_job(&id).await.unwrap().unwrap();
    let taken_task = app.store.list_tasks(&id).await.unwrap();

    // One training thread: the next job runs only once the lost run has stopped.
    let r = app
        .post_json("/train", &json!({"activate": "always"}))
        .await;
    let next = format!("/train/{}", r.json()["job_id"].as_str().unwrap());
    app.poll(&next, |j| j["status"] == "running").await;
    engine.release_training.store(true, Ordering::SeqCst);
    let done = app.poll(&next, |j| j["status"] == "succeeded").await;
    let models = app.store.list_models().await.unwrap();
    assert_eq!(models.len(), 1, "only the second job stored a model");
    assert_eq!(models[0].version, done["model_version"].as_i64().unwrap());
    let after = app.store.get_job(&id).await.unwrap().unwrap();
    assert_eq!(
        after, taken,
        "the lost run wrote nothing after the take-over"
    );
    let after_task = app.store.list_tasks(&id).await.unwrap();
    assert_eq!(after_task, taken_task, "nor to its task");
    app.stop().await;
}

/// A graceful shutdown puts its job back with the attempt given back: three rolling
/// restarts, then a crash, and the job still runs (it used to fail: four interruptions).
async fn a_graceful_requeue_gives_the_attempt_back(backend: Backend) {
    let db = TestDb::new(backend).await;
    let store = Store::connect(&db.url).await.unwrap();
    store
        .insert_job_row(&job_row("j", JobStatus::Queued, 0))
        .await
        .unwrap();
    let lease = Duration::from_secs(30);
    let requeue = JobEnd {
        status: JobStatus::Queued,
        error: None,
        metrics: None,
        progress: INITIAL_PROGRESS.into(),
    };
    for restart in 0..3 {
        let owner = format!("replica-{restart}");
        let claim = store.claim_job("j", &owner, lease).await.unwrap().unwrap();
        assert_eq!(claim.attempt, 1, "restart {restart}");
        assert!(store.end_job(&claim, &requeue).await.unwrap());
        // The claim it held cannot write once the job is back in the queue.
        assert!(!store.renew_lease(&claim, lease).await.unwrap());
    }
    let row = store.get_job("j").await.unwrap().unwrap();
    assert_eq!((row.status, row.attempts), (JobStatus::Queued, 0));
    let crashed = store
        .claim_job("j", "replica-x", lease)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(crashed.attempt, 1);
    store.close().await;
}

/// A replica with a stable id crashed mid-job (its lease still has an hour to run); started
/// again under the same id it runs the job at once, while another replica's live lease
/// stays untouched.
async fn a_replica_restarted_under_its_id_takes_its_job_back_at_once(backend: Backend) {
    let db = TestDb::new(backend).await;
    let store = history_only(&db).await;
    let far = now_ms() + 3_600_000;
    for row in [
        leased_job_row("mine", 1, "replica-7", far),
        leased_job_row("theirs", 1, "replica-8", far),
    ] {
        store.insert_job_row(&row).await.unwrap();
    }
    store.close().await;
    let mut config = short_leases_config(&db.url);
    config.job_leases.replica_id = Some("replica-7".into());
    let app = spawn_with(config, Arc::new(TestEngine::released())).await;
    let done = app
        .poll("/train/mine", |j| j["status"] == "succeeded")
        .await;
    assert_eq!(done["attempts"], 2, "{done}");
    let theirs = app.store.get_job("theirs").await.unwrap().unwrap();
    assert_eq!(theirs.status, JobStatus::Running);
    assert_eq!(theirs.lease_expires_at_ms, Some(far));
    app.stop().await;
}

/// Without `--replica-id`, a replica's id is its host's name and listening address: a
/// replica that crashed mid-job and is started again on the same port takes the job back
/// at once, its lease an hour from running out.
async fn a_replica_restarted_on_its_address_takes_its_job_back_at_once(backend: Backend) {
    let db = TestDb::new(backend).await;
    let store = history_only(&db).await;
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|name| name.trim().to_owned())
        .unwrap_or_else(|_| "localhost".to_owned());
    let owner = format!("{host}@127.0.0.1:{port}");
    let far = now_ms() + 3_600_000;
    store
        .insert_job_row(&leased_job_row("crashed", 1, &owner, far))
        .await
        .unwrap();
    store.close().await;
    let mut config = short_leases_config(&db.url);
    config.bind = format!("127.0.0.1:{port}");
    let app = spawn_with(config, Arc::new(TestEngine::released())).await;
    let done = app
        .poll("/train/crashed", |j| j["status"] == "succeeded")
        .await;
    assert_eq!(done["attempts"], 2, "{done}");
    app.stop().await;
}
