//! `POST /train`, `GET /train/{id}`, `DELETE /train/{id}`.

use crate::service::dto::{JobAccepted, JobResponse, ProgressDto, StationTaskDto, TrainRequest};
use crate::service::error::ApiError;
use crate::service::extract::ApiJson;
use crate::service::state::AppState;
use crate::service::store::{CreateJob, JobRow, JobStatus, TaskRow};
use crate::service::time::{format_rfc3339_ms, now_ms};
use crate::service::training::progress::{Count, JobProgress};
use crate::service::training::spec::TrainJobSpec;
use crate::service::training::task_progress::{job_progress, TaskView};
use crate::service::training::LiveSnapshot;
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;

const IDEMPOTENCY_KEY: &str = "idempotency-key";

pub async fn create(
    State(state): State<AppState>,
    headers: HeaderMap,
    ApiJson(request): ApiJson<TrainRequest>,
) -> Result<Response, ApiError> {
    // Checked once, here: the job stores the spec and runs it as it is.
    let spec = TrainJobSpec::try_from(request)?;
    let key = idempotency_key(&headers)?;
    let canonical = spec
        .to_json()
        .map_err(|err| ApiError::Internal(err.message()))?;
    let id = uuid::Uuid::new_v4().simple().to_string();
    let job = match state
        .store
        .create_job(&id, &canonical, key.as_deref())
        .await?
    {
        CreateJob::Created(job) => {
            state.jobs.wake();
            tracing::info!(job_id = %job.id, "training job queued");
            job
        }
        CreateJob::Existing(job) => job,
        CreateJob::KeyReused => {
            return Err(ApiError::invalid(
                "Idempotency-Key",
                "this key was already used with a different request body",
            ))
        }
    };
    let location = format!("/train/{}", job.id);
    let body = JobAccepted {
        job_id: job.id,
        status: job.status,
    };
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        Json(body),
    )
        .into_response())
}

fn idempotency_key(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    let mut values = headers.get_all(IDEMPOTENCY_KEY).iter();
    let Some(value) = values.next() else {
        return Ok(None);
    };
    // Two keys name two different requests: which one would the job be found by?
    if values.next().is_some() {
        return Err(ApiError::invalid(
            "Idempotency-Key",
            "give the header once (it was repeated)",
        ));
    }
    // The spec's `^[!-~]+$`, 1 to 255 long (HTTP already strips surrounding whitespace).
    let bytes = value.as_bytes();
    let text = std::str::from_utf8(bytes)
        .ok()
        .filter(|t| (1..=255).contains(&t.len()) && bytes.iter().all(u8::is_ascii_graphic))
        .ok_or_else(|| {
            ApiError::invalid(
                "Idempotency-Key",
                "must be 1 to 255 visible ASCII characters",
            )
        })?;
    Ok(Some(text.to_owned()))
}

pub async fn show(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<JobResponse>, ApiError> {
    let live = state.jobs.live_snapshot(&id);
    let job = state.store.get_job(&id).await?.ok_or_else(|| no_job(&id))?;
    let tasks = tasks_of(&state, &job).await?;
    Ok(Json(response(live, job, &tasks)))
}

/// A planned job's tasks (none before it is planned).
async fn tasks_of(state: &AppState, job: &JobRow) -> Result<Vec<TaskRow>, ApiError> {
    if job.plan.is_none() {
        return Ok(Vec::new());
    }
    Ok(state.store.list_tasks(&job.id).await?)
}

/// Cancels: at once when queued (200), by flagging the runner when running (202).
pub async fn cancel(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let before = state.store.get_job(&id).await?.ok_or_else(|| no_job(&id))?;
    if matches!(before.status, JobStatus::Succeeded | JobStatus::Failed) {
        return Err(ApiError::Conflict(format!(
            "job {id} has already {}; nothing to cancel",
            before.status.as_str()
        )));
    }
    let job = state
        .store
        .request_cancel(&id)
        .await?
        .ok_or_else(|| no_job(&id))?;
    state.jobs.cancel(&id);
    let live = state.jobs.live_snapshot(&id);
    let status = if job.status == JobStatus::Running {
        StatusCode::ACCEPTED
    } else {
        StatusCode::OK
    };
    let tasks = tasks_of(&state, &job).await?;
    Ok((status, Json(response(live, job, &tasks))).into_response())
}

fn no_job(id: &str) -> ApiError {
    ApiError::NotFound(format!("training job `{id}` does not exist"))
}

/// The job as its rows say, with `live` (taken before the rows were read) for the work
/// this replica runs: live while it runs; otherwise what the replica running it (or the
/// one that ran it) last wrote.
fn response(mut live: LiveSnapshot, job: JobRow, tasks: &[TaskRow]) -> JobResponse {
    let running = job.status == JobStatus::Running;
    let views: Vec<TaskView<'_>> = tasks
        .iter()
        .map(|t| {
            let progress = live
                .tasks
                .remove(&t.station_code)
                .filter(|_| running && t.status == JobStatus::Running);
            TaskView::new(t, progress)
        })
        .collect();
    // Read through its count: rows written by other (e.g. older) replicas are not trusted
    // to keep done <= total.
    let stored: Option<JobProgress> = serde_json::from_str(&job.progress).ok();
    let progress = if job.plan.is_some() && job.status != JobStatus::Succeeded {
        job_progress(&views, job.status, now_ms())
    } else {
        live.progress
            .filter(|_| running)
            .or(stored)
            .unwrap_or_else(|| JobProgress::new(job.status.as_str(), None, Count::default(), None))
    };
    // The job's attempts: its planning's, or its most interrupted station's.
    let attempts = tasks
        .iter()
        .map(|t| t.attempts)
        .fold(job.attempts, i64::max);
    let json = |text: &str| serde_json::from_str(text).unwrap_or(serde_json::Value::Null);
    JobResponse {
        job_id: job.id,
        status: job.status,
        progress: progress_dto(progress),
        stations: views.iter().map(station_dto).collect(),
        metrics: job.metrics.as_deref().map(json),
        model_version: job.model_version,
        error: job.error,
        cancel_requested: job.cancel_requested,
        attempts,
        // As the job runs it, every parameter resolved.
        request: TrainJobSpec::from_stored(&job.request)
            .ok()
            .and_then(|spec| serde_json::to_value(TrainRequest::from(&spec)).ok())
            .unwrap_or_else(|| json(&job.request)),
        created_at: format_rfc3339_ms(job.created_at_ms),
        started_at: job.started_at_ms.map(format_rfc3339_ms),
        finished_at: job.finished_at_ms.map(format_rfc3339_ms),
    }
}

fn progress_dto(progress: JobProgress) -> ProgressDto {
    ProgressDto {
        phase: progress.phase,
        epoch: progress.epoch,
        done: progress.count.done(),
        total: progress.count.total(),
        eta_s: progress.eta_s,
    }
}

fn station_dto(view: &TaskView<'_>) -> StationTaskDto {
    StationTaskDto {
        code: view.row.station_code.clone(),
        status: view.row.status,
        phase: view.progress.phase.clone(),
        done: view.progress.training.done(),
        total: view.progress.training.total(),
        attempts: view.row.attempts,
        replica: view.row.replica.clone(),
    }
}
