//! Training jobs: a bounded set of worker threads (never the solve pool), progress,
//! cancellation, and the activation policy. Jobs live in the store, so they survive
//! restarts and are shared by the replicas on one database: a thread claims a job with a
//! lease that it renews while the job runs ([`crate::service::store`] has the claim
//! rules), and idle threads sweep for queued jobs and for jobs whose lease ran out (their
//! replica is gone).

use super::config::JobLeases;
use super::dto::{Activation, ProgressDto};
use super::engine::{EngineError, Model, PhaseProgress, RouteEngine};
use super::job_spec::TrainJobSpec;
use super::progress::{progress, Count, Meter, Report};
use super::served::{serve_model, ModelSlot, ServedModel};
use super::store::{
    JobClaim, JobEnd, JobStatus, NewModel, Recovery, Store, StoreError, INITIAL_PROGRESS,
};
use super::telemetry::{TRAINING_JOBS_FINISHED, TRAINING_JOBS_RUNNING, TRAINING_PROGRESS};
use super::training::{self, TrainedModel};
use crate::domain::HistoricalRoute;
use crate::learn::ModelParams;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tokio::runtime::Handle;

/// A job interrupted this many times (its replica stopped, or lost its lease) is failed
/// instead of re-queued.
pub const MAX_ATTEMPTS: i64 = 3;
/// Progress is written to the store at most this often within a phase (it is always live
/// in memory, and a new phase is written at once): what other replicas show.
const PERSIST_EVERY: Duration = Duration::from_secs(1);
/// How often a running job reads the store for a cancel requested on another replica.
const CANCEL_POLL: Duration = Duration::from_secs(1);

/// A running job's in-memory state.
#[derive(Debug)]
pub struct LiveJob {
    /// What the engine polls: set by a user's cancel, by shutdown, or by a lost claim.
    stop: Arc<AtomicBool>,
    user_cancelled: AtomicBool,
    /// Set when a write found the claim gone: another replica runs the job now, so this
    /// run stops and writes nothing more (its results would overwrite the newer run's).
    lost: AtomicBool,
    progress: Mutex<ProgressDto>,
}

impl LiveJob {
    /// A user's cancel, from a `DELETE` on this replica or one recorded in the store.
    fn cancel(&self) {
        self.user_cancelled.store(true, Ordering::SeqCst);
        self.stop.store(true, Ordering::SeqCst);
    }

    /// The claim is gone (the lease ran out and another replica took the job over).
    fn lose(&self, claim: &JobClaim) {
        if !self.lost.swap(true, Ordering::SeqCst) {
            tracing::warn!(
                job_id = %claim.job_id,
                attempt = claim.attempt,
                "this replica's lease on the training job ran out and another claim replaced \
                 it: stopping the job here without writing its results"
            );
        }
        self.stop.store(true, Ordering::SeqCst);
    }

    fn is_lost(&self) -> bool {
        self.lost.load(Ordering::SeqCst)
    }
}

type LiveMap = Arc<Mutex<HashMap<String, Arc<LiveJob>>>>;

/// The training threads: how many, and how they share jobs with other replicas.
#[derive(Debug, Clone)]
pub struct Workers {
    pub count: usize,
    pub leases: JobLeases,
    pub speed_m_per_s: f64,
}

#[derive(Clone)]
struct Context {
    store: Store,
    engine: Arc<dyn RouteEngine>,
    model: ModelSlot,
    runtime: Handle,
    live: LiveMap,
    shutting_down: Arc<AtomicBool>,
    speed_m_per_s: f64,
    /// This replica's id, the owner of the leases it takes (`ServiceConfig`'s, or a random
    /// one). Claims are fenced by owner and attempt, so a restarted replica's new claims
    /// never pass for its previous life's.
    replica: Arc<str>,
    leases: JobLeases,
    /// Set at start with a stable replica id (the default one is): the first sweep ends
    /// this id's leases, which can only be a previous life's (this process has claimed
    /// nothing yet, and no other live process has its id).
    reclaim_own: Arc<AtomicBool>,
}

