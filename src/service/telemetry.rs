//! JSON logs (tracing) and Prometheus metrics.
//!
//! Metrics go through the `metrics` facade into one process-wide Prometheus recorder;
//! `GET /metrics` renders it. Several servers in one process (the integration tests)
//! share that recorder.

use axum::extract::{MatchedPath, Request};
use axum::middleware::Next;
use axum::response::Response;
use metrics_exporter_prometheus::{Matcher, PrometheusBuilder, PrometheusHandle};
use std::sync::OnceLock;
use std::time::Instant;

pub const HTTP_REQUESTS: &str = "routelore_http_requests_total";
pub const HTTP_DURATION: &str = "routelore_http_request_duration_seconds";
pub const SOLVE_DURATION: &str = "routelore_solve_duration_seconds";
pub const SOLVE_QUEUE_DEPTH: &str = "routelore_solve_queue_depth";
pub const SOLVES_REJECTED: &str = "routelore_solves_rejected_total";
pub const SOLVES_ABANDONED: &str = "routelore_solves_abandoned_total";
pub const SOLVES_WAITING: &str = "routelore_solves_waiting";
pub const TRAINING_PROGRESS: &str = "routelore_training_progress_ratio";
pub const TRAINING_JOBS_RUNNING: &str = "routelore_training_jobs_running";
pub const TRAINING_JOBS_FINISHED: &str = "routelore_training_jobs_finished_total";
pub const ACTIVE_MODEL_VERSION: &str = "routelore_active_model_version";
pub const MODEL_BEHIND: &str = "routelore_model_behind";
pub const MODEL_LOAD_FAILURES: &str = "routelore_model_load_failures_total";
pub const TRAINING_TASKS_FINISHED: &str = "routelore_training_tasks_finished_total";
pub const CONNECTIONS_OPEN: &str = "routelore_connections_open";
pub const CONNECTIONS_REFUSED: &str = "routelore_connections_refused_total";
pub const CONNECTIONS_TIMED_OUT: &str = "routelore_connections_timed_out_total";
pub const TRAVEL_TIME_SOURCE: &str = "routelore_travel_time_source_total";
pub const OSRM_REQUESTS: &str = "routelore_osrm_requests_total";
pub const OSRM_REQUEST_DURATION: &str = "routelore_osrm_request_duration_seconds";
pub const OSRM_CACHE: &str = "routelore_osrm_cache_total";
pub const OSRM_CACHE_BYTES: &str = "routelore_osrm_cache_bytes";
pub const OSRM_BREAKER_OPEN: &str = "routelore_osrm_breaker_open";

/// JSON lines on stdout, filtered by `RUST_LOG` (default `info`). Idempotent.
pub fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _already_set = tracing_subscriber::fmt()
        .json()
        .with_env_filter(filter)
        .with_current_span(true)
        .try_init();
}

/// The process-wide Prometheus recorder, installed on first use.
pub fn metrics_handle() -> PrometheusHandle {
    static HANDLE: OnceLock<PrometheusHandle> = OnceLock::new();
    HANDLE
        .get_or_init(|| {
            let latency = [
                0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0,
            ];
            let builder = PrometheusBuilder::new()
                .set_buckets_for_metric(Matcher::Suffix("_seconds".into()), &latency)
                .unwrap_or_else(|_| PrometheusBuilder::new());
            let recorder = builder.build_recorder();
            let handle = recorder.handle();
            // Fails only when another recorder was installed first; then ours stays empty
            // but rendering still works.
            if metrics::set_global_recorder(recorder).is_err() {
                tracing::warn!("a metrics recorder was already installed");
            }
            describe();
            handle
        })
        .clone()
}

fn describe() {
    metrics::describe_gauge!(CONNECTIONS_OPEN, "Open client connections");
    metrics::describe_counter!(
        CONNECTIONS_REFUSED,
        "Connections answered 503 and closed because --max-connections were open"
    );
    metrics::describe_counter!(
        CONNECTIONS_TIMED_OUT,
        "Connections closed by the header or idle timeout, by reason"
    );
    metrics::describe_counter!(
        HTTP_REQUESTS,
        "HTTP requests by endpoint, method and status"
    );
    metrics::describe_histogram!(HTTP_DURATION, "HTTP request latency by endpoint and status");
    metrics::describe_histogram!(SOLVE_DURATION, "Time spent solving one route");
    metrics::describe_gauge!(
        SOLVE_QUEUE_DEPTH,
        "Routes being solved or waiting for a solve slot"
    );
    metrics::describe_counter!(
        SOLVES_REJECTED,
        "Routes refused with 503 because all solve slots were busy"
    );
    metrics::describe_counter!(
        SOLVES_ABANDONED,
        "Solves cancelled because their client hung up before the answer"
    );
    metrics::describe_gauge!(
        SOLVES_WAITING,
        "POST /route requests waiting for a solve slot (bounded by --max-waiting-solves)"
    );
    metrics::describe_gauge!(
        TRAINING_PROGRESS,
        "Progress of the running training job, 0 to 1"
    );
    metrics::describe_gauge!(
        TRAINING_JOBS_RUNNING,
        "Training jobs this replica's threads work on now (planning one, or a station's task)"
    );
    metrics::describe_counter!(TRAINING_JOBS_FINISHED, "Training jobs finished, by status");
    metrics::describe_gauge!(
        ACTIVE_MODEL_VERSION,
        "Version of the model serving requests (0: none)"
    );
    metrics::describe_gauge!(
        MODEL_BEHIND,
        "1 while the database's active model could not be loaded and an older one is served"
    );
    metrics::describe_counter!(
        MODEL_LOAD_FAILURES,
        "Failed loads of the database's active model (each check retries)"
    );
    metrics::describe_counter!(
        TRAVEL_TIME_SOURCE,
        "Routes answered, by where their travel times came from (request, osrm, great_circle)"
    );
    metrics::describe_counter!(
        OSRM_REQUESTS,
        "OSRM requests by service (table, route) and outcome (ok, failed: timeout, no connection or 5xx; refused: 4xx or an unreadable answer; breaker_open: not sent)"
    );
    metrics::describe_histogram!(
        OSRM_REQUEST_DURATION,
        "One OSRM request (by service: table, route), answered or not"
    );
    metrics::describe_counter!(
        OSRM_CACHE,
        "OSRM table blocks looked up in the in-memory cache, by result (hit, miss)"
    );
    metrics::describe_gauge!(
        OSRM_CACHE_BYTES,
        "Bytes the OSRM block cache holds (bounded by --osrm-cache-mb)"
    );
    metrics::describe_gauge!(
        OSRM_BREAKER_OPEN,
        "1 while the OSRM circuit breaker refuses requests (open or probing)"
    );
    metrics::describe_counter!(
        TRAINING_TASKS_FINISHED,
        "Training tasks (one station of a job) this replica ended, by status"
    );
}

/// Middleware: counts and times every request by its route template (not the raw path,
/// so `/train/{id}` is one series).
pub async fn track_requests(request: Request, next: Next) -> Response {
    let endpoint = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_owned(), |p| p.as_str().to_owned());
    let method = request.method().as_str().to_owned();
    let started = Instant::now();
    let response = next.run(request).await;
    let status = response.status().as_u16().to_string();
    let labels = [
        ("endpoint", endpoint),
        ("method", method),
        ("status", status),
    ];
    metrics::counter!(HTTP_REQUESTS, &labels).increment(1);
    metrics::histogram!(HTTP_DURATION, &labels).record(started.elapsed().as_secs_f64());
    response
}
