//! Starting the real server: in this test process (`spawn_app`, `spawn_with`) or as a
//! `routelore serve` process of its own (`ServerProcess`).

use super::client::Client;
use super::db::TestDb;
use super::engine::TestEngine;
use super::fixtures::counts_model;
use routelore::service::engine::RouteEngine;
use routelore::service::{Application, JobLeases, ServiceConfig, Shutdown, Store};
use serde_json::Value;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The service built and run in this test process.
pub struct TestApp {
    client: Client,
    pub store: Store,
    shutdown: Shutdown,
    server: Option<tokio::task::JoinHandle<std::io::Result<()>>>,
}

/// Test configuration: port 0, small limits so limit tests stay cheap.
pub fn test_config(database_url: &str) -> ServiceConfig {
    let mut config = ServiceConfig {
        bind: "127.0.0.1:0".into(),
        database_url: database_url.to_owned(),
        shutdown_grace: Duration::from_secs(5),
        ..ServiceConfig::default()
    };
    config.limits.max_body_bytes = 2 * 1024 * 1024;
    config
}

/// [`test_config`] with job leases short enough for tests to see them run out and swept.
pub fn short_leases_config(database_url: &str) -> ServiceConfig {
    let mut config = test_config(database_url);
    config.job_leases = JobLeases {
        lease: Duration::from_millis(1_000),
        renew_every: Duration::from_millis(200),
        sweep_every: Duration::from_millis(100),
        replica_id: None,
    };
    config
}

pub async fn spawn_app(db: &TestDb) -> TestApp {
    spawn_with(test_config(&db.url), Arc::new(TestEngine::default())).await
}

pub async fn spawn_with(config: ServiceConfig, engine: Arc<dyn RouteEngine>) -> TestApp {
    let app = Application::build_with_engine(config, engine)
        .await
        .expect("build app");
    let addr = app.local_addr();
    let store = app.store();
    let shutdown = app.shutdown_handle();
    let server = tokio::spawn(app.run_until_stopped());
    TestApp {
        client: Client { addr },
        store,
        shutdown,
        server: Some(server),
    }
}

impl TestApp {
    /// Stores [`counts_model`] and activates it over HTTP (`POST /models/{v}/activate`);
    /// its version.
    pub async fn activate_counts_model(&self) -> i64 {
        let version = self
            .store
            .insert_model(&counts_model(), false)
            .await
            .unwrap();
        let activate = format!("/models/{version}/activate");
        let activated = self.post_raw(&activate, "application/json", b"").await;
        assert_eq!(activated.status, 200, "{}", activated.text());
        version
    }

    /// Stops the server gracefully and waits for it.
    pub async fn stop(mut self) {
        self.shutdown.trigger();
        if let Some(server) = self.server.take() {
            let _ = tokio::time::timeout(Duration::from_secs(10), server).await;
        }
    }
}

impl std::ops::Deref for TestApp {
    type Target = Client;

    fn deref(&self) -> &Client {
        &self.client
    }
}

/// `routelore serve` in a process of its own (another replica on the same database), killed
/// when dropped.
pub struct ServerProcess {
    client: Client,
    child: std::process::Child,
    /// Every JSON log line the server has written so far.
    logs: Arc<std::sync::Mutex<Vec<Value>>>,
}

impl ServerProcess {
    /// Starts the binary on a free port and waits until it says where it listens.
    pub fn start(database_url: &str) -> ServerProcess {
        Self::start_with(database_url, &[])
    }

    /// As [`ServerProcess::start`], with more `serve` flags.
    pub fn start_with(database_url: &str, flags: &[&str]) -> ServerProcess {
        use std::io::BufRead;
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_routelore"))
            .args([
                "serve",
                "--bind",
                "127.0.0.1:0",
                "--database-url",
                database_url,
            ])
            .args(flags)
            .env("RUST_LOG", "info")
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("start routelore serve");
        let stdout = child.stdout.take().expect("stdout");
        let (sender, receiver) = std::sync::mpsc::channel();
        let logs: Arc<std::sync::Mutex<Vec<Value>>> = Arc::default();
        let kept = logs.clone();
        // Reads the log to the end, so the server never blocks on a full pipe.
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
            {
                let log: Value = serde_json::from_str(&line).unwrap_or_default();
                if log["fields"]["message"] == "routelore listening" {
                    let _ = sender.send(log["fields"]["addr"].as_str().map(str::to_owned));
                }
                kept.lock().unwrap_or_else(|e| e.into_inner()).push(log);
            }
        });
        let addr = receiver
            .recv_timeout(Duration::from_secs(30))
            .ok()
            .flatten()
            .and_then(|a| a.parse().ok())
            .expect("the server logs its address");
        ServerProcess {
            client: Client { addr },
            child,
            logs,
        }
    }

    /// Kills the process with SIGKILL (no shutdown of any kind) and reaps it.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Waits (10 s at most) for a log line that `matches`, and returns it.
    pub async fn wait_for_log(&self, matches: impl Fn(&Value) -> bool) -> Option<Value> {
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            let found = self
                .logs
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .iter()
                .find(|log| matches(log))
                .cloned();
            if found.is_some() {
                return found;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        None
    }
}

impl std::ops::Deref for ServerProcess {
    type Target = Client;

    fn deref(&self) -> &Client {
        &self.client
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
