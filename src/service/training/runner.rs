//! The training threads: a bounded set (never the solve pool) that each loop on the
//! store's queue (recovering work whose lease ran out, then claiming a task, else a job
//! to plan), the [`Waker`] that starts idle ones at once, and the shutdown that hands
//! running work back to the queue.

use super::context::{is_shutting_down, task_station, Context, LiveMap, LiveSnapshot};
use crate::service::config::JobLeases;
use crate::service::engine::RouteEngine;
use crate::service::model_sync::ModelSync;
use crate::service::store::{JobClaim, Store, StoreError, TaskClaim};
use crate::service::sync::lock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tokio::runtime::Handle;

/// A job's planning, or a station's task, interrupted this many times (its replica
/// stopped, or lost its lease) fails (and its job with it) instead of being re-queued.
pub const MAX_ATTEMPTS: i64 = 3;

/// The training threads: how many, and how they share jobs with other replicas.
#[derive(Debug, Clone)]
pub struct Workers {
    pub count: usize,
    pub leases: JobLeases,
    pub speed_mps: f64,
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

pub struct JobRunner {
    waker: Waker,
    live: LiveMap,
    shutting_down: Arc<AtomicBool>,
    threads: Mutex<Vec<JoinHandle<()>>>,
    replica: Arc<str>,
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
            speed_mps: workers.speed_mps,
            replica: replica.clone(),
            leases: workers.leases,
            reclaim_own: Arc::new(AtomicBool::new(stable.is_some())),
        };
        let threads = (0..count)
            .map(|n| spawn_worker(n, &context, &wakes, &waker))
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
    waker: &Waker,
) -> Result<JoinHandle<()>, StoreError> {
    let (context, wakes, waker) = (context.clone(), wakes.clone(), waker.clone());
    std::thread::Builder::new()
        .name(format!("train-{n}"))
        .spawn(move || work(&context, &wakes, &waker))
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

fn work(context: &Context, wakes: &Mutex<Receiver<()>>, waker: &Waker) {
    loop {
        // Woken or not, once the sweep period is over the thread looks for work.
        let woken = lock(wakes).recv_timeout(context.leases.sweep_every);
        if woken == Err(RecvTimeoutError::Disconnected) || is_shutting_down(context) {
            return;
        }
        while let Some(work) = next_work(context) {
            let done = match &work {
                Work::Plan(claim) => super::plan::run(context, claim).map(|planned| {
                    if planned {
                        // This thread takes a task next; the others may take the rest.
                        waker.wake_all();
                    }
                }),
                Work::Task(claim) => super::task::run(context, claim),
            };
            if let Err(err) = done {
                tracing::error!(error = %err.message(), "training job bookkeeping failed");
            }
        }
    }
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
