//! Fresh databases per test: a SQLite file in a temp dir, or a PostgreSQL database of its
//! own (with `backend_tests!`, which declares each test once per backend).

/// Which database a test runs against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

/// Declares one test per backend: `name::sqlite` and `name::postgres`. The PostgreSQL one
/// skips (saying so) without ROUTELORE_TEST_POSTGRES_URL, and fails instead when
/// ROUTELORE_REQUIRE_POSTGRES=1 (as in CI).
#[macro_export]
macro_rules! backend_tests {
    ($($name:ident),* $(,)?) => {$(
        mod $name {
            use $crate::helpers::Backend;
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn sqlite() {
                super::$name(Backend::Sqlite).await;
            }
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn postgres() {
                if $crate::helpers::postgres_url().is_some() {
                    super::$name(Backend::Postgres).await;
                }
            }
        }
    )*};
}

/// The PostgreSQL server for tests, or `None` (the test then skips, or fails when
/// PostgreSQL is required).
pub fn postgres_url() -> Option<String> {
    match std::env::var("ROUTELORE_TEST_POSTGRES_URL") {
        Ok(url) if !url.is_empty() => Some(url),
        _ => {
            assert!(
                std::env::var("ROUTELORE_REQUIRE_POSTGRES").as_deref() != Ok("1"),
                "ROUTELORE_REQUIRE_POSTGRES=1 but ROUTELORE_TEST_POSTGRES_URL is not set"
            );
            eprintln!("postgres test SKIPPED: set ROUTELORE_TEST_POSTGRES_URL to run it");
            None
        }
    }
}

/// A fresh database: a SQLite file in a temp dir, or a PostgreSQL database of its own,
/// dropped when this value is.
pub struct TestDb {
    pub url: String,
    _dir: tempfile::TempDir,
    postgres: Option<(String, String)>,
}

impl TestDb {
    pub async fn new(backend: Backend) -> TestDb {
        let dir = tempfile::tempdir().expect("temp dir");
        match backend {
            Backend::Sqlite => TestDb {
                url: format!("sqlite://{}", dir.path().join("test.db").display()),
                _dir: dir,
                postgres: None,
            },
            Backend::Postgres => {
                let admin = postgres_url().expect("postgres url");
                let name = format!("routelore_test_{}", uuid::Uuid::new_v4().simple());
                let pool = sqlx::PgPool::connect(&admin)
                    .await
                    .expect("connect to postgres");
                sqlx::query(&format!("CREATE DATABASE {name}"))
                    .execute(&pool)
                    .await
                    .expect("create test database");
                pool.close().await;
                let (base, _) = admin.rsplit_once('/').expect("postgres url has a database");
                TestDb {
                    url: format!("{base}/{name}"),
                    _dir: dir,
                    postgres: Some((admin, name)),
                }
            }
        }
    }
}

impl Drop for TestDb {
    fn drop(&mut self) {
        let Some((admin, name)) = self.postgres.take() else {
            return;
        };
        // Drop may run inside the test's runtime: do the async cleanup on a thread of its own.
        let _ = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .expect("runtime");
            rt.block_on(async {
                if let Ok(pool) = sqlx::PgPool::connect(&admin).await {
                    let _ = sqlx::query(&format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)"))
                        .execute(&pool)
                        .await;
                    pool.close().await;
                }
            });
        })
        .join();
    }
}
