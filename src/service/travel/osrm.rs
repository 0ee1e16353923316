//! The OSRM source: a route's travel times and the road path of its planned order.
//! Times: the route's locations, deduplicated and sorted, split into blocks under the
//! engine's table limit, each block from the cache or from `/table`, assembled into one
//! matrix over the locations asked for. Path: the planned order's waypoints in chunks
//! under the engine's viaroute limit, each from `/route`, joined. Every request goes the
//! one way [`OsrmSource::send`] sends it: bounded concurrency, a deadline per request,
//! retries with jittered backoff, all behind the circuit breaker. A whole fetch has a
//! deadline of its own (`--osrm-deadline-ms`): each request's timeout is cut to what is
//! left of it, so a stalled engine costs a route that much at most, and its timeouts still
//! count for the breaker.

use super::blocks::{self, Block};
use super::breaker::Breaker;
use super::cache::{BlockCache, BlockKey};
use super::config::OsrmConfig;
use super::geometry::{self, Position};
use super::http::{FetchError, HttpGet};
use super::retry::{backoff, jitter_rng};
use super::table::{self, Coord, TableBlock};
use crate::domain::LatLng;
use crate::service::telemetry::{
    OSRM_BREAKER_OPEN, OSRM_CACHE, OSRM_CACHE_BYTES, OSRM_REQUESTS, OSRM_REQUEST_DURATION,
};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::Semaphore;
use tokio::task::JoinSet;

/// The longest pause between two tries of one request.
const BACKOFF_CAP: Duration = Duration::from_secs(1);

/// The engine's times between the locations asked for, in their order.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadMatrix {
    pub n: usize,
    /// Row-major seconds; `None`: the engine knows no route between the two.
    pub durations: Vec<Option<f64>>,
    /// Per location, metres from its coordinates to the road the engine snapped it to.
    pub snap_m: Vec<f64>,
    /// `/table` requests sent (retries included) and blocks served from the cache.
    pub requests: usize,
    pub cache_hits: usize,
}

impl RoadMatrix {
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        self.durations.get(i * self.n + j).copied().flatten()
    }
}

/// The engine's road path through the waypoints asked for, in their order.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadPath {
    pub line: Vec<Position>,
    /// `/route` requests sent, retries included.
    pub requests: usize,
}

/// A fetch's end: the instant, and the budget it closes (for the error).
type Deadline = Option<(Instant, Duration)>;

/// Why the engine gave no matrix (or no path).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SourceError {
    #[error("the engine failed repeatedly and is not asked for {0:?} (circuit breaker open)")]
    BreakerOpen(Duration),
    #[error("no complete answer within the fetch deadline of {0:?}")]
    Deadline(Duration),
    #[error(transparent)]
    Fetch(#[from] FetchError),
}

impl SourceError {
    /// Whether trying again later may help (what a 503's `Retry-After` is for).
    pub fn retry_after(&self, config: &OsrmConfig) -> Duration {
        match self {
            SourceError::BreakerOpen(d) => *d,
            SourceError::Fetch(_) | SourceError::Deadline(_) => {
                config.breaker_open.min(Duration::from_secs(5))
            }
        }
    }
}

#[derive(Debug)]
pub struct OsrmSource {
    config: OsrmConfig,
    http: HttpGet,
    breaker: Breaker,
    cache: BlockCache,
}

/// One block fetched: its answer, the requests it took, whether the cache had it.
struct Fetched {
    block: Block,
    table: Arc<TableBlock>,
    requests: usize,
    hit: bool,
}

impl OsrmSource {
    pub fn new(config: OsrmConfig) -> Self {
        OsrmSource {
            http: HttpGet::default(),
            breaker: Breaker::new(config.breaker_failures, config.breaker_open),
            cache: BlockCache::new(config.cache_bytes),
            config,
        }
    }

    pub fn config(&self) -> &OsrmConfig {
        &self.config
    }

    /// The bytes the block cache holds now.
    pub fn cache_bytes(&self) -> usize {
        self.cache.bytes()
    }

