//! Request bodies, rows and models to start from: small hand-written ones, the real sample
//! routes of `../shared`, and synthetic data sets.

use routelore::service::store::{JobRow, JobStatus, NewModel, INITIAL_PROGRESS};
use serde_json::{json, Value};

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
    crate::testdata::shared("data/lmrrc/sample")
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
