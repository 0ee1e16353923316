//! Planning a claimed job: its history read and split once, each station with training
//! routes becomes a task (with its planned TSP calls), in one transaction that also ends
//! the job's own lease. A planning thread that stops ends the job by why it stopped: a
//! user's cancel leaves it `cancelled`, shutdown puts it back in the queue (`queued`), and
//! a lost lease writes nothing (the claim is gone).

use super::context::Context;
use super::error::JobError;
use super::lease::Lease;
use super::model::plan_stations;
use super::progress::{Count, JobProgress, Report};
use super::publish::JobPlan;
use super::reporter::Claimed;
use super::spec::TrainJobSpec;
use crate::service::store::{JobClaim, JobEnd, JobStatus, NewTask, StoreError, INITIAL_PROGRESS};
use crate::service::sync::lock;
use crate::service::telemetry::{TRAINING_JOBS_FINISHED, TRAINING_JOBS_RUNNING};
use std::sync::atomic::Ordering;

const LOADING: &str = "loading history";
const READING: &str = "reading routes";
/// The phase of a planned job before any station trains.
const TRAINING: &str = "training";

enum Planned {
    Tasks,
    Stopped,
    /// The claim was gone by then: nothing was written.
    Lost,
}

/// Plans the claimed job; `Ok(true)` when its tasks are stored (idle threads may take them).
pub(super) fn run(context: &Context, claim: &JobClaim) -> Result<bool, JobError> {
    let (store, rt, id) = (&context.store, &context.runtime, claim.job_id.as_str());
    let Some(row) = rt.block_on(store.get_job(id))? else {
        return Ok(false);
    };
    let (live, watch) =
        super::lease::start_work(context, id, row.cancel_requested, Lease::Job(claim.clone()));
    tracing::info!(job_id = %id, attempt = claim.attempt, "training job started: planning its stations");
    let reporter = Reporter::new(context, claim, &live);
    let outcome = plan(context, &row.request, &reporter);
    watch.abort();
    metrics::gauge!(TRAINING_JOBS_RUNNING).decrement(1.0);
    let planned = matches!(outcome, Ok(Planned::Tasks));
    // As for a task: the live entry stays until the end is stored.
    let status = match outcome {
        Ok(Planned::Tasks) => Ok(None),
        Ok(Planned::Lost) => Ok(None),
        _ if live.is_lost() => Ok(None),
        Ok(Planned::Stopped) => stopped(context, &reporter),
        Err(reason) => failed(context, &reporter, reason),
    };
    lock(&context.live).remove(id);
    let status = status?;
    if let Some(status) = status {
        metrics::counter!(TRAINING_JOBS_FINISHED, "status" => status.as_str()).increment(1);
    }
    Ok(planned)
}

/// Reads the job's history, and stores its plan and one task per station.
fn plan(context: &Context, stored: &str, reporter: &Reporter<'_>) -> Result<Planned, JobError> {
    let (store, rt) = (&context.store, &context.runtime);
    let stop = &reporter.live.stop;
    reporter.report(LOADING);
    let spec = TrainJobSpec::from_stored(stored)?;
    let history = rt.block_on(store.load_history(&spec.history_filter()))?;
    if history.is_empty() {
        return Err(JobError::NoHistory);
    }
    if stop.load(Ordering::SeqCst) {
        return Ok(Planned::Stopped);
    }
    reporter.report(READING);
    let planned = plan_stations(&spec, &history)?;
    if stop.load(Ordering::SeqCst) {
        return Ok(Planned::Stopped);
    }
    let plan = JobPlan::new(context.speed_mps, planned.rejected);
    let tasks: Vec<NewTask> = planned
        .stations
        .iter()
        .map(|(code, calls)| NewTask {
            station_code: code.clone(),
            planned_calls: i64::try_from(*calls).unwrap_or(i64::MAX),
        })
        .collect();
    let total: usize = planned.stations.iter().map(|(_, calls)| calls).sum();
    let progress = JobProgress::new(TRAINING, None, Count::new(0, total as u64), None);
    let plan_json = serde_json::to_string(&plan).map_err(JobError::serialise("plan"))?;
    let progress = serde_json::to_string(&progress).map_err(JobError::serialise("progress"))?;
    if !rt.block_on(store.plan_job(reporter.claim, &plan_json, &tasks, &progress))? {
        reporter.live.lose(&reporter.claim.describe());
        return Ok(Planned::Lost);
    }
    tracing::info!(job_id = %reporter.claim.job_id, stations = tasks.len(), "training job planned: one task per station");
    Ok(Planned::Tasks)
}

/// The end of a job without a plan: a re-queued job shows `queued` again, one that stopped
/// shows where it was.
fn ended(status: JobStatus, error: Option<String>, reporter: &Reporter<'_>) -> JobEnd {
    let progress = match status {
        JobStatus::Queued => INITIAL_PROGRESS.to_owned(),
        _ => reporter.final_progress(),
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
        reporter.live.lose(&reporter.claim.describe());
    }
    Ok(written)
}

/// A stopped job is cancelled when a user asked, and re-queued when shutdown stopped it.
/// `None` when the claim turned out to be gone.
fn stopped(context: &Context, reporter: &Reporter<'_>) -> Result<Option<JobStatus>, StoreError> {
    let status = if reporter.live.is_user_cancelled() {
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
    reason: JobError,
) -> Result<Option<JobStatus>, StoreError> {
    let message = reason.message();
    let end = ended(JobStatus::Failed, Some(message.clone()), reporter);
    if !write_end(context, reporter, &end)? {
        return Ok(None);
    }
    tracing::warn!(job_id = %reporter.claim.job_id, error = %message, "training job failed");
    Ok(Some(JobStatus::Failed))
}

/// Planning's progress: phases that count nothing.
type Reporter<'a> = super::reporter::Reporter<'a, JobClaim>;

impl Reporter<'_> {
    /// Shows planning's phase, live and in the store (at once on a new phase).
    fn report(&self, phase: &str) {
        let report = Report {
            phase,
            epoch: None,
            counting: None,
            count: Count::default(),
        };
        let shown = self.show(&report);
        *lock(&self.live.progress) = shown.clone();
        self.persist(&shown.phase, || {
            serde_json::to_string(&shown).map_err(JobError::serialise("progress"))
        });
    }

    /// Where planning stopped, as JSON, without an ETA.
    fn final_progress(&self) -> String {
        let mut last = lock(&self.live.progress).clone();
        last.epoch = None;
        last.eta_s = None;
        serde_json::to_string(&last).unwrap_or_else(|_| INITIAL_PROGRESS.to_owned())
    }
}