pub struct JobRunner {
    /// Wakes an idle training thread; dropped at shutdown, which ends the idle threads.
    waker: Mutex<Option<SyncSender<()>>>,
    live: LiveMap,
    shutting_down: Arc<AtomicBool>,
    threads: Mutex<Vec<JoinHandle<()>>>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl JobRunner {
    /// Starts the training threads; each looks for work at once (jobs queued, or left by a
    /// replica that is gone), when woken, and every sweep period.
    pub fn start(
        store: Store,
        engine: Arc<dyn RouteEngine>,
        model: ModelSlot,
        workers: Workers,
    ) -> Result<JobRunner, StoreError> {
        let count = workers.count.max(1);
        // Bounded: one pending wake-up per thread is all that can matter.
        let (waker, wakes) = sync_channel::<()>(count);
        let wakes = Arc::new(Mutex::new(wakes));
        let live: LiveMap = Arc::default();
        let shutting_down = Arc::new(AtomicBool::new(false));
        let stable = workers.leases.replica_id.clone();
        let replica: Arc<str> = stable
            .clone()
            .unwrap_or_else(|| uuid::Uuid::new_v4().simple().to_string())
            .into();
        tracing::info!(replica = %replica, "training jobs: this replica's lease owner id");
        let context = Context {
            store,
            engine,
            model,
            runtime: Handle::current(),
            live: live.clone(),
            shutting_down: shutting_down.clone(),
            speed_m_per_s: workers.speed_m_per_s,
            replica,
            leases: workers.leases,
            reclaim_own: Arc::new(AtomicBool::new(stable.is_some())),
        };
        let threads = (0..count)
            .map(|n| spawn_worker(n, &context, &wakes))
            .collect::<Result<Vec<_>, _>>()?;
        for _ in 0..count {
            let _ = waker.try_send(());
        }
        Ok(JobRunner {
            waker: Mutex::new(Some(waker)),
            live,
            shutting_down,
            threads: Mutex::new(threads),
        })
    }

    /// Wakes an idle training thread: a job was queued here. (Idle threads of every
    /// replica find it at their next sweep anyway; this starts it at once.)
    pub fn wake(&self) {
        if let Some(waker) = lock(&self.waker).as_ref() {
            // Full: every thread has a wake-up pending already.
            let _ = waker.try_send(());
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

    /// Stops taking jobs, asks running ones to stop (they go back to the queue, for another
    /// replica or the next start), and waits for the threads up to `grace`.
    pub fn shutdown(&self, grace: Duration) {
        self.shutting_down.store(true, Ordering::SeqCst);
        for job in lock(&self.live).values() {
            job.stop.store(true, Ordering::SeqCst);
        }
        lock(&self.waker).take();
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

fn spawn_worker(
    n: usize,
    context: &Context,
    wakes: &Arc<Mutex<Receiver<()>>>,
) -> Result<JoinHandle<()>, StoreError> {
    let (context, wakes) = (context.clone(), wakes.clone());
    std::thread::Builder::new()
        .name(format!("train-{n}"))
        .spawn(move || work(&context, &wakes))
        .map_err(|err| StoreError::Corrupt {
            what: "training thread".into(),
            detail: err.to_string(),
        })
}

fn work(context: &Context, wakes: &Mutex<Receiver<()>>) {
    loop {
        // Woken or not, once the sweep period is over the thread looks for work.
        let woken = lock(wakes).recv_timeout(context.leases.sweep_every);
        if woken == Err(RecvTimeoutError::Disconnected) || is_shutting_down(context) {
            return;
        }
        while let Some(claim) = next_claim(context) {
            if let Err(err) = run_job(context, &claim) {
                tracing::error!(job_id = %claim.job_id, error = %err, "training job bookkeeping failed");
            }
        }
    }
}

fn is_shutting_down(context: &Context) -> bool {
    context.shutting_down.load(Ordering::SeqCst)
}

/// Recovers the jobs of replicas that are gone, then claims the oldest queued job that no
/// other replica (or thread) claims first. `None` when there is none, when shutting down,
/// or when the store cannot say (the next sweep tries again).
fn next_claim(context: &Context) -> Option<JobClaim> {
    let (store, rt) = (&context.store, &context.runtime);
    if context.reclaim_own.swap(false, Ordering::SeqCst) {
        match rt.block_on(store.end_leases_of(&context.replica)) {
            Ok(0) => {}
            Ok(n) => tracing::info!(
                replica = %context.replica,
                jobs = n,
                "this replica restarted: its previous run's jobs are recovered now"
            ),
            Err(err) => {
                // The leases run out by themselves; recovery then only takes longer.
                tracing::warn!(error = %err, "could not end this replica's previous leases");
            }
        }
    }
    let recovery = rt
        .block_on(store.recover_jobs(MAX_ATTEMPTS))
        .map_err(|err| tracing::warn!(error = %err, "could not look for training jobs"))
        .ok()?;
    log_recovery(&recovery);
    for id in &recovery.queued {
        if is_shutting_down(context) {
            return None;
        }
        let claim = store.claim_job(id, &context.replica, context.leases.lease);
        match rt.block_on(claim) {
            Ok(Some(claim)) => return Some(claim),
            Ok(None) => {} // cancelled, or claimed elsewhere first
            Err(err) => {
                tracing::warn!(job_id = %id, error = %err, "could not claim training job");
                return None;
            }
        }
    }
    None
}

fn log_recovery(recovery: &Recovery) {
    for id in &recovery.requeued {
        tracing::info!(job_id = %id, "recovered training job: its replica's lease ran out");
    }
    for id in &recovery.failed {
        tracing::warn!(job_id = %id, "training job failed: its lease ran out on its last attempt");
    }
}

fn run_job(context: &Context, claim: &JobClaim) -> Result<(), StoreError> {
    let (store, rt, id) = (&context.store, &context.runtime, claim.job_id.as_str());
    let Some(row) = rt.block_on(store.get_job(id))? else {
        return Ok(());
    };
    let live = Arc::new(LiveJob {
        stop: Arc::new(AtomicBool::new(row.cancel_requested)),
        user_cancelled: AtomicBool::new(row.cancel_requested),
        lost: AtomicBool::new(false),
        progress: Mutex::new(progress(LOADING, None, 0, 0, None)),
    });
    lock(&context.live).insert(id.to_owned(), live.clone());
    // Checked after the insert: a shutdown that began meanwhile either sees this job in
    // the map or is seen here, and the job goes straight back to the queue.
    if is_shutting_down(context) {
        live.stop.store(true, Ordering::SeqCst);
    }
    let watch = rt.spawn(watch(
        store.clone(),
        claim.clone(),
        live.clone(),
        context.leases.clone(),
    ));
    metrics::gauge!(TRAINING_JOBS_RUNNING).increment(1.0);
    tracing::info!(job_id = %id, attempt = claim.attempt, "training job started");
    let reporter = Reporter::new(context, claim, &live);
    let outcome = run_training(context, &row.request, &reporter);
    watch.abort();
    lock(&context.live).remove(id);
    metrics::gauge!(TRAINING_JOBS_RUNNING).decrement(1.0);
    let status = match outcome {
        Ok(Finished::Model) => Some(JobStatus::Succeeded),
        Ok(Finished::Lost) => None,
        // Another replica runs the job now: its run writes how the job ends.
        _ if live.is_lost() => None,
        Ok(Finished::Stopped) => stopped(context, &reporter)?,
        Err(reason) => failed(context, &reporter, reason)?,
    };
    if let Some(status) = status {
        metrics::counter!(TRAINING_JOBS_FINISHED, "status" => status.as_str()).increment(1);
    }
    Ok(())
}

/// While a job runs: renews its lease, and sets its cancel flag once the store says a user
/// asked (a `DELETE` may reach any replica, and only this one can stop the job).
async fn watch(store: Store, claim: JobClaim, live: Arc<LiveJob>, leases: JobLeases) {
    let mut cancel_poll = tokio::time::interval(CANCEL_POLL);
    let mut renewal = tokio::time::interval(leases.renew_every);
    renewal.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    renewal.tick().await; // immediate: the claim has just set the lease
    let mut cancelled = false;
    loop {
        tokio::select! {
            _ = cancel_poll.tick(), if !cancelled => {
                cancelled = poll_cancel(&store, &claim.job_id, &live).await;
            }
            _ = renewal.tick() => {
                if !renew(&store, &claim, &live, leases.lease).await {
                    return;
                }
            }
        }
    }
}

/// True once a user asked the job to stop (and the job was told).
async fn poll_cancel(store: &Store, id: &str, live: &LiveJob) -> bool {
    match store.cancel_requested(id).await {
        Ok(true) => {
            live.cancel();
            true
        }
        Ok(false) => false,
        Err(err) => {
            tracing::warn!(job_id = %id, error = %err, "could not read cancel flag");
            false
        }
    }
}

/// Renews the lease; false once the claim is gone. A failed write keeps the job going: if
/// the lease runs out meanwhile, its next write learns that another replica took it over.
async fn renew(store: &Store, claim: &JobClaim, live: &LiveJob, lease: Duration) -> bool {
    match store.renew_lease(claim, lease).await {
        Ok(true) => true,
        Ok(false) => {
            live.lose(claim);
            false
        }
        Err(err) => {
            tracing::warn!(job_id = %claim.job_id, error = %err, "could not renew the job's lease");
            true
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

/// Writes how a job ended; false (the run is lost) when its claim is gone.
fn write_end(context: &Context, reporter: &Reporter<'_>, end: &JobEnd) -> Result<bool, StoreError> {
    let written = context
        .runtime
        .block_on(context.store.end_job(reporter.claim, end))?;
    if !written {
        reporter.live.lose(reporter.claim);
    }
    Ok(written)
}

/// A stopped job is cancelled when a user asked, and re-queued when shutdown stopped it.
/// `None` when the claim turned out to be gone.
fn stopped(context: &Context, reporter: &Reporter<'_>) -> Result<Option<JobStatus>, StoreError> {
    let status = if reporter.live.user_cancelled.load(Ordering::SeqCst) {
        JobStatus::Cancelled
    } else {
        JobStatus::Queued
    };
    if !write_end(context, reporter, &ended(status, None, reporter))? {
        return Ok(None);
    }
    tracing::info!(job_id = %reporter.claim.job_id, status = status.as_str(), "training job stopped");
    Ok(Some(status))
}

fn failed(
    context: &Context,
    reporter: &Reporter<'_>,
    reason: String,
) -> Result<Option<JobStatus>, StoreError> {
    let end = ended(JobStatus::Failed, Some(reason.clone()), reporter);
    if !write_end(context, reporter, &end)? {
        return Ok(None);
    }
    tracing::warn!(job_id = %reporter.claim.job_id, error = %reason, "training job failed");
    Ok(Some(JobStatus::Failed))
}

enum Finished {
    Model,
    Stopped,
    /// The model was not stored: the claim was gone by then.
    Lost,
}

/// The phases the job itself reports (the engine names the training ones).
const LOADING: &str = "loading history";
const EVALUATING: &str = "evaluating holdout";
const STORING: &str = "storing model";
/// A succeeded job's last phase.
const DONE: &str = "done";

/// Runs a claimed job's training from its stored spec to the stored model.
fn run_training(
    context: &Context,
    stored: &str,
    reporter: &Reporter<'_>,
) -> Result<Finished, String> {
    let rt = &context.runtime;
    let stop = &reporter.live.stop;
    reporter.report(None, PhaseProgress::uncounted(LOADING));
    let spec = TrainJobSpec::from_stored(stored)?;
    let history = rt
        .block_on(context.store.load_history(&spec.history_filter()))
        .map_err(|err| err.to_string())?;
    if history.is_empty() {
        return Err("no stored history matches the requested stations and dates".into());
    }
    let params = ModelParams {
        speed_mps: context.speed_m_per_s,
        ..ModelParams::default()
    };
    let report = |p: PhaseProgress| reporter.report(Some(Count::Training), p);
    let trained =
        training::train_from_history(&*context.engine, &spec, params, &history, &report, stop);
    if stop.load(Ordering::SeqCst) {
        return Ok(Finished::Stopped);
    }
    let trained = trained.map_err(|err| err.to_string())?;
    let current = context.model.load_full();
    let scores = holdout_scores(
        context,
        &trained.model,
        current.as_deref(),
        &trained.holdout,
        reporter,
    )?;
    if stop.load(Ordering::SeqCst) {
        return Ok(Finished::Stopped);
    }
    let activate = activation(spec.activate, current.is_some(), scores);
    publish(
        context,
        Trained {
            trained,
            scores,
            activate,
        },
        reporter,
    )
}

/// The holdout scores of the new model and of the active one (`None`: not scored), counted
/// as their own phase: every holdout route the engine scores, for each model.
fn holdout_scores(
    context: &Context,
    new: &Model,
    current: Option<&ServedModel>,
    holdout: &[HistoricalRoute],
    reporter: &Reporter<'_>,
) -> Result<(Option<f64>, Option<f64>), String> {
    if holdout.is_empty() {
        return Ok((None, None));
    }
    let holdout: Vec<&HistoricalRoute> = holdout.iter().collect();
    let models = 1 + u64::from(current.is_some());
    let score = |k: u64, model: &Model| {
        let report = |done: u64, total: u64| {
            let p = PhaseProgress {
                phase: EVALUATING.into(),
                epoch: None,
                done: k * total + done,
                total: models * total,
            };
            reporter.report(Some(Count::Holdout), p);
        };
        context.engine.score(model, &holdout, &report)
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
fn activation(policy: Activation, has_current: bool, scores: (Option<f64>, Option<f64>)) -> bool {
    match policy {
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
    trained: TrainedModel,
    scores: (Option<f64>, Option<f64>),
    activate: bool,
}

/// Stores the model (and the job's success) and serves it when activated, unless the
/// claim is gone by then (another replica's run of the job publishes instead).
fn publish(
    context: &Context,
    trained: Trained,
    reporter: &Reporter<'_>,
) -> Result<Finished, String> {
    let (claim, id) = (reporter.claim, reporter.claim.job_id.as_str());
    reporter.report(None, PhaseProgress::uncounted(STORING));
    let Trained {
        trained: stored,
        scores: (new_score, current_score),
        activate,
    } = trained;
    let (holdout_routes, training_routes) = (stored.holdout.len(), stored.training_routes);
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
        format_version: i64::from(stored.model.format_version),
        job_id: Some(id.to_owned()),
        metadata: stored.metadata.to_string(),
        metrics: metrics.clone(),
        artifact: stored.artifact_json,
    };
    let progress = reporter.final_progress(Some(DONE));
    let finish = context
        .store
        .finish_job_with_model(claim, &new, activate, &metrics, &progress);
    let version = context
        .runtime
        .block_on(finish)
        .map_err(|e| e.to_string())?;
    let Some(version) = version else {
        reporter.live.lose(claim);
        return Ok(Finished::Lost);
    };
    tracing::info!(job_id = %id, version, activate, "training job stored a model");
    if activate {
        serve_model(
            &context.model,
            ServedModel {
                version: Some(version),
                model: stored.model,
            },
        );
    }
    Ok(Finished::Model)
}

/// Turns engine progress into shown progress (see [`Meter`]), a metric, and store writes:
/// at once on a new phase, throttled within one.
struct Reporter<'a> {
    context: &'a Context,
    claim: &'a JobClaim,
    live: &'a LiveJob,
    meter: Mutex<Meter>,
    /// When progress was last written, and in which phase.
    persisted: Mutex<Option<(Instant, String)>>,
}

impl<'a> Reporter<'a> {
    fn new(context: &'a Context, claim: &'a JobClaim, live: &'a LiveJob) -> Self {
        Reporter {
            context,
            claim,
            live,
            meter: Mutex::default(),
            persisted: Mutex::new(None),
        }
    }

    fn report(&self, count: Option<Count>, p: PhaseProgress) {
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
            self.persist(&dto);
        }
    }

    /// Writes progress for other replicas to show; a refused write means the claim is gone.
    fn persist(&self, dto: &ProgressDto) {
        if self.live.is_lost() {
            return;
        }
        let json = serde_json::to_string(dto).unwrap_or_default();
        let write = self.context.store.update_job_progress(self.claim, &json);
        match self.context.runtime.block_on(write) {
            Ok(true) => {}
            Ok(false) => self.live.lose(self.claim),
            Err(err) => {
                tracing::warn!(job_id = %self.claim.job_id, error = %err, "could not persist progress")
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
