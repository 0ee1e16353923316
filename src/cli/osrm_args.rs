//! The road-routing engine's flags, shared by `serve` and `route` (docs/road-networks.md).

use routelore::service::travel::{EngineFallback, OsrmConfig};
use std::time::Duration;

/// The defaults the flags show are [`OsrmConfig::new`]'s.
fn defaults() -> OsrmConfig {
    OsrmConfig::new("")
}

#[derive(clap::Args, Debug, Clone)]
pub struct OsrmArgs {
    /// An OSRM server (`http://host:port`): routes without travel times get theirs from its
    /// `/table` service; unset, great-circle times at the model's speed.
    #[arg(long, env = "ROUTELORE_OSRM_URL")]
    pub osrm_url: Option<String>,
    /// The profile path segment of OSRM requests (`/table/v1/<profile>/...`).
    #[arg(long, env = "ROUTELORE_OSRM_PROFILE", default_value_t = defaults().profile)]
    pub osrm_profile: String,
    /// Most sources (and destinations) per /table request: the engine's own
    /// `--max-table-size` (OSRM's default, 100); larger routes are fetched in blocks.
    #[arg(long, env = "ROUTELORE_OSRM_MAX_TABLE_SIZE", default_value_t = defaults().max_table_size)]
    pub osrm_max_table_size: usize,
    /// Most waypoints per /route request (a route's road path, `options.geometry`): the
    /// engine's own `--max-viaroute-size` (OSRM's default, 500); longer orders in chunks.
    #[arg(long, env = "ROUTELORE_OSRM_MAX_VIAROUTE_SIZE", default_value_t = defaults().max_viaroute_size)]
    pub osrm_max_viaroute_size: usize,
    /// /table requests of one route in flight at once.
    #[arg(long, env = "ROUTELORE_OSRM_CONCURRENCY", default_value_t = defaults().concurrency)]
    pub osrm_concurrency: usize,
    /// Deadline of one /table request, in milliseconds.
    #[arg(long, env = "ROUTELORE_OSRM_TIMEOUT_MS", default_value_t = millis(defaults().timeout))]
    pub osrm_timeout_ms: u64,
    /// Deadline of a whole route's fetch (every block, retries included), in milliseconds:
    /// past it the route falls back (`--engine-fallback`).
    #[arg(long, env = "ROUTELORE_OSRM_DEADLINE_MS", default_value_t = millis(defaults().deadline))]
    pub osrm_deadline_ms: u64,
    /// Retries of a request after a timeout, a refused connection or a 5xx (jittered
    /// exponential backoff from 50 ms).
    #[arg(long, env = "ROUTELORE_OSRM_RETRIES", default_value_t = defaults().retries)]
    pub osrm_retries: u32,
    /// Failed requests in a row that open the circuit breaker.
    #[arg(long, env = "ROUTELORE_OSRM_BREAKER_FAILURES", default_value_t = defaults().breaker_failures)]
    pub osrm_breaker_failures: u32,
    /// Milliseconds an open breaker answers every route at once without asking the engine.
    #[arg(long, env = "ROUTELORE_OSRM_BREAKER_OPEN_MS", default_value_t = millis(defaults().breaker_open))]
    pub osrm_breaker_open_ms: u64,
    /// A stop that OSRM snaps onto a road farther than this (metres) gets a warning.
    #[arg(long, env = "ROUTELORE_OSRM_SNAP_WARN_M", default_value_t = defaults().snap_warn_m)]
    pub osrm_snap_warn_m: f64,
    /// Bound of the in-memory cache of OSRM answers, in MiB (0: no cache).
    #[arg(long, env = "ROUTELORE_OSRM_CACHE_MB", default_value_t = defaults().cache_bytes / (1024 * 1024))]
    pub osrm_cache_mb: usize,
    /// When the engine gives no answer: `great-circle` (plan with great-circle times, with
    /// a warning) or `error` (503 with Retry-After).
    #[arg(
        long,
        env = "ROUTELORE_ENGINE_FALLBACK",
        default_value = "great-circle"
    )]
    pub engine_fallback: EngineFallback,
}

fn millis(d: Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX)
}

impl OsrmArgs {
    /// The engine's configuration, when one is named.
    pub fn config(&self) -> Option<OsrmConfig> {
        let url = self.osrm_url.clone()?;
        Some(OsrmConfig {
            profile: self.osrm_profile.clone(),
            max_table_size: self.osrm_max_table_size,
            max_viaroute_size: self.osrm_max_viaroute_size,
            concurrency: self.osrm_concurrency,
            timeout: Duration::from_millis(self.osrm_timeout_ms),
            deadline: Duration::from_millis(self.osrm_deadline_ms),
            retries: self.osrm_retries,
            breaker_failures: self.osrm_breaker_failures,
            breaker_open: Duration::from_millis(self.osrm_breaker_open_ms),
            snap_warn_m: self.osrm_snap_warn_m,
            cache_bytes: self.osrm_cache_mb.saturating_mul(1024 * 1024),
            fallback: self.engine_fallback,
            ..OsrmConfig::new(url)
        })
    }
}
