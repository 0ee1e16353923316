//! Keeping the served model the database's active one, on every replica.
//!
//! Whatever changes the active model (an activation, a rollback, a training job's
//! publish, on any replica) sends a PostgreSQL notification in its own transaction; each
//! replica listens and, on one, reads the active version and loads it if it is not the one
//! it serves. Notifications are lost while the listening connection is down, so every
//! replica also reads the active version every `--model-check-ms` (the safety net, and the
//! only path on SQLite). Loads are serialized with local activations, so an older version
//! read before a newer one was served locally never replaces it. A version that cannot be
//! loaded leaves the previous model serving: `/readyz` says why and
//! `routelore_model_behind` is 1 until a later check loads the active version.

use super::config::ModelSyncConfig;
use super::engine::parse_model;
use super::served::{serve_model, ModelSlot, ServedModel};
use super::store::{Notice, Store};
use super::sync::lock;
use super::telemetry::{MODEL_BEHIND, MODEL_LOAD_FAILURES};
use serde::Serialize;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::task::JoinHandle;

/// How long the listener waits before connecting again after a failure.
const RECONNECT_AFTER: Duration = Duration::from_secs(1);

/// Whether this replica hears of changes at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Notifications {
    /// Listening on PostgreSQL.
    Listening,
    /// The listening connection is down; the periodic check still runs.
    Reconnecting,
    /// Turned off (`--model-notifications false`), or serving a `--model` file.
    Off,
    /// SQLite: one replica, nothing to hear.
    Unsupported,
}

/// What `/readyz` shows of the served model's agreement with the database.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SyncStatus {
    /// The database's active version at the last check.
    pub active_version: Option<i64>,
    /// Why the active version is not the one served (it could not be loaded).
    pub model_error: Option<String>,
    pub model_notifications: Notifications,
}

pub struct ModelSync {
    slot: ModelSlot,
    store: Store,
    config: ModelSyncConfig,
    /// False when serving a `--model` file: the database's active model is not followed.
    follows: bool,
    /// Held while a model is loaded from the database or served after a local activation.
    serving: tokio::sync::Mutex<()>,
    status: Mutex<SyncStatus>,
}

impl ModelSync {
    pub fn new(
        slot: ModelSlot,
        store: Store,
        config: ModelSyncConfig,
        follows: bool,
    ) -> Arc<ModelSync> {
        let notifications = match (&store, follows, config.notifications) {
            (_, false, _) | (Store::Postgres(_), true, false) => Notifications::Off,
            (Store::Sqlite(_), true, _) => Notifications::Unsupported,
            (Store::Postgres(_), true, true) => Notifications::Reconnecting,
        };
        Arc::new(ModelSync {
            slot,
            store,
            config,
            follows,
            serving: tokio::sync::Mutex::new(()),
            status: Mutex::new(SyncStatus {
                active_version: None,
                model_error: None,
                model_notifications: notifications,
            }),
        })
    }

    pub fn slot(&self) -> &ModelSlot {
        &self.slot
    }

    pub fn status(&self) -> SyncStatus {
        lock(&self.status).clone()
    }

    /// The version being served (`None`: none, or a `--model` file).
    pub fn serving_version(&self) -> Option<i64> {
        self.slot.load().as_ref().and_then(|m| m.version)
    }

    /// Serves a model this replica has just made active (its transaction committed).
    pub async fn serve(&self, version: i64, model: super::engine::Model) {
        let _serving = self.serving.lock().await;
        serve_model(
            &self.slot,
            ServedModel {
                version: Some(version),
                model,
            },
        );
        let mut status = lock(&self.status);
        status.active_version = Some(version);
        status.model_error = None;
        metrics::gauge!(MODEL_BEHIND).set(0.0);
    }

