//! Keeping claimed work's lease: the watch that renews it and polls the store for a
//! cancel.

use super::context::{is_shutting_down, Context, LiveWork};
use crate::service::config::JobLeases;
use crate::service::store::{JobClaim, Store, TaskClaim};
use crate::service::sync::lock;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;

/// How often running work reads the store for a cancel requested on another replica.
const CANCEL_POLL: Duration = Duration::from_secs(1);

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