    /// The travel times between `points`. Dropping the future stops every request in
    /// flight (a client that hung up costs the engine nothing more).
    pub async fn matrix(self: &Arc<Self>, points: &[LatLng]) -> Result<RoadMatrix, SourceError> {
        let deadline = self.deadline();
        let coords: Vec<Coord> = points.iter().copied().map(Coord::from).collect();
        let mut unique = coords.clone();
        unique.sort_unstable();
        unique.dedup();
        let index: Vec<usize> = coords
            .iter()
            .map(|c| unique.binary_search(c).unwrap_or_default())
            .collect();
        let unique = Arc::new(unique);
        let slots = Arc::new(Semaphore::new(self.config.concurrency));
        let mut tasks = JoinSet::new();
        for block in blocks::plan(unique.len(), self.config.max_table_size) {
            let (source, unique, slots) = (self.clone(), unique.clone(), slots.clone());
            tasks.spawn(async move {
                let _slot = slots.acquire_owned().await;
                source.block(&unique, block, deadline).await
            });
        }
        let u = unique.len();
        let mut full = vec![None; u * u];
        let mut snap = vec![0.0f64; u];
        let (mut requests, mut cache_hits) = (0, 0);
        while let Some(joined) = tasks.join_next().await {
            // A panicked or aborted task is a bug, not an engine fault: say so as one.
            let fetched = joined.map_err(|e| {
                SourceError::Fetch(FetchError::BadAnswer(format!("block task: {e}")))
            })??;
            requests += fetched.requests;
            cache_hits += usize::from(fetched.hit);
            let Fetched { block, table, .. } = fetched;
            let cols = block.cols.len();
            for (r, i) in block.rows.clone().enumerate() {
                snap[i] = snap[i].max(table.source_snap_m[r]);
                for (c, j) in block.cols.clone().enumerate() {
                    full[i * u + j] = table.durations[r * cols + c];
                }
            }
            for (c, j) in block.cols.clone().enumerate() {
                snap[j] = snap[j].max(table.dest_snap_m[c]);
            }
        }
        let n = points.len();
        let durations = (0..n * n)
            .map(|k| full[index[k / n] * u + index[k % n]])
            .collect();
        Ok(RoadMatrix {
            n,
            durations,
            snap_m: index.iter().map(|&i| snap[i]).collect(),
            requests,
            cache_hits,
        })
    }

    /// The road path through `points` in their order, from `/route` in chunks of at most
    /// `--osrm-max-viaroute-size` waypoints (fetched at once, as many as the table's blocks
    /// may be), joined. Not cached: a path is of one order, which rarely comes again.
    pub async fn route_geometry(
        self: &Arc<Self>,
        points: &[LatLng],
    ) -> Result<RoadPath, SourceError> {
        let deadline = self.deadline();
        let coords: Arc<Vec<Coord>> = Arc::new(points.iter().copied().map(Coord::from).collect());
        let slots = Arc::new(Semaphore::new(self.config.concurrency));
        let chunks = geometry::chunks(coords.len(), self.config.max_viaroute_size);
        let mut tasks = JoinSet::new();
        for (k, chunk) in chunks.iter().cloned().enumerate() {
            let (source, coords, slots) = (self.clone(), coords.clone(), slots.clone());
            tasks.spawn(async move {
                let _slot = slots.acquire_owned().await;
                let path = geometry::path(&source.config.profile, &coords[chunk]);
                let sent = source.send("route", &path, deadline, geometry::parse).await;
                sent.map(|answer| (k, answer))
            });
        }
        let mut parts = vec![Vec::new(); chunks.len()];
        let mut requests = 0;
        while let Some(joined) = tasks.join_next().await {
            let (k, (line, sent)) = joined.map_err(|e| {
                SourceError::Fetch(FetchError::BadAnswer(format!("route task: {e}")))
            })??;
            parts[k] = line;
            requests += sent;
        }
        let line = geometry::join(parts);
        // A tour always has two waypoints at least (the station, out and back); a shorter
        // list has no line to draw, which GeoJSON cannot write either.
        if line.len() < 2 {
            let why = format!("{} waypoints make no line", points.len());
            return Err(SourceError::Fetch(FetchError::BadAnswer(why)));
        }
        Ok(RoadPath { line, requests })
    }

    /// A fetch starting now ends at most this much later (`--osrm-deadline-ms`).
    fn deadline(&self) -> Deadline {
        let budget = self.config.deadline;
        Instant::now().checked_add(budget).map(|end| (end, budget))
    }

