//! Training jobs in the store, and the leases that let several replicas share them.
//!
//! A replica claims a queued job with one conditional `UPDATE` (whoever's `UPDATE` matches
//! `status = 'queued'` first wins), which records the replica's id as the lease owner and
//! a lease expiry that the replica keeps renewing. Every later write of the job matches the
//! claim (owner and attempt): a replica whose lease ran out and whose job was taken over
//! changes nothing, and learns so from the write's result. Lease times are the replicas'
//! own clocks: they should agree to well within a lease.

use super::*;

/// The queued-job insert, shared by both branches of [`Store::create_job`].
macro_rules! insert_job {
    ($tx:expr, $id:expr, $request:expr, $now:expr) => {
        sqlx::query(
            "INSERT INTO training_jobs (id, status, request, progress, created_at_ms, updated_at_ms) \
             VALUES ($1, 'queued', $2, $3, $4, $4)",
        )
        .bind($id)
        .bind($request)
        .bind(INITIAL_PROGRESS)
        .bind($now)
        .execute($tx)
        .await
    };
}

/// The columns a job row is written with ([`Store::insert_job_row`]).
const JOB_FIELDS: &str = "id, status, request, progress, metrics, model_version, error, \
     attempts, cancel_requested, created_at_ms, started_at_ms, finished_at_ms, updated_at_ms, \
     lease_owner, lease_expires_at_ms";

/// The columns a [`JobRow`] is read from: [`JOB_FIELDS`] and its plan.
pub(super) const JOB_COLUMNS: &str = "id, status, request, progress, metrics, model_version, \
     error, attempts, cancel_requested, created_at_ms, started_at_ms, finished_at_ms, \
     updated_at_ms, lease_owner, lease_expires_at_ms, plan";

/// A running job being planned whose lease is over, or that has none, with the current
/// time as `$2`. (A planned job has no lease: its tasks do.)
fn lease_over() -> String {
    format!(
        "status = 'running' AND plan IS NULL AND {}",
        lease::lease_over(2)
    )
}

/// Job ids as queried.
type IdRows = Vec<(String,)>;

