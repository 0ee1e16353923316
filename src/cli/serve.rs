//! `routelore serve`: the HTTP service.

use super::osrm_args::OsrmArgs;
use routelore::service::map_tiles::MapTiles;
use routelore::service::{
    telemetry, Application, Connections, JobLeases, Limits, ModelSyncConfig, ServiceConfig,
};
use std::path::PathBuf;
use std::time::Duration;

#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Address to listen on (port 0 picks a free port).
    #[arg(long, env = "ROUTELORE_BIND", default_value = "127.0.0.1:8080")]
    pub bind: String,
    /// `sqlite://FILE` (created on first start) or `postgres://user@host/db`.
    #[arg(
        long,
        env = "ROUTELORE_DATABASE_URL",
        default_value = "sqlite://routelore.db"
    )]
    pub database_url: String,
    /// Serve this model file instead of the database's active model.
    #[arg(long, env = "ROUTELORE_MODEL")]
    pub model: Option<PathBuf>,
    /// Most stops accepted in one route.
    #[arg(long, env = "ROUTELORE_MAX_STOPS", default_value_t = Limits::default().max_stops)]
    pub max_stops: usize,
    /// Largest request body in bytes.
    #[arg(long, env = "ROUTELORE_MAX_BODY_BYTES", default_value_t = Limits::default().max_body_bytes)]
    pub max_body_bytes: usize,
    /// Routes solved at once; more get 503 with Retry-After (default: number of cores).
    #[arg(long, env = "ROUTELORE_MAX_CONCURRENT_SOLVES")]
    pub max_concurrent_solves: Option<usize>,
    /// Route requests that may wait for a busy solve slot before 503 with Retry-After.
    #[arg(long, env = "ROUTELORE_MAX_WAITING_SOLVES", default_value_t = Limits::default().max_waiting_solves)]
    pub max_waiting_solves: usize,
    /// Time budget per route when a request names none, in milliseconds.
    #[arg(long, env = "ROUTELORE_DEFAULT_TIME_BUDGET_MS", default_value_t = Limits::default().default_time_budget_ms)]
    pub default_time_budget_ms: u64,
    /// Cap on a request's time budget per route, in milliseconds.
    #[arg(long, env = "ROUTELORE_MAX_TIME_BUDGET_MS", default_value_t = Limits::default().max_time_budget_ms)]
    pub max_time_budget_ms: u64,
    /// Most routes in one POST /routes batch.
    #[arg(long, env = "ROUTELORE_MAX_BATCH_ROUTES", default_value_t = Limits::default().max_batch_routes)]
    pub max_batch_routes: usize,
    /// POST /history uploads read at once; more get 503 with Retry-After.
    #[arg(long, env = "ROUTELORE_MAX_CONCURRENT_UPLOADS", default_value_t = Limits::default().max_concurrent_uploads)]
    pub max_concurrent_uploads: usize,
    /// Speed for great-circle travel times when a route has none, in metres per second.
    #[arg(long = "speed-m-per-s", value_name = "SPEED_M_PER_S", env = "ROUTELORE_SPEED_M_PER_S", default_value_t = ServiceConfig::default().speed_mps)]
    pub speed_mps: f64,
    /// Threads running training jobs.
    #[arg(long, env = "ROUTELORE_TRAINING_WORKERS", default_value_t = ServiceConfig::default().training_workers)]
    pub training_workers: usize,
    /// How long a replica's claim on a running training job holds without renewal, in
    /// milliseconds: after a replica dies, others take its job over this long after.
    #[arg(long, env = "ROUTELORE_JOB_LEASE_MS", default_value_t = millis(JobLeases::default().lease))]
    pub job_lease_ms: u64,
    /// How often a running job's lease is renewed, in milliseconds (below the lease).
    #[arg(long, env = "ROUTELORE_JOB_LEASE_RENEW_MS", default_value_t = millis(JobLeases::default().renew_every))]
    pub job_lease_renew_ms: u64,
    /// How often idle training threads look for queued jobs and expired leases, in ms.
    #[arg(long, env = "ROUTELORE_JOB_SWEEP_MS", default_value_t = millis(JobLeases::default().sweep_every))]
    pub job_sweep_ms: u64,
    /// The id of this replica's job leases, one per replica; restarted after a crash under
    /// the same id, it takes its own interrupted jobs back at once instead of waiting out
    /// their lease. Default: the host name and the listening address (`host@ip:port`), set
    /// it when those are not unique or not stable (e.g. a pod's name).
    #[arg(long, env = "ROUTELORE_REPLICA_ID")]
    pub replica_id: Option<String>,
    /// How often this replica reads the database's active model version and loads it when
    /// it changed, in milliseconds: the safety net for lost change notifications (and the
    /// only path on SQLite).
    #[arg(long, env = "ROUTELORE_MODEL_CHECK_MS", default_value_t = millis(ModelSyncConfig::default().check_every))]
    pub model_check_ms: u64,
    /// Listen for PostgreSQL notifications of a change of the active model (and of new
    /// training tasks), so every replica follows within moments; `false` behind a pooler
    /// that cannot keep a LISTEN (then the periodic check alone).
    #[arg(long, env = "ROUTELORE_MODEL_NOTIFICATIONS", default_value_t = true, action = clap::ArgAction::Set)]
    pub model_notifications: bool,
    /// Most open client connections; one more is answered 503 and closed at once (keep
    /// it well under the process's file limit, `ulimit -n`).
    #[arg(long, env = "ROUTELORE_MAX_CONNECTIONS", default_value_t = Connections::default().max_connections)]
    pub max_connections: usize,
    /// Milliseconds from a request's first byte to the end of its headers before the
    /// connection is closed.
    #[arg(long, env = "ROUTELORE_HEADER_READ_TIMEOUT_MS", default_value_t = millis(Connections::default().header_read_timeout))]
    pub header_read_timeout_ms: u64,
    /// Milliseconds a request body may take to arrive (408 after).
    #[arg(long, env = "ROUTELORE_BODY_READ_TIMEOUT_MS", default_value_t = millis(Connections::default().body_read_timeout))]
    pub body_read_timeout_ms: u64,
    /// Milliseconds a connection may stay open with no request in flight.
    #[arg(long, env = "ROUTELORE_IDLE_TIMEOUT_MS", default_value_t = millis(Connections::default().idle_timeout))]
    pub idle_timeout_ms: u64,
    /// Seconds shutdown waits for in-flight requests.
    #[arg(long, env = "ROUTELORE_SHUTDOWN_GRACE_S", default_value_t = ServiceConfig::default().shutdown_grace.as_secs())]
    pub shutdown_grace_s: u64,
    /// On an empty database, store a small synthetic station (DSY1), train and activate a
    /// model for it, then serve (examples/demo-route-request.json routes against it).
    #[arg(long, env = "ROUTELORE_DEMO")]
    pub demo: bool,
    /// A tile server's URL template for the web page's map
    /// (`https://tile.example/{z}/{x}/{y}.png`; `{s}.` as the first host label for
    /// subdomains). Unset: the map draws the stops and paths without tiles, and the page
    /// loads nothing from anywhere but this server.
    #[arg(long, env = "ROUTELORE_MAP_TILES")]
    pub map_tiles: Option<MapTiles>,
    #[command(flatten)]
    pub osrm: OsrmArgs,
}

