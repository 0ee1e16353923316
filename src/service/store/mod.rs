//! Persistence: one [`Store`] over SQLite and PostgreSQL, chosen by the URL scheme.
//!
//! The SQL is shared (both accept `$n` placeholders, `ON CONFLICT`, `RETURNING`); only the
//! DDL differs, in `migrations/sqlite` and `migrations/postgres`. Each method that writes
//! more than one row as one change does so in one transaction. The training jobs' queries
//! are in `jobs`, their tasks' in `tasks`, and the leases both hold in `lease`.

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
    #[error("cannot connect to PostgreSQL at {server}: {source}")]
    Connect { server: String, source: sqlx::Error },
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
    ($store:expr, $tx:expr, $model:expr, $activate:expr, $now:expr) => {{
        if $activate {
            if let Some(lock) = $store.activation_lock() {
                sqlx::query(lock).execute(&mut **$tx).await?;
            }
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
        if $activate {
            if let Some(notify) = $store.notify_sql(notify::MODEL_CHANNEL) {
                sqlx::query(notify).execute(&mut **$tx).await?;
            }
        }
        version
    }};
}

/// Inside the transaction `$tx`, whose first statement locked job `$id`'s row: ends a
/// running, planned job whose tasks say it is over (one failed; or none left to run, all
/// succeeded, or some cancelled). All succeeded: `$publish` (when given) builds the model,
/// stored and the job succeeded in this same transaction. Evaluates to how the job ended,
/// `None` when it goes on (or was not running).
macro_rules! settle_job {
    ($store:expr, $tx:expr, $id:expr, $now:expr, $publish:expr) => {{
        let sql = format!(
            "SELECT {} FROM training_jobs WHERE id = $1",
            jobs::JOB_COLUMNS
        );
        let job: Option<JobTuple> = sqlx::query_as(&sql)
            .bind($id)
            .fetch_optional(&mut **$tx)
            .await?;
        let job = job.map(JobRow::try_from).transpose()?;
        let publish: Option<Publish<'_>> = $publish;
        match job {
            Some(job) if job.status == JobStatus::Running && job.plan.is_some() => {
                let sql = format!(
                    "SELECT {} FROM training_tasks WHERE job_id = $1 ORDER BY station_code",
                    tasks::TASK_COLUMNS
                );
                let rows: Vec<TaskTuple> =
                    sqlx::query_as(&sql).bind($id).fetch_all(&mut **$tx).await?;
                let rows = rows
                    .into_iter()
                    .map(TaskRow::try_from)
                    .collect::<Result<Vec<_>, _>>()?;
                let mut settle = tasks::settlement(&rows);
                if let (Some(tasks::Settle::Publish), Some(publish)) = (&settle, publish) {
                    let active: Option<(i64, String)> =
                        sqlx::query_as("SELECT version, artifact FROM models WHERE active")
                            .fetch_optional(&mut **$tx)
                            .await?;
                    let active = active.as_ref().map(|(version, artifact)| ActiveArtifact {
                        version: *version,
                        artifact,
                    });
                    settle = Some(match publish(&job, &rows, active) {
                        Ok(publication) => tasks::Settle::Published(publication),
                        Err(reason) => tasks::Settle::Fail(reason),
                    });
                }
                match settle {
                    None | Some(tasks::Settle::Publish) => None,
                    Some(tasks::Settle::Fail(reason)) => {
                        sqlx::query(tasks::FAIL_JOB)
                            .bind($id)
                            .bind(&reason)
                            .bind($now)
                            .execute(&mut **$tx)
                            .await?;
                        sqlx::query(CANCEL_QUEUED_TASKS)
                            .bind($id)
                            .bind($now)
                            .execute(&mut **$tx)
                            .await?;
                        Some(JobEnded {
                            status: JobStatus::Failed,
                            model_version: None,
                            activated: false,
                        })
                    }
                    Some(tasks::Settle::Cancel) => {
                        sqlx::query(tasks::CANCEL_JOB)
                            .bind($id)
                            .bind($now)
                            .execute(&mut **$tx)
                            .await?;
                        Some(JobEnded {
                            status: JobStatus::Cancelled,
                            model_version: None,
                            activated: false,
                        })
                    }
                    Some(tasks::Settle::Published(p)) => {
                        let version = insert_model!($store, $tx, &p.model, p.activate, $now);
                        sqlx::query(tasks::SUCCEED_JOB)
                            .bind($id)
                            .bind(version)
                            .bind(&p.metrics)
                            .bind($now)
                            .bind(&p.progress)
                            .execute(&mut **$tx)
                            .await?;
                        Some(JobEnded {
                            status: JobStatus::Succeeded,
                            model_version: Some(version),
                            activated: p.activate,
                        })
                    }
                }
            }
            _ => None,
        }
    }};
}

/// Cancels a job's queued tasks (`$1` the job, `$2` now).
const CANCEL_QUEUED_TASKS: &str = "UPDATE training_tasks SET status = 'cancelled', \
     finished_at_ms = $2, updated_at_ms = $2 WHERE job_id = $1 AND status = 'queued'";

// Declared after the macros above, which they use.
mod history_pages;
mod jobs;
mod lease;
mod notify;
mod tasks;

pub use notify::{Listener, Notice};

pub use history_pages::{HistoryKey, HistoryPage, HistoryQuery, HistorySummary};

