//! Training jobs: a bounded set of worker threads (never the solve pool), progress,
//! cancellation, and the activation policy. Jobs live in the store, so they survive
//! restarts: [`JobRunner::start`] re-queues what a dead process left running.

use super::dto::{Activation, ProgressDto, TrainRequest, DEFAULT_HOLDOUT};
use super::engine::{
    parse_model, EngineError, Model, RouteEngine, TrainProgress, TrainSpec, TrainedModel,
};
use super::progress::{progress, Count, Meter, Report};
use super::state::{serve_model, ModelSlot, ServedModel};
use super::store::{
    HistoryFilter, HistoryRecord, JobEnd, JobStatus, NewModel, Store, StoreError, INITIAL_PROGRESS,
};
use super::telemetry::{TRAINING_JOBS_FINISHED, TRAINING_JOBS_RUNNING, TRAINING_PROGRESS};
use rand::seq::SliceRandom;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tokio::runtime::Handle;

/// A job interrupted by this many restarts is failed instead of re-queued.
pub const MAX_ATTEMPTS: i64 = 3;
/// Progress is written to the store at most this often within a phase (it is always live
/// in memory, and a new phase is written at once): what other replicas show.
const PERSIST_EVERY: Duration = Duration::from_secs(1);
/// How often a running job reads the store for a cancel requested on another replica.
const CANCEL_POLL: Duration = Duration::from_secs(1);

/// A running job's in-memory state.
#[derive(Debug)]
pub struct LiveJob {
    /// What the engine polls: set by a user's cancel or by shutdown.
    stop: Arc<AtomicBool>,
    user_cancelled: AtomicBool,
    progress: Mutex<ProgressDto>,
}

impl LiveJob {
    /// A user's cancel, from a `DELETE` on this replica or one recorded in the store.
    fn cancel(&self) {
        self.user_cancelled.store(true, Ordering::SeqCst);
        self.stop.store(true, Ordering::SeqCst);
    }
}

type LiveMap = Arc<Mutex<HashMap<String, Arc<LiveJob>>>>;

#[derive(Clone)]
struct Context {
    store: Store,
    engine: Arc<dyn RouteEngine>,
    model: ModelSlot,
    runtime: Handle,
    live: LiveMap,
    shutting_down: Arc<AtomicBool>,
    speed_m_per_s: f64,
}

