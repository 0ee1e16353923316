//! `spawn_app`, a small HTTP/1.1 client over a TCP stream, per-test databases, and a test
//! engine whose training and routing the tests can hold and release.

use routelore::domain::HistoricalRoute;
use routelore::domain::RouteInstance;
use routelore::learn::{
    ModelParams, Phase, Progress, StationModel, StationProgress, StationResult, TrainOptions,
    TrainingSummary,
};
use routelore::service::engine::{
    EngineError, Model, RouteEngine, RouteOutcome, RouteSettings, Transitions,
};
use routelore::service::store::{JobRow, JobStatus, NewModel, INITIAL_PROGRESS};
use routelore::service::{Application, JobLeases, ServiceConfig, Shutdown, Store};
use serde_json::{json, Value};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

/// Which database a test runs against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

/// Declares one test per backend: `name::sqlite` and `name::postgres`. The PostgreSQL one
/// skips (saying so) without ROUTELORE_TEST_POSTGRES_URL, and fails instead when
/// ROUTELORE_REQUIRE_POSTGRES=1 (as in CI).
#[macro_export]
macro_rules! backend_tests {
    ($($name:ident),* $(,)?) => {$(
        mod $name {
            use $crate::helpers::Backend;
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn sqlite() {
                super::$name(Backend::Sqlite).await;
            }
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn postgres() {
                if $crate::helpers::postgres_url().is_some() {
                    super::$name(Backend::Postgres).await;
                }
            }
        }
    )*};
}

/// The PostgreSQL server for tests, or `None` (the test then skips, or fails when
/// PostgreSQL is required).
pub fn postgres_url() -> Option<String> {
    match std::env::var("ROUTELORE_TEST_POSTGRES_URL") {
        Ok(url) if !url.is_empty() => Some(url),
        _ => {
            assert!(
                std::env::var("ROUTELORE_REQUIRE_POSTGRES").as_deref() != Ok("1"),
                "ROUTELORE_REQUIRE_POSTGRES=1 but ROUTELORE_TEST_POSTGRES_URL is not set"
            );
            eprintln!("postgres test SKIPPED: set ROUTELORE_TEST_POSTGRES_URL to run it");
            None
        }
    }
}

/// A fresh database: a SQLite file in a temp dir, or a PostgreSQL database of its own,
/// dropped when this value is.
pub struct TestDb {
    pub url: String,
    _dir: tempfile::TempDir,
    postgres: Option<(String, String)>,
}

impl TestDb {
    pub async fn new(backend: Backend) -> TestDb {
        let dir = tempfile::tempdir().expect("temp dir");
        match backend {
            Backend::Sqlite => TestDb {
                url: format!("sqlite://{}", dir.path().join("test.db").display()),
                _dir: dir,
                postgres: None,
            },
            Backend::Postgres => {
                let admin = postgres_url().expect("postgres url");
                let name = format!("routelore_test_{}", uuid::Uuid::new_v4().simple());
                let pool = sqlx::PgPool::connect(&admin)
                    .await
                    .expect("connect to postgres");
                sqlx::query(&format!("CREATE DATABASE {name}"))
                    .execute(&pool)
                    .await
                    .expect("create test database");
                pool.close().await;
                let (base, _) = admin.rsplit_once('/').expect("postgres url has a database");
                TestDb {
                    url: format!("{base}/{name}"),
                    _dir: dir,
                    postgres: Some((admin, name)),
                }
            }
        }
    }
}

impl Drop for TestDb {
    fn drop(&mut self) {
        let Some((admin, name)) = self.postgres.take() else {
            return;
        };
        // Drop may run inside the test's runtime: do the async cleanup on a thread of its own.
        let _ = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .expect("runtime");
            rt.block_on(async {
                if let Ok(pool) = sqlx::PgPool::connect(&admin).await {
                    let _ = sqlx::query(&format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)"))
                        .execute(&pool)
                        .await;
                    pool.close().await;
                }
            });
        })
        .join();
    }
}