const MODEL_COLUMNS: &str =
    "version, created_at_ms, format_version, job_id, metadata, metrics, active";
const HISTORY_COLUMNS: &str =
    "route_id, station_code, route_date, label, stop_count, has_travel_times, travel_time_source, content";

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
            // One direct connection first: the pool retries for its acquire timeout and
            // then says only "pool timed out"; a direct attempt says why (refused, unknown
            // host, authentication) at once.
            match <sqlx::PgConnection as sqlx::Connection>::connect_with(&options).await {
                Ok(probe) => {
                    let _ = sqlx::Connection::close(probe).await;
                }
                Err(source) => {
                    let server = format!("{}:{}", options.get_host(), options.get_port());
                    return Err(StoreError::Connect { server, source });
                }
            }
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
             label, stop_count, has_travel_times, travel_time_source, content, created_at_ms, \
             updated_at_ms) \
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $9) \
             ON CONFLICT (route_id) DO UPDATE SET station_code = excluded.station_code, \
             route_date = excluded.route_date, label = excluded.label, \
             stop_count = excluded.stop_count, has_travel_times = excluded.has_travel_times, \
             travel_time_source = excluded.travel_time_source, \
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
                    .bind(r.travel_time_source.map(StoredTimes::as_str))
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
             AND ($3 IS NULL OR station_code = $3) ORDER BY route_id"
        );
        // One station (a station's training task): only its rows are read.
        let one = match filter.stations.as_deref() {
            Some([one]) => Some(one.as_str()),
            _ => None,
        };
        let rows: Vec<HistoryTuple> = with_pool!(self, pool => {
            sqlx::query_as(&sql)
                .bind(&filter.from_date)
                .bind(&filter.to_date)
                .bind(one)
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
            let version = insert_model!(self, &mut tx, model, activate, now_ms());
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
            if let Some(lock) = self.activation_lock() {
                sqlx::query(lock).execute(&mut *tx).await?;
            }
            sqlx::query("UPDATE models SET active = FALSE WHERE active AND version <> $1")
                .bind(version)
                .execute(&mut *tx)
                .await?;
            let done = sqlx::query("UPDATE models SET active = TRUE WHERE version = $1")
                .bind(version)
                .execute(&mut *tx)
                .await?;
            if let Some(notify) = self.notify_sql(notify::MODEL_CHANNEL) {
                sqlx::query(notify).execute(&mut *tx).await?;
            }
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
}

/// Serializes changes of the active model on PostgreSQL. The key is any constant no other
/// code of this database locks; this one is "RLAM" in ASCII.
const ACTIVATION_LOCK: &str = "SELECT pg_advisory_xact_lock(1380729165)";

impl Store {
    /// Taken first in every transaction that changes which model is active. Two such
    /// transactions interleaving on PostgreSQL (read committed) each miss the other's
    /// newly active row in their deactivating UPDATE and one then breaks the unique index
    /// `models_one_active`; the transaction-scoped advisory lock makes the second wait for
    /// the first to commit, after which its statements see the first's row. SQLite needs
    /// nothing: its first write takes the database's one write lock until commit.
    ///
    /// The statement to run, or `None` when none is needed. (A no-op statement would not do
    /// on SQLite: a transaction that reads first and writes later can fail to upgrade its
    /// lock with `SQLITE_BUSY_SNAPSHOT`, which the busy timeout does not retry.)
    fn activation_lock(&self) -> Option<&'static str> {
        match self {
            Store::Postgres(_) => Some(ACTIVATION_LOCK),
            Store::Sqlite(_) => None,
        }
    }

    /// SQLite: `ok`, or the first problem `PRAGMA quick_check` finds (damaged pages,
    /// broken b-trees; it skips the slower index-content checks of `integrity_check`), or
    /// why the check could not run. PostgreSQL: `not_checked` (it has its own checksums).
    pub async fn integrity(&self) -> String {
        match self {
            Store::Sqlite(pool) => {
                let rows: Result<Vec<(String,)>, sqlx::Error> =
                    sqlx::query_as("PRAGMA quick_check(1)")
                        .fetch_all(pool)
                        .await;
                match rows {
                    Ok(rows) => rows.into_iter().next().map_or_else(
                        || "PRAGMA quick_check answered nothing".to_owned(),
                        |(first,)| first,
                    ),
                    Err(err) => format!("PRAGMA quick_check failed: {err}"),
                }
            }
            Store::Postgres(_) => INTEGRITY_NOT_CHECKED.to_owned(),
        }
    }
}

/// [`Store::integrity`] of an intact SQLite file.
pub const INTEGRITY_OK: &str = "ok";
/// [`Store::integrity`] on PostgreSQL.
pub const INTEGRITY_NOT_CHECKED: &str = "not_checked";

const INSERT_MODEL: &str = "INSERT INTO models (created_at_ms, format_version, job_id, \
     metadata, metrics, artifact, active) VALUES ($1, $2, $3, $4, $5, $6, $7) RETURNING version";

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_refused_postgres_connection_says_so() {
        // Port 1 on loopback: nothing listens there, the connection is refused at once.
        let err = Store::connect("postgres://postgres@127.0.0.1:1/test")
            .await
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            err.starts_with("cannot connect to PostgreSQL at 127.0.0.1:1:"),
            "{err}"
        );
        assert!(!err.contains("pool timed out"), "{err}");
    }
}