    /// Reads the database's active version and serves it unless it is served already.
    /// Nothing active: what is served stays (a replica never serves nothing).
    pub async fn refresh(&self) {
        let _serving = self.serving.lock().await;
        let active = match self.store.active_model_version().await {
            Ok(active) => active,
            Err(err) => {
                tracing::warn!(error = %err, "could not read the active model version");
                return;
            }
        };
        lock(&self.status).active_version = active;
        let Some(version) = active else {
            return;
        };
        let serving = self.serving_version();
        if serving == Some(version) {
            return;
        }
        match self.load(version).await {
            Ok(model) => {
                serve_model(
                    &self.slot,
                    ServedModel {
                        version: Some(version),
                        model,
                    },
                );
                lock(&self.status).model_error = None;
                metrics::gauge!(MODEL_BEHIND).set(0.0);
                tracing::info!(version, previous = ?serving, "serving the database's active model");
            }
            Err(error) => {
                metrics::counter!(MODEL_LOAD_FAILURES).increment(1);
                metrics::gauge!(MODEL_BEHIND).set(1.0);
                let mut status = lock(&self.status);
                if status.model_error.as_deref() != Some(error.as_str()) {
                    tracing::error!(
                        version,
                        serving = ?serving,
                        error = %error,
                        "the active model cannot be loaded: still serving the previous one, retrying at every check"
                    );
                }
                status.model_error = Some(error);
            }
        }
    }

    async fn load(&self, version: i64) -> Result<super::engine::Model, String> {
        let artifact = self
            .store
            .model_artifact(version)
            .await
            .map_err(|e| format!("version {version}: {e}"))?
            .ok_or_else(|| format!("version {version} is not in the database"))?;
        // Parsing a large model takes a while: off the async threads.
        let parsed = tokio::task::spawn_blocking(move || parse_model(&artifact)).await;
        match parsed {
            Ok(Ok(model)) => Ok(model),
            Ok(Err(err)) => Err(format!("version {version}: {err}")),
            Err(err) => Err(format!("version {version}: loading stopped: {err}")),
        }
    }

    /// Starts the periodic check and, on PostgreSQL with notifications on, the listener
    /// (`wake_tasks` is called when a job's tasks are ready for any replica). None when
    /// serving a `--model` file.
    pub fn start(
        self: &Arc<Self>,
        wake_tasks: impl Fn() + Send + Sync + 'static,
    ) -> Vec<JoinHandle<()>> {
        if !self.follows {
            return Vec::new();
        }
        let check = tokio::spawn({
            let sync = self.clone();
            async move {
                let mut tick = tokio::time::interval(sync.config.check_every);
                tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
                loop {
                    tick.tick().await;
                    sync.refresh().await;
                }
            }
        });
        let mut tasks = vec![check];
        if self.config.notifications && matches!(self.store, Store::Postgres(_)) {
            tasks.push(tokio::spawn(self.clone().listen(wake_tasks)));
        }
        tasks
    }

    fn set_notifications(&self, state: Notifications) {
        lock(&self.status).model_notifications = state;
    }

    /// Listens until the process ends, reconnecting when the connection drops; each
    /// (re)connection is followed by a check, for what was missed meanwhile.
    async fn listen(self: Arc<Self>, wake_tasks: impl Fn() + Send + Sync + 'static) {
        loop {
            let mut listener = match self.store.listen().await {
                Ok(Some(listener)) => listener,
                Ok(None) => return,
                Err(err) => {
                    self.set_notifications(Notifications::Reconnecting);
                    tracing::warn!(error = %err, "cannot listen for model changes; retrying");
                    tokio::time::sleep(RECONNECT_AFTER).await;
                    continue;
                }
            };
            self.set_notifications(Notifications::Listening);
            self.refresh().await;
            wake_tasks();
            loop {
                match listener.next().await {
                    Ok(Some(Notice::ActiveModel)) => self.refresh().await,
                    Ok(Some(Notice::Tasks)) => wake_tasks(),
                    Ok(None) => {
                        // Reconnected already; what was sent meanwhile is lost.
                        tracing::warn!("the listening connection dropped and was re-established");
                        self.refresh().await;
                        wake_tasks();
                    }
                    Err(err) => {
                        self.set_notifications(Notifications::Reconnecting);
                        tracing::warn!(error = %err, "the listening connection failed; reconnecting");
                        break;
                    }
                }
            }
            tokio::time::sleep(RECONNECT_AFTER).await;
        }
    }
}
