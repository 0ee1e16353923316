//! One training path: `routelore train` and a `POST /train` job over the same routes give
//! the same station models, and a station's model depends on its own routes only.

use crate::backend_tests;
use crate::helpers::{
    counts_model, first_route_id, spawn_with, test_config, Backend, TestApp, TestDb,
};
use routelore::data::synth::{write_dataset, SynthConfig};
use routelore::service::default_engine;
use routelore::service::store::NewModel;
use serde_json::{json, Value};
use std::path::Path;
use std::process::Command;

backend_tests!(
    cli_and_service_train_the_same_stations,
    cli_and_service_agree_on_model_parameters,
    cli_and_service_refuse_the_same_model_parameters,
    another_stations_history_changes_nothing_for_this_one,
    training_some_stations_keeps_the_others
);

/// Two synthetic stations, DSY1 and DSY2, small enough to train in seconds.
fn dataset(dir: &Path) {
    let config = SynthConfig {
        stations: 2,
        routes_per_station: 15,
        min_stops: 15,
        max_stops: 30,
        mean_stops: 20.0,
        sd_stops: 4.0,
        seed: 11,
        ..SynthConfig::default()
    };
    write_dataset(&config, dir).unwrap();
}

/// The data set in a temporary directory and a server on a fresh database (keep the
/// directory and the database alive while the server runs).
async fn started(backend: Backend) -> (tempfile::TempDir, std::path::PathBuf, TestDb, TestApp) {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    dataset(&data);
    let db = TestDb::new(backend).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    (tmp, data, db, app)
}

/// The data set's routes of `stations` as a `POST /history` body.
fn history(dir: &Path, stations: &[&str]) -> Value {
    let read = |name: &str| -> Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
    };
    let route_data = read("route_data.json");
    let keep: Vec<&String> = route_data
        .as_object()
        .unwrap()
        .iter()
        .filter(|(_, r)| stations.contains(&r["station_code"].as_str().unwrap()))
        .map(|(id, _)| id)
        .collect();
    let mut body = json!({});
    for (part, file) in [
        ("route_data", "route_data.json"),
        ("actual_sequences", "actual_sequences.json"),
        ("travel_times", "travel_times.json"),
        ("package_data", "package_data.json"),
    ] {
        let all = read(file);
        let picked: serde_json::Map<String, Value> = keep
            .iter()
            .map(|id| ((*id).clone(), all[id.as_str()].clone()))
            .collect();
        body[part] = Value::Object(picked);
    }
    body
}

/// Runs a training job to success and returns its model artifact.
async fn train(app: &TestApp, body: Value) -> Value {
    train_job(app, body).await.1
}

/// Runs a training job to success and returns the job and its model artifact.
async fn train_job(app: &TestApp, body: Value) -> (Value, Value) {
    let done = app.train_to_success(&body).await;
    let version = done["model_version"].as_i64().unwrap();
    let artifact = app.store.model_artifact(version).await.unwrap().unwrap();
    (done, serde_json::from_str(&artifact).unwrap())
}

const ITERATIONS: u64 = 30;
const SEED: u64 = 4;

async fn cli_and_service_train_the_same_stations(backend: Backend) {
    same_model(backend, &[], json!({})).await;
}

/// Every model parameter `routelore train` takes, away from its default, given to both.
async fn cli_and_service_agree_on_model_parameters(backend: Backend) {
    let served = same_model(
        backend,
        &[
            "--alpha",
            "2",
            "--validation-alphas",
            "",
            "--backoff",
            "none",
            "--label-weights",
            "Medium=0.5,Low=0",
            "--reference-routes",
            "2",
            "--reference-weighting",
            "share",
            "--straight-line-share",
            "0.25",
        ],
        json!({
            "alpha": 2,
            "backoff": "none",
            "label_weights": {"medium": 0.5, "low": 0},
            "reference_routes": 2,
            "reference_weighting": "share",
            "straight_line_share": 0.25,
            "params": {"validation": {"alphas": []}},
        }),
    )
    .await;
    let params = &served["params"];
    assert_eq!(params["zone_model"]["alpha"], 2.0);
    assert_eq!(params["zone_model"]["backoff"], "none");
    assert_eq!(params["zone_model"]["labels"]["medium"], 0.5);
    assert_eq!(params["zone_model"]["labels"]["low"], 0.0);
    assert_eq!(params["reference_routes"], 2);
    assert_eq!(params["reference_weighting"], "share");
    assert_eq!(params["straight_line_share"], 0.25);
}

