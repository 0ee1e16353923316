//! `GET /train/{id}` progress while a job runs: polled every few milliseconds, it names the
//! current phase in order, never shows done above total nor moving back within a count,
//! and shows an ETA only once there is a rate to go by.

use crate::backend_tests;
use crate::helpers::{
    sample_history, spawn_with, test_config, Backend, TestApp, TestDb, TestEngine,
};
use routelore::service::default_engine;
use serde_json::{json, Value};
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

backend_tests!(
    real_training_progress_is_ordered_bounded_and_monotone,
    holdout_evaluation_is_its_own_counted_phase
);

/// Where a phase comes in a job, and which count (0 training, 1 holdout) its figures are of.
fn rank(phase: &str) -> Option<(u8, u8)> {
    let rank = match phase {
        "queued" => (0, 0),
        "loading history" => (1, 0),
        "reading routes" => (2, 0),
        "training" => (3, 0),
        "evaluating holdout" => (5, 1),
        "storing model" => (6, 1),
        "done" => (7, 1),
        _ => {
            let (station, sub) = phase.strip_prefix("training ")?.split_once(": ")?;
            (!station.is_empty() && !sub.is_empty()).then_some((4, 0))?
        }
    };
    Some(rank)
}

/// One poll: the job, and the time since it was posted (at least the time it has run).
struct Snapshot {
    job: Value,
    at: Duration,
}

impl Snapshot {
    fn phase(&self) -> &str {
        self.job["progress"]["phase"].as_str().unwrap()
    }

    fn figure(&self, name: &str) -> u64 {
        self.job["progress"][name].as_u64().unwrap()
    }
}