pub struct JobRunner {
    sender: Mutex<Option<Sender<String>>>,
    live: LiveMap,
    shutting_down: Arc<AtomicBool>,
    threads: Mutex<Vec<JoinHandle<()>>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl JobRunner {
    /// Recovers interrupted jobs, then starts `workers` threads working the queue.
    pub async fn start(
        store: Store,
        engine: Arc<dyn RouteEngine>,
        model: ModelSlot,
        workers: usize,
        speed_m_per_s: f64,
    ) -> Result<JobRunner, StoreError> {
        let queued = store.recover_jobs(MAX_ATTEMPTS).await?;
        let (sender, receiver) = channel::<String>();
        let receiver = Arc::new(Mutex::new(receiver));
        let live: LiveMap = Arc::default();
        let shutting_down = Arc::new(AtomicBool::new(false));
        let context = Context {
            store,
            engine,
            model,
            runtime: Handle::current(),
            live: live.clone(),
            shutting_down: shutting_down.clone(),
            speed_m_per_s,
        };
        let mut threads = Vec::new();
        for n in 0..workers.max(1) {
            let (context, receiver) = (context.clone(), receiver.clone());
            let thread = std::thread::Builder::new()
                .name(format!("train-{n}"))
                .spawn(move || work(&context, &receiver))
                .map_err(|err| StoreError::Corrupt {
                    what: "training thread".into(),
                    detail: err.to_string(),
                })?;
            threads.push(thread);
        }
        for id in queued {
            tracing::info!(job_id = %id, "re-queued training job at startup");
            let _ = sender.send(id);
        }
        Ok(JobRunner {
            sender: Mutex::new(Some(sender)),
            live,
            shutting_down,
            threads: Mutex::new(threads),
        })
    }

    /// Queues a job that is already `queued` in the store.
    pub fn enqueue(&self, id: &str) {
        if let Some(sender) = lock(&self.sender).as_ref() {
            let _ = sender.send(id.to_owned());
        }
    }

    /// The in-memory progress of a running job.
    pub fn live_progress(&self, id: &str) -> Option<ProgressDto> {
        let live = lock(&self.live).get(id).cloned()?;
        let progress = lock(&live.progress).clone();
        Some(progress)
    }

    /// Tells a running job to stop; false when it is not running here.
    pub fn cancel(&self, id: &str) -> bool {
        match lock(&self.live).get(id) {
            Some(job) => {
                job.cancel();
                true
            }
            None => false,
        }
    }

    /// Stops taking jobs, asks running ones to stop (they go back to the queue for the
    /// next start), and waits for the threads up to `grace`.
    pub fn shutdown(&self, grace: Duration) {
        self.shutting_down.store(true, Ordering::SeqCst);
        for job in lock(&self.live).values() {
            job.stop.store(true, Ordering::SeqCst);
        }
        lock(&self.sender).take();
        let deadline = Instant::now() + grace;
        let threads = std::mem::take(&mut *lock(&self.threads));
        for thread in threads {
            while !thread.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
            if thread.is_finished() {
                let _ = thread.join();
            }
        }
    }
}

fn work(context: &Context, receiver: &Mutex<Receiver<String>>) {
    loop {
        let next = lock(receiver).recv();
        let Ok(id) = next else { return };
        if context.shutting_down.load(Ordering::SeqCst) {
            return;
        }
        if let Err(err) = run_job(context, &id) {
            tracing::error!(job_id = %id, error = %err, "training job bookkeeping failed");
        }
    }
}

fn run_job(context: &Context, id: &str) -> Result<(), StoreError> {
    let store = &context.store;
    let rt = &context.runtime;
    if !rt.block_on(store.start_job(id))? {
        return Ok(()); // cancelled while queued, or already taken
    }
    let Some(row) = rt.block_on(store.get_job(id))? else {
        return Ok(());
    };
    let live = Arc::new(LiveJob {
        stop: Arc::new(AtomicBool::new(row.cancel_requested)),
        user_cancelled: AtomicBool::new(row.cancel_requested),
        progress: Mutex::new(progress(LOADING, None, 0, 0, None)),
    });
    lock(&context.live).insert(id.to_owned(), live.clone());
    let watch = rt.spawn(watch_cancel(store.clone(), id.to_owned(), live.clone()));
    metrics::gauge!(TRAINING_JOBS_RUNNING).increment(1.0);
    tracing::info!(job_id = %id, attempt = row.attempts, "training job started");
    let reporter = Reporter::new(context, id, &live);
    let outcome = train(context, id, &row.request, &reporter);
    watch.abort();
    lock(&context.live).remove(id);
    metrics::gauge!(TRAINING_JOBS_RUNNING).decrement(1.0);
    let status = match outcome {
        Ok(Finished::Model) => JobStatus::Succeeded,
        Ok(Finished::Stopped) => stopped(context, id, &reporter)?,
        Err(reason) => {
            let end = ended(JobStatus::Failed, Some(reason.clone()), &reporter);
            rt.block_on(store.end_job(id, &end))?;
            tracing::warn!(job_id = %id, error = %reason, "training job failed");
            JobStatus::Failed
        }
    };
    metrics::counter!(TRAINING_JOBS_FINISHED, "status" => status.as_str()).increment(1);
    Ok(())
}

/// Sets the job's cancel flag once the store says a user asked: a `DELETE` may reach any
/// replica, and only this one can stop the job.
async fn watch_cancel(store: Store, id: String, live: Arc<LiveJob>) {
    let mut ticks = tokio::time::interval(CANCEL_POLL);
    loop {
        ticks.tick().await;
        match store.cancel_requested(&id).await {
            Ok(true) => {
                live.cancel();
                return;
            }
            Ok(false) => {}
            Err(err) => tracing::warn!(job_id = %id, error = %err, "could not read cancel flag"),
        }
    }
}

/// The end of a job without a model: a re-queued job shows `queued` again, one that stopped
/// shows where it was (without an ETA).
fn ended(status: JobStatus, error: Option<String>, reporter: &Reporter<'_>) -> JobEnd {
    let progress = match status {
        JobStatus::Queued => INITIAL_PROGRESS.to_owned(),
        _ => reporter.final_progress(None),
    };
    JobEnd {
        status,
        error,
        metrics: None,
        progress,
    }
}

/// A stopped job is cancelled when a user asked, and re-queued when shutdown stopped it.
fn stopped(context: &Context, id: &str, reporter: &Reporter<'_>) -> Result<JobStatus, StoreError> {
    let status = if reporter.live.user_cancelled.load(Ordering::SeqCst) {
        JobStatus::Cancelled
    } else {
        JobStatus::Queued
    };
    let end = ended(status, None, reporter);
    context.runtime.block_on(context.store.end_job(id, &end))?;
    tracing::info!(job_id = %id, status = status.as_str(), "training job stopped");
    Ok(status)
}

enum Finished {
    Model,
    Stopped,
}

/// The phases the job itself reports (the engine names the training ones).
const LOADING: &str = "loading history";
const EVALUATING: &str = "evaluating holdout";
const STORING: &str = "storing model";
/// A succeeded job's last phase.
const DONE: &str = "done";

fn train(
    context: &Context,
    id: &str,
    request: &str,
    reporter: &Reporter<'_>,
) -> Result<Finished, String> {
    let rt = &context.runtime;
    let stop = &reporter.live.stop;
    reporter.report(None, TrainProgress::uncounted(LOADING));
    let request: TrainRequest = serde_json::from_str(request)
        .map_err(|err| format!("stored request is unreadable: {err}"))?;
    let filter = HistoryFilter {
        stations: request.stations.clone(),
        from_date: request.from_date.clone(),
        to_date: request.to_date.clone(),
    };
    let history = rt
        .block_on(context.store.load_history(&filter))
        .map_err(|err| err.to_string())?;
    if history.is_empty() {
        return Err("no stored history matches the requested stations and dates".into());
    }
    let seed = request.seed.unwrap_or(0);
    let (training, holdout) = split(
        history,
        request.holdout_fraction.unwrap_or(DEFAULT_HOLDOUT),
        seed,
    );
    let spec = TrainSpec {
        params: request
            .params
            .clone()
            .unwrap_or_else(|| serde_json::json!({})),
        seed,
        speed_m_per_s: context.speed_m_per_s,
    };
    let report = |p: TrainProgress| reporter.report(Some(Count::Training), p);
    let trained = context.engine.train(&training, &spec, &report, stop);
    if stop.load(Ordering::SeqCst) {
        return Ok(Finished::Stopped);
    }
    let trained = trained.map_err(|err| err.to_string())?;
    let model = parse_model(&trained.artifact_json).map_err(|e| format!("trained model: {e}"))?;
    let current = context.model.load_full();
    let scores = holdout_scores(context, &model, current.as_deref(), &holdout, reporter)?;
    if stop.load(Ordering::SeqCst) {
        return Ok(Finished::Stopped);
    }
    let activate = activation(&request, current.is_some(), scores);
    let trained = Trained {
        model,
        stored: trained,
        scores,
        activate,
    };
    publish(
        context,
        id,
        trained,
        holdout.len(),
        training.len(),
        reporter,
    )?;
    Ok(Finished::Model)
}

/// The holdout scores of the new model and of the active one (`None`: not scored), counted
/// as their own phase: every holdout route the engine scores, for each model.
fn holdout_scores(
    context: &Context,
    new: &Model,
    current: Option<&ServedModel>,
    holdout: &[HistoryRecord],
    reporter: &Reporter<'_>,
) -> Result<(Option<f64>, Option<f64>), String> {
    if holdout.is_empty() {
        return Ok((None, None));
    }
    let models = 1 + u64::from(current.is_some());
    let score = |k: u64, model: &Model| {
        let report = |done: u64, total: u64| {
            let p = TrainProgress {
                phase: EVALUATING.into(),
                epoch: None,
                done: k * total + done,
                total: models * total,
            };
            reporter.report(Some(Count::Holdout), p);
        };
        context.engine.score(model, holdout, &report)
    };
    // A holdout without travel times cannot be scored: no score, not a failed job.
    let new_score = match score(0, new) {
        Err(EngineError::BadInput(_)) => None,
        Ok(score) => Some(score),
        Err(e) => return Err(format!("scoring the new model: {e}")),
    };
    let current_score = current.and_then(|served| score(1, &served.model).ok());
    Ok((new_score, current_score))
}

/// The activation policy, given the new and the active model's holdout scores.
fn activation(
    request: &TrainRequest,
    has_current: bool,
    scores: (Option<f64>, Option<f64>),
) -> bool {
    match request.activate.unwrap_or_default() {
        Activation::Always => true,
        Activation::Never => false,
        Activation::IfBetter => match scores {
            (new_score, None) => !has_current || new_score.is_some(),
            (Some(new), Some(old)) => new < old,
            (None, Some(_)) => false,
        },
    }
}

/// A trained and evaluated model, with the activation decided.
struct Trained {
    model: Model,
    stored: TrainedModel,
    scores: (Option<f64>, Option<f64>),
    activate: bool,
}

/// Stores the model (and the job's success) and serves it when activated.
fn publish(
    context: &Context,
    id: &str,
    trained: Trained,
    holdout_routes: usize,
    training_routes: usize,
    reporter: &Reporter<'_>,
) -> Result<(), String> {
    reporter.report(None, TrainProgress::uncounted(STORING));
    let Trained {
        model,
        stored,
        scores: (new_score, current_score),
        activate,
    } = trained;
    let metrics = serde_json::json!({
        "training_routes": training_routes,
        "holdout_routes": holdout_routes,
        "holdout_score": new_score,
        "active_model_holdout_score": current_score,
        "activated": activate,
        "training": stored.metrics,
    });
    let metrics = metrics.to_string();
    let new = NewModel {
        format_version: stored.format_version,
        job_id: Some(id.to_owned()),
        metadata: stored.metadata.to_string(),
        metrics: metrics.clone(),
        artifact: stored.artifact_json,
    };
    let progress = reporter.final_progress(Some(DONE));
    let finish = context
        .store
        .finish_job_with_model(id, &new, activate, &metrics, &progress);
    let version = context
        .runtime
        .block_on(finish)
        .map_err(|e| e.to_string())?;
    tracing::info!(job_id = %id, version, activate, "training job stored a model");
    if activate {
        serve_model(
            &context.model,
            ServedModel {
                version: Some(version),
                model,
            },
        );
    }
    Ok(())
}

/// A seeded, reproducible train/holdout split; the holdout is empty below two routes.
fn split(
    mut routes: Vec<HistoryRecord>,
    fraction: f64,
    seed: u64,
) -> (Vec<HistoryRecord>, Vec<HistoryRecord>) {
    routes.sort_by(|a, b| a.route_id.cmp(&b.route_id));
    routes.shuffle(&mut crate::rng::seeded(seed));
    let wanted = (routes.len() as f64 * fraction).round() as usize;
    let holdout_len = wanted.min(routes.len().saturating_sub(1));
    let holdout = routes.split_off(routes.len() - holdout_len);
    (routes, holdout)
}

/// Turns engine progress into shown progress (see [`Meter`]), a metric, and store writes:
/// at once on a new phase, throttled within one.
struct Reporter<'a> {
    context: &'a Context,
    id: &'a str,
    live: &'a LiveJob,
    meter: Mutex<Meter>,
    /// When progress was last written, and in which phase.
    persisted: Mutex<Option<(Instant, String)>>,
}