/// A model parameter out of bounds: `routelore train` exits with an error carrying the
/// words of `POST /train`'s 422 detail, naming the same field.
async fn cli_and_service_refuse_the_same_model_parameters(backend: Backend) {
    let tmp = tempfile::tempdir().unwrap();
    let db = TestDb::new(backend).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    for (flag, value, body, field) in [
        ("--alpha", "-1", json!({"alpha": -1}), "alpha"),
        (
            "--reference-routes",
            "1001",
            json!({"reference_routes": 1001}),
            "reference_routes",
        ),
    ] {
        let problem = app
            .post_json("/train", &body)
            .await
            .assert_problem(422, Some(field));
        let detail = problem["detail"].as_str().unwrap();
        let cli = Command::new(env!("CARGO_BIN_EXE_routelore"))
            .args(["train", "--data"])
            .arg(tmp.path())
            .arg("--out")
            .arg(tmp.path().join("model.json"))
            .args([flag, value])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&cli.stderr);
        assert!(!cli.status.success(), "{flag} {value} trained: {stderr}");
        assert!(
            stderr.contains(&format!("`{field}`: {detail}")),
            "{flag} {value}: `{stderr}` does not say `{field}`: {detail}"
        );
        assert!(!tmp.path().join("model.json").exists());
    }
    app.stop().await;
}

/// `routelore train` with `cli_extra` and a `POST /train` job with `body_extra` over the
/// same routes: the same parameters, options and station models, exactly. Returns the
/// service's model artifact.
async fn same_model(backend: Backend, cli_extra: &[&str], body_extra: Value) -> Value {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    dataset(&data);
    let out = tmp.path().join("model.json");
    let cli = Command::new(env!("CARGO_BIN_EXE_routelore"))
        .args(["train", "--data"])
        .arg(&data)
        .args(["--stations", "DSY1,DSY2", "--split", "chronological:0.8"])
        // The service keeps the uploaded package data, so its jobs train under the
        // routes' windows (issue 26): the CLI reads the same file.
        .arg("--package-data")
        .args(["--seed", &SEED.to_string()])
        .args(["--train-iterations", &ITERATIONS.to_string(), "--out"])
        .arg(&out)
        .args(cli_extra)
        .output()
        .unwrap();
    assert!(
        cli.status.success(),
        "{}",
        String::from_utf8_lossy(&cli.stderr)
    );
    let cli: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();

    let db = TestDb::new(backend).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    let r = app
        .post_json("/history", &history(&data, &["DSY1", "DSY2"]))
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let mut body = json!({
        "stations": ["DSY1", "DSY2"],
        "holdout_fraction": 0.2,
        "seed": SEED,
        "params": {"budget": {"iterations": ITERATIONS}},
        "activate": "always",
    });
    for (key, value) in body_extra.as_object().unwrap() {
        match (key.as_str(), value) {
            ("params", Value::Object(more)) => {
                for (k, v) in more {
                    body["params"][k] = v.clone();
                }
            }
            _ => body[key] = value.clone(),
        }
    }
    let (done, served) = train_job(&app, body).await;
    app.stop().await;

    assert_eq!(served["params"], cli["params"]);
    assert_eq!(served["train_options"], cli["train_options"]);
    for code in ["DSY1", "DSY2"] {
        let (a, b) = (&cli["stations"][code], &served["stations"][code]);
        assert!(a["stage1_setting"].is_object(), "validation chose: {a}");
        // The history has windows: validation chose the station's lateness weight too.
        assert!(a["lateness_weight"].is_number(), "validation chose: {a}");
        // Counts, weights and both chosen settings, exactly.
        assert_eq!(a, b, "station {code}");
    }
    assert_eq!(served["training"], cli["training"]);
    assert_eq!(served["fallback"], cli["fallback"]);
    // The job's resolved request names every model parameter as the model keeps it.
    let request = &done["request"];
    let params = &served["params"];
    assert_eq!(request["alpha"], params["zone_model"]["alpha"]);
    assert_eq!(request["backoff"], params["zone_model"]["backoff"]);
    assert_eq!(request["label_weights"], params["zone_model"]["labels"]);
    assert_eq!(request["reference_routes"], params["reference_routes"]);
    assert_eq!(
        request["reference_weighting"],
        params["reference_weighting"]
    );
    assert_eq!(
        request["straight_line_share"],
        params["straight_line_share"]
    );
    served
}

