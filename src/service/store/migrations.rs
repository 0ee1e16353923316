//! The SQL migrations under `migrations/<backend>/`, embedded in the binary (so a deployed
//! server needs no files beside it) and applied by sqlx's migrator at startup.

use sqlx::error::BoxDynError;
use sqlx::migrate::{Migration, MigrationSource, MigrationType, Migrator};
use std::borrow::Cow;
use std::future::Future;
use std::pin::Pin;

/// (version, description, SQL), in version order. A test checks this list against the
/// files on disk, so a new migration file cannot be forgotten here.
type Embedded = &'static [(i64, &'static str, &'static str)];

pub(super) const SQLITE: Embedded = &[
    (
        1,
        "initial",
        include_str!("../../../migrations/sqlite/0001_initial.sql"),
    ),
    (
        2,
        "job_leases",
        include_str!("../../../migrations/sqlite/0002_job_leases.sql"),
    ),
    (
        3,
        "training_tasks",
        include_str!("../../../migrations/sqlite/0003_training_tasks.sql"),
    ),
    (
        4,
        "history_newest",
        include_str!("../../../migrations/sqlite/0004_history_newest.sql"),
    ),
    (
        5,
        "history_travel_time_source",
        include_str!("../../../migrations/sqlite/0005_history_travel_time_source.sql"),
    ),
];

pub(super) const POSTGRES: Embedded = &[
    (
        1,
        "initial",
        include_str!("../../../migrations/postgres/0001_initial.sql"),
    ),
    (
        2,
        "job_leases",
        include_str!("../../../migrations/postgres/0002_job_leases.sql"),
    ),
    (
        3,
        "training_tasks",
        include_str!("../../../migrations/postgres/0003_training_tasks.sql"),
    ),
    (
        4,
        "history_newest",
        include_str!("../../../migrations/postgres/0004_history_newest.sql"),
    ),
    (
        5,
        "history_travel_time_source",
        include_str!("../../../migrations/postgres/0005_history_travel_time_source.sql"),
    ),
];

#[derive(Debug)]
struct Source(Embedded);

impl<'s> MigrationSource<'s> for Source {
    fn resolve(
        self,
    ) -> Pin<Box<dyn Future<Output = Result<Vec<Migration>, BoxDynError>> + Send + 's>> {
        let migrations = self
            .0
            .iter()
            .map(|&(version, description, sql)| {
                Migration::new(
                    version,
                    Cow::Borrowed(description),
                    MigrationType::Simple,
                    Cow::Borrowed(sql),
                    false,
                )
            })
            .collect();
        Box::pin(async move { Ok(migrations) })
    }
}

pub(super) async fn migrator(embedded: Embedded) -> Result<Migrator, sqlx::migrate::MigrateError> {
    Migrator::new(Source(embedded)).await
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::str::FromStr;

    fn on_disk(backend: &str) -> Vec<String> {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("migrations")
            .join(backend);
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".sql"))
            .collect();
        names.sort();
        names
    }

    fn embedded_names(list: Embedded) -> Vec<String> {
        list.iter()
            .map(|(v, d, _)| format!("{v:04}_{d}.sql"))
            .collect()
    }

    #[test]
    fn every_migration_file_is_embedded() {
        assert_eq!(embedded_names(SQLITE), on_disk("sqlite"));
        assert_eq!(embedded_names(POSTGRES), on_disk("postgres"));
    }

    /// A job a server from before leases was running when it died (columns of 0001 only).
    const OLD_RUNNING_JOB: &str = "INSERT INTO training_jobs (id, status, request, progress, \
         attempts, created_at_ms, started_at_ms, updated_at_ms) \
         VALUES ('old', 'running', '{}', '{}', 1, 1, 1, 1)";

    /// Two routes stored before travel_time_source (0005): one with its upload's matrix,
    /// one without.
    const OLD_ROUTES: &str = "INSERT INTO history_routes (route_id, station_code, stop_count, \
         has_travel_times, content, created_at_ms, updated_at_ms) \
         VALUES ('with', 'D1', 2, TRUE, '{}', 1, 1), ('without', 'D1', 2, FALSE, '{}', 1, 1)";

    /// Applies only 0001 to `$pool`, writes [`OLD_RUNNING_JOB`] and [`OLD_ROUTES`] and
    /// closes the pool.
    macro_rules! at_0001 {
        ($pool:expr, $embedded:expr) => {
            migrator(&$embedded[..1])
                .await
                .unwrap()
                .run(&$pool)
                .await
                .unwrap();
            sqlx::query(OLD_RUNNING_JOB).execute(&$pool).await.unwrap();
            sqlx::query(OLD_ROUTES).execute(&$pool).await.unwrap();
            $pool.close().await;
        };
    }

    /// The current store opens a database that only 0001 was applied to: the job it holds
    /// reads back without a lease, and is recovered as one whose replica is gone; its
    /// routes' matrices read as their uploads' own (every matrix stored then was).
    async fn check_upgraded(url: &str) {
        use crate::service::store::StoredTimes;
        let store = crate::service::store::Store::connect(url).await.unwrap();
        for (id, source) in [("with", Some(StoredTimes::Request)), ("without", None)] {
            let route = store.history_route(id).await.unwrap().unwrap();
            assert_eq!(route.travel_time_source, source, "{id}");
        }
        let job = store.get_job("old").await.unwrap().unwrap();
        assert_eq!((job.lease_owner, job.lease_expires_at_ms), (None, None));
        let recovery = store.recover_jobs(3).await.unwrap();
        assert_eq!(recovery.requeued, ["old"]);
        assert_eq!(recovery.queued, ["old"]);
        store.close().await;
    }

    #[tokio::test]
    async fn a_sqlite_database_at_0001_migrates() {
        use sqlx::sqlite::{SqliteConnectOptions, SqlitePool};
        let dir = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}", dir.path().join("old.db").display());
        let options = SqliteConnectOptions::from_str(&url)
            .unwrap()
            .create_if_missing(true);
        let pool = SqlitePool::connect_with(options).await.unwrap();
        at_0001!(pool, SQLITE);
        check_upgraded(&url).await;
    }

    /// Against ROUTELORE_TEST_POSTGRES_URL's server, in a database of its own; skipped
    /// without it.
    #[tokio::test]
    async fn a_postgres_database_at_0001_migrates() {
        let Some(admin) = std::env::var("ROUTELORE_TEST_POSTGRES_URL")
            .ok()
            .filter(|u| !u.is_empty())
        else {
            eprintln!("postgres test SKIPPED: set ROUTELORE_TEST_POSTGRES_URL to run it");
            return;
        };
        let name = format!("routelore_migrate_{}", uuid::Uuid::new_v4().simple());
        let server = sqlx::PgPool::connect(&admin).await.unwrap();
        let create = format!("CREATE DATABASE {name}");
        sqlx::query(&create).execute(&server).await.unwrap();
        let url = format!("{}/{name}", admin.rsplit_once('/').unwrap().0);
        let pool = sqlx::PgPool::connect(&url).await.unwrap();
        at_0001!(pool, POSTGRES);
        check_upgraded(&url).await;
        let drop = format!("DROP DATABASE {name} WITH (FORCE)");
        sqlx::query(&drop).execute(&server).await.unwrap();
        server.close().await;
    }
}