impl Store {
    /// Creates a queued job; with an idempotency key, a repeat of the same request returns
    /// the job created first, and a different request under the same key is refused.
    pub async fn create_job(
        &self,
        id: &str,
        request: &str,
        idempotency_key: Option<&str>,
    ) -> Result<CreateJob, StoreError> {
        let now = now_ms();
        let existing: Option<(String, String)> = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            if let Some(key) = idempotency_key {
                let claimed = sqlx::query(
                    "INSERT INTO idempotency_keys (idempotency_key, request, job_id, created_at_ms) \
                     VALUES ($1, $2, $3, $4) ON CONFLICT (idempotency_key) DO NOTHING",
                )
                .bind(key)
                .bind(request)
                .bind(id)
                .bind(now)
                .execute(&mut *tx)
                .await?;
                if claimed.rows_affected() == 0 {
                    tx.rollback().await?;
                    let row: (String, String) = sqlx::query_as(
                        "SELECT request, job_id FROM idempotency_keys WHERE idempotency_key = $1",
                    )
                    .bind(key)
                    .fetch_one(pool)
                    .await?;
                    Some(row)
                } else {
                    insert_job!(&mut *tx, id, request, now)?;
                    tx.commit().await?;
                    None
                }
            } else {
                insert_job!(&mut *tx, id, request, now)?;
                tx.commit().await?;
                None
            }
        });
        let job_id = match existing {
            None => id.to_owned(),
            Some((first_request, _)) if first_request != request => {
                return Ok(CreateJob::KeyReused)
            }
            Some((_, job_id)) => job_id,
        };
        let job = self
            .get_job(&job_id)
            .await?
            .ok_or_else(|| StoreError::Corrupt {
                what: format!("job `{job_id}`"),
                detail: "named by an idempotency key but missing".into(),
            })?;
        Ok(if job_id == id {
            CreateJob::Created(job)
        } else {
            CreateJob::Existing(job)
        })
    }

    pub async fn get_job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        let sql = format!("SELECT {JOB_COLUMNS} FROM training_jobs WHERE id = $1");
        let row: Option<JobTuple> =
            with_pool!(self, pool => sqlx::query_as(&sql).bind(id).fetch_optional(pool).await)?;
        row.map(JobRow::try_from).transpose()
    }

    /// Claims a queued job for replica `owner` with a lease of `lease`: `None` when it is
    /// not queued any more (cancelled, or claimed by another replica first).
    pub async fn claim_job(
        &self,
        id: &str,
        owner: &str,
        lease: Duration,
    ) -> Result<Option<JobClaim>, StoreError> {
        let attempt = self.claim_row(&lease::JOBS, &[id], owner, lease).await?;
        Ok(attempt.map(|attempt| JobClaim {
            job_id: id.to_owned(),
            owner: owner.to_owned(),
            attempt,
        }))
    }

    /// Extends a claim's lease to `lease` from now; false when the claim is no longer the
    /// job's (another replica took it over, or the job ended).
    pub async fn renew_lease(&self, claim: &JobClaim, lease: Duration) -> Result<bool, StoreError> {
        self.renew_claim(claim, lease).await
    }

    /// Whether a user asked the job to stop (on any replica); false for an unknown job.
    pub async fn cancel_requested(&self, id: &str) -> Result<bool, StoreError> {
        let row: Option<(bool,)> = with_pool!(self, pool => {
            sqlx::query_as("SELECT cancel_requested FROM training_jobs WHERE id = $1")
                .bind(id)
                .fetch_optional(pool)
                .await
        })?;
        Ok(row.is_some_and(|(requested,)| requested))
    }

    /// Writes a running job's progress; false when the claim is no longer the job's.
    pub async fn update_job_progress(
        &self,
        claim: &JobClaim,
        progress: &str,
    ) -> Result<bool, StoreError> {
        self.claimed_progress(claim, progress).await
    }

    /// Ends a job without a model (failed or cancelled) or puts it back in the queue,
    /// releasing its lease; false (and nothing written) when the claim is no longer the job's.
    ///
    /// Back in the queue (a graceful shutdown stopped it), the job gets its attempt back:
    /// attempts count interruptions the job could not prevent (a replica that died), so
    /// rolling restarts never fail a job. The next claim then has the same attempt number
    /// but another owner, so the claim it replaces still cannot write.
    pub async fn end_job(&self, claim: &JobClaim, end: &JobEnd) -> Result<bool, StoreError> {
        let sql = lease::JOBS.end_sql();
        let end = lease::LeaseEnd {
            status: end.status,
            outputs: [
                end.error.as_deref(),
                end.metrics.as_deref(),
                Some(&end.progress),
            ],
            now: now_ms(),
        };
        let done = with_pool!(self, pool => {
            lease::ended_query(&sql, claim, &end)
                .execute(pool)
                .await
                .map(|r| r.rows_affected())
        })?;
        Ok(done == 1)
    }

    /// Ends a job with its model, in one transaction: the model row, the optional
    /// activation and the job's `succeeded` status (with its last progress) are written
    /// together or not at all. `None`, with nothing written, when the claim is no longer
    /// the job's: the replica that took the job over publishes its own model.
    pub async fn finish_job_with_model(
        &self,
        claim: &JobClaim,
        model: &NewModel,
        activate: bool,
        job_metrics: &str,
        progress: &str,
    ) -> Result<Option<i64>, StoreError> {
        let now = now_ms();
        let sql = format!(
            "UPDATE training_jobs SET status = 'succeeded', model_version = $4, \
             metrics = $5, error = NULL, finished_at_ms = $6, updated_at_ms = $6, \
             progress = $7, {} WHERE {}",
            lease::RELEASE,
            lease::JOBS.claimed()
        );
        let version = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            let version = insert_model!(self, &mut tx, model, activate, now);
            let done = lease::claimed_query(&sql, claim)
                .bind(version)
                .bind(job_metrics)
                .bind(now)
                .bind(progress)
                .execute(&mut *tx)
                .await?;
            if done.rows_affected() == 1 {
                tx.commit().await?;
                Some(version)
            } else {
                tx.rollback().await?;
                None
            }
        });
        Ok(version)
    }

    /// Asks a job to stop: a queued job is cancelled at once, a running one is flagged
    /// (its runners stop it), and a planned job's queued tasks are cancelled at once (the
    /// job too, when none of its tasks is running). Returns the job as it now stands.
    pub async fn request_cancel(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        let now = now_ms();
        with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            // The first statement writes the job row: it locks it (as every transaction
            // ending a task does first), so the job's end is decided once.
            sqlx::query(
                "UPDATE training_jobs SET status = 'cancelled', cancel_requested = TRUE, \
                 finished_at_ms = $2, updated_at_ms = $2 WHERE id = $1 AND status = 'queued'",
            )
            .bind(id)
            .bind(now)
            .execute(&mut *tx)
            .await?;
            sqlx::query(
                "UPDATE training_jobs SET cancel_requested = TRUE, updated_at_ms = $2 \
                 WHERE id = $1 AND status = 'running'",
            )
            .bind(id)
            .bind(now)
            .execute(&mut *tx)
            .await?;
            sqlx::query(CANCEL_QUEUED_TASKS)
                .bind(id)
                .bind(now)
                .execute(&mut *tx)
                .await?;
            let _ended = settle_job!(self, &mut tx, id, now, None);
            tx.commit().await?;
        });
        self.get_job(id).await
    }

    /// Recovers the jobs of replicas that are gone: a `running` job whose lease ran out (or
    /// that has none) goes back to the queue (showing `queued` progress again), is cancelled
    /// when a user asked, or fails once it has used `max_attempts`. A job whose lease is
    /// live is left to its replica. Returns what it recovered and every queued job.
    ///
    /// Each statement stands alone (its `WHERE` re-checks the lease), so no transaction:
    /// replicas recovering at the same time take no locks in conflicting orders.
    pub async fn recover_jobs(&self, max_attempts: i64) -> Result<Recovery, StoreError> {
        let now = now_ms();
        let (release, over) = (lease::RELEASE, lease_over());
        let fail = format!(
            "UPDATE training_jobs SET status = 'failed', finished_at_ms = $2, updated_at_ms = $2, \
             {release}, \
             error = 'interrupted on attempt ' || CAST(attempts AS TEXT) \
             || ', the last allowed: the replica running it stopped and its lease ran out' \
             WHERE {over} AND attempts >= $1 RETURNING id"
        );
        let requeue = format!(
            "UPDATE training_jobs SET status = CASE WHEN cancel_requested THEN 'cancelled' \
             ELSE 'queued' END, progress = CASE WHEN cancel_requested THEN progress \
             ELSE $3 END, finished_at_ms = CASE WHEN cancel_requested THEN $2 END, \
             updated_at_ms = $2, {release} \
             WHERE {over} AND attempts < $1 RETURNING id"
        );
        let (failed, requeued, queued): (IdRows, IdRows, IdRows) = with_pool!(self, pool => {
            let failed = sqlx::query_as(&fail)
                .bind(max_attempts)
                .bind(now)
                .fetch_all(pool)
                .await?;
            let requeued = sqlx::query_as(&requeue)
                .bind(max_attempts)
                .bind(now)
                .bind(INITIAL_PROGRESS)
                .fetch_all(pool)
                .await?;
            let queued = sqlx::query_as(
                "SELECT id FROM training_jobs WHERE status = 'queued' \
                 ORDER BY created_at_ms, id",
            )
            .fetch_all(pool)
            .await?;
            (failed, requeued, queued)
        });
        let ids = |rows: Vec<(String,)>| rows.into_iter().map(|(id,)| id).collect();
        Ok(Recovery {
            requeued: ids(requeued),
            failed: ids(failed),
            queued: ids(queued),
        })
    }

    /// Ends the leases held under `owner` now, of jobs and of tasks (they stay `running`,
    /// for the next [`Store::recover_jobs`] and [`Store::recover_tasks`] to requeue or fail
    /// at once): a replica restarted with a
    /// stable id calls it before it claims anything, so these can only be its previous
    /// run's. Returns how many.
    pub async fn end_leases_of(&self, owner: &str) -> Result<u64, StoreError> {
        let tasks = self.end_leases_in(&lease::TASKS, owner).await?;
        let jobs = self.end_leases_in(&lease::JOBS, owner).await?;
        Ok(jobs + tasks)
    }

    /// Inserts a job row as given (tests of recovery write `running` jobs, with or without
    /// a lease).
    pub async fn insert_job_row(&self, job: &JobRow) -> Result<(), StoreError> {
        let sql = format!(
            "INSERT INTO training_jobs ({JOB_FIELDS}) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15)"
        );
        with_pool!(self, pool => {
            sqlx::query(&sql)
                .bind(&job.id)
                .bind(job.status.as_str())
                .bind(&job.request)
                .bind(&job.progress)
                .bind(&job.metrics)
                .bind(job.model_version)
                .bind(&job.error)
                .bind(job.attempts)
                .bind(job.cancel_requested)
                .bind(job.created_at_ms)
                .bind(job.started_at_ms)
                .bind(job.finished_at_ms)
                .bind(job.updated_at_ms)
                .bind(&job.lease_owner)
                .bind(job.lease_expires_at_ms)
                .execute(pool)
                .await
                .map(|r| r.rows_affected())
        })?;
        Ok(())
    }
}
