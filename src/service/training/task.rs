//! Running one station's task: its routes read and split, the station trained (the
//! library's one-station training), its holdout scored with the new station model and
//! with the served one, the result stored; the transaction that stores the last task's
//! result publishes the job's model ([`super::publish`]).
//!
//! A replica killed mid-task loses that task's progress only: the others keep their
//! stored results, and the task itself is claimed again once its lease runs out.

use super::context::{task_key, Context, LiveWork};
use super::error::JobError;
use super::lease::Lease;
use super::model::{train_station_part, StationPart};
use super::progress::{Count, Report};
use super::publish::{publication, JobPlan, TaskResult};
use super::reporter::Claimed;
use super::spec::TrainJobSpec;
use super::task_progress::{TaskProgress, TaskStage};
use crate::domain::HistoricalRoute;
use crate::learn::{assemble_model, ModelParams};
use crate::service::engine::{EngineError, Model};
use crate::service::served::ServedModel;
use crate::service::store::{
    ActiveArtifact, JobEnded, JobRow, JobStatus, Publication, StoreError, TaskClaim, TaskEnd,
    TaskEnded, TaskRow,
};
use crate::service::sync::lock;
use crate::service::telemetry::{
    TRAINING_JOBS_FINISHED, TRAINING_JOBS_RUNNING, TRAINING_PROGRESS, TRAINING_TASKS_FINISHED,
};
use crate::service::time::now_ms;
use std::sync::atomic::Ordering;
use std::sync::Mutex;

const LOADING: &str = "loading history";
const EVALUATING: &str = "evaluating holdout";
const DONE: &str = "done";

pub(super) fn run(context: &Context, claim: &TaskClaim) -> Result<(), JobError> {
    let (store, rt) = (&context.store, &context.runtime);
    let Some(job) = rt.block_on(store.get_job(&claim.job_id))? else {
        return Ok(());
    };
    let key = task_key(&claim.job_id, &claim.station);
    let (live, watch) = super::lease::start_work(
        context,
        &key,
        job.cancel_requested,
        Lease::Task(claim.clone()),
    );
    tracing::info!(job_id = %claim.job_id, station = %claim.station, attempt = claim.attempt, "training task started");
    let reporter = Reporter::new(context, claim, &live);
    let outcome = train(context, &job, claim, &reporter);
    watch.abort();
    metrics::gauge!(TRAINING_JOBS_RUNNING).decrement(1.0);
    // The live entry stays until the end is stored: until then this replica shows the
    // task's last progress, never the older one its row may still hold.
    let ended = end(context, claim, &live, &reporter, outcome);
    lock(&context.live).remove(&key);
    ended
}

fn end(
    context: &Context,
    claim: &TaskClaim,
    live: &LiveWork,
    reporter: &Reporter<'_>,
    outcome: Result<Option<TaskResult>, JobError>,
) -> Result<(), JobError> {
    if live.is_lost() {
        return Ok(());
    }
    // A result that cannot be stored fails the task, as any other failure does.
    let outcome = outcome.and_then(|result| {
        result
            .map(|r| serde_json::to_string(&r).map_err(JobError::serialise("task result")))
            .transpose()
    });
    let end = match outcome {
        Ok(Some(result)) => TaskEnd {
            status: JobStatus::Succeeded,
            result: Some(result),
            error: None,
            progress: reporter.finished().to_json()?,
        },
        Ok(None) => TaskEnd {
            status: if live.is_user_cancelled() {
                JobStatus::Cancelled
            } else {
                JobStatus::Queued
            },
            result: None,
            error: None,
            progress: reporter.stopped()?,
        },
        Err(reason) => TaskEnd {
            status: JobStatus::Failed,
            result: None,
            error: Some(reason.message()),
            progress: reporter.stopped()?,
        },
    };
    Ok(end_task(context, claim, live, &end)?)
}

/// Stores how the task ended (and, when it was the last, the job's model); serves the
/// model at once when it was activated here.
fn end_task(
    context: &Context,
    claim: &TaskClaim,
    live: &LiveWork,
    end: &TaskEnd,
) -> Result<(), StoreError> {
    let built: Mutex<Option<Model>> = Mutex::default();
    let publish = |job: &JobRow, tasks: &[TaskRow], active: Option<ActiveArtifact<'_>>| {
        // The store keeps a failed publication's message: the error with its causes.
        let (publication, model): (Publication, Model) =
            publication(job, tasks, active).map_err(|err| err.message())?;
        *lock(&built) = Some(model);
        Ok(publication)
    };
    let ended = context
        .runtime
        .block_on(context.store.end_task(claim, end, &publish))?;
    let job = match ended {
        TaskEnded::Lost => {
            live.lose(&claim.describe());
            return Ok(());
        }
        TaskEnded::Ended { job } => job,
    };
    metrics::counter!(TRAINING_TASKS_FINISHED, "status" => end.status.as_str()).increment(1);
    tracing::info!(job_id = %claim.job_id, station = %claim.station, status = end.status.as_str(), error = ?end.error, "training task ended");
    let Some(JobEnded {
        status,
        model_version,
        activated,
    }) = job
    else {
        return Ok(());
    };
    metrics::counter!(TRAINING_JOBS_FINISHED, "status" => status.as_str()).increment(1);
    tracing::info!(job_id = %claim.job_id, status = status.as_str(), version = ?model_version, activated, "training job ended with its last task");
    let model = lock(&built).take();
    if let (true, Some(version), Some(model)) = (activated, model_version, model) {
        context.runtime.block_on(context.sync.serve(version, model));
    }
    Ok(())
}

