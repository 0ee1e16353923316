//! Persistence: one [`Store`] over SQLite and PostgreSQL, chosen by the URL scheme.
//!
//! The SQL is shared (both accept `$n` placeholders, `ON CONFLICT`, `RETURNING`); only the
//! DDL differs, in `migrations/sqlite` and `migrations/postgres`. Each method that writes
//! more than one row does so in one transaction.

mod migrations;
mod types;

pub use types::*;

use crate::service::time::now_ms;
use sqlx::postgres::{PgConnectOptions, PgPool, PgPoolOptions};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions};
use std::str::FromStr;
use std::time::Duration;

/// The database behind the service.
#[derive(Debug, Clone)]
pub enum Store {
    Sqlite(SqlitePool),
    Postgres(PgPool),
}

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database URL `{0}` must start with sqlite: or postgres:// (postgresql://)")]
    UnsupportedUrl(String),
    #[error("database: {0}")]
    Sqlx(#[from] sqlx::Error),
    #[error("migrations: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("stored {what} is corrupt: {detail}")]
    Corrupt { what: String, detail: String },
}

/// Runs `$body` with `$pool` bound to the concrete pool of either backend.
macro_rules! with_pool {
    ($store:expr, $pool:ident => $body:expr) => {
        match $store {
            Store::Sqlite($pool) => $body,
            Store::Postgres($pool) => $body,
        }
    };
}

/// Inserts a model inside the transaction `$tx`, first deactivating the active one when
/// the new one is to be active; evaluates to its version.
macro_rules! insert_model {
    ($tx:expr, $model:expr, $activate:expr, $now:expr) => {{
        if $activate {
            sqlx::query("UPDATE models SET active = FALSE WHERE active")
                .execute(&mut **$tx)
                .await?;
        }
        let (version,): (i64,) = sqlx::query_as(INSERT_MODEL)
            .bind($now)
            .bind($model.format_version)
            .bind(&$model.job_id)
            .bind(&$model.metadata)
            .bind(&$model.metrics)
            .bind(&$model.artifact)
            .bind($activate)
            .fetch_one(&mut **$tx)
            .await?;
        version
    }};
}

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

const JOB_COLUMNS: &str = "id, status, request, progress, metrics, model_version, error, \
     attempts, cancel_requested, created_at_ms, started_at_ms, finished_at_ms, updated_at_ms";
const MODEL_COLUMNS: &str =
    "version, created_at_ms, format_version, job_id, metadata, metrics, active";
const HISTORY_COLUMNS: &str =
    "route_id, station_code, route_date, label, stop_count, has_travel_times, content";

