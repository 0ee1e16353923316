//! Per-station tasks: a job's stations train on whichever replicas' threads are free, the
//! model assembled from them is the one a single replica trains, a replica killed mid-task
//! loses only that task, cancel stops every task, and a job's model is published exactly
//! once even when its last two tasks end at the same moment.

use crate::backend_tests;
use crate::helpers::{
    postgres_url, short_leases_config, spawn_with, synth_history, Backend, Client, ServerProcess,
    TestApp, TestDb, TestEngine,
};
use routelore::service::default_engine;
use routelore::service::store::{
    JobStatus, NewModel, NewTask, Publication, TaskEnd, TaskEnded, INITIAL_PROGRESS,
};
use routelore::service::Store;
use serde_json::{json, Value};
use std::collections::BTreeSet;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

backend_tests!(
    the_last_two_tasks_ending_at_once_publish_once,
    cancel_stops_every_task
);

/// Three synthetic stations, DSY1 to DSY3.
fn three_stations() -> Value {
    synth_history(3, 15, 11)
}

/// Posts a job and polls it (on `watcher`) to its end; the final job.
async fn run_job(poster: &Client, watcher: &Client, body: &Value) -> Value {
    let r = poster.post_json("/train", body).await;
    assert_eq!(r.status, 202, "{}", r.text());
    let path = format!("/train/{}", r.json()["job_id"].as_str().unwrap());
    watcher
        .poll(&path, |j| {
            !matches!(j["status"].as_str(), Some("queued" | "running"))
        })
        .await
}

fn replicas(job: &Value) -> BTreeSet<String> {
    job["stations"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|s| s["replica"].as_str().map(str::to_owned))
        .collect()
}

async fn artifact(app: &TestApp, job: &Value) -> String {
    let version = job["model_version"].as_i64().unwrap();
    app.store.model_artifact(version).await.unwrap().unwrap()
}

/// Small real training: seconds per station.
fn job_body() -> Value {
    json!({
        "seed": 4,
        "holdout_fraction": 0.2,
        "params": {"budget": {"iterations": 30}},
        "activate": "always",
    })
}

/// Two replicas share a three-station job (each trains at least one station), and the
/// model they publish is byte for byte the one a single replica trains from the same
/// routes, parameters and seed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_replicas_train_the_model_one_replica_trains() {
    if postgres_url().is_none() {
        return;
    }
    let history = three_stations();
    let shared = TestDb::new(Backend::Postgres).await;
    let a = spawn_with(short_leases_config(&shared.url), default_engine()).await;
    let b = spawn_with(short_leases_config(&shared.url), default_engine()).await;
    assert_eq!(a.post_json("/history", &history).await.status, 200);
    let together = run_job(&a, &b, &job_body()).await;
    assert_eq!(together["status"], "succeeded", "{together}");
    let stations = together["stations"].as_array().unwrap();
    let codes: Vec<&str> = stations
        .iter()
        .map(|s| s["code"].as_str().unwrap())
        .collect();
    assert_eq!(codes, ["DSY1", "DSY2", "DSY3"], "{together}");
    assert!(
        stations
            .iter()
            .all(|s| s["status"] == "succeeded" && s["done"] == s["total"]),
        "{together}"
    );
    assert_eq!(
        replicas(&together).len(),
        2,
        "both replicas ran tasks: {together}"
    );
    let shared_model = artifact(&a, &together).await;
    a.stop().await;
    b.stop().await;

    let alone_db = TestDb::new(Backend::Postgres).await;
    let alone = spawn_with(short_leases_config(&alone_db.url), default_engine()).await;
    assert_eq!(alone.post_json("/history", &history).await.status, 200);
    let single = run_job(&alone, &alone, &job_body()).await;
    assert_eq!(single["status"], "succeeded", "{single}");
    assert_eq!(replicas(&single).len(), 1, "{single}");
    let single_model = artifact(&alone, &single).await;
    alone.stop().await;
    let parsed: Value = serde_json::from_str(&single_model).unwrap();
    assert_eq!(parsed["stations"].as_object().unwrap().len(), 3);
    assert!(shared_model == single_model, "the two models differ");
    assert_eq!(
        together["metrics"]["training_routes"],
        single["metrics"]["training_routes"]
    );
}

