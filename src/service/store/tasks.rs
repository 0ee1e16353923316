//! Training tasks: one per station of a planned job, shared by every replica's training
//! threads.
//!
//! A task is claimed, leased and fenced like a job, by the same statements (`lease`): one
//! conditional `UPDATE` claims it, its runner renews the lease, and every write matches the claim
//! (owner and attempt). Every transaction that ends a task, or may end its job, writes the
//! job's row first: on PostgreSQL that row lock makes two replicas ending a job's last two
//! tasks at the same moment take turns (the second then sees the first's task ended, and
//! only it finds none left), on SQLite the first write takes the database's write lock.
//! So a job's model is assembled and published exactly once, in the transaction that ends
//! its last task.

use super::*;

pub(super) const TASK_COLUMNS: &str = "job_id, station_code, status, planned_calls, attempts, \
     lease_owner, lease_expires_at_ms, replica, progress, result, error, created_at_ms, \
     started_at_ms, finished_at_ms, updated_at_ms";

/// Locks job `$1`'s row for the rest of the transaction (`$2` now): the first statement
/// of every transaction that ends a task.
const LOCK_JOB: &str = "UPDATE training_jobs SET updated_at_ms = $2 WHERE id = $1";

pub(super) const FAIL_JOB: &str = "UPDATE training_jobs SET status = 'failed', error = $2, \
     finished_at_ms = $3, updated_at_ms = $3, lease_owner = NULL, lease_expires_at_ms = NULL \
     WHERE id = $1 AND status = 'running'";
pub(super) const CANCEL_JOB: &str = "UPDATE training_jobs SET status = 'cancelled', \
     finished_at_ms = $2, updated_at_ms = $2, lease_owner = NULL, lease_expires_at_ms = NULL \
     WHERE id = $1 AND status = 'running'";
pub(super) const SUCCEED_JOB: &str = "UPDATE training_jobs SET status = 'succeeded', \
     model_version = $2, metrics = $3, error = NULL, finished_at_ms = $4, updated_at_ms = $4, \
     progress = $5, lease_owner = NULL, lease_expires_at_ms = NULL \
     WHERE id = $1 AND status = 'running'";

/// How a running, planned job stands, from its tasks.
#[derive(Debug)]
pub(super) enum Settle {
    /// A task failed: the job fails with its reason.
    Fail(String),
    /// None left to run, some cancelled.
    Cancel,
    /// Every task succeeded: the model is to be published.
    Publish,
    /// ... and here it is.
    Published(Publication),
}

/// `None` while a task is queued or running (and none failed).
pub(super) fn settlement(tasks: &[TaskRow]) -> Option<Settle> {
    if let Some(failed) = tasks.iter().find(|t| t.status == JobStatus::Failed) {
        let error = failed.error.as_deref().unwrap_or("failed");
        return Some(Settle::Fail(format!(
            "station {}: {error}",
            failed.station_code
        )));
    }
    if tasks.iter().any(|t| !t.status.is_finished()) {
        return None;
    }
    if tasks.iter().all(|t| t.status == JobStatus::Succeeded) {
        Some(Settle::Publish)
    } else {
        Some(Settle::Cancel)
    }
}

/// The task's status given how its runner ended it and how its job stands: a task of a
/// job that ended, or that a user asked to stop, is cancelled rather than re-queued.
fn effective(end: JobStatus, job: Option<&(String, bool)>) -> JobStatus {
    let stopping = job.is_none_or(|(status, cancel)| status != "running" || *cancel);
    match end {
        JobStatus::Queued if stopping => JobStatus::Cancelled,
        other => other,
    }
}

