//! A real `osrm-routed` on the synthetic street grid, one per test (so a test can stop its
//! engine without touching another's): scripts/ci/osrm.sh installs the pinned release and
//! builds the graph (once per checkout, run from here when missing), the process is
//! started on a free loopback port and killed by its PID when dropped.
//!
//! Without the engine (no network for the install, say) a test skips, saying so, unless
//! ROUTELORE_REQUIRE_OSRM=1 (as in CI), which turns that into a failure.

use super::{spawn_with, test_config, Backend, TestApp, TestDb};
use routelore::service::default_engine;
use routelore::service::travel::OsrmConfig;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The prepared engine: its bin folder and the grid graph, or why there is none.
fn prepared() -> &'static Result<(PathBuf, PathBuf), String> {
    static PREPARED: OnceLock<Result<(PathBuf, PathBuf), String>> = OnceLock::new();
    PREPARED.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let script = root.join("scripts/ci/osrm.sh");
        let run = |what: &str| -> Result<PathBuf, String> {
            let out = Command::new("bash")
                .arg(&script)
                .arg(what)
                .output()
                .map_err(|e| format!("{}: {e}", script.display()))?;
            if !out.status.success() {
                return Err(format!(
                    "scripts/ci/osrm.sh {what} failed: {}",
                    String::from_utf8_lossy(&out.stderr)
                ));
            }
            let printed = String::from_utf8_lossy(&out.stdout).trim().to_owned();
            Ok(root.join(printed.lines().last().unwrap_or_default()))
        };
        run("prepare")?;
        Ok((run("bin")?, run("graph")?))
    })
}

/// A running osrm-routed of this test's own.
pub struct Osrm {
    child: Option<Child>,
    pub url: String,
    log: tempfile::NamedTempFile,
}

impl Osrm {
    /// Starts an engine on the grid; `None` (after saying SKIPPED) when there is no engine
    /// and it is not required.
    pub fn start() -> Option<Osrm> {
        let (bin, graph) = match prepared() {
            Ok(paths) => paths,
            Err(why) => {
                assert!(
                    std::env::var("ROUTELORE_REQUIRE_OSRM").as_deref() != Ok("1"),
                    "ROUTELORE_REQUIRE_OSRM=1 but the engine is not available: {why}"
                );
                eprintln!("osrm test SKIPPED: {why}");
                return None;
            }
        };
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let log = tempfile::NamedTempFile::new().expect("log file");
        let child = Command::new(bin.join("osrm-routed"))
            .args([
                "-i",
                "127.0.0.1",
                "-p",
                &port.to_string(),
                "-t",
                "1",
                "-a",
                "MLD",
            ])
            // The server's own limit above the client's blocks (the tests set those).
            .args(["--max-table-size", "1000"])
            .arg(graph)
            .stdout(log.reopen().expect("log"))
            .stderr(Stdio::null())
            .spawn()
            .expect("start osrm-routed");
        let mut osrm = Osrm {
            child: Some(child),
            url: format!("http://127.0.0.1:{port}"),
            log,
        };
        let deadline = Instant::now() + Duration::from_secs(10);
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                Instant::now() < deadline,
                "osrm-routed did not listen within 10 s"
            );
            if let Some(status) = osrm
                .child
                .as_mut()
                .and_then(|c| c.try_wait().ok().flatten())
            {
                panic!("osrm-routed exited: {status}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Some(osrm)
    }

    pub fn addr(&self) -> std::net::SocketAddr {
        self.url
            .trim_start_matches("http://")
            .parse()
            .expect("a loopback address")
    }

    /// The engine's own `/table` answer (durations and distances) over a `POST /route`
    /// body's nodes, station first: what the tests check the service's answers against.
    pub async fn table(&self, route: &serde_json::Value) -> serde_json::Value {
        let node = |v: &serde_json::Value| format!("{},{}", v["lng"], v["lat"]);
        let stops = route["stops"].as_array().expect("stops");
        let coords: Vec<String> = std::iter::once(node(&route["station"]))
            .chain(stops.iter().map(node))
            .collect();
        let path = format!(
            "/table/v1/driving/{}?annotations=duration,distance",
            coords.join(";")
        );
        let answer = super::request(self.addr(), "GET", &path, &[], None).await;
        assert_eq!(answer.status, 200, "{}", answer.text());
        answer.json()
    }

    /// The `/table` requests it has answered so far (its log has one line per request).
    pub fn table_requests(&self) -> usize {
        self.requests("table")
    }

    /// The `/route` requests it has answered so far.
    pub fn route_requests(&self) -> usize {
        self.requests("route")
    }

    fn requests(&self, service: &str) -> usize {
        let text = std::fs::read_to_string(self.log.path()).unwrap_or_default();
        let needle = format!(" /{service}/v1/");
        text.lines().filter(|l| l.contains(&needle)).count()
    }

    /// Kills the process by its PID and reaps it.
    pub fn stop(&mut self) {
        if let Some(mut child) = self.child.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Drop for Osrm {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A server routing with the real learning core and an active model, asking the engine
/// at `url` (its settings changed by `tweak`). Keep the database while the server runs.
pub async fn serve_with_osrm(url: &str, tweak: impl FnOnce(&mut OsrmConfig)) -> (TestDb, TestApp) {
    serve_with_osrm_on(Backend::Sqlite, url, tweak).await
}

/// [`serve_with_osrm`] on either database (the history tests run on both).
pub async fn serve_with_osrm_on(
    backend: Backend,
    url: &str,
    tweak: impl FnOnce(&mut OsrmConfig),
) -> (TestDb, TestApp) {
    let db = TestDb::new(backend).await;
    let mut config = test_config(&db.url);
    let mut engine = OsrmConfig::new(url);
    tweak(&mut engine);
    config.osrm = Some(engine);
    let app = spawn_with(config, default_engine()).await;
    app.activate_counts_model().await;
    (db, app)
}

/// `POST /route`, checked against the spec.
pub async fn route_on_grid(app: &TestApp, body: &Value) -> Value {
    app.post_json("/route", body).await.assert_matches_spec()
}

/// A route answer's warnings.
pub fn warnings(answer: &Value) -> Vec<String> {
    serde_json::from_value(answer["warnings"].clone()).unwrap_or_default()
}

/// Fails unless one of the answer's warnings contains `needle`.
pub fn assert_warned(answer: &Value, needle: &str) {
    let all = warnings(answer);
    assert!(
        all.iter().any(|w| w.contains(needle)),
        "no `{needle}` in {all:?}"
    );
}

/// Fails unless `refused` is the 503 of `--engine-fallback error` with its `Retry-After`.
pub fn assert_engine_unavailable(refused: &super::Response) {
    let problem = refused.assert_problem(503, None);
    assert_eq!(
        problem["type"],
        "urn:routelore:problem:travel-times-unavailable"
    );
    let retry: u32 = refused.header("retry-after").unwrap().parse().unwrap();
    assert!((1..=60).contains(&retry));
}