/// Real HTTP requests to one server.
pub struct Client {
    pub addr: SocketAddr,
}

/// The service built and run in this test process.
pub struct TestApp {
    client: Client,
    pub store: Store,
    shutdown: Shutdown,
    server: Option<tokio::task::JoinHandle<std::io::Result<()>>>,
}

/// Test configuration: port 0, small limits so limit tests stay cheap.
pub fn test_config(database_url: &str) -> ServiceConfig {
    let mut config = ServiceConfig {
        bind: "127.0.0.1:0".into(),
        database_url: database_url.to_owned(),
        shutdown_grace: Duration::from_secs(5),
        ..ServiceConfig::default()
    };
    config.limits.max_body_bytes = 2 * 1024 * 1024;
    config
}

/// [`test_config`] with job leases short enough for tests to see them run out and swept.
pub fn short_leases_config(database_url: &str) -> ServiceConfig {
    let mut config = test_config(database_url);
    config.job_leases = JobLeases {
        lease: Duration::from_millis(1_000),
        renew_every: Duration::from_millis(200),
        sweep_every: Duration::from_millis(100),
        replica_id: None,
    };
    config
}

/// A job row to insert as if a server had written it (tests of recovery and leases);
/// without a lease, as rows from before leases are.
pub fn job_row(id: &str, status: JobStatus, attempts: i64) -> JobRow {
    JobRow {
        id: id.into(),
        status,
        request: r#"{"activate":"always"}"#.into(),
        progress: INITIAL_PROGRESS.into(),
        metrics: None,
        model_version: None,
        error: None,
        attempts,
        cancel_requested: false,
        created_at_ms: 1,
        started_at_ms: Some(1),
        finished_at_ms: None,
        updated_at_ms: 1,
        lease_owner: None,
        lease_expires_at_ms: None,
        plan: None,
    }
}

/// [`job_row`], `running` on a lease of replica `owner` that runs out at `expires_at_ms`.
pub fn leased_job_row(id: &str, attempts: i64, owner: &str, expires_at_ms: i64) -> JobRow {
    JobRow {
        lease_owner: Some(owner.into()),
        lease_expires_at_ms: Some(expires_at_ms),
        ..job_row(id, JobStatus::Running, attempts)
    }
}

pub async fn spawn_app(db: &TestDb) -> TestApp {
    spawn_with(test_config(&db.url), Arc::new(TestEngine::default())).await
}

pub async fn spawn_with(config: ServiceConfig, engine: Arc<dyn RouteEngine>) -> TestApp {
    let app = Application::build_with_engine(config, engine)
        .await
        .expect("build app");
    let addr = app.local_addr();
    let store = app.store();
    let shutdown = app.shutdown_handle();
    let server = tokio::spawn(app.run_until_stopped());
    TestApp {
        client: Client { addr },
        store,
        shutdown,
        server: Some(server),
    }
}

impl TestApp {
    /// Stores [`counts_model`] and activates it over HTTP (`POST /models/{v}/activate`);
    /// its version.
    pub async fn activate_counts_model(&self) -> i64 {
        let version = self
            .store
            .insert_model(&counts_model(), false)
            .await
            .unwrap();
        let activate = format!("/models/{version}/activate");
        let activated = self.post_raw(&activate, "application/json", b"").await;
        assert_eq!(activated.status, 200, "{}", activated.text());
        version
    }

    /// Stops the server gracefully and waits for it.
    pub async fn stop(mut self) {
        self.shutdown.trigger();
        if let Some(server) = self.server.take() {
            let _ = tokio::time::timeout(Duration::from_secs(10), server).await;
        }
    }
}

impl std::ops::Deref for TestApp {
    type Target = Client;

    fn deref(&self) -> &Client {
        &self.client
    }
}