/// Replica A (`routelore serve` in a process of its own) is killed with SIGKILL while it
/// trains the second of three stations: the first station's result is kept, and replica B
/// trains the other two (the interrupted one from the start, once A's lease runs out).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_replica_killed_mid_task_loses_only_that_task() {
    if postgres_url().is_none() {
        return;
    }
    let db = TestDb::new(Backend::Postgres).await;
    let (lease, sweep) = (Duration::from_millis(1_000), Duration::from_millis(100));
    let flags = [
        "--job-lease-ms",
        "1000",
        "--job-lease-renew-ms",
        "200",
        "--job-sweep-ms",
        "100",
    ];
    let mut a = ServerProcess::start_with(&db.url, &flags);
    assert_eq!(a.post_json("/history", &three_stations()).await.status, 200);
    // A few seconds per station, so that A is surely mid-task when it is killed.
    let body = json!({
        "seed": 4,
        "params": {"budget": {"iterations": 150}, "stage2_epochs": 2},
        "activate": "always",
    });
    let r = a.post_json("/train", &body).await;
    assert_eq!(r.status, 202, "{}", r.text());
    let id = r.json()["job_id"].as_str().unwrap().to_owned();
    let path = format!("/train/{id}");
    let mid = a
        .poll(&path, |j| {
            let s = &j["stations"];
            s[0]["status"] == "succeeded"
                && s[1]["status"] == "running"
                && s[1]["done"].as_u64() > Some(0)
        })
        .await;
    a.kill();
    let killed = Instant::now();
    let a_id = mid["stations"][0]["replica"].as_str().unwrap().to_owned();

    let mut config = short_leases_config(&db.url);
    config.job_leases.replica_id = Some("replica-b".into());
    let b = spawn_with(config, default_engine()).await;
    let done = b
        .poll(&path, |j| {
            !matches!(j["status"].as_str(), Some("queued" | "running"))
        })
        .await;
    let took = killed.elapsed();
    assert_eq!(done["status"], "succeeded", "{done}");
    assert!(done["model_version"].is_i64(), "{done}");
    let s = &done["stations"];
    assert_eq!(
        (s[0]["replica"].as_str(), s[0]["attempts"].as_i64()),
        (Some(a_id.as_str()), Some(1)),
        "{done}"
    );
    assert_eq!(
        (s[1]["replica"].as_str(), s[1]["attempts"].as_i64()),
        (Some("replica-b"), Some(2)),
        "{done}"
    );
    assert_eq!(
        (s[2]["replica"].as_str(), s[2]["attempts"].as_i64()),
        (Some("replica-b"), Some(1)),
        "{done}"
    );
    assert_eq!(done["attempts"], 2, "{done}");
    // Within the lease, a sweep and B's own training of the two stations it ran (plus
    // B's start and the polling).
    let tasks = b.store.list_tasks(&id).await.unwrap();
    let own: i64 = tasks[1..]
        .iter()
        .map(|t| t.finished_at_ms.unwrap() - t.started_at_ms.unwrap())
        .sum();
    let bound = lease + sweep + Duration::from_millis(u64::try_from(own).unwrap() + 1_500);
    assert!(took < bound, "took {took:?}, bound {bound:?}: {done}");
    b.stop().await;
}