impl ServeArgs {
    pub fn config(&self) -> ServiceConfig {
        let defaults = Limits::default();
        ServiceConfig {
            bind: self.bind.clone(),
            database_url: self.database_url.clone(),
            model_file: self.model.clone(),
            limits: Limits {
                max_stops: self.max_stops,
                max_body_bytes: self.max_body_bytes,
                max_concurrent_solves: self
                    .max_concurrent_solves
                    .unwrap_or(defaults.max_concurrent_solves),
                max_waiting_solves: self.max_waiting_solves,
                default_time_budget_ms: self.default_time_budget_ms,
                max_time_budget_ms: self.max_time_budget_ms,
                max_batch_routes: self.max_batch_routes,
                max_concurrent_uploads: self.max_concurrent_uploads,
            },
            speed_mps: self.speed_mps,
            training_workers: self.training_workers,
            job_leases: JobLeases {
                lease: Duration::from_millis(self.job_lease_ms),
                renew_every: Duration::from_millis(self.job_lease_renew_ms),
                sweep_every: Duration::from_millis(self.job_sweep_ms),
                replica_id: self.replica_id.clone(),
            },
            model_sync: ModelSyncConfig {
                check_every: Duration::from_millis(self.model_check_ms),
                notifications: self.model_notifications,
            },
            connections: Connections {
                max_connections: self.max_connections,
                header_read_timeout: Duration::from_millis(self.header_read_timeout_ms),
                body_read_timeout: Duration::from_millis(self.body_read_timeout_ms),
                idle_timeout: Duration::from_millis(self.idle_timeout_ms),
            },
            shutdown_grace: Duration::from_secs(self.shutdown_grace_s),
            demo: self.demo,
            map_tiles: self.map_tiles.clone(),
            osrm: self.osrm.config(),
        }
    }
}

/// A default duration as a flag's milliseconds.
fn millis(d: Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX)
}