/// `routelore serve` in a process of its own (another replica on the same database), killed
/// when dropped.
pub struct ServerProcess {
    client: Client,
    child: std::process::Child,
    /// Every JSON log line the server has written so far.
    logs: Arc<std::sync::Mutex<Vec<Value>>>,
}

impl ServerProcess {
    /// Starts the binary on a free port and waits until it says where it listens.
    pub fn start(database_url: &str) -> ServerProcess {
        Self::start_with(database_url, &[])
    }

    /// As [`ServerProcess::start`], with more `serve` flags.
    pub fn start_with(database_url: &str, flags: &[&str]) -> ServerProcess {
        use std::io::BufRead;
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_routelore"))
            .args([
                "serve",
                "--bind",
                "127.0.0.1:0",
                "--database-url",
                database_url,
            ])
            .args(flags)
            .env("RUST_LOG", "info")
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("start routelore serve");
        let stdout = child.stdout.take().expect("stdout");
        let (sender, receiver) = std::sync::mpsc::channel();
        let logs: Arc<std::sync::Mutex<Vec<Value>>> = Arc::default();
        let kept = logs.clone();
        // Reads the log to the end, so the server never blocks on a full pipe.
        std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
            {
                let log: Value = serde_json::from_str(&line).unwrap_or_default();
                if log["fields"]["message"] == "routelore listening" {
                    let _ = sender.send(log["fields"]["addr"].as_str().map(str::to_owned));
                }
                kept.lock().unwrap_or_else(|e| e.into_inner()).push(log);
            }
        });
        let addr = receiver
            .recv_timeout(Duration::from_secs(30))
            .ok()
            .flatten()
            .and_then(|a| a.parse().ok())
            .expect("the server logs its address");
        ServerProcess {
            client: Client { addr },
            child,
            logs,
        }
    }

    /// Kills the process with SIGKILL (no shutdown of any kind) and reaps it.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Waits (10 s at most) for a log line that `matches`, and returns it.
    pub async fn wait_for_log(&self, matches: impl Fn(&Value) -> bool) -> Option<Value> {
        let deadline = Instant::now() + Duration::from_secs(10);
        while Instant::now() < deadline {
            let found = self
                .logs
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .iter()
                .find(|log| matches(log))
                .cloned();
            if found.is_some() {
                return found;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        None
    }
}

impl std::ops::Deref for ServerProcess {
    type Target = Client;

    fn deref(&self) -> &Client {
        &self.client
    }
}

impl Drop for ServerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Client {
    pub async fn get(&self, path: &str) -> Response {
        request(self.addr, "GET", path, &[], None).await
    }

    pub async fn delete(&self, path: &str) -> Response {
        request(self.addr, "DELETE", path, &[], None).await
    }

    pub async fn post_json(&self, path: &str, body: &Value) -> Response {
        let bytes = serde_json::to_vec(body).expect("json");
        self.post_raw(path, "application/json", &bytes).await
    }

    pub async fn post_raw(&self, path: &str, content_type: &str, body: &[u8]) -> Response {
        request(
            self.addr,
            "POST",
            path,
            &[("content-type", content_type)],
            Some(body),
        )
        .await
    }

    pub async fn post_with_headers(
        &self,
        path: &str,
        headers: &[(&str, &str)],
        body: &Value,
    ) -> Response {
        let bytes = serde_json::to_vec(body).expect("json");
        let mut all = vec![("content-type", "application/json")];
        all.extend_from_slice(headers);
        request(self.addr, "POST", path, &all, Some(&bytes)).await
    }

    /// Stores the sample history, then posts a job that, on the real engine, reports often
    /// and runs for minutes (many cheap stage-2 epochs). Returns its `/train/{id}` path.
    pub async fn post_long_job(&self) -> String {
        assert_eq!(
            self.post_json("/history", &sample_history()).await.status,
            200
        );
        let params =
            json!({"budget": {"iterations": 100000}, "stage2_epochs": 100, "validation": null});
        let r = self.post_json("/train", &json!({"params": params})).await;
        assert_eq!(r.status, 202, "{}", r.text());
        format!("/train/{}", r.json()["job_id"].as_str().unwrap())
    }

    /// Polls `GET path` until `done` holds for its JSON body (60 s at most: real training
    /// on a loaded 2-core machine).
    pub async fn poll(&self, path: &str, done: impl Fn(&Value) -> bool) -> Value {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let body = self.get(path).await.assert_matches_spec();
            if done(&body) {
                return body;
            }
            assert!(
                Instant::now() < deadline,
                "timed out polling {path}: last {body}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

#[derive(Debug)]
pub struct Response {
    /// The request's method and target, so the response can be checked against the spec.
    pub method: String,
    pub path: String,
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Response {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!(
                "body is not JSON ({e}): {}",
                String::from_utf8_lossy(&self.body)
            )
        })
    }

    pub fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    /// The JSON body, after checking status, content type and body against what
    /// `openapi.yaml` declares for this request's operation.
    pub fn assert_matches_spec(&self) -> Value {
        let template = crate::spec::template(&self.path)
            .unwrap_or_else(|| panic!("{} is not a path of the spec", self.path));
        let body = self.json();
        let content_type = self.header("content-type").unwrap_or("");
        if let Err(errors) =
            crate::spec::check(&self.method, template, self.status, content_type, &body)
        {
            panic!(
                "{} {} answered {} ({content_type}) against the spec:\n{errors}\nbody: {body}",
                self.method, self.path, self.status
            );
        }
        body
    }

    /// Asserts a problem+json response with this status, naming `field` when given, and
    /// that the spec declares it for the operation (or, for a path or method the spec does
    /// not have, that the body is a `Problem`).
    pub fn assert_problem(&self, status: u16, field: Option<&str>) -> Value {
        assert_eq!(self.status, status, "{}", self.text());
        assert_eq!(
            self.header("content-type"),
            Some("application/problem+json")
        );
        let problem = match crate::spec::template(&self.path) {
            Some(t) if crate::spec::has_operation(&self.method, t) => self.assert_matches_spec(),
            _ => {
                let problem = self.json();
                crate::spec::check_component("Problem", &problem)
                    .unwrap_or_else(|e| panic!("not a Problem: {e}\n{problem}"));
                problem
            }
        };
        assert_eq!(problem["status"], status);
        assert!(problem["type"]
            .as_str()
            .unwrap_or("")
            .starts_with("urn:routelore:problem:"));
        assert!(
            problem["title"].is_string() && problem["detail"].is_string(),
            "{problem}"
        );
        if let Some(field) = field {
            assert_eq!(problem["field"], field, "{problem}");
        }
        problem
    }
}

/// One HTTP/1.1 request on a fresh connection (`Connection: close`).
pub async fn request(
    addr: SocketAddr,
    method: &str,
    path: &str,
    headers: &[(&str, &str)],
    body: Option<&[u8]>,
) -> Response {
    let mut stream = TcpStream::connect(addr).await.expect("connect");
    let mut head = format!("{method} {path} HTTP/1.1\r\nhost: {addr}\r\nconnection: close\r\n");
    for (k, v) in headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    let body = body.unwrap_or(&[]);
    if !body.is_empty() || method == "POST" {
        head.push_str(&format!("content-length: {}\r\n", body.len()));
    }
    head.push_str("\r\n");
    stream.write_all(head.as_bytes()).await.expect("write head");
    // The server may answer (413) and close before reading a large body.
    let _ = stream.write_all(body).await;
    let mut raw = Vec::new();
    let _ = stream.read_to_end(&mut raw).await;
    parse_response(method, path, &raw)
}

pub fn parse_response(method: &str, path: &str, raw: &[u8]) -> Response {
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no header end in {:?}", String::from_utf8_lossy(raw)));
    let head = String::from_utf8_lossy(&raw[..split]).into_owned();
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .and_then(|l| l.split(' ').nth(1))
        .and_then(|s| s.parse().ok())
        .expect("status line");
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    let mut body = raw[split + 4..].to_vec();
    if headers
        .iter()
        .any(|(k, v)| k == "transfer-encoding" && v.contains("chunked"))
    {
        body = dechunk(&body);
    }
    Response {
        method: method.to_owned(),
        path: path.to_owned(),
        status,
        headers,
        body,
    }
}

fn dechunk(mut data: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    while let Some(eol) = data.windows(2).position(|w| w == b"\r\n") {
        let size =
            usize::from_str_radix(String::from_utf8_lossy(&data[..eol]).trim(), 16).unwrap_or(0);
        if size == 0 {
            break;
        }
        let start = eol + 2;
        out.extend_from_slice(&data[start..start + size]);
        data = &data[start + size + 2..];
    }
    out
}

/// A test double of the learning core (the service's machinery is what these tests
/// exercise): training reports progress until released or cancelled; scoring reports
/// its routes, optionally waiting until released; routing visits the stops in request
/// order, optionally waiting until released.
#[derive(Debug, Default)]
pub struct TestEngine {
    /// While false, `train_station` keeps running (reporting progress) until cancelled.
    pub release_training: AtomicBool,
    /// While true, `route` waits until it turns false (or its cancel flag is set).
    pub hold_routes: AtomicBool,
    /// Calls of `route` so far (tests wait for a solve to be running).
    pub routes_started: AtomicUsize,
    /// While true, `score` waits (having reported none of its routes scored).
    pub hold_scoring: AtomicBool,
    pub score: f64,
}

impl TestEngine {
    pub fn released() -> TestEngine {
        TestEngine {
            release_training: AtomicBool::new(true),
            ..TestEngine::default()
        }
    }
}

impl RouteEngine for TestEngine {
    fn route(
        &self,
        _: &Model,
        instance: &RouteInstance,
        options: &RouteSettings,
        cancel: &Arc<AtomicBool>,
    ) -> Result<RouteOutcome, EngineError> {
        self.routes_started.fetch_add(1, Ordering::SeqCst);
        let deadline = Instant::now() + Duration::from_secs(10);
        while self.hold_routes.load(Ordering::SeqCst) && Instant::now() < deadline {
            if cancel.load(Ordering::SeqCst) {
                return Err(EngineError::Cancelled);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = options;
        let sequence: Vec<usize> = (0..instance.len()).collect();
        let travel = routelore::learn::TravelTimes::new(instance, 8.0);
        let timing = routelore::learn::RouteTiming::new(instance, &travel)
            .map_err(|e| EngineError::BadInput(e.to_string()))?;
        Ok(RouteOutcome {
            schedule: timing.windows.schedule(&sequence),
            sequence,
            zone_sequence: vec![],
            total_travel_time_s: 0.0,
            transitions: Transitions::default(),
            warnings: vec!["test engine: stops in request order".into()],
        })
    }

    fn train_station(
        &self,
        routes: &[&HistoricalRoute],
        params: &ModelParams,
        _: &TrainOptions,
        progress: &dyn Progress,
        cancel: &Arc<AtomicBool>,
    ) -> Result<StationResult, EngineError> {
        let deadline = Instant::now() + Duration::from_secs(20);
        let code = routes[0].instance().station().code().to_owned();
        let mut done = 0;
        while !self.release_training.load(Ordering::SeqCst) || done == 0 {
            if cancel.load(Ordering::SeqCst) {
                return Err(EngineError::Cancelled);
            }
            assert!(Instant::now() < deadline, "test engine was never released");
            done = (done + 1).min(routes.len());
            progress.report(&StationProgress {
                station: &code,
                phase: Phase::Stage1,
                epoch: 0,
                done,
                total: routes.len(),
                mistakes: 0,
            });
            std::thread::sleep(Duration::from_millis(5));
        }
        // Counts only: the service's machinery, not learning, is under test.
        Ok(StationResult {
            code,
            model: StationModel::from_routes(routes, &params.zone_model.labels),
            summary: TrainingSummary::of(routes),
        })
    }

    fn score(
        &self,
        _: &Model,
        routes: &[&HistoricalRoute],
        progress: &dyn Fn(u64, u64),
    ) -> Result<f64, EngineError> {
        let total = routes.len() as u64;
        progress(0, total);
        wait_while(&self.hold_scoring);
        for done in 1..=total {
            progress(done, total);
        }
        Ok(self.score)
    }
}

/// Waits while `flag` is set, 10 s at most.
fn wait_while(flag: &AtomicBool) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while flag.load(Ordering::SeqCst) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The five real sample routes of `../shared/data/lmrrc/sample` as a `POST /history` body.
pub fn sample_history() -> Value {
    let dir = sample_dir();
    let read = |name: &str| -> Value {
        let text =
            std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        serde_json::from_str(&text).expect("sample json")
    };
    serde_json::json!({
        "route_data": read("route_data.json"),
        "actual_sequences": read("actual_sequences.json"),
        "travel_times": read("travel_times.json"),
        "package_data": read("package_data.json"),
    })
}

/// The first route id (in key order) of a `POST /history` body.
pub fn first_route_id(history: &Value) -> String {
    let routes = history["route_data"].as_object().expect("route_data");
    routes.keys().next().expect("a route").clone()
}

/// A small valid `POST /route` body.
pub fn small_route() -> Value {
    serde_json::json!({
        "station": {"id": "ST", "code": "DXX1", "lat": 47.0, "lng": -122.0},
        "stops": [
            {"id": "AA", "lat": 47.01, "lng": -122.0, "zone_id": "A-1.1A"},
            {"id": "BB", "lat": 47.02, "lng": -122.01, "zone_id": "A-1.2A"},
            {"id": "CC", "lat": 47.03, "lng": -122.0, "zone_id": null}
        ]
    })
}

/// The sample directory's path.
pub fn sample_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/lmrrc/sample")
}

/// [`counts_model_json`] as a model row to store.
pub fn counts_model() -> NewModel {
    NewModel {
        format_version: 1,
        job_id: None,
        metadata: "{}".into(),
        metrics: "{}".into(),
        artifact: counts_model_json(),
    }
}

/// A real (counts-only, untrained weights) model artifact from the five sample routes.
pub fn counts_model_json() -> String {
    let dataset =
        routelore::data::load_dataset(&sample_dir(), &routelore::data::LoadOptions::all())
            .expect("sample");
    let model = routelore::learn::Model::from_history(
        &dataset.routes,
        routelore::learn::ModelParams::default(),
    );
    let mut out = Vec::new();
    model.to_writer(&mut out).expect("write model");
    String::from_utf8(out).expect("utf-8")
}

/// A synthetic data set of `stations` stations (`DSY1`, `DSY2`, ...), small enough to train
/// in seconds, as a `POST /history` body.
pub fn synth_history(stations: usize, routes_per_station: usize, seed: u64) -> Value {
    let config = routelore::data::synth::SynthConfig {
        stations,
        routes_per_station,
        min_stops: 15,
        max_stops: 30,
        mean_stops: 20.0,
        sd_stops: 4.0,
        seed,
        ..routelore::data::synth::SynthConfig::default()
    };
    let dir = tempfile::tempdir().expect("temp dir");
    routelore::data::synth::write_dataset(&config, dir.path()).expect("synth data set");
    let read = |name: &str| -> Value {
        let text = std::fs::read_to_string(dir.path().join(name)).expect("synth file");
        serde_json::from_str(&text).expect("synth json")
    };
    json!({
        "route_data": read("route_data.json"),
        "actual_sequences": read("actual_sequences.json"),
        "travel_times": read("travel_times.json"),
        "package_data": read("package_data.json"),
    })
}