impl Store {
    /// Plans a claimed job: inserts its tasks and stores its plan in one transaction, which
    /// also ends the job's lease (its tasks hold leases from now on). False, with nothing
    /// written, when the claim is no longer the job's.
    pub async fn plan_job(
        &self,
        claim: &JobClaim,
        plan: &str,
        tasks: &[NewTask],
        progress: &str,
    ) -> Result<bool, StoreError> {
        let now = now_ms();
        let initial = r#"{"stage":"queued","phase":"queued","epoch":null,"done":0,"total":0}"#;
        let sql = format!(
            "UPDATE training_jobs SET plan = $4, progress = $5, updated_at_ms = $6, {} \
             WHERE {} AND plan IS NULL",
            lease::RELEASE,
            lease::JOBS.claimed()
        );
        let planned = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            let done = lease::claimed_query(&sql, claim)
            .bind(plan)
            .bind(progress)
            .bind(now)
            .execute(&mut *tx)
            .await?;
            if done.rows_affected() == 1 {
                for task in tasks {
                    sqlx::query(
                        "INSERT INTO training_tasks (job_id, station_code, status, \
                         planned_calls, progress, created_at_ms, updated_at_ms) \
                         VALUES ($1, $2, 'queued', $3, $4, $5, $5)",
                    )
                    .bind(&claim.job_id)
                    .bind(&task.station_code)
                    .bind(task.planned_calls)
                    .bind(initial)
                    .bind(now)
                    .execute(&mut *tx)
                    .await?;
                }
                if let Some(notify) = self.notify_sql(notify::TASK_CHANNEL) {
                    sqlx::query(notify).execute(&mut *tx).await?;
                }
                tx.commit().await?;
                true
            } else {
                tx.rollback().await?;
                false
            }
        });
        Ok(planned)
    }

    /// A job's tasks, in station code order (none before it is planned).
    pub async fn list_tasks(&self, job_id: &str) -> Result<Vec<TaskRow>, StoreError> {
        let sql = format!(
            "SELECT {TASK_COLUMNS} FROM training_tasks WHERE job_id = $1 ORDER BY station_code"
        );
        let rows: Vec<TaskTuple> =
            with_pool!(self, pool => sqlx::query_as(&sql).bind(job_id).fetch_all(pool).await)?;
        rows.into_iter().map(TaskRow::try_from).collect()
    }

    /// Claims a queued task of a running job for replica `owner`: `None` when it is not
    /// queued any more (claimed elsewhere first, or cancelled).
    pub async fn claim_task(
        &self,
        job_id: &str,
        station: &str,
        owner: &str,
        lease: Duration,
    ) -> Result<Option<TaskClaim>, StoreError> {
        let attempt = self
            .claim_row(&lease::TASKS, &[job_id, station], owner, lease)
            .await?;
        Ok(attempt.map(|attempt| TaskClaim {
            job_id: job_id.to_owned(),
            station: station.to_owned(),
            owner: owner.to_owned(),
            attempt,
        }))
    }

    /// Extends a task claim's lease; false when the claim is no longer the task's.
    pub async fn renew_task_lease(
        &self,
        claim: &TaskClaim,
        lease: Duration,
    ) -> Result<bool, StoreError> {
        self.renew_claim(claim, lease).await
    }

    /// Writes a running task's progress; false when the claim is no longer the task's.
    pub async fn update_task_progress(
        &self,
        claim: &TaskClaim,
        progress: &str,
    ) -> Result<bool, StoreError> {
        self.claimed_progress(claim, progress).await
    }

    /// Whether a job's runners should stop: a user asked, or the job has ended (another
    /// of its tasks failed). False for an unknown job... which then cannot be written.
    pub async fn job_stopping(&self, id: &str) -> Result<bool, StoreError> {
        let row: Option<(String, bool)> = with_pool!(self, pool => {
            sqlx::query_as("SELECT status, cancel_requested FROM training_jobs WHERE id = $1")
                .bind(id)
                .fetch_optional(pool)
                .await
        })?;
        Ok(row.is_some_and(|(status, cancel)| cancel || status != "running"))
    }

    /// Ends a task as its runner says, releasing its lease, and with it the job when the
    /// job is over: when this was the last task and all succeeded, `publish` builds the
    /// model, stored (and activated) with the job's success in this same transaction.
    /// Back in the queue (`Queued`), the task gets its attempt back, as a job does.
    pub async fn end_task(
        &self,
        claim: &TaskClaim,
        end: &TaskEnd,
        publish: Publish<'_>,
    ) -> Result<TaskEnded, StoreError> {
        let now = now_ms();
        let sql = lease::TASKS.end_sql();
        let ended = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            sqlx::query(LOCK_JOB).bind(&claim.job_id).bind(now).execute(&mut *tx).await?;
            let job: Option<(String, bool)> = sqlx::query_as(
                "SELECT status, cancel_requested FROM training_jobs WHERE id = $1",
            )
            .bind(&claim.job_id)
            .fetch_optional(&mut *tx)
            .await?;
            let status = effective(end.status, job.as_ref());
            let requeued = status == JobStatus::Queued;
            let ended = lease::LeaseEnd {
                status,
                outputs: [end.result.as_deref(), end.error.as_deref(), Some(&end.progress)],
                now,
            };
            let done = lease::ended_query(&sql, claim, &ended)
                .execute(&mut *tx)
                .await?;
            if done.rows_affected() == 0 {
                tx.rollback().await?;
                TaskEnded::Lost
            } else {
                let job = if requeued {
                    None
                } else {
                    settle_job!(self, &mut tx, &claim.job_id, now, Some(publish))
                };
                tx.commit().await?;
                TaskEnded::Ended { job }
            }
        });
        Ok(ended)
    }

    /// Recovers the tasks of replicas that are gone: a `running` task whose lease ran out
    /// goes back to the queue, is cancelled when its job is stopping, or fails (and its job
    /// with it) once it has used `max_attempts`; a job left with nothing to run ends. Each
    /// task in a transaction of its own that locks its job first. Returns what it did and
    /// every queued task of a running job.
    pub async fn recover_tasks(&self, max_attempts: i64) -> Result<TaskRecovery, StoreError> {
        let now = now_ms();
        let sql = format!(
            "SELECT job_id, station_code, lease_owner, attempts FROM training_tasks \
             WHERE status = 'running' AND {}",
            lease::lease_over(1)
        );
        let expired: Vec<(String, String, Option<String>, i64)> = with_pool!(self, pool => {
            sqlx::query_as(&sql)
            .bind(now)
            .fetch_all(pool)
            .await
        })?;
        // The expired task as read, matched again: another replica may have recovered it.
        let recover = format!(
            "UPDATE training_tasks SET status = $5, error = $6, finished_at_ms = $7, \
             updated_at_ms = $8, {} WHERE job_id = $1 AND station_code = $2 \
             AND status = 'running' AND COALESCE(lease_owner, '') = COALESCE($3, '') \
             AND attempts = $4 AND {}",
            lease::RELEASE,
            lease::lease_over(8)
        );
        let mut recovery = TaskRecovery::default();
        for (job_id, station, owner, attempts) in expired {
            let last = attempts >= max_attempts;
            let error = format!(
                "interrupted on attempt {attempts}, the last allowed: the replica running \
                 it stopped and its lease ran out"
            );
            let outcome: Option<JobStatus> = with_pool!(self, pool => {
                let mut tx = pool.begin().await?;
                sqlx::query(LOCK_JOB).bind(&job_id).bind(now).execute(&mut *tx).await?;
                let job: Option<(String, bool)> = sqlx::query_as(
                    "SELECT status, cancel_requested FROM training_jobs WHERE id = $1",
                )
                .bind(&job_id)
                .fetch_optional(&mut *tx)
                .await?;
                let wanted = if last { JobStatus::Failed } else { JobStatus::Queued };
                let status = effective(wanted, job.as_ref());
                let requeued = status == JobStatus::Queued;
                let done = sqlx::query(&recover)
                .bind(&job_id)
                .bind(&station)
                .bind(&owner)
                .bind(attempts)
                .bind(status.as_str())
                .bind((status == JobStatus::Failed).then_some(&error))
                .bind((!requeued).then_some(now))
                .bind(now)
                .execute(&mut *tx)
                .await?;
                if done.rows_affected() == 0 {
                    tx.rollback().await?;
                    None
                } else {
                    if !requeued {
                        let _ended = settle_job!(self, &mut tx, &job_id, now, None);
                    }
                    tx.commit().await?;
                    Some(status)
                }
            });
            match outcome {
                Some(JobStatus::Queued) => recovery.requeued.push((job_id, station)),
                Some(JobStatus::Failed) => recovery.failed.push((job_id, station)),
                _ => {}
            }
        }
        recovery.queued = with_pool!(self, pool => {
            sqlx::query_as(
                "SELECT t.job_id, t.station_code FROM training_tasks t \
                 JOIN training_jobs j ON j.id = t.job_id \
                 WHERE t.status = 'queued' AND j.status = 'running' \
                 ORDER BY j.created_at_ms, t.job_id, t.station_code",
            )
            .fetch_all(pool)
            .await
        })?;
        Ok(recovery)
    }
}
