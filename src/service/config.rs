//! What the service is started with: where it listens, its database, and its limits.

use super::map_tiles::MapTiles;
use super::travel::OsrmConfig;
use crate::learn::instance::DEFAULT_SPEED_MPS;
use std::path::PathBuf;
use std::time::Duration;

/// The service's per-request and per-server bounds (route size, body size, solve slots and
/// their queue, time budgets, batch size, concurrent uploads).
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// Stops per route (the station not counted).
    pub max_stops: usize,
    /// Request body size in bytes (413 above).
    pub max_body_bytes: usize,
    /// Routes solved at once.
    pub max_concurrent_solves: usize,
    /// `POST /route` requests that may wait for a busy solve slot; one more gets 503 with
    /// `Retry-After` (a bounded queue: clients beyond the cores wait briefly instead of failing).
    pub max_waiting_solves: usize,
    /// Time budget per route when the request names none.
    pub default_time_budget_ms: u64,
    /// Requests asking for more are capped to this (with a warning).
    pub max_time_budget_ms: u64,
    /// Routes per `POST /routes` batch.
    pub max_batch_routes: usize,
    /// `POST /history` bodies read and split at once; one more gets 503 with `Retry-After`
    /// before its body is read. An upload takes about twice its body in memory while it is
    /// split, so this times the body limit bounds what uploads can take.
    pub max_concurrent_uploads: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_stops: 1_000,
            max_body_bytes: 64 * 1024 * 1024,
            max_concurrent_solves: std::thread::available_parallelism().map_or(2, |n| n.get()),
            max_waiting_solves: 32,
            default_time_budget_ms: 1_000,
            max_time_budget_ms: 10_000,
            max_batch_routes: 500,
            max_concurrent_uploads: 2,
        }
    }
}

/// How replicas sharing a database share its training jobs ([`crate::service::training`]).
#[derive(Debug, Clone, PartialEq)]
pub struct JobLeases {
    /// How long a claim on a running job holds without renewal: a replica that dies
    /// leaves its job to the others this long after its last renewal.
    pub lease: Duration,
    /// How often a running job's lease is renewed (well under `lease`, so a slow
    /// database write or two does not lose it).
    pub renew_every: Duration,
    /// How often an idle training thread looks for queued jobs and jobs whose lease ran
    /// out (jobs posted to this replica start at once).
    pub sweep_every: Duration,
    /// The owner id this replica's leases carry. `None`: the host's name and the address
    /// the server listens on (`host@127.0.0.1:8080`), which no other live process can
    /// have. Stable across restarts, so a replica restarted after a crash takes its own
    /// interrupted jobs back at once instead of waiting out their lease.
    pub replica_id: Option<String>,
}

impl Default for JobLeases {
    fn default() -> Self {
        JobLeases {
            lease: Duration::from_secs(30),
            renew_every: Duration::from_secs(5),
            sweep_every: Duration::from_secs(5),
            replica_id: None,
        }
    }
}

impl JobLeases {
    /// Why these durations cannot work, if they cannot: a zero period cannot be timed,
    /// and a lease renewed no sooner than it runs out is lost between renewals.
    pub fn problem(&self) -> Option<String> {
        if self.lease.is_zero() || self.renew_every.is_zero() || self.sweep_every.is_zero() {
            return Some("the job lease, renewal and sweep periods must be above zero".into());
        }
        if let Some(id) = &self.replica_id {
            let printable = id.bytes().all(|b| b.is_ascii_graphic());
            if id.is_empty() || id.len() > 128 || !printable {
                return Some(format!(
                    "the replica id `{id}` must be 1 to 128 visible ASCII characters"
                ));
            }
        }
        (self.renew_every >= self.lease).then(|| {
            format!(
                "the job lease renewal period ({:?}) must be shorter than the lease ({:?})",
                self.renew_every, self.lease
            )
        })
    }
}

/// How a replica keeps serving the database's active model ([`crate::service::model_sync`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSyncConfig {
    /// How often the active version is read (the safety net for lost notifications, and
    /// the only path on SQLite): one indexed single-row query per period.
    pub check_every: Duration,
    /// Listen for PostgreSQL notifications of a change (off: e.g. behind a pooler in
    /// transaction mode, which cannot keep a `LISTEN`).
    pub notifications: bool,
}

impl Default for ModelSyncConfig {
    fn default() -> Self {
        ModelSyncConfig {
            check_every: Duration::from_secs(1),
            notifications: true,
        }
    }
}

impl ModelSyncConfig {
    pub fn problem(&self) -> Option<String> {
        self.check_every
            .is_zero()
            .then(|| "the model check period must be above zero".into())
    }
}