/// Trains the station and scores its holdout: `Ok(None)` when stopped.
fn train(
    context: &Context,
    job: &JobRow,
    claim: &TaskClaim,
    reporter: &Reporter<'_>,
) -> Result<Option<TaskResult>, JobError> {
    let (store, rt, code) = (&context.store, &context.runtime, claim.station.as_str());
    let stop = &reporter.live.stop;
    reporter.stage(TaskStage::Loading, LOADING);
    let spec = TrainJobSpec::from_stored(&job.request)?;
    let plan = JobPlan::from_stored(job.plan.as_deref())?;
    let mut filter = spec.history_filter();
    filter.stations = Some(vec![code.to_owned()]);
    let history = rt.block_on(store.load_history(&filter))?;
    let params = plan.params(&spec);
    let report = |r: &Report<'_>| reporter.training(r);
    let part = train_station_part(
        &*context.engine,
        &spec,
        &params,
        code,
        &history,
        &report,
        stop,
    );
    if stop.load(Ordering::SeqCst) {
        return Ok(None);
    }
    let part = part?;
    let scores = holdout_scores(context, &part, &params, &spec, reporter)?;
    if stop.load(Ordering::SeqCst) {
        return Ok(None);
    }
    let scored_routes = part
        .holdout
        .iter()
        .filter(|r| r.instance().travel().is_some())
        .count();
    Ok(Some(TaskResult {
        holdout_routes: part.holdout.len(),
        training_routes: part.training_routes,
        scored_routes,
        new_score: scores.0,
        current_score: scores.1,
        station: part.result,
    }))
}

/// The station's holdout scores: its new model's and the served model's (`None`: not
/// scored), counted as the task's holdout phase: every holdout route, for each model.
fn holdout_scores(
    context: &Context,
    part: &StationPart,
    params: &ModelParams,
    spec: &TrainJobSpec,
    reporter: &Reporter<'_>,
) -> Result<(Option<f64>, Option<f64>), JobError> {
    if part.holdout.is_empty() {
        return Ok((None, None));
    }
    let new = assemble_model([part.result.clone()], *params, &spec.options);
    let current = context.sync.slot().load_full();
    let holdout: Vec<&HistoricalRoute> = part.holdout.iter().collect();
    let models = 1 + u64::from(current.is_some());
    let score = |k: u64, model: &Model| {
        let report = |done: u64, total: u64| reporter.holdout(k * total + done, models * total);
        context.engine.score(model, &holdout, &report)
    };
    // A holdout without travel times cannot be scored: no score, not a failed task.
    let new_score = match score(0, &new) {
        Err(EngineError::BadInput(_)) => None,
        Ok(score) => Some(score),
        Err(e) => return Err(JobError::Scoring(e)),
    };
    let current_score = current
        .as_deref()
        .and_then(|served: &ServedModel| score(1, &served.model).ok());
    Ok((new_score, current_score))
}

/// A task's progress: its training's count, then its holdout's.
type Reporter<'a> = super::reporter::Reporter<'a, TaskClaim>;

impl Reporter<'_> {
    fn update(&self, change: impl FnOnce(&mut TaskProgress)) {
        let progress = {
            let mut progress = lock(&self.live.task);
            change(&mut progress);
            progress.clone()
        };
        let training = progress.training;
        if training.total() > 0 {
            let share = training.done() as f64 / training.total() as f64;
            metrics::gauge!(TRAINING_PROGRESS).set(share);
        }
        self.persist(&progress.phase, || progress.to_json());
    }

    fn stage(&self, stage: TaskStage, phase: &str) {
        self.update(|p| {
            p.stage = stage;
            p.phase = phase.to_owned();
            p.epoch = None;
        });
    }

    /// A training report (the engine's, with this station's counts).
    fn training(&self, report: &Report<'_>) {
        let shown = self.show(report);
        self.update(|t| {
            t.stage = TaskStage::Training;
            t.phase = shown.phase;
            t.epoch = shown.epoch;
            t.training = shown.count;
        });
    }

    /// Scoring the holdout: `done` of `total` routes over both models. The first call
    /// ends training's count (its done is its total).
    fn holdout(&self, done: u64, total: u64) {
        self.update(|t| {
            if t.stage != TaskStage::Evaluating {
                t.stage = TaskStage::Evaluating;
                t.phase = EVALUATING.into();
                t.epoch = None;
                t.training = t.training.completed();
                t.holdout_started_at_ms = Some(now_ms());
            }
            // Never back: the larger total so far, the most done so far.
            let held = Count::new(done, t.holdout.total().max(total));
            t.holdout = Count::new(t.holdout.done().max(held.done()), held.total());
        });
    }

    /// A succeeded task's last progress, shown live from now on.
    fn finished(&self) -> TaskProgress {
        let mut last = lock(&self.live.task);
        if last.stage != TaskStage::Evaluating {
            // No holdout: training's count is the last.
            last.training = last.training.completed();
        }
        last.stage = TaskStage::Done;
        last.phase = DONE.into();
        last.epoch = None;
        last.clone()
    }

    /// Where a stopped task was, JSON.
    fn stopped(&self) -> Result<String, JobError> {
        lock(&self.live.task).to_json()
    }
}
