//! Building and running the server: `Application::build` binds the port (0 picks one, as
//! the tests do), `run_until_stopped` serves until Ctrl-C, SIGTERM or [`Shutdown::trigger`],
//! then drains in-flight requests.

use super::config::{JobLeases, ServiceConfig};
use super::engine::{default_engine, parse_model, RouteEngine};
use super::http::router;
use super::model_sync::ModelSync;
use super::served::{serve_model, ModelSlot, ServedModel};
use super::state::{AppState, Inner};
use super::store::{Store, StoreError};
use super::telemetry::metrics_handle;
use super::training::{JobRunner, Workers};
use arc_swap::ArcSwapOption;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::{Notify, Semaphore};

#[derive(Debug, thiserror::Error)]
pub enum StartupError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("cannot listen on `{bind}`: {source}")]
    Bind {
        bind: String,
        source: std::io::Error,
    },
    #[error("model file `{path}`: {detail}")]
    ModelFile { path: String, detail: String },
    #[error(transparent)]
    Demo(#[from] super::demo::DemoError),
    #[error("{0}")]
    JobLeases(String),
    #[error("{0}")]
    Connections(String),
    #[error("{0}")]
    ModelSync(String),
    #[error("{0}")]
    Osrm(String),
}

/// Stops a running [`Application`] gracefully, from anywhere.
#[derive(Clone, Debug, Default)]
pub struct Shutdown(Arc<Notify>);

impl Shutdown {
    pub fn trigger(&self) {
        self.0.notify_one();
    }
}

pub struct Application {
    listener: TcpListener,
    addr: SocketAddr,
    state: AppState,
    shutdown: Shutdown,
    /// The model check and the listener ([`ModelSync::start`]), stopped at shutdown.
    sync_tasks: Vec<tokio::task::JoinHandle<()>>,
}

impl Application {
    /// Connects the database (migrating it), loads the model, starts the training threads
    /// (which at once take up queued jobs and those whose replica's lease ran out) and
    /// binds the port, with the engine `serve` uses.
    pub async fn build(config: ServiceConfig) -> Result<Application, StartupError> {
        Self::build_with_engine(config, default_engine()).await
    }

    pub async fn build_with_engine(
        config: ServiceConfig,
        engine: Arc<dyn RouteEngine>,
    ) -> Result<Application, StartupError> {
        if let Some(problem) = config.job_leases.problem() {
            return Err(StartupError::JobLeases(problem));
        }
        if let Some(problem) = config.connections.problem() {
            return Err(StartupError::Connections(problem));
        }
        if let Some(problem) = config.model_sync.problem() {
            return Err(StartupError::ModelSync(problem));
        }
        if let Some(problem) = config.osrm.as_ref().and_then(|o| o.problem()) {
            return Err(StartupError::Osrm(problem));
        }
        // Not asked at start-up: an engine that starts after this server (or restarts) is
        // used from its first answer, and until then routes fall back as configured.
        let osrm = config
            .osrm
            .clone()
            .map(|o| Arc::new(super::travel::OsrmSource::new(o)));
        let store = Store::connect(&config.database_url).await?;
        // Damaged pages pass the migrations (they read a few pages) and would otherwise
        // surface as 500s on whichever request reads them. Coming up not ready, rather
        // than refusing to start, lets an operator still read /readyz and the log.
        let database_integrity = store.integrity().await;
        if !matches!(
            database_integrity.as_str(),
            super::store::INTEGRITY_OK | super::store::INTEGRITY_NOT_CHECKED
        ) {
            tracing::error!(
                problem = %database_integrity,
                "the SQLite database failed PRAGMA quick_check: not ready until it is repaired (sqlite3 .recover) and the server restarted"
            );
        }
        if config.demo {
            super::demo::prepare(&store, &engine, config.speed_mps).await?;
        }
        let slot: ModelSlot = Arc::new(ArcSwapOption::empty());
        let follows = config.model_file.is_none();
        let sync = ModelSync::new(
            slot.clone(),
            store.clone(),
            config.model_sync.clone(),
            follows,
        );
        if follows {
            sync.refresh().await;
            if slot.load().is_none() {
                tracing::warn!("no active model loaded from the database: POST /route answers 503 until one is trained or activated");
            }
        } else {
            load_model_file(&config, &slot).await?;
        }
        let listener =
            TcpListener::bind(&config.bind)
                .await
                .map_err(|source| StartupError::Bind {
                    bind: config.bind.clone(),
                    source,
                })?;
        let addr = listener.local_addr().map_err(|source| StartupError::Bind {
            bind: config.bind.clone(),
            source,
        })?;
        let jobs = JobRunner::start(
            store.clone(),
            engine.clone(),
            sync.clone(),
            Workers {
                count: config.training_workers,
                leases: JobLeases {
                    replica_id: Some(replica_id(&config.job_leases, addr)),
                    ..config.job_leases.clone()
                },
                speed_mps: config.speed_mps,
            },
        )?;
        let waker = jobs.waker();
        let sync_tasks = sync.start(move || waker.wake_all());
        let solves = Arc::new(Semaphore::new(config.limits.max_concurrent_solves.max(1)));
        let uploads = Arc::new(Semaphore::new(config.limits.max_concurrent_uploads.max(1)));
        let state = AppState(Arc::new(Inner {
            config,
            store,
            engine,
            model: slot,
            sync,
            solves,
            uploads,
            queue_depth: AtomicI64::new(0),
            waiting_solves: AtomicI64::new(0),
            mean_solve_s: AtomicU64::new(0),
            database_integrity,
            jobs,
            draining: AtomicBool::new(false),
            metrics: metrics_handle(),
            osrm,
        }));
        Ok(Application {
            listener,
            addr,
            state,
            shutdown: Shutdown::default(),
            sync_tasks,
        })
    }

