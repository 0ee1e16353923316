//! Rows of the store, and the tuples they are decoded from (tuples decode on both backends
//! without sqlx's derive macros).

use super::StoreError;
use crate::data::stored::{read_stored_route, read_stored_routes, RouteRejected, StoredRouteError};
use crate::domain::HistoricalRoute;

/// The progress of a job that has not started.
pub const INITIAL_PROGRESS: &str =
    r#"{"phase":"queued","epoch":null,"done":0,"total":0,"eta_s":null}"#;

/// One driven route as stored for training.
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryRecord {
    pub route_id: String,
    pub station_code: String,
    /// `YYYY-MM-DD`.
    pub date: Option<String>,
    /// `High`, `Medium` or `Low`.
    pub label: Option<String>,
    pub stop_count: i64,
    pub has_travel_times: bool,
    /// Where its `travel_times` came from; `None` without.
    pub travel_time_source: Option<StoredTimes>,
    /// The route's slice of the challenge files, as JSON: `{"route_data": {...},
    /// "actual_sequences": {...}, "travel_times": {...}?, "package_data": {...}?}`.
    pub content: String,
}

impl HistoryRecord {
    /// The stored route read back by the core's one reader ([`crate::data::stored`]), or why
    /// training would drop it: what `POST /history` checks before storing.
    pub fn historical_route(&self) -> Result<HistoricalRoute, RouteRejected> {
        read_stored_route(&self.route_id, &self.content)
    }
}

/// Stored routes read back as training reads them ([`read_stored_routes`]); routes the
/// readers reject are counted, not fatal.
pub fn historical_routes(
    records: &[HistoryRecord],
) -> Result<(Vec<HistoricalRoute>, usize), StoredRouteError> {
    let dataset = read_stored_routes(
        records
            .iter()
            .map(|r| (r.route_id.as_str(), r.content.as_str())),
    )?;
    let rejected = records.len().saturating_sub(dataset.routes.len());
    Ok((dataset.routes, rejected))
}

/// Where a stored route's travel times came from (its `travel_time_source` column; the
/// store's own names, so the store needs nothing of the travel-time sources).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StoredTimes {
    /// Its upload's own `travel_times`.
    Request,
    /// The road-routing engine's, fetched at upload.
    Osrm,
}

impl StoredTimes {
    pub fn as_str(self) -> &'static str {
        match self {
            StoredTimes::Request => "request",
            StoredTimes::Osrm => "osrm",
        }
    }

    /// The column's text read back; anything else reads as none.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "request" => Some(StoredTimes::Request),
            "osrm" => Some(StoredTimes::Osrm),
            _ => None,
        }
    }
}

pub(super) type HistoryTuple = (
    String,
    String,
    Option<String>,
    Option<String>,
    i64,
    bool,
    Option<String>,
    String,
);

