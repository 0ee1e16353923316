//! The OSRM travel-time source: a route's locations, deduplicated and sorted, split into
//! blocks under the engine's table limit, each block from the cache or from `/table`
//! (bounded concurrency, a deadline per request, retries with jittered backoff, all behind
//! the circuit breaker), assembled into one matrix over the locations asked for. The whole
//! fetch has a deadline of its own (`--osrm-deadline-ms`): each request's timeout is cut
//! to what is left of it, so a stalled engine costs a route that much at most, and its
//! timeouts still count for the breaker.

use super::blocks::{self, Block};
use super::breaker::Breaker;
use super::cache::{BlockCache, BlockKey};
use super::config::OsrmConfig;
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

/// Why the engine gave no matrix.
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
        let budget = self.config.deadline;
        let deadline = Instant::now().checked_add(budget).map(|end| (end, budget));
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

    /// One block, within `deadline` (the instant, and the budget it ends, for the error).
    async fn block(
        &self,
        unique: &[Coord],
        block: Block,
        deadline: Option<(Instant, Duration)>,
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
        let url = format!("{}{path}", self.config.url.trim_end_matches('/'));
        let (rows, cols) = (block.rows.len(), block.cols.len());
        let mut rng = jitter_rng();
        let mut requests = 0;
        loop {
            if !self.breaker.allow(Instant::now()) {
                metrics::counter!(OSRM_REQUESTS, "outcome" => "breaker_open").increment(1);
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
            let answer =
                self.http.get(&url, timeout).await.and_then(|body| {
                    table::parse(&body, rows, cols).map_err(FetchError::BadAnswer)
                });
            metrics::histogram!(OSRM_REQUEST_DURATION).record(started.elapsed().as_secs_f64());
            match answer {
                Ok(table) => {
                    self.breaker.success();
                    self.report_breaker();
                    metrics::counter!(OSRM_REQUESTS, "outcome" => "ok").increment(1);
                    let table = Arc::new(table);
                    self.cache.insert(key, table.clone());
                    metrics::gauge!(OSRM_CACHE_BYTES).set(self.cache.bytes() as f64);
                    return Ok(Fetched {
                        block,
                        table,
                        requests,
                        hit: false,
                    });
                }
                Err(err) if err.is_transient() => {
                    self.breaker.failure(Instant::now());
                    self.report_breaker();
                    metrics::counter!(OSRM_REQUESTS, "outcome" => "failed").increment(1);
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
                    metrics::counter!(OSRM_REQUESTS, "outcome" => "refused").increment(1);
                    return Err(err.into());
                }
            }
        }
    }

    fn report_breaker(&self) {
        metrics::gauge!(OSRM_BREAKER_OPEN).set(if self.breaker.is_open() { 1.0 } else { 0.0 });
    }
}