impl<'a> Reporter<'a> {
    fn new(context: &'a Context, id: &'a str, live: &'a LiveJob) -> Self {
        Reporter {
            context,
            id,
            live,
            meter: Mutex::default(),
            persisted: Mutex::new(None),
        }
    }

    fn report(&self, count: Option<Count>, p: TrainProgress) {
        let report = Report {
            phase: &p.phase,
            epoch: p.epoch,
            count,
            done: p.done,
            total: p.total,
        };
        let dto = lock(&self.meter).show(&report, Instant::now());
        if dto.total > 0 {
            metrics::gauge!(TRAINING_PROGRESS).set(dto.done as f64 / dto.total as f64);
        }
        *lock(&self.live.progress) = dto.clone();
        if self.persist_due(&dto.phase) {
            let json = serde_json::to_string(&dto).unwrap_or_default();
            let write = self.context.store.update_job_progress(self.id, &json);
            if let Err(err) = self.context.runtime.block_on(write) {
                tracing::warn!(job_id = %self.id, error = %err, "could not persist progress");
            }
        }
    }

    fn persist_due(&self, phase: &str) -> bool {
        let mut last = lock(&self.persisted);
        let due = last
            .as_ref()
            .is_none_or(|(at, written)| written != phase || at.elapsed() >= PERSIST_EVERY);
        if due {
            *last = Some((Instant::now(), phase.to_owned()));
        }
        due
    }