impl From<HistoryTuple> for HistoryRecord {
    fn from(t: HistoryTuple) -> Self {
        HistoryRecord {
            route_id: t.0,
            station_code: t.1,
            date: t.2,
            label: t.3,
            stop_count: t.4,
            has_travel_times: t.5,
            travel_time_source: t.6.as_deref().and_then(StoredTimes::parse),
            content: t.7,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PutOutcome {
    Stored,
    Unchanged,
}

/// Which history a training job reads.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HistoryFilter {
    pub stations: Option<Vec<String>>,
    pub from_date: Option<String>,
    pub to_date: Option<String>,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StationStats {
    pub station_code: String,
    pub routes: i64,
    pub with_travel_times: i64,
    pub high: i64,
    pub medium: i64,
    pub low: i64,
    pub first_date: Option<String>,
    pub last_date: Option<String>,
}

pub(super) type StatsTuple = (
    String,
    i64,
    i64,
    i64,
    i64,
    i64,
    Option<String>,
    Option<String>,
);

impl From<StatsTuple> for StationStats {
    fn from(t: StatsTuple) -> Self {
        StationStats {
            station_code: t.0,
            routes: t.1,
            with_travel_times: t.2,
            high: t.3,
            medium: t.4,
            low: t.5,
            first_date: t.6,
            last_date: t.7,
        }
    }
}

/// A model to insert.
#[derive(Debug, Clone, PartialEq)]
pub struct NewModel {
    pub format_version: i64,
    pub job_id: Option<String>,
    /// JSON object.
    pub metadata: String,
    /// JSON object.
    pub metrics: String,
    /// The artifact JSON (the whole model).
    pub artifact: String,
}

/// A stored model without its artifact.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRow {
    pub version: i64,
    pub created_at_ms: i64,
    pub format_version: i64,
    pub job_id: Option<String>,
    pub metadata: String,
    pub metrics: String,
    pub active: bool,
}

pub(super) type ModelTuple = (i64, i64, i64, Option<String>, String, String, bool);

impl From<ModelTuple> for ModelRow {
    fn from(t: ModelTuple) -> Self {
        ModelRow {
            version: t.0,
            created_at_ms: t.1,
            format_version: t.2,
            job_id: t.3,
            metadata: t.4,
            metrics: t.5,
            active: t.6,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }

    pub fn is_finished(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }
}

impl std::str::FromStr for JobStatus {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "queued" => Ok(JobStatus::Queued),
            "running" => Ok(JobStatus::Running),
            "succeeded" => Ok(JobStatus::Succeeded),
            "failed" => Ok(JobStatus::Failed),
            "cancelled" => Ok(JobStatus::Cancelled),
            other => Err(format!("unknown job status `{other}`")),
        }
    }
}

/// A training job as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRow {
    pub id: String,
    pub status: JobStatus,
    /// The `POST /train` request, JSON.
    pub request: String,
    /// JSON: phase, epoch, done, total, eta_s.
    pub progress: String,
    pub metrics: Option<String>,
    pub model_version: Option<i64>,
    pub error: Option<String>,
    pub attempts: i64,
    pub cancel_requested: bool,
    pub created_at_ms: i64,
    pub started_at_ms: Option<i64>,
    pub finished_at_ms: Option<i64>,
    pub updated_at_ms: i64,
    /// The replica id holding a `running` job's lease (none when not running, and on
    /// rows from before leases).
    pub lease_owner: Option<String>,
    /// When that lease runs out unless renewed, Unix ms.
    pub lease_expires_at_ms: Option<i64>,
    /// Once planned, the plan (JSON): its stations are tasks ([`TaskRow`]), which hold the
    /// leases from then on.
    pub plan: Option<String>,
}

pub(super) type JobTuple = (
    String,
    String,
    String,
    String,
    Option<String>,
    Option<i64>,
    Option<String>,
    i64,
    bool,
    i64,
    Option<i64>,
    Option<i64>,
    i64,
    Option<String>,
    Option<i64>,
    Option<String>,
);

impl TryFrom<JobTuple> for JobRow {
    type Error = StoreError;
    fn try_from(t: JobTuple) -> Result<Self, StoreError> {
        let status = t.1.parse().map_err(|detail| StoreError::Corrupt {
            what: format!("job `{}`", t.0),
            detail,
        })?;
        Ok(JobRow {
            id: t.0,
            status,
            request: t.2,
            progress: t.3,
            metrics: t.4,
            model_version: t.5,
            error: t.6,
            attempts: t.7,
            cancel_requested: t.8,
            created_at_ms: t.9,
            started_at_ms: t.10,
            finished_at_ms: t.11,
            updated_at_ms: t.12,
            lease_owner: t.13,
            lease_expires_at_ms: t.14,
            plan: t.15,
        })
    }
}

/// How a job ended without producing a model (or went back to the queue).
#[derive(Debug, Clone, PartialEq)]
pub struct JobEnd {
    pub status: JobStatus,
    pub error: Option<String>,
    pub metrics: Option<String>,
    /// The progress JSON the job keeps.
    pub progress: String,
}

/// What [`super::Store::create_job`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum CreateJob {
    Created(JobRow),
    /// The idempotency key was used before with the same request: its job.
    Existing(JobRow),
    /// The idempotency key was used before with a different request.
    KeyReused,
}

/// One replica's claim on a running job: the job's writes match all three, so once another
/// claim replaces it (a later attempt, or another owner) they change nothing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JobClaim {
    pub job_id: String,
    /// The claiming replica's id.
    pub owner: String,
    /// The job's `attempts` as this claim set it.
    pub attempt: i64,
}

/// What [`super::Store::recover_jobs`] did, and what is left to run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recovery {
    /// Jobs whose lease had run out, back in the queue (or cancelled, when asked).
    pub requeued: Vec<String>,
    /// Jobs whose lease had run out on their last allowed attempt.
    pub failed: Vec<String>,
    /// Every queued job, oldest first.
    pub queued: Vec<String>,
}

