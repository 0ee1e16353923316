//! Training jobs: a bounded set of worker threads (never the solve pool), progress,
//! cancellation, and the activation policy. Jobs live in the store, so they survive
//! restarts and are shared by the replicas on one database.
//!
//! A job is worked on in two kinds of pieces, both claimed with a lease that the claiming
//! thread renews ([`crate::service::store`] has the claim rules): first its planning (one
//! thread reads the job's history and turns each station into a task, [`plan`]), then one
//! task per station, which any idle thread of any replica claims ([`task`]); the thread
//! that ends the last task publishes the model in the same transaction ([`publish`]).
//! Idle threads sweep for queued work and for work whose lease ran out (its replica is
//! gone); a notification of new tasks (PostgreSQL) wakes them at once.

use super::progress::progress;
use super::task_progress::TaskProgress;
use crate::service::config::JobLeases;
use crate::service::dto::ProgressDto;
use crate::service::engine::RouteEngine;
use crate::service::model_sync::ModelSync;
use crate::service::store::{JobClaim, Store, StoreError, TaskClaim};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tokio::runtime::Handle;

/// A job's planning, or a station's task, interrupted this many times (its replica
/// stopped, or lost its lease) fails (and its job with it) instead of being re-queued.
pub const MAX_ATTEMPTS: i64 = 3;
/// Progress is written to the store at most this often within a phase (it is always live
/// in memory, and a new phase is written at once): what other replicas show.
const PERSIST_EVERY: Duration = Duration::from_secs(1);
/// How often running work reads the store for a cancel requested on another replica.
const CANCEL_POLL: Duration = Duration::from_secs(1);

/// Running work's in-memory state: a job being planned, or one station's task.
#[derive(Debug)]
pub struct LiveWork {
    /// What the engine polls: set by a user's cancel, by shutdown, or by a lost claim.
    pub(super) stop: Arc<AtomicBool>,
    user_cancelled: AtomicBool,
    /// Set when a write found the claim gone: another replica runs the work now, so this
    /// run stops and writes nothing more (its results would overwrite the newer run's).
    lost: AtomicBool,
    /// Planning: the job's progress.
    pub(super) progress: Mutex<ProgressDto>,
    /// A task: its progress.
    pub(super) task: Mutex<TaskProgress>,
}

impl LiveWork {
    fn new(cancelled: bool) -> LiveWork {
        LiveWork {
            stop: Arc::new(AtomicBool::new(cancelled)),
            user_cancelled: AtomicBool::new(cancelled),
            lost: AtomicBool::new(false),
            progress: Mutex::new(progress("loading history", None, 0, 0, None)),
            task: Mutex::default(),
        }
    }

    /// A user's cancel (on this replica or recorded in the store), or the job has ended.
    fn cancel(&self) {
        self.user_cancelled.store(true, Ordering::SeqCst);
        self.stop.store(true, Ordering::SeqCst);
    }

    /// The claim is gone (the lease ran out and another replica took the work over).
    pub(super) fn lose(&self, what: &str) {
        if !self.lost.swap(true, Ordering::SeqCst) {
            tracing::warn!(
                work = what,
                "this replica's lease ran out and another claim replaced it: stopping here \
                 without writing the results"
            );
        }
        self.stop.store(true, Ordering::SeqCst);
    }

    pub(super) fn is_lost(&self) -> bool {
        self.lost.load(Ordering::SeqCst)
    }

    pub(super) fn is_user_cancelled(&self) -> bool {
        self.user_cancelled.load(Ordering::SeqCst)
    }
}

/// Keyed by job id (planning) or [`task_key`].
type LiveMap = Arc<Mutex<HashMap<String, Arc<LiveWork>>>>;

/// A job's in-memory progress on this replica, as [`JobRunner::live_snapshot`] took it.
#[derive(Debug, Clone, Default)]
pub struct LiveSnapshot {
    /// Its planning's, when this replica plans it.
    pub progress: Option<ProgressDto>,
    /// Its tasks running here, by station code.
    pub tasks: HashMap<String, TaskProgress>,
}

pub(super) fn task_key(job_id: &str, station: &str) -> String {
    format!("{job_id}/{station}")
}

/// The station of a [`task_key`] of job `job_id`; `None` for any other key.
fn task_station<'k>(key: &'k str, job_id: &str) -> Option<&'k str> {
    key.strip_prefix(job_id)?.strip_prefix('/')
}