/// Per-connection limits of the accept loop ([`crate::service::conn`]): how long a client
/// may take, and how many may be connected at once.
#[derive(Debug, Clone, PartialEq)]
pub struct Connections {
    /// Open connections at once; one more is answered 503 and closed at once. Well under
    /// the usual 1,024 file limit, so stalled clients cannot use up the server's descriptors
    /// (then nothing, health checks included, could connect).
    pub max_connections: usize,
    /// From a request's first byte to the end of its headers.
    pub header_read_timeout: Duration,
    /// Reading a request body, once its handler asks for it (408 after).
    pub body_read_timeout: Duration,
    /// A connection with no request in flight and no bytes moving is closed after this.
    pub idle_timeout: Duration,
}

impl Default for Connections {
    fn default() -> Self {
        Connections {
            max_connections: 512,
            header_read_timeout: Duration::from_secs(10),
            body_read_timeout: Duration::from_secs(30),
            idle_timeout: Duration::from_secs(60),
        }
    }
}

impl Connections {
    /// Why these limits cannot work: no connection could be served, or a zero timeout would
    /// close every connection before its first byte.
    pub fn problem(&self) -> Option<String> {
        if self.max_connections == 0 {
            return Some("the connection limit must be above zero".into());
        }
        let zero = [
            self.header_read_timeout,
            self.body_read_timeout,
            self.idle_timeout,
        ]
        .iter()
        .any(Duration::is_zero);
        zero.then(|| "the header, body and idle timeouts must be above zero".into())
    }
}

/// Everything [`crate::service::Application::build`] needs.
#[derive(Debug, Clone)]
pub struct ServiceConfig {
    /// `host:port`; port 0 picks a free port (tests).
    pub bind: String,
    /// `sqlite://FILE` (created if missing), `sqlite::memory:` or `postgres://...`.
    pub database_url: String,
    /// Serve this model file instead of the database's active model.
    pub model_file: Option<PathBuf>,
    pub limits: Limits,
    /// Speed (m/s) turning great-circle metres into seconds for routes without travel
    /// times, in the models this server trains (a model keeps the speed it was trained with).
    pub speed_mps: f64,
    /// Threads running training jobs (they never share the solve pool).
    pub training_workers: usize,
    pub job_leases: JobLeases,
    pub model_sync: ModelSyncConfig,
    pub connections: Connections,
    /// How long shutdown waits for in-flight requests before giving up.
    pub shutdown_grace: Duration,
    /// On an empty database, store a synthetic station's history and train and activate a
    /// model before serving ([`crate::service::demo`]).
    pub demo: bool,
    /// The web page's map tiles; `None` draws the map without tiles.
    pub map_tiles: Option<MapTiles>,
    /// The road-routing engine for routes without travel times; `None`: great-circle
    /// times ([`crate::service::travel`]).
    pub osrm: Option<OsrmConfig>,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        ServiceConfig {
            bind: "127.0.0.1:8080".into(),
            database_url: "sqlite://routelore.db".into(),
            model_file: None,
            limits: Limits::default(),
            speed_mps: DEFAULT_SPEED_MPS,
            training_workers: 1,
            job_leases: JobLeases::default(),
            model_sync: ModelSyncConfig::default(),
            connections: Connections::default(),
            shutdown_grace: Duration::from_secs(30),
            demo: false,
            map_tiles: None,
            osrm: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connection_limits_are_checked() {
        assert_eq!(Connections::default().problem(), None);
        let none = Connections {
            max_connections: 0,
            ..Connections::default()
        };
        assert!(none.problem().unwrap().contains("above zero"));
        let instant = Connections {
            idle_timeout: Duration::ZERO,
            ..Connections::default()
        };
        assert!(instant.problem().unwrap().contains("timeouts"));
    }

    #[test]
    fn job_lease_periods_are_checked() {
        assert_eq!(JobLeases::default().problem(), None);
        let ms = Duration::from_millis;
        let leases = |lease, renew_every, sweep_every| JobLeases {
            lease: ms(lease),
            renew_every: ms(renew_every),
            sweep_every: ms(sweep_every),
            replica_id: None,
        };
        assert_eq!(leases(1_000, 200, 100).problem(), None);
        let slow_renewal = leases(1_000, 1_000, 100).problem().unwrap();
        assert!(
            slow_renewal.contains("shorter than the lease"),
            "{slow_renewal}"
        );
        for zero in [
            leases(0, 0, 100),
            leases(1_000, 0, 100),
            leases(1_000, 200, 0),
        ] {
            assert!(zero.problem().unwrap().contains("above zero"));
        }
    }
}