async fn another_stations_history_changes_nothing_for_this_one(backend: Backend) {
    let (_tmp, data, _db, app) = started(backend).await;
    // DSY1 sorts first: the old positional seeding and the split over all stations'
    // routes both changed DSY2's model when DSY1's history came in; test the other way
    // round too by storing DSY2 first.
    let job = json!({
        "seed": SEED,
        "params": {"budget": {"iterations": ITERATIONS}},
        "activate": "always",
    });
    assert_eq!(
        app.post_json("/history", &history(&data, &["DSY2"]))
            .await
            .status,
        200
    );
    let alone = train(&app, job.clone()).await;
    assert_eq!(
        app.post_json("/history", &history(&data, &["DSY1"]))
            .await
            .status,
        200
    );
    let both = train(&app, job).await;
    app.stop().await;
    let bytes = |model: &Value| serde_json::to_string(&model["stations"]["DSY2"]).unwrap();
    assert!(both["stations"]["DSY1"].is_object());
    assert_eq!(bytes(&alone), bytes(&both));
}

async fn training_some_stations_keeps_the_others(backend: Backend) {
    let (_tmp, data, _db, app) = started(backend).await;
    let r = app
        .post_json("/history", &history(&data, &["DSY1", "DSY2"]))
        .await;
    assert_eq!(r.status, 200, "{}", r.text());
    let job = |extra: Value| {
        let mut body = json!({
            "seed": SEED,
            "params": {"budget": {"iterations": ITERATIONS}},
            "activate": "always",
        });
        for (k, v) in extra.as_object().unwrap() {
            body[k] = v.clone();
        }
        body
    };
    let (_, both) = train_job(&app, job(json!({}))).await;
    // Retraining DSY1 alone (another seed) keeps DSY2 exactly as the active model had it.
    let (done, one) = train_job(&app, job(json!({"stations": ["DSY1"], "seed": SEED + 1}))).await;
    assert_eq!(done["metrics"]["kept_stations"], json!(["DSY2"]), "{done}");
    assert_eq!(done["request"]["keep_other_stations"], true, "{done}");
    assert_eq!(one["stations"]["DSY2"], both["stations"]["DSY2"]);
    assert_ne!(one["stations"]["DSY1"], both["stations"]["DSY1"]);
    // The served model routes DSY2 as a station it knows.
    app.poll("/models", |m| m["serving_version"] == done["model_version"])
        .await;
    let route_id = first_route_id(&history(&data, &["DSY2"]));
    let stored = app.get(&format!("/history/{route_id}")).await.json();
    let r = app.post_json("/route", &stored["request"]).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let warnings = r.json()["warnings"].to_string();
    assert!(!warnings.contains("not in the model"), "{warnings}");
    // Without keeping, the model holds exactly the stations trained.
    let (done, alone) = train_job(
        &app,
        job(json!({"stations": ["DSY1"], "keep_other_stations": false})),
    )
    .await;
    assert_eq!(done["metrics"]["kept_stations"], json!([]), "{done}");
    let codes: Vec<&String> = alone["stations"].as_object().unwrap().keys().collect();
    assert_eq!(codes, ["DSY1"]);
    // An active model that cannot be read: keeping its stations fails the job, saying
    // why, and not keeping them replaces it.
    let broken = NewModel {
        artifact: "not a model".into(),
        ..counts_model()
    };
    let version = app.store.insert_model(&broken, true).await.unwrap();
    let r = app
        .post_json("/train", &job(json!({"stations": ["DSY1"]})))
        .await;
    let id = r.json()["job_id"].as_str().unwrap().to_owned();
    let failed = app
        .poll(&format!("/train/{id}"), |j| {
            j["status"] == "failed" || j["status"] == "succeeded"
        })
        .await;
    let error = failed["error"].as_str().unwrap_or_default();
    assert!(
        error.contains(&format!("active model (version {version}) is unreadable")),
        "{failed}"
    );
    let (done, _) = train_job(
        &app,
        job(json!({"stations": ["DSY1"], "keep_other_stations": false})),
    )
    .await;
    assert_eq!(done["metrics"]["kept_stations"], json!([]), "{done}");
    app.stop().await;
}
