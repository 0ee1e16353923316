//! What a training thread works with: the shared [`Context`], and the in-memory state of
//! the work it runs ([`LiveWork`]), kept in the live map that `GET /train/{id}` reads.

use super::progress::{Count, JobProgress};
use super::task_progress::TaskProgress;
use crate::service::config::JobLeases;
use crate::service::engine::RouteEngine;
use crate::service::model_sync::ModelSync;
use crate::service::store::Store;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use tokio::runtime::Handle;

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
    pub(super) progress: Mutex<JobProgress>,
    /// A task: its progress.
    pub(super) task: Mutex<TaskProgress>,
}

impl LiveWork {
    pub(super) fn new(cancelled: bool) -> LiveWork {
        LiveWork {
            stop: Arc::new(AtomicBool::new(cancelled)),
            user_cancelled: AtomicBool::new(cancelled),
            lost: AtomicBool::new(false),
            progress: Mutex::new(JobProgress::new(
                "loading history",
                None,
                Count::default(),
                None,
            )),
            task: Mutex::default(),
        }
    }

    /// A user's cancel (on this replica or recorded in the store), or the job has ended.
    pub(super) fn cancel(&self) {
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
pub(super) type LiveMap = Arc<Mutex<HashMap<String, Arc<LiveWork>>>>;

/// A job's in-memory progress on this replica, as [`JobRunner::live_snapshot`] took it.
#[derive(Debug, Clone, Default)]
pub struct LiveSnapshot {
    /// Its planning's, when this replica plans it.
    pub progress: Option<JobProgress>,
    /// Its tasks running here, by station code.
    pub tasks: HashMap<String, TaskProgress>,
}

pub(super) fn task_key(job_id: &str, station: &str) -> String {
    format!("{job_id}/{station}")
}

/// The station of a [`task_key`] of job `job_id`; `None` for any other key.
pub(super) fn task_station<'k>(key: &'k str, job_id: &str) -> Option<&'k str> {
    key.strip_prefix(job_id)?.strip_prefix('/')
}

#[derive(Clone)]
pub(super) struct Context {
    pub(super) store: Store,
    pub(super) engine: Arc<dyn RouteEngine>,
    pub(super) sync: Arc<ModelSync>,
    pub(super) runtime: Handle,
    pub(super) live: LiveMap,
    pub(super) shutting_down: Arc<AtomicBool>,
    pub(super) speed_mps: f64,
    /// This replica's id, the owner of the leases it takes (`ServiceConfig`'s, or a random
    /// one). Claims are fenced by owner and attempt, so a restarted replica's new claims
    /// never pass for its previous life's.
    pub(super) replica: Arc<str>,
    pub(super) leases: JobLeases,
    /// Set at start with a stable replica id (the default one is): the first sweep ends
    /// this id's leases, which can only be a previous life's (this process has claimed
    /// nothing yet, and no other live process has its id).
    pub(super) reclaim_own: Arc<AtomicBool>,
}

pub(super) fn is_shutting_down(context: &Context) -> bool {
    context.shutting_down.load(Ordering::SeqCst)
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