    /// The progress a job ends with, as JSON: where it was, in `phase` when given, no ETA.
    fn final_progress(&self, phase: Option<&str>) -> String {
        let mut last = lock(&self.live.progress).clone();
        if let Some(phase) = phase {
            last.phase = phase.to_owned();
        }
        last.epoch = None;
        last.eta_s = None;
        serde_json::to_string(&last).unwrap_or_else(|_| INITIAL_PROGRESS.to_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(id: &str) -> HistoryRecord {
        HistoryRecord {
            route_id: id.into(),
            station_code: "D".into(),
            date: None,
            label: None,
            stop_count: 1,
            has_travel_times: false,
            content: "{}".into(),
        }
    }

    #[test]
    fn split_is_reproducible_and_keeps_a_training_route() {
        let routes: Vec<_> = (0..10).map(|i| record(&format!("R{i}"))).collect();
        let (a_train, a_hold) = split(routes.clone(), 0.2, 5);
        let (b_train, b_hold) = split(routes.into_iter().rev().collect(), 0.2, 5);
        assert_eq!(a_hold, b_hold);
        assert_eq!(a_train, b_train);
        assert_eq!(a_hold.len(), 2);
        let (train, hold) = split(vec![record("only")], 0.5, 1);
        assert_eq!((train.len(), hold.len()), (1, 0));
    }
}