/// The training threads: how many, and how they share jobs with other replicas.
#[derive(Debug, Clone)]
pub struct Workers {
    pub count: usize,
    pub leases: JobLeases,
    pub speed_m_per_s: f64,
}

/// Wakes idle training threads. Dropped senders (shutdown) end the idle threads.
#[derive(Clone)]
pub struct Waker {
    sender: Arc<Mutex<Option<SyncSender<()>>>>,
    threads: usize,
}

impl Waker {
    /// One idle thread: a job was queued here.
    pub fn wake(&self) {
        if let Some(sender) = lock(&self.sender).as_ref() {
            // Full: every thread has a wake-up pending already.
            let _ = sender.try_send(());
        }
    }

    /// Every idle thread: tasks are ready.
    pub fn wake_all(&self) {
        for _ in 0..self.threads {
            self.wake();
        }
    }
}

#[derive(Clone)]
pub(super) struct Context {
    pub(super) store: Store,
    pub(super) engine: Arc<dyn RouteEngine>,
    pub(super) sync: Arc<ModelSync>,
    pub(super) runtime: Handle,
    pub(super) live: LiveMap,
    pub(super) shutting_down: Arc<AtomicBool>,
    pub(super) speed_m_per_s: f64,
    /// This replica's id, the owner of the leases it takes (`ServiceConfig`'s, or a random
    /// one). Claims are fenced by owner and attempt, so a restarted replica's new claims
    /// never pass for its previous life's.
    pub(super) replica: Arc<str>,
    pub(super) leases: JobLeases,
    /// Set at start with a stable replica id (the default one is): the first sweep ends
    /// this id's leases, which can only be a previous life's (this process has claimed
    /// nothing yet, and no other live process has its id).
    pub(super) reclaim_own: Arc<AtomicBool>,
    pub(super) waker: Waker,
}

pub struct JobRunner {
    waker: Waker,
    live: LiveMap,
    shutting_down: Arc<AtomicBool>,
    threads: Mutex<Vec<JoinHandle<()>>>,
    replica: Arc<str>,
}