/// Cancelling a job stops its tasks on every replica and cancels those not started.
async fn cancel_stops_every_task(backend: Backend) {
    let db = TestDb::new(backend).await;
    // Training runs until cancelled.
    let a = spawn_with(
        short_leases_config(&db.url),
        Arc::new(TestEngine::default()),
    )
    .await;
    let b = spawn_with(
        short_leases_config(&db.url),
        Arc::new(TestEngine::default()),
    )
    .await;
    assert_eq!(a.post_json("/history", &three_stations()).await.status, 200);
    let r = a.post_json("/train", &json!({"activate": "always"})).await;
    let path = format!("/train/{}", r.json()["job_id"].as_str().unwrap());
    let running = |j: &Value| {
        j["stations"]
            .as_array()
            .is_some_and(|s| s.iter().filter(|t| t["status"] == "running").count() == 2)
    };
    let both = b.poll(&path, running).await;
    assert_eq!(replicas(&both).len(), 2, "{both}");
    let c = b.delete(&path).await;
    assert_eq!(c.status, 202, "{}", c.text());
    let cancelled = a.poll(&path, |j| j["status"] == "cancelled").await;
    let statuses: Vec<&str> = cancelled["stations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["status"].as_str().unwrap())
        .collect();
    assert_eq!(statuses, ["cancelled"; 3], "{cancelled}");
    assert_eq!(cancelled["model_version"], Value::Null);
    assert_eq!(cancelled["progress"]["eta_s"], Value::Null);
    assert!(a.store.list_models().await.unwrap().is_empty());
    a.stop().await;
    b.stop().await;
}

/// Two replicas end a job's last two tasks at the same moment, many times over: each time
/// exactly one of them publishes, and exactly one model is stored.
async fn the_last_two_tasks_ending_at_once_publish_once(backend: Backend) {
    let db = TestDb::new(backend).await;
    let (one, two) = (
        Store::connect(&db.url).await.unwrap(),
        Store::connect(&db.url).await.unwrap(),
    );
    let lease = Duration::from_secs(60);
    let built = AtomicUsize::new(0);
    let publish = |job: &routelore::service::store::JobRow,
                   _: &[_],
                   _: Option<routelore::service::store::ActiveArtifact<'_>>| {
        built.fetch_add(1, Ordering::SeqCst);
        Ok(Publication {
            model: NewModel {
                format_version: 1,
                job_id: Some(job.id.clone()),
                metadata: "{}".into(),
                metrics: "{}".into(),
                artifact: "{}".into(),
            },
            activate: true,
            metrics: "{}".into(),
            progress: INITIAL_PROGRESS.into(),
        })
    };
    let end = TaskEnd {
        status: JobStatus::Succeeded,
        result: Some("{}".into()),
        error: None,
        progress: "{}".into(),
    };
    const JOBS: usize = 12;
    for n in 0..JOBS {
        let id = format!("job-{n}");
        one.create_job(&id, "{}", None).await.unwrap();
        let claim = one.claim_job(&id, "planner", lease).await.unwrap().unwrap();
        let tasks = ["S1", "S2"].map(|code| NewTask {
            station_code: code.into(),
            planned_calls: 1,
        });
        assert!(one.plan_job(&claim, "{}", &tasks, "{}").await.unwrap());
        let first = one
            .claim_task(&id, "S1", "replica-1", lease)
            .await
            .unwrap()
            .unwrap();
        let second = two
            .claim_task(&id, "S2", "replica-2", lease)
            .await
            .unwrap()
            .unwrap();
        let (a, b) = tokio::join!(
            one.end_task(&first, &end, &publish),
            two.end_task(&second, &end, &publish)
        );
        let published: Vec<TaskEnded> = [a.unwrap(), b.unwrap()]
            .into_iter()
            .filter(|e| matches!(e, TaskEnded::Ended { job: Some(_) }))
            .collect();
        assert_eq!(published.len(), 1, "job {n}: {published:?}");
        let job = one.get_job(&id).await.unwrap().unwrap();
        assert_eq!(job.status, JobStatus::Succeeded, "job {n}");
    }
    assert_eq!(built.load(Ordering::SeqCst), JOBS);
    assert_eq!(one.list_models().await.unwrap().len(), JOBS);
    one.close().await;
    two.close().await;
}
