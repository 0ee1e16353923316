//! PostgreSQL notifications between the replicas of one database: a change of the active
//! model, and new training tasks to claim. `NOTIFY` is sent inside the transaction that
//! makes the change, so PostgreSQL delivers it exactly when the change commits (never for a
//! rolled-back one). Notifications are lost while a listening connection is down: they
//! are the prompt path only, and every replica also checks the active version
//! periodically ([`crate::service::model_sync`]). SQLite has none (one replica).

use super::{Store, StoreError};
use sqlx::postgres::{PgListener, PgPoolOptions};

/// Sent when the active model changes (activation, rollback, a published job).
pub(super) const MODEL_CHANNEL: &str = "routelore_active_model";
/// Sent when a job is planned: its station tasks wait for any replica's idle threads.
pub(super) const TASK_CHANNEL: &str = "routelore_training_tasks";

/// The `application_name` of the listening connection (`pg_stat_activity` shows it).
pub const LISTENER_APPLICATION_NAME: &str = "routelore-listener";

/// What a notification said.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Notice {
    ActiveModel,
    Tasks,
}

/// A connection listening on both channels.
pub struct Listener(PgListener);

impl Store {
    /// The `NOTIFY` statement for `channel`, on PostgreSQL.
    pub(super) fn notify_sql(&self, channel: &str) -> Option<&'static str> {
        match (self, channel) {
            (Store::Postgres(_), MODEL_CHANNEL) => {
                Some("SELECT pg_notify('routelore_active_model', '')")
            }
            (Store::Postgres(_), _) => Some("SELECT pg_notify('routelore_training_tasks', '')"),
            (Store::Sqlite(_), _) => None,
        }
    }

    /// A new listening connection of its own (not one of the pool's), named
    /// [`LISTENER_APPLICATION_NAME`]; `None` on SQLite.
    pub async fn listen(&self) -> Result<Option<Listener>, StoreError> {
        let Store::Postgres(pool) = self else {
            return Ok(None);
        };
        let options = (*pool.connect_options())
            .clone()
            .application_name(LISTENER_APPLICATION_NAME);
        // The listener reconnects through this one-connection pool.
        let own = PgPoolOptions::new()
            .max_connections(1)
            .max_lifetime(None)
            .idle_timeout(None)
            .connect_lazy_with(options);
        let mut listener = PgListener::connect_with(&own).await?;
        listener.listen_all([MODEL_CHANNEL, TASK_CHANNEL]).await?;
        Ok(Some(Listener(listener)))
    }
}

impl Listener {
    /// The next notice; `Ok(None)` when the connection was lost (it is re-established
    /// before this returns, but notifications sent meanwhile are gone).
    pub async fn next(&mut self) -> Result<Option<Notice>, StoreError> {
        let notification = self.0.try_recv().await?;
        Ok(notification.map(|n| {
            if n.channel() == MODEL_CHANNEL {
                Notice::ActiveModel
            } else {
                Notice::Tasks
            }
        }))
    }
}