impl Store {
    /// Connects (creating a SQLite file if missing) and applies the migrations.
    pub async fn connect(url: &str) -> Result<Store, StoreError> {
        let store = if url.starts_with("sqlite:") {
            let options = SqliteConnectOptions::from_str(url)?
                .create_if_missing(true)
                .journal_mode(SqliteJournalMode::Wal)
                .busy_timeout(Duration::from_secs(10))
                .foreign_keys(true);
            // An in-memory database exists once per connection: keep exactly one.
            let max = if url.contains(":memory:") { 1 } else { 4 };
            let pool = SqlitePoolOptions::new()
                .max_connections(max)
                .connect_with(options)
                .await?;
            migrations::migrator(migrations::SQLITE)
                .await?
                .run(&pool)
                .await?;
            Store::Sqlite(pool)
        } else if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            let options = PgConnectOptions::from_str(url)?;
            let pool = PgPoolOptions::new()
                .max_connections(8)
                .acquire_timeout(Duration::from_secs(10))
                .connect_with(options)
                .await?;
            migrations::migrator(migrations::POSTGRES)
                .await?
                .run(&pool)
                .await?;
            Store::Postgres(pool)
        } else {
            return Err(StoreError::UnsupportedUrl(url.to_owned()));
        };
        Ok(store)
    }

    /// `sqlite` or `postgres`.
    pub fn backend(&self) -> &'static str {
        match self {
            Store::Sqlite(_) => "sqlite",
            Store::Postgres(_) => "postgres",
        }
    }

    /// True when a trivial query answers.
    pub async fn ping(&self) -> bool {
        let result: Result<(i64,), sqlx::Error> = with_pool!(self, pool => sqlx::query_as("SELECT CAST(1 AS BIGINT)").fetch_one(pool).await);
        result.is_ok()
    }

    pub async fn close(&self) {
        with_pool!(self, pool => pool.close().await);
    }

    // ---- history ----

    /// Stores routes, one transaction for all; a route whose content is unchanged is not
    /// rewritten. Returns per route whether it was stored or unchanged.
    pub async fn put_history(
        &self,
        routes: &[HistoryRecord],
    ) -> Result<Vec<PutOutcome>, StoreError> {
        const UPSERT: &str = "INSERT INTO history_routes (route_id, station_code, route_date, \
             label, stop_count, has_travel_times, content, created_at_ms, updated_at_ms) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $8) \
             ON CONFLICT (route_id) DO UPDATE SET station_code = excluded.station_code, \
             route_date = excluded.route_date, label = excluded.label, \
             stop_count = excluded.stop_count, has_travel_times = excluded.has_travel_times, \
             content = excluded.content, updated_at_ms = excluded.updated_at_ms \
             WHERE history_routes.content <> excluded.content";
        let now = now_ms();
        let outcomes = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            let mut outcomes = Vec::with_capacity(routes.len());
            for r in routes {
                let done = sqlx::query(UPSERT)
                    .bind(&r.route_id)
                    .bind(&r.station_code)
                    .bind(&r.date)
                    .bind(&r.label)
                    .bind(r.stop_count)
                    .bind(r.has_travel_times)
                    .bind(&r.content)
                    .bind(now)
                    .execute(&mut *tx)
                    .await?;
                outcomes.push(if done.rows_affected() == 0 {
                    PutOutcome::Unchanged
                } else {
                    PutOutcome::Stored
                });
            }
            tx.commit().await?;
            outcomes
        });
        Ok(outcomes)
    }

    /// Route counts per station, in station order.
    pub async fn history_stats(&self) -> Result<Vec<StationStats>, StoreError> {
        const SQL: &str = "SELECT station_code, COUNT(*), \
             SUM(CASE WHEN has_travel_times THEN 1 ELSE 0 END), \
             SUM(CASE WHEN label = 'High' THEN 1 ELSE 0 END), \
             SUM(CASE WHEN label = 'Medium' THEN 1 ELSE 0 END), \
             SUM(CASE WHEN label = 'Low' THEN 1 ELSE 0 END), \
             MIN(route_date), MAX(route_date) \
             FROM history_routes GROUP BY station_code ORDER BY station_code";
        let rows: Vec<StatsTuple> =
            with_pool!(self, pool => sqlx::query_as(SQL).fetch_all(pool).await)?;
        Ok(rows.into_iter().map(StationStats::from).collect())
    }

    /// The stored routes of the given stations (all when `None`) in a date range
    /// (inclusive, `YYYY-MM-DD`), in route id order.
    pub async fn load_history(
        &self,
        filter: &HistoryFilter,
    ) -> Result<Vec<HistoryRecord>, StoreError> {
        let sql = format!(
            "SELECT {HISTORY_COLUMNS} FROM history_routes \
             WHERE ($1 IS NULL OR route_date >= $1) AND ($2 IS NULL OR route_date <= $2) \
             ORDER BY route_id"
        );
        let rows: Vec<HistoryTuple> = with_pool!(self, pool => {
            sqlx::query_as(&sql)
                .bind(&filter.from_date)
                .bind(&filter.to_date)
                .fetch_all(pool)
                .await
        })?;
        Ok(rows
            .into_iter()
            .map(HistoryRecord::from)
            .filter(|r| {
                filter
                    .stations
                    .as_ref()
                    .is_none_or(|s| s.contains(&r.station_code))
            })
            .collect())
    }

    // ---- models ----

    /// Inserts a model, activating it (and deactivating the previous one) when asked, in
    /// one transaction. Returns its version.
    pub async fn insert_model(&self, model: &NewModel, activate: bool) -> Result<i64, StoreError> {
        let version = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            let version = insert_model!(&mut tx, model, activate, now_ms());
            tx.commit().await?;
            version
        });
        Ok(version)
    }

    /// All models, newest first, without their artifacts.
    pub async fn list_models(&self) -> Result<Vec<ModelRow>, StoreError> {
        let sql = format!("SELECT {MODEL_COLUMNS} FROM models ORDER BY version DESC");
        let rows: Vec<ModelTuple> =
            with_pool!(self, pool => sqlx::query_as(&sql).fetch_all(pool).await)?;
        Ok(rows.into_iter().map(ModelRow::from).collect())
    }

    pub async fn get_model(&self, version: i64) -> Result<Option<ModelRow>, StoreError> {
        let sql = format!("SELECT {MODEL_COLUMNS} FROM models WHERE version = $1");
        let row: Option<ModelTuple> = with_pool!(self, pool => {
            sqlx::query_as(&sql).bind(version).fetch_optional(pool).await
        })?;
        Ok(row.map(ModelRow::from))
    }

    /// The artifact JSON of a model.
    pub async fn model_artifact(&self, version: i64) -> Result<Option<String>, StoreError> {
        let row: Option<(String,)> = with_pool!(self, pool => {
            sqlx::query_as("SELECT artifact FROM models WHERE version = $1")
                .bind(version)
                .fetch_optional(pool)
                .await
        })?;
        Ok(row.map(|(a,)| a))
    }

    /// The active model's version, if any.
    pub async fn active_model_version(&self) -> Result<Option<i64>, StoreError> {
        let row: Option<(i64,)> = with_pool!(self, pool => {
            sqlx::query_as("SELECT version FROM models WHERE active")
                .fetch_optional(pool)
                .await
        })?;
        Ok(row.map(|(v,)| v))
    }

    /// Makes `version` the one active model (one transaction). False when it does not exist.
    pub async fn activate_model(&self, version: i64) -> Result<bool, StoreError> {
        let found = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            sqlx::query("UPDATE models SET active = FALSE WHERE active AND version <> $1")
                .bind(version)
                .execute(&mut *tx)
                .await?;
            let done = sqlx::query("UPDATE models SET active = TRUE WHERE version = $1")
                .bind(version)
                .execute(&mut *tx)
                .await?;
            if done.rows_affected() == 1 {
                tx.commit().await?;
                true
            } else {
                tx.rollback().await?;
                false
            }
        });
        Ok(found)
    }

    // ---- training jobs ----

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

    /// Moves a queued job to running; false when it was not queued (e.g. cancelled).
    pub async fn start_job(&self, id: &str) -> Result<bool, StoreError> {
        let now = now_ms();
        let done = with_pool!(self, pool => {
            sqlx::query(
                "UPDATE training_jobs SET status = 'running', attempts = attempts + 1, \
                 started_at_ms = $2, updated_at_ms = $2 WHERE id = $1 AND status = 'queued'",
            )
            .bind(id)
            .bind(now)
            .execute(pool)
            .await
            .map(|r| r.rows_affected())
        })?;
        Ok(done == 1)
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

    pub async fn update_job_progress(&self, id: &str, progress: &str) -> Result<(), StoreError> {
        with_pool!(self, pool => {
            sqlx::query(
                "UPDATE training_jobs SET progress = $2, updated_at_ms = $3 \
                 WHERE id = $1 AND status = 'running'",
            )
            .bind(id)
            .bind(progress)
            .bind(now_ms())
            .execute(pool)
            .await
            .map(|r| r.rows_affected())
        })?;
        Ok(())
    }

    /// Ends a job without a model (failed or cancelled) or puts it back in the queue.
    pub async fn end_job(&self, id: &str, end: &JobEnd) -> Result<(), StoreError> {
        let now = now_ms();
        let finished = (end.status != JobStatus::Queued).then_some(now);
        with_pool!(self, pool => {
            sqlx::query(
                "UPDATE training_jobs SET status = $2, error = $3, metrics = $4, \
                 finished_at_ms = $5, updated_at_ms = $6, progress = $7 WHERE id = $1",
            )
            .bind(id)
            .bind(end.status.as_str())
            .bind(&end.error)
            .bind(&end.metrics)
            .bind(finished)
            .bind(now)
            .bind(&end.progress)
            .execute(pool)
            .await
            .map(|r| r.rows_affected())
        })?;
        Ok(())
    }

    /// Ends a job with its model, in one transaction: the model row, the optional
    /// activation and the job's `succeeded` status (with its last progress) are written
    /// together or not at all.
    pub async fn finish_job_with_model(
        &self,
        id: &str,
        model: &NewModel,
        activate: bool,
        job_metrics: &str,
        progress: &str,
    ) -> Result<i64, StoreError> {
        let now = now_ms();
        let version = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            let version = insert_model!(&mut tx, model, activate, now);
            sqlx::query(
                "UPDATE training_jobs SET status = 'succeeded', model_version = $2, \
                 metrics = $3, error = NULL, finished_at_ms = $4, updated_at_ms = $4, \
                 progress = $5 WHERE id = $1",
            )
            .bind(id)
            .bind(version)
            .bind(job_metrics)
            .bind(now)
            .bind(progress)
            .execute(&mut *tx)
            .await?;
            tx.commit().await?;
            version
        });
        Ok(version)
    }

    /// Asks a job to stop: a queued job is cancelled at once, a running one is flagged
    /// (its runner stops it). Returns the job as it now stands.
    pub async fn request_cancel(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        let now = now_ms();
        with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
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
            tx.commit().await?;
        });
        self.get_job(id).await
    }

    /// At startup: jobs left `running` by a process that died go back to the queue (showing
    /// `queued` progress again), or fail once they have been interrupted `max_attempts`
    /// times. Returns the queued job ids, oldest first.
    pub async fn recover_jobs(&self, max_attempts: i64) -> Result<Vec<String>, StoreError> {
        let now = now_ms();
        let rows: Vec<(String,)> = with_pool!(self, pool => {
            let mut tx = pool.begin().await?;
            sqlx::query(
                "UPDATE training_jobs SET status = 'failed', finished_at_ms = $2, updated_at_ms = $2, \
                 error = 'interrupted: the server stopped while this job was running, ' \
                 || CAST(attempts AS TEXT) || ' times' \
                 WHERE status = 'running' AND attempts >= $1",
            )
            .bind(max_attempts)
            .bind(now)
            .execute(&mut *tx)
            .await?;
            sqlx::query(
                "UPDATE training_jobs SET status = CASE WHEN cancel_requested THEN 'cancelled' \
                 ELSE 'queued' END, progress = CASE WHEN cancel_requested THEN progress \
                 ELSE $2 END, updated_at_ms = $1 WHERE status = 'running'",
            )
            .bind(now)
            .bind(INITIAL_PROGRESS)
            .execute(&mut *tx)
            .await?;
            let rows = sqlx::query_as(
                "SELECT id FROM training_jobs WHERE status = 'queued' ORDER BY created_at_ms, id",
            )
            .fetch_all(&mut *tx)
            .await?;
            tx.commit().await?;
            rows
        });
        Ok(rows.into_iter().map(|(id,)| id).collect())
    }

    /// Inserts a job row as given (tests of restart recovery write a `running` job).
    pub async fn insert_job_row(&self, job: &JobRow) -> Result<(), StoreError> {
        let sql = format!(
            "INSERT INTO training_jobs ({JOB_COLUMNS}) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13)"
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
                .execute(pool)
                .await
                .map(|r| r.rows_affected())
        })?;
        Ok(())
    }
}

const INSERT_MODEL: &str = "INSERT INTO models (created_at_ms, format_version, job_id, \
     metadata, metrics, artifact, active) VALUES ($1, $2, $3, $4, $5, $6, $7) RETURNING version";