    /// One block, from the cache or the engine, within `deadline`.
    async fn block(
        &self,
        unique: &[Coord],
        block: Block,
        deadline: Deadline,
    ) -> Result<Fetched, SourceError> {
        let key = BlockKey {
            sources: unique[block.rows.clone()].to_vec(),
            destinations: unique[block.cols.clone()].to_vec(),
        };
        if let Some(table) = self.cache.get(&key) {
            metrics::counter!(OSRM_CACHE, "result" => "hit").increment(1);
            return Ok(Fetched {
                block,
                table,
                requests: 0,
                hit: true,
            });
        }
        metrics::counter!(OSRM_CACHE, "result" => "miss").increment(1);
        let path = table::path(
            &self.config.profile,
            &key.sources,
            &key.destinations,
            block.is_diagonal(),
        );
        let (rows, cols) = (block.rows.len(), block.cols.len());
        let (table, requests) = self
            .send("table", &path, deadline, |body| {
                table::parse(body, rows, cols)
            })
            .await?;
        let table = Arc::new(table);
        self.cache.insert(key, table.clone());
        metrics::gauge!(OSRM_CACHE_BYTES).set(self.cache.bytes() as f64);
        Ok(Fetched {
            block,
            table,
            requests,
            hit: false,
        })
    }

    /// `GET` of `path` (`/table/...` or `/route/...`, `service` naming it in the metrics)
    /// through the breaker, with the request timeout cut to `deadline`, retried after a
    /// transient failure; `read` turns a 200 body into the answer (its refusal is not
    /// retried: the same request would get the same answer). The answer and the requests
    /// it took.
    async fn send<T>(
        &self,
        service: &'static str,
        path: &str,
        deadline: Deadline,
        read: impl Fn(&[u8]) -> Result<T, String>,
    ) -> Result<(T, usize), SourceError> {
        let url = format!("{}{path}", self.config.url.trim_end_matches('/'));
        let mut rng = jitter_rng();
        let mut requests = 0;
        loop {
            if !self.breaker.allow(Instant::now()) {
                metrics::counter!(OSRM_REQUESTS, "service" => service, "outcome" => "breaker_open")
                    .increment(1);
                return Err(SourceError::BreakerOpen(self.config.breaker_open));
            }
            let started = Instant::now();
            let timeout = match deadline {
                Some((end, budget)) => {
                    let left = end.saturating_duration_since(started);
                    if left.is_zero() {
                        return Err(SourceError::Deadline(budget));
                    }
                    left.min(self.config.timeout)
                }
                None => self.config.timeout,
            };
            requests += 1;
            let answer = self
                .http
                .get(&url, timeout)
                .await
                .and_then(|body| read(&body).map_err(FetchError::BadAnswer));
            metrics::histogram!(OSRM_REQUEST_DURATION, "service" => service)
                .record(started.elapsed().as_secs_f64());
            match answer {
                Ok(value) => {
                    self.breaker.success();
                    self.report_breaker();
                    metrics::counter!(OSRM_REQUESTS, "service" => service, "outcome" => "ok")
                        .increment(1);
                    return Ok((value, requests));
                }
                Err(err) if err.is_transient() => {
                    self.breaker.failure(Instant::now());
                    self.report_breaker();
                    metrics::counter!(OSRM_REQUESTS, "service" => service, "outcome" => "failed")
                        .increment(1);
                    let retry = u32::try_from(requests).unwrap_or(u32::MAX);
                    let pause = backoff(retry, self.config.backoff, BACKOFF_CAP, &mut rng);
                    let past_deadline =
                        deadline.is_some_and(|(end, _)| Instant::now() + pause >= end);
                    if retry > self.config.retries || past_deadline {
                        return Err(err.into());
                    }
                    tokio::time::sleep(pause).await;
                }
                Err(err) => {
                    // The engine answered, so it is up: the request itself is the problem,
                    // and sending it again would get the same answer.
                    self.breaker.success();
                    self.report_breaker();
                    metrics::counter!(OSRM_REQUESTS, "service" => service, "outcome" => "refused")
                        .increment(1);
                    return Err(err.into());
                }
            }
        }
    }

    fn report_breaker(&self) {
        metrics::gauge!(OSRM_BREAKER_OPEN).set(if self.breaker.is_open() { 1.0 } else { 0.0 });
    }
}