pub(super) fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl JobRunner {
    /// Starts the training threads; each looks for work at once (jobs and tasks queued, or
    /// left by a replica that is gone), when woken, and every sweep period.
    pub fn start(
        store: Store,
        engine: Arc<dyn RouteEngine>,
        sync: Arc<ModelSync>,
        workers: Workers,
    ) -> Result<JobRunner, StoreError> {
        let count = workers.count.max(1);
        // Bounded: one pending wake-up per thread is all that can matter.
        let (sender, wakes) = sync_channel::<()>(count);
        let waker = Waker {
            sender: Arc::new(Mutex::new(Some(sender))),
            threads: count,
        };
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
            sync,
            runtime: Handle::current(),
            live: live.clone(),
            shutting_down: shutting_down.clone(),
            speed_m_per_s: workers.speed_m_per_s,
            replica: replica.clone(),
            leases: workers.leases,
            reclaim_own: Arc::new(AtomicBool::new(stable.is_some())),
            waker: waker.clone(),
        };
        let threads = (0..count)
            .map(|n| spawn_worker(n, &context, &wakes))
            .collect::<Result<Vec<_>, _>>()?;
        waker.wake_all();
        Ok(JobRunner {
            waker,
            live,
            shutting_down,
            threads: Mutex::new(threads),
            replica,
        })
    }

    /// Wakes an idle training thread: a job was queued here. (Idle threads of every
    /// replica find it at their next sweep anyway; this starts it at once.)
    pub fn wake(&self) {
        self.waker.wake();
    }

    /// What wakes this replica's idle threads (a notification of tasks calls it).
    pub fn waker(&self) -> Waker {
        self.waker.clone()
    }

    /// This replica's lease owner id (what a task's `replica` shows).
    pub fn replica(&self) -> &str {
        &self.replica
    }

    /// What this replica holds in memory of a job: its planning's progress and its tasks'
    /// running here. Taken *before* the job's rows are read: a task that ends in between
    /// has its final progress in its row by then (the live entry goes only after the end
    /// is stored), while a snapshot taken after the read could miss both and leave the
    /// row's older, throttled progress to be shown.
    pub fn live_snapshot(&self, id: &str) -> LiveSnapshot {
        let live = lock(&self.live);
        let progress = live.get(id).map(|work| lock(&work.progress).clone());
        let tasks = live
            .iter()
            .filter_map(|(key, work)| {
                let station = task_station(key, id)?;
                Some((station.to_owned(), lock(&work.task).clone()))
            })
            .collect();
        LiveSnapshot { progress, tasks }
    }

    /// Tells a job's planning and tasks running here to stop; false when none runs here.
    pub fn cancel(&self, id: &str) -> bool {
        let live = lock(&self.live);
        let mut found = false;
        for (key, work) in live.iter() {
            if key == id || task_station(key, id).is_some() {
                work.cancel();
                found = true;
            }
        }
        found
    }

    /// Stops taking work, asks running work to stop (it goes back to the queue, for
    /// another replica or the next start), and waits for the threads up to `grace`.
    pub fn shutdown(&self, grace: Duration) {
        self.shutting_down.store(true, Ordering::SeqCst);
        for work in lock(&self.live).values() {
            work.stop.store(true, Ordering::SeqCst);
        }
        lock(&self.waker.sender).take();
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

/// A claimed piece of work.
enum Work {
    Plan(JobClaim),
    Task(TaskClaim),
}

fn work(context: &Context, wakes: &Mutex<Receiver<()>>) {
    loop {
        // Woken or not, once the sweep period is over the thread looks for work.
        let woken = lock(wakes).recv_timeout(context.leases.sweep_every);
        if woken == Err(RecvTimeoutError::Disconnected) || is_shutting_down(context) {
            return;
        }
        while let Some(work) = next_work(context) {
            let done = match &work {
                Work::Plan(claim) => super::plan::run(context, claim),
                Work::Task(claim) => super::task::run(context, claim),
            };
            if let Err(err) = done {
                tracing::error!(error = %err, "training job bookkeeping failed");
            }
        }
    }
}

fn is_shutting_down(context: &Context) -> bool {
    context.shutting_down.load(Ordering::SeqCst)
}

/// Registers claimed work (a job to plan or a station's task) under `key`: its live flags,
/// stopped at once when a shutdown has begun, and the watch that renews its lease; the
/// running gauge counts it. The caller aborts the watch and decrements the gauge when
/// the work ends, and removes the live entry when its end is stored.
pub(super) fn start_work(
    context: &Context,
    key: &str,
    cancel_requested: bool,
    lease: Lease,
) -> (Arc<LiveWork>, tokio::task::JoinHandle<()>) {
    let live = Arc::new(LiveWork::new(cancel_requested));
    lock(&context.live).insert(key.to_owned(), live.clone());
    // Checked after the insert: a shutdown that began meanwhile either sees this work in
    // the map or is seen here, and the work goes straight back to the queue.
    if is_shutting_down(context) {
        live.stop.store(true, Ordering::SeqCst);
    }
    let watch = context.runtime.spawn(watch(
        context.store.clone(),
        lease,
        live.clone(),
        context.leases.clone(),
    ));
    metrics::gauge!(crate::service::telemetry::TRAINING_JOBS_RUNNING).increment(1.0);
    (live, watch)
}

/// Recovers the work of replicas that are gone, then claims the first queued task of the
/// oldest job, else the oldest queued job to plan, that no other replica (or thread)
/// claims first. `None` when there is none, when shutting down, or when the store cannot
/// say (the next sweep tries again).
fn next_work(context: &Context) -> Option<Work> {
    let (store, rt) = (&context.store, &context.runtime);
    if context.reclaim_own.swap(false, Ordering::SeqCst) {
        match rt.block_on(store.end_leases_of(&context.replica)) {
            Ok(0) => {}
            Ok(n) => tracing::info!(
                replica = %context.replica,
                leases = n,
                "this replica restarted: its previous run's jobs and tasks are recovered now"
            ),
            Err(err) => {
                // The leases run out by themselves; recovery then only takes longer.
                tracing::warn!(error = %err, "could not end this replica's previous leases");
            }
        }
    }
    let looked = |err: StoreError| tracing::warn!(error = %err, "could not look for training work");
    let jobs = rt
        .block_on(store.recover_jobs(MAX_ATTEMPTS))
        .map_err(looked)
        .ok()?;
    for id in &jobs.requeued {
        tracing::info!(job_id = %id, "recovered training job: its replica's lease ran out");
    }
    for id in &jobs.failed {
        tracing::warn!(job_id = %id, "training job failed: its lease ran out on its last attempt");
    }
    let tasks = rt
        .block_on(store.recover_tasks(MAX_ATTEMPTS))
        .map_err(looked)
        .ok()?;
    for (id, station) in &tasks.requeued {
        tracing::info!(job_id = %id, station = %station, "recovered training task: its replica's lease ran out");
    }
    for (id, station) in &tasks.failed {
        tracing::warn!(job_id = %id, station = %station, "training job failed: a task's lease ran out on its last attempt");
    }
    let lease = context.leases.lease;
    for (id, station) in &tasks.queued {
        if is_shutting_down(context) {
            return None;
        }
        match rt.block_on(store.claim_task(id, station, &context.replica, lease)) {
            Ok(Some(claim)) => return Some(Work::Task(claim)),
            Ok(None) => {} // cancelled, or claimed elsewhere first
            Err(err) => {
                tracing::warn!(job_id = %id, station = %station, error = %err, "could not claim training task");
                return None;
            }
        }
    }
    for id in &jobs.queued {
        if is_shutting_down(context) {
            return None;
        }
        match rt.block_on(store.claim_job(id, &context.replica, lease)) {
            Ok(Some(claim)) => return Some(Work::Plan(claim)),
            Ok(None) => {}
            Err(err) => {
                tracing::warn!(job_id = %id, error = %err, "could not claim training job");
                return None;
            }
        }
    }
    None
}

/// A lease to keep: a job's planning, or a task.
#[derive(Clone)]
pub(super) enum Lease {
    Job(JobClaim),
    Task(TaskClaim),
}

impl Lease {
    fn job_id(&self) -> &str {
        match self {
            Lease::Job(claim) => &claim.job_id,
            Lease::Task(claim) => &claim.job_id,
        }
    }

    fn describe(&self) -> String {
        match self {
            Lease::Job(claim) => format!("job {} (attempt {})", claim.job_id, claim.attempt),
            Lease::Task(claim) => format!(
                "job {} station {} (attempt {})",
                claim.job_id, claim.station, claim.attempt
            ),
        }
    }
}

/// While work runs: renews its lease, and sets its cancel flag once the store says a user
/// asked (a `DELETE` may reach any replica, and only this one can stop the work) or, for a
/// task, that its job has ended.
async fn watch(store: Store, lease: Lease, live: Arc<LiveWork>, leases: JobLeases) {
    let mut cancel_poll = tokio::time::interval(CANCEL_POLL);
    let mut renewal = tokio::time::interval(leases.renew_every);
    renewal.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    renewal.tick().await; // immediate: the claim has just set the lease
    let mut cancelled = false;
    loop {
        tokio::select! {
            _ = cancel_poll.tick(), if !cancelled => {
                let stopping = match &lease {
                    Lease::Job(claim) => store.cancel_requested(&claim.job_id).await,
                    Lease::Task(claim) => store.job_stopping(&claim.job_id).await,
                };
                match stopping {
                    Ok(true) => {
                        live.cancel();
                        cancelled = true;
                    }
                    Ok(false) => {}
                    Err(err) => {
                        tracing::warn!(job_id = %lease.job_id(), error = %err, "could not read cancel flag");
                    }
                }
            }
            _ = renewal.tick() => {
                let renewed = match &lease {
                    Lease::Job(claim) => store.renew_lease(claim, leases.lease).await,
                    Lease::Task(claim) => store.renew_task_lease(claim, leases.lease).await,
                };
                match renewed {
                    Ok(true) => {}
                    Ok(false) => {
                        live.lose(&lease.describe());
                        return;
                    }
                    // A failed write keeps the work going: if the lease runs out meanwhile,
                    // its next write learns that another replica took it over.
                    Err(err) => {
                        tracing::warn!(job_id = %lease.job_id(), error = %err, "could not renew the lease");
                    }
                }
            }
        }
    }
}

/// Whether a phase's progress is due to be written: at once on a new phase, then at most
/// every [`PERSIST_EVERY`].
#[derive(Default)]
pub(super) struct Throttle(Mutex<Option<(Instant, String)>>);

impl Throttle {
    pub(super) fn due(&self, phase: &str) -> bool {
        let mut last = lock(&self.0);
        let due = last
            .as_ref()
            .is_none_or(|(at, written)| written != phase || at.elapsed() >= PERSIST_EVERY);
        if due {
            *last = Some((Instant::now(), phase.to_owned()));
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_station_reads_back_a_task_key_of_that_job_only() {
        let key = task_key("ab12", "DLA3");
        assert_eq!(task_station(&key, "ab12"), Some("DLA3"));
        // Another job whose id starts the same, and the job's own planning key.
        assert_eq!(task_station(&key, "ab1"), None);
        assert_eq!(task_station("ab12", "ab12"), None);
    }
}
