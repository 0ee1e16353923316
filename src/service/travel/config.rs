//! What the service is told about its road-routing engine (`serve --osrm-url` and friends,
//! docs/road-networks.md).

use std::time::Duration;

/// What a route gets when the engine is configured but gives no answer.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum EngineFallback {
    /// Great-circle times at the model's speed, as without an engine, with a warning.
    #[default]
    GreatCircle,
    /// 503 problem+json with `Retry-After`.
    Error,
}

impl std::str::FromStr for EngineFallback {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "great-circle" => Ok(EngineFallback::GreatCircle),
            "error" => Ok(EngineFallback::Error),
            other => Err(format!(
                "unknown engine fallback `{other}` (expected great-circle or error)"
            )),
        }
    }
}

/// An OSRM server and how it is asked.
#[derive(Debug, Clone, PartialEq)]
pub struct OsrmConfig {
    /// `http://host:port` (a path prefix is kept); no TLS.
    pub url: String,
    /// The path segment after `/table/v1/` (`driving`; osrm-routed serves its one graph
    /// under any name, a proxy in front of several may not).
    pub profile: String,
    /// Most sources (and most destinations) per `/table` request: the engine's
    /// `--max-table-size` (OSRM's default is 100).
    pub max_table_size: usize,
    /// Most waypoints per `/route` request (a planned order's road path, `options.geometry`):
    /// the engine's `--max-viaroute-size` (OSRM's default is 500); a longer order is
    /// fetched in chunks that overlap by one waypoint.
    pub max_viaroute_size: usize,
    /// `/table` (and `/route`) requests of one route in flight at once.
    pub concurrency: usize,
    /// One request's deadline, from sending to the last byte of the answer.
    pub timeout: Duration,
    /// A whole route's fetch (every block, retries included): past it the route falls back.
    pub deadline: Duration,
    /// Retries of a request after a transient failure (a timeout, no connection, 5xx).
    pub retries: u32,
    /// First retry's pause ceiling (doubling per retry, fully jittered, at most 1 s).
    pub backoff: Duration,
    /// Failed requests in a row that open the circuit breaker.
    pub breaker_failures: u32,
    /// How long an open breaker refuses every request before one probe.
    pub breaker_open: Duration,
    /// A stop snapped farther than this from its coordinates onto a road gets a warning.
    pub snap_warn_m: f64,
    /// The table-block cache's bound in bytes (0: no cache).
    pub cache_bytes: usize,
    pub fallback: EngineFallback,
}

impl OsrmConfig {
    /// This engine with the defaults below.
    pub fn new(url: impl Into<String>) -> Self {
        OsrmConfig {
            url: url.into(),
            profile: "driving".into(),
            max_table_size: 100,
            max_viaroute_size: 500,
            concurrency: 4,
            timeout: Duration::from_millis(2_000),
            deadline: Duration::from_millis(10_000),
            retries: 2,
            backoff: Duration::from_millis(50),
            breaker_failures: 3,
            breaker_open: Duration::from_millis(5_000),
            snap_warn_m: 500.0,
            cache_bytes: 64 * 1024 * 1024,
            fallback: EngineFallback::default(),
        }
    }

    /// Why this configuration cannot work, naming the flag.
    pub fn problem(&self) -> Option<String> {
        let uri: Result<hyper::Uri, _> = self.url.parse();
        match uri {
            Ok(u) if u.scheme_str() == Some("http") && u.host().is_some() => {}
            _ => {
                return Some(format!(
                    "--osrm-url `{}` must be an http://host:port URL",
                    self.url
                ))
            }
        }
        let segment_ok = !self.profile.is_empty()
            && self
                .profile
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
        if !segment_ok {
            return Some(format!(
                "--osrm-profile `{}` must be letters, digits, `-` or `_`",
                self.profile
            ));
        }
        if self.max_table_size == 0 || self.concurrency == 0 {
            return Some("--osrm-max-table-size and --osrm-concurrency must be above zero".into());
        }
        // A chunk of the road path needs two waypoints, and shares one with the next.
        if self.max_viaroute_size < 2 {
            return Some("--osrm-max-viaroute-size must be at least 2".into());
        }
        if self.timeout.is_zero() || self.deadline.is_zero() {
            return Some("--osrm-timeout-ms and --osrm-deadline-ms must be above zero".into());
        }
        if !(self.snap_warn_m.is_finite() && self.snap_warn_m >= 0.0) {
            return Some("--osrm-snap-warn-m must be a finite number of metres, at least 0".into());
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_settings_name_their_flag() {
        assert_eq!(OsrmConfig::new("http://127.0.0.1:5000").problem(), None);
        assert!(OsrmConfig::new("https://x")
            .problem()
            .unwrap()
            .contains("--osrm-url"));
        assert!(OsrmConfig::new("localhost:5000")
            .problem()
            .unwrap()
            .contains("--osrm-url"));
        let mut c = OsrmConfig::new("http://h:1");
        c.profile = "car/../x".into();
        assert!(c.problem().unwrap().contains("--osrm-profile"));
        c.profile = "car".into();
        c.max_table_size = 0;
        assert!(c.problem().unwrap().contains("--osrm-max-table-size"));
        c.max_table_size = 100;
        c.max_viaroute_size = 1;
        assert!(c.problem().unwrap().contains("--osrm-max-viaroute-size"));
        assert_eq!("error".parse(), Ok(EngineFallback::Error));
        assert!("none".parse::<EngineFallback>().is_err());
    }
}