/// Polls the job posted at `posted` every 10 ms until it ends.
async fn watch(app: &TestApp, id: &str, posted: Instant) -> Vec<Snapshot> {
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut seen = Vec::new();
    loop {
        let job = app.get(&format!("/train/{id}")).await.json();
        let at = posted.elapsed();
        let status = job["status"].as_str().unwrap_or("").to_owned();
        seen.push(Snapshot { job, at });
        if !matches!(status.as_str(), "queued" | "running") {
            return seen;
        }
        assert!(Instant::now() < deadline, "job {id} did not end");
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// The invariants every poll must keep; returns the phases seen, in order, without repeats.
fn check(seen: &[Snapshot]) -> Vec<String> {
    let mut phases: Vec<String> = Vec::new();
    for (k, now) in seen.iter().enumerate() {
        let (job, phase) = (&now.job, now.phase());
        let (done, total) = (now.figure("done"), now.figure("total"));
        let place = rank(phase).unwrap_or_else(|| panic!("unknown phase `{phase}`: {job}"));
        assert!(done <= total, "done above total: {job}");
        if let Some(eta) = job["progress"]["eta_s"].as_f64() {
            assert!(eta >= 0.0, "{job}");
            assert!(
                now.at >= Duration::from_secs(3),
                "an ETA in the first 3 s: {job}"
            );
            assert!(
                done * 100 >= total * 3,
                "an ETA before 3% of the work: {job}"
            );
        }
        if let Some(before) = k.checked_sub(1).map(|b| &seen[b]) {
            let last = rank(before.phase()).unwrap();
            assert!(
                place.0 >= last.0,
                "`{phase}` after `{}`: {job}",
                before.phase()
            );
            if place.1 == last.1 {
                assert!(done >= before.figure("done"), "done went back: {job}");
            }
            if (place.0, last.0) == (4, 4) {
                // Stations are trained one after the other, in code order.
                let station = |p: &str| p.split_once(": ").map(|(s, _)| s.to_owned());
                assert!(station(phase) >= station(before.phase()), "{job}");
            }
        }
        if phases.last().map(String::as_str) != Some(phase) {
            phases.push(phase.to_owned());
        }
    }
    phases
}

/// Once training has run 3.5 s past a poll and done 3% more than it showed then, the
/// observed rate is enough for an ETA: an unfinished training poll must show one.
fn check_eta_appears(training: &[&Snapshot]) {
    let Some(first) = training.first() else {
        return;
    };
    for later in training {
        let (done, total) = (later.figure("done"), later.figure("total"));
        let enough = later.at >= first.at + Duration::from_millis(3500)
            && (done - first.figure("done")) * 100 >= total * 3 + 100
            && done < total;
        if enough {
            assert!(
                later.job["progress"]["eta_s"].is_f64(),
                "no ETA: {}",
                later.job
            );
        }
    }
}

async fn real_training_progress_is_ordered_bounded_and_monotone(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    assert_eq!(
        app.post_json("/history", &sample_history()).await.status,
        200
    );
    // Budget and epochs that make training take seconds: long enough to poll it often.
    let params = json!({"budget": {"iterations": 30000}, "stage2_epochs": 20, "validation": null});
    let body = json!({"params": params, "holdout_fraction": 0.4, "seed": 3});
    let posted = Instant::now();
    let r = app.post_json("/train", &body).await;
    assert_eq!(r.status, 202, "{}", r.text());
    let id = r.json()["job_id"].as_str().unwrap().to_owned();
    let seen = watch(&app, &id, posted).await;
    let phases = check(&seen);
    let end = &seen.last().unwrap().job;
    assert_eq!(end["status"], "succeeded", "{end}");
    assert_eq!(end["progress"]["phase"], "done", "{end}");
    assert_eq!(end["progress"]["eta_s"], Value::Null, "{end}");
    let training: Vec<&Snapshot> = seen
        .iter()
        .filter(|s| rank(s.phase()) == Some((4, 0)))
        .collect();
    let took = seen.last().unwrap().at;
    eprintln!(
        "training polled {} times, job {took:?}: {phases:?}",
        training.len()
    );
    assert!(
        training.len() > 10,
        "training polled {} times: {phases:?}",
        training.len()
    );
    assert!(
        phases.iter().any(|p| p.starts_with("training DBO1: ")),
        "{phases:?}"
    );
    check_eta_appears(&training);
    // The stored row (what other replicas show) agrees with the end.
    let row = app.store.get_job(&id).await.unwrap().unwrap();
    let stored: Value = serde_json::from_str(&row.progress).unwrap();
    assert_eq!(stored, end["progress"]);
    app.stop().await;
}

/// Scoring the holdout is a phase of its own with its own count: every holdout route for
/// the new model, and again for the active one.
async fn holdout_evaluation_is_its_own_counted_phase(backend: Backend) {
    let db = TestDb::new(backend).await;
    let engine = Arc::new(TestEngine::released());
    let app = spawn_with(test_config(&db.url), engine.clone()).await;
    assert_eq!(
        app.post_json("/history", &sample_history()).await.status,
        200
    );
    let body = json!({"activate": "always", "holdout_fraction": 0.4});
    for (job, scored) in [(1, 2), (2, 4)] {
        engine.hold_scoring.store(true, Ordering::SeqCst);
        let r = app.post_json("/train", &body).await;
        let id = r.json()["job_id"].as_str().unwrap().to_owned();
        let path = format!("/train/{id}");
        let held = app
            .poll(&path, |j| j["progress"]["phase"] == "evaluating holdout")
            .await;
        assert_eq!(held["status"], "running", "{held}");
        let p = &held["progress"];
        assert_eq!(
            (p["done"].as_u64(), p["total"].as_u64()),
            (Some(0), Some(scored)),
            "job {job}: {held}"
        );
        // A new phase is written at once (not a second later with the next report: none
        // comes while scoring is held), for the replicas that do not run the station's
        // task.
        let deadline = Instant::now() + Duration::from_secs(2);
        loop {
            let tasks = app.store.list_tasks(&id).await.unwrap();
            if tasks[0].progress.contains("evaluating holdout") {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "not stored: {}",
                tasks[0].progress
            );
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        engine.hold_scoring.store(false, Ordering::SeqCst);
        let seen = watch(&app, &id, Instant::now()).await;
        check(&seen);
        let end = &seen.last().unwrap().job["progress"];
        assert_eq!(
            (
                end["phase"].as_str(),
                end["done"].as_u64(),
                end["total"].as_u64()
            ),
            (Some("done"), Some(scored), Some(scored)),
            "{end}"
        );
    }
    app.stop().await;
}