/// One station of a planned job, to insert.
#[derive(Debug, Clone, PartialEq)]
pub struct NewTask {
    pub station_code: String,
    /// Training's TSP calls as planned (what the station shows before it starts).
    pub planned_calls: i64,
}

/// One station's task as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskRow {
    pub job_id: String,
    pub station_code: String,
    pub status: JobStatus,
    pub planned_calls: i64,
    pub attempts: i64,
    pub lease_owner: Option<String>,
    pub lease_expires_at_ms: Option<i64>,
    /// The replica that claimed it last (kept when its lease ends).
    pub replica: Option<String>,
    /// JSON, the task's progress as its runner last wrote it.
    pub progress: String,
    /// JSON, the station's trained model and holdout scores, once succeeded.
    pub result: Option<String>,
    pub error: Option<String>,
    pub created_at_ms: i64,
    pub started_at_ms: Option<i64>,
    pub finished_at_ms: Option<i64>,
    pub updated_at_ms: i64,
}

pub(super) type TaskTuple = (
    String,
    String,
    String,
    i64,
    i64,
    Option<String>,
    Option<i64>,
    Option<String>,
    String,
    Option<String>,
    Option<String>,
    i64,
    Option<i64>,
    Option<i64>,
    i64,
);

impl TryFrom<TaskTuple> for TaskRow {
    type Error = StoreError;
    fn try_from(t: TaskTuple) -> Result<Self, StoreError> {
        let status = t.2.parse().map_err(|detail| StoreError::Corrupt {
            what: format!("task `{}/{}`", t.0, t.1),
            detail,
        })?;
        Ok(TaskRow {
            job_id: t.0,
            station_code: t.1,
            status,
            planned_calls: t.3,
            attempts: t.4,
            lease_owner: t.5,
            lease_expires_at_ms: t.6,
            replica: t.7,
            progress: t.8,
            result: t.9,
            error: t.10,
            created_at_ms: t.11,
            started_at_ms: t.12,
            finished_at_ms: t.13,
            updated_at_ms: t.14,
        })
    }
}

/// One replica's claim on a running task, fenced as [`JobClaim`] is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskClaim {
    pub job_id: String,
    pub station: String,
    pub owner: String,
    pub attempt: i64,
}

/// How a task ended: `Succeeded` with its result, `Failed` with its error, `Cancelled`, or
/// `Queued` (back in the queue, its attempt given back: a graceful shutdown stopped it).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskEnd {
    pub status: JobStatus,
    pub result: Option<String>,
    pub error: Option<String>,
    pub progress: String,
}

/// What the model of a job whose every task succeeded is published as (built by the
/// caller from the job and its tasks, inside the publishing transaction).
#[derive(Debug, Clone, PartialEq)]
pub struct Publication {
    pub model: NewModel,
    pub activate: bool,
    /// The job's metrics, JSON.
    pub metrics: String,
    /// The job's last progress, JSON.
    pub progress: String,
}

/// Builds a job's [`Publication`] from the job, its tasks (all succeeded) and whether the
/// database has an active model; an error fails the job with that reason.
pub type Publish<'a> = &'a (dyn Fn(&JobRow, &[TaskRow], Option<ActiveArtifact<'_>>) -> Result<Publication, String>
         + Sync);

/// The model that is active when a job publishes, as stored.
#[derive(Debug, Clone, Copy)]
pub struct ActiveArtifact<'a> {
    pub version: i64,
    pub artifact: &'a str,
}

/// A job that ended with one of its tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JobEnded {
    pub status: JobStatus,
    pub model_version: Option<i64>,
    pub activated: bool,
}

/// What [`super::Store::end_task`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TaskEnded {
    /// Nothing written: the claim was no longer the task's.
    Lost,
    /// The task ended (as asked, or cancelled when its job had ended), and with it the
    /// job when this was its last task.
    Ended { job: Option<JobEnded> },
}

/// What [`super::Store::recover_tasks`] did, and what is left to run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TaskRecovery {
    /// `(job, station)` of tasks whose lease had run out, back in the queue.
    pub requeued: Vec<(String, String)>,
    /// Tasks whose lease ran out on their last allowed attempt (their job failed).
    pub failed: Vec<(String, String)>,
    /// Every queued task of a running job, oldest job first, stations in code order.
    pub queued: Vec<(String, String)>,
}