pub fn run(args: ServeArgs) -> Result<(), Box<dyn std::error::Error>> {
    telemetry::init_logging();
    let config = args.config();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    runtime.block_on(async move {
        let app = Application::build(config).await?;
        app.run_until_stopped().await?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        serve: ServeArgs,
    }

    fn leases(args: &[&str]) -> JobLeases {
        let cli = Cli::try_parse_from(std::iter::once("serve").chain(args.iter().copied()));
        cli.unwrap().serve.config().job_leases
    }

    #[test]
    fn connection_flags_reach_the_config() {
        let parse = |args: &[&str]| {
            let cli = Cli::try_parse_from(std::iter::once("serve").chain(args.iter().copied()));
            cli.unwrap().serve.config().connections
        };
        assert_eq!(parse(&[]), Connections::default());
        let flags = [
            "--max-connections",
            "7",
            "--header-read-timeout-ms",
            "100",
            "--body-read-timeout-ms",
            "200",
            "--idle-timeout-ms",
            "300",
        ];
        let expected = Connections {
            max_connections: 7,
            header_read_timeout: Duration::from_millis(100),
            body_read_timeout: Duration::from_millis(200),
            idle_timeout: Duration::from_millis(300),
        };
        assert_eq!(parse(&flags), expected);
    }

    #[test]
    fn model_sync_flags_reach_the_config() {
        let parse = |args: &[&str]| {
            let cli = Cli::try_parse_from(std::iter::once("serve").chain(args.iter().copied()));
            cli.unwrap().serve.config().model_sync
        };
        assert_eq!(parse(&[]), ModelSyncConfig::default());
        let expected = ModelSyncConfig {
            check_every: Duration::from_millis(250),
            notifications: false,
        };
        let flags = ["--model-check-ms", "250", "--model-notifications", "false"];
        assert_eq!(parse(&flags), expected);
    }

    #[test]
    fn the_upload_limit_reaches_the_config() {
        let limits = |args: &[&str]| {
            let cli = Cli::try_parse_from(std::iter::once("serve").chain(args.iter().copied()));
            cli.unwrap().serve.config().limits.max_concurrent_uploads
        };
        assert_eq!(limits(&[]), 2);
        assert_eq!(limits(&["--max-concurrent-uploads", "5"]), 5);
    }

    #[test]
    fn map_tiles_reach_the_config_once_checked() {
        let parse = |args: &[&str]| {
            Cli::try_parse_from(std::iter::once("serve").chain(args.iter().copied()))
                .map(|cli| cli.serve.config().map_tiles)
        };
        assert_eq!(parse(&[]).ok(), Some(None));
        let tiles = parse(&["--map-tiles", "https://t.example/{z}/{x}/{y}.png"]);
        let origin = tiles.ok().flatten().map(|t| t.origin().to_owned());
        assert_eq!(origin.as_deref(), Some("https://t.example"));
        assert!(parse(&["--map-tiles", "https://t.example/tiles.png"]).is_err());
    }

    #[test]
    fn osrm_flags_reach_the_config() {
        use routelore::service::travel::{EngineFallback, OsrmConfig};
        let parse = |args: &[&str]| {
            let cli = Cli::try_parse_from(std::iter::once("serve").chain(args.iter().copied()));
            cli.unwrap().serve.config().osrm
        };
        assert_eq!(parse(&[]), None);
        let url = "http://127.0.0.1:5000";
        assert_eq!(parse(&["--osrm-url", url]), Some(OsrmConfig::new(url)));
        let flags = [
            "--osrm-url",
            url,
            "--osrm-profile",
            "car",
            "--osrm-max-table-size",
            "250",
            "--osrm-max-viaroute-size",
            "40",
            "--osrm-cache-mb",
            "0",
            "--osrm-deadline-ms",
            "1500",
            "--engine-fallback",
            "error",
        ];
        let expected = OsrmConfig {
            profile: "car".into(),
            max_table_size: 250,
            max_viaroute_size: 40,
            cache_bytes: 0,
            deadline: Duration::from_millis(1500),
            fallback: EngineFallback::Error,
            ..OsrmConfig::new(url)
        };
        assert_eq!(parse(&flags), Some(expected));
        let bad = Cli::try_parse_from(["serve", "--osrm-url", url, "--engine-fallback", "none"]);
        assert!(bad.is_err());
    }

    #[test]
    fn job_lease_flags_reach_the_config() {
        assert_eq!(leases(&[]), JobLeases::default());
        let flags = [
            "--job-lease-ms",
            "1500",
            "--job-lease-renew-ms",
            "250",
            "--job-sweep-ms",
            "100",
        ];
        let expected = JobLeases {
            lease: Duration::from_millis(1500),
            renew_every: Duration::from_millis(250),
            sweep_every: Duration::from_millis(100),
            replica_id: None,
        };
        assert_eq!(leases(&flags), expected);
        let named = leases(&["--replica-id", "routelore-0"]);
        assert_eq!(named.replica_id.as_deref(), Some("routelore-0"));
    }
}