    pub fn port(&self) -> u16 {
        self.addr.port()
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// A handle that stops the server gracefully.
    pub fn shutdown_handle(&self) -> Shutdown {
        self.shutdown.clone()
    }

    /// The store the server uses (tests inspect and prepare it).
    pub fn store(&self) -> Store {
        self.state.store.clone()
    }

    /// Serves until stopped, then finishes in-flight requests (up to the configured
    /// grace), stops training jobs (they go back to the queue, for another replica or the
    /// next start) and closes the store.
    pub async fn run_until_stopped(self) -> std::io::Result<()> {
        let Application {
            listener,
            state,
            shutdown,
            addr,
            sync_tasks,
        } = self;
        tracing::info!(%addr, backend = state.store.backend(), "routelore listening");
        let upkeep = tokio::spawn({
            let handle = state.metrics.clone();
            async move {
                let mut tick = tokio::time::interval(Duration::from_secs(5));
                loop {
                    tick.tick().await;
                    handle.run_upkeep();
                }
            }
        });
        let (drained_tx, drained_rx) = tokio::sync::oneshot::channel::<()>();
        let app = router(state.clone());
        let server = tokio::spawn(super::conn::serve(
            listener,
            app,
            state.config.connections.clone(),
            async move {
                let _ = drained_rx.await;
            },
        ));
        stop_signal(&shutdown).await;
        state.draining.store(true, Ordering::SeqCst);
        tracing::info!("shutting down: draining in-flight requests");
        let _ = drained_tx.send(());
        let grace = state.config.shutdown_grace;
        let served = match tokio::time::timeout(grace, server).await {
            Ok(Ok(result)) => result,
            Ok(Err(join)) => Err(std::io::Error::other(join)),
            Err(_) => {
                tracing::warn!(?grace, "in-flight requests did not finish in time");
                Ok(())
            }
        };
        upkeep.abort();
        for task in sync_tasks {
            task.abort();
        }
        let jobs_state = state.clone();
        let _ = tokio::task::spawn_blocking(move || jobs_state.jobs.shutdown(grace)).await;
        state.store.close().await;
        tracing::info!("stopped");
        served
    }
}

/// Serves `--model FILE` (the database's active model is then not followed).
async fn load_model_file(config: &ServiceConfig, slot: &ModelSlot) -> Result<(), StartupError> {
    let Some(path) = &config.model_file else {
        return Ok(());
    };
    let file_error = |detail: String| StartupError::ModelFile {
        path: path.display().to_string(),
        detail,
    };
    let text = tokio::fs::read_to_string(path)
        .await
        .map_err(|e| file_error(e.to_string()))?;
    let model = parse_model(&text).map_err(|e| file_error(e.to_string()))?;
    serve_model(
        slot,
        ServedModel {
            version: None,
            model,
        },
    );
    Ok(())
}

async fn stop_signal(shutdown: &Shutdown) {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
        () = shutdown.0.notified() => {},
    }
}

/// The owner id of this replica's job leases: `--replica-id` when given, else the host's
/// name and the address this process listens on. Two live processes cannot listen on one
/// host's address, so the default is unique among live replicas, and a replica restarted
/// on the same host and port (a crash, then a restart) gets its id back and takes its own
/// interrupted jobs back at once instead of waiting out their lease. Were it shared after
/// all (two hosts set to one name, each behind its own network namespace), a job would at
/// worst be restarted: claims are fenced by their attempt number too.
fn replica_id(leases: &JobLeases, addr: SocketAddr) -> String {
    if let Some(id) = &leases.replica_id {
        return id.clone();
    }
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|name| name.trim().to_owned())
        .filter(|name| !name.is_empty())
        .unwrap_or_else(|| "localhost".to_owned());
    format!("{host}@{addr}")
}
