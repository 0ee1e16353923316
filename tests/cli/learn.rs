//! The learning commands on a small synthetic data set: train -> route -> score round trip,
//! and evaluate's JSON.

use crate::{routelore, routelore_command};
use std::ffi::OsStr;
use std::path::Path;

fn s(text: &str) -> &OsStr {
    OsStr::new(text)
}

fn synth(dir: &Path) {
    let mut args: Vec<&OsStr> = [
        "synth",
        "--stations",
        "2",
        "--routes-per-station",
        "20",
        "--mean-stops",
        "25",
        "--min-stops",
        "15",
        "--max-stops",
        "40",
        "--seed",
        "5",
        "--out",
    ]
    .map(s)
    .to_vec();
    args.push(dir.as_os_str());
    routelore(&args);
}

/// `routelore evaluate` with small budgets on a synthetic data set, the JSON written to
/// `json`, plus `extra` flags; its standard output and the JSON document.
fn evaluate(data: &Path, json: &Path, extra: &[&str]) -> (String, serde_json::Value) {
    let mut args: Vec<&OsStr> = ["evaluate", "--train-iterations", "30", "--iterations", "30"]
        .map(s)
        .to_vec();
    args.extend(extra.iter().map(|e| s(e)));
    args.extend([s("--data"), data.as_os_str(), s("--json"), json.as_os_str()]);
    let out = routelore(&args);
    let doc = serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap();
    (String::from_utf8_lossy(&out.stdout).into_owned(), doc)
}

#[test]
fn train_route_score_round_trip_gives_every_route_a_valid_proposal() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    synth(&data);
    let model = tmp.path().join("model.json");
    routelore(&[
        s("train"),
        s("--split"),
        s("chronological:0.8"),
        s("--train-iterations"),
        s("50"),
        s("--iterations"),
        s("50"),
        s("--data"),
        data.as_os_str(),
        s("--out"),
        model.as_os_str(),
    ]);
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    assert_eq!(
        doc["format_version"],
        routelore::learn::model::FORMAT_VERSION
    );
    // 16 of each station's 20 routes train; the 8 held-out ones are scored into the model.
    assert_eq!(doc["training"]["routes"], 32);
    assert_eq!(doc["metrics"]["default.routes_scored"], 8.0);
    assert!(doc["metrics"]["default.stop_score"].as_f64().unwrap() < 0.2);

    let proposed = tmp.path().join("proposed_sequences.json");
    let (route_data, travel) = (data.join("route_data.json"), data.join("travel_times.json"));
    routelore(&[
        s("route"),
        s("--iterations"),
        s("50"),
        s("--model"),
        model.as_os_str(),
        s("--route-data"),
        route_data.as_os_str(),
        s("--travel-times"),
        travel.as_os_str(),
        s("--out"),
        proposed.as_os_str(),
    ]);
    let actual = data.join("actual_sequences.json");
    let out = routelore(&[
        s("score"),
        s("--json"),
        s("--actual"),
        actual.as_os_str(),
        s("--proposed"),
        proposed.as_os_str(),
        s("--travel-times"),
        travel.as_os_str(),
    ]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let routes = report["routes"].as_object().unwrap();
    assert_eq!(routes.len(), 40);
    assert!(routes.values().all(|r| r["valid"] == true), "{report}");
}

#[test]
fn evaluate_writes_every_method_and_the_default() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    synth(&data);
    let json = tmp.path().join("eval.json");
    let (tables, doc) = evaluate(&data, &json, &["--split", "random:0.8:3"]);
    assert!(tables.contains("| High+Medium |"), "{tables}");
    for method in ["distance", "markov", "markov_distance", "sop"] {
        assert!(doc["zone_score"][method].is_number(), "{doc}");
        for w in ["mild", "paper", "sop"] {
            assert!(doc["stop_score"][format!("{method}/{w}")].is_number());
        }
    }
    assert!(doc["stop_score"]["travel_time"].is_number());
    assert!(doc["default"]["stop_score"].is_number());
    // Stratified per station and label: floor(0.8 n) of each group trains.
    let scored = doc["routes_scored"].as_u64().unwrap();
    assert!((8..=14).contains(&scored), "{scored}");
    assert_eq!(doc["per_station"].as_object().unwrap().len(), 2);
}

#[test]
fn leave_station_out_scores_each_station_with_the_others_pooled_weights() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    synth(&data);
    let json = tmp.path().join("lso.json");
    let (tables, doc) = evaluate(&data, &json, &["--split", "leave-station-out"]);
    assert!(tables.contains("### leave-station-out"), "{tables}");
    let stations = doc.as_object().unwrap();
    assert_eq!(stations.len(), 2, "{doc}");
    for (code, row) in stations {
        // The last 20% of 20 routes are scored, with the pooled weights and the own ones.
        assert_eq!(row["routes"], 4, "{code}: {row}");
        // Beside them, the station with no history: pooled weights, and by distance.
        for key in [
            "pooled_stop",
            "own_stop",
            "pooled_zone",
            "own_zone",
            "no_history_stop",
            "no_history_zone",
            "by_distance_stop",
            "by_distance_zone",
        ] {
            let v = row[key].as_f64().unwrap();
            assert!(v.is_finite() && v >= 0.0, "{code} {key}: {v}");
        }
    }
    // A bad fraction is refused by the argument parser.
    let refused = routelore_command()
        .args(["evaluate", "--split", "leave-station-out:1.5", "--data"])
        .arg(&data)
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("leave-station-out"));
}

#[test]
fn evaluate_default_only_reports_the_default_per_station() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    synth(&data);
    let json = tmp.path().join("default.json");
    let (_, doc) = evaluate(&data, &json, &["--default-only"]);
    assert_eq!(doc["all"]["routes"], 8, "{doc}");
    for key in ["stop", "zone", "true_zone_order"] {
        assert!(doc["all"][key].as_f64().unwrap() >= 0.0, "{doc}");
    }
    assert_eq!(doc["split"], "chronological:0.8");
    // Every scored route is listed, and the per-route scores average to the table's.
    let rows = doc["per_route"].as_array().unwrap();
    assert_eq!(rows.len(), 8, "{doc}");
    let mean = rows
        .iter()
        .map(|r| r["stop"].as_f64().unwrap())
        .sum::<f64>()
        / 8.0;
    assert!(
        (mean - doc["all"]["stop"].as_f64().unwrap()).abs() < 1e-9,
        "{doc}"
    );
    assert!(rows
        .iter()
        .all(|r| r["route_id"].is_string() && r["station"].is_string()));
}

#[test]
fn evaluate_default_only_writes_the_plans_it_scored() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    synth(&data);
    let (json, plans) = (
        tmp.path().join("default.json"),
        tmp.path().join("plans.json"),
    );
    let plans_flag = plans.to_str().unwrap();
    let (_, doc) = evaluate(&data, &json, &["--default-only", "--plans", plans_flag]);
    // `routelore score` reads the plans and gives each test route the score evaluate did.
    let out = routelore(&[
        s("score"),
        s("--json"),
        s("--actual"),
        data.join("actual_sequences.json").as_os_str(),
        s("--proposed"),
        plans.as_os_str(),
        s("--travel-times"),
        data.join("travel_times.json").as_os_str(),
    ]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = doc["per_route"].as_array().unwrap();
    assert_eq!(rows.len(), 8, "{doc}");
    for row in rows {
        let route = &report["routes"][row["route_id"].as_str().unwrap()];
        assert_eq!(route["valid"], true, "{report}");
        let (ours, theirs) = (route["score"].as_f64(), row["stop"].as_f64());
        assert!((ours.unwrap() - theirs.unwrap()).abs() < 1e-12, "{report}");
    }
    // Only the routes evaluate scored have a plan.
    let written: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&plans).unwrap()).unwrap();
    assert_eq!(written.as_object().unwrap().len(), 8);

    // Without --default-only (or with leave-station-out) there is no single plan per route.
    for extra in [
        &[][..],
        &["--default-only", "--split", "leave-station-out"][..],
    ] {
        let mut args = vec![
            s("evaluate"),
            s("--data"),
            data.as_os_str(),
            s("--plans"),
            plans.as_os_str(),
        ];
        args.extend(extra.iter().map(|e| s(e)));
        let out = routelore_command().args(&args).output().unwrap();
        assert!(!out.status.success());
        assert!(String::from_utf8_lossy(&out.stderr).contains("--plans needs --default-only"));
    }
}

#[test]
fn evaluate_scores_routes_without_travel_times_on_the_estimate_apart() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    synth(&data);
    // DSY2's routes lose their travel times.
    let path = data.join("travel_times.json");
    let mut times: serde_json::Map<String, serde_json::Value> =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let routes: serde_json::Value =
        serde_json::from_slice(&std::fs::read(data.join("route_data.json")).unwrap()).unwrap();
    times.retain(|id, _| routes[id]["station_code"] == "DSY1");
    std::fs::write(&path, serde_json::to_vec(&times).unwrap()).unwrap();
    let json = tmp.path().join("default.json");
    let (_, without) = evaluate(&data, &json, &["--default-only"]);
    assert_eq!(without["all"]["routes"], 4, "{without}");
    assert!(without["all, estimated times"].is_null(), "{without}");
    let (tables, with) = evaluate(
        &data,
        &json,
        &["--default-only", "--estimate-missing-times"],
    );
    // The real-time figures are unchanged; the estimated ones are reported apart.
    for key in ["routes", "stop", "zone", "true_zone_order"] {
        assert_eq!(with["all"][key], without["all"][key], "{key}: {with}");
    }
    assert_eq!(with["DSY2 (estimated times)"]["routes"], 4, "{with}");
    assert_eq!(with["all, estimated times"]["routes"], 4, "{with}");
    assert!(
        tables.contains("| DSY2 (estimated times) | 4 |"),
        "{tables}"
    );
    let estimated = with["per_route"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["estimated_times"] == true)
        .count();
    assert_eq!(estimated, 4, "{with}");
    // Leave-station-out skips a station without travel times unless asked.
    let (_, skipped) = evaluate(&data, &json, &["--split", "leave-station-out"]);
    assert!(skipped["DSY2"].is_null(), "{skipped}");
    let (tables, lso) = evaluate(
        &data,
        &json,
        &["--split", "leave-station-out", "--estimate-missing-times"],
    );
    assert_eq!(lso["DSY2"]["estimated_times"], true, "{lso}");
    assert_eq!(lso["DSY1"]["estimated_times"], false, "{lso}");
    assert_eq!(
        lso["DSY1"], skipped["DSY1"],
        "the real-time station is unchanged"
    );
    assert!(tables.contains("| all, estimated times | 4 |"), "{tables}");
}

#[test]
fn history_days_train_on_the_last_days_and_report_a_curve() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("data");
    synth(&data);
    let json = tmp.path().join("days.json");
    let extra = ["--default-only", "--history-days", "1,5,3650"];
    let (tables, doc) = evaluate(&data, &json, &extra);
    assert!(
        tables.contains("### Stop score against days of history"),
        "{tables}"
    );
    let curve = doc["history_days"].as_array().unwrap();
    let days: Vec<u64> = curve.iter().map(|c| c["days"].as_u64().unwrap()).collect();
    assert_eq!(days, [1, 5, 3650]);
    // More days never train fewer routes, and all of them train every training route.
    let routes: Vec<u64> = curve
        .iter()
        .map(|c| c["training_routes"].as_u64().unwrap())
        .collect();
    assert!(routes.windows(2).all(|w| w[0] <= w[1]), "{routes:?}");
    assert!(routes[0] > 0);
    // The same test routes are scored whatever the history.
    for c in curve {
        let all = &c["means"]["all"];
        assert_eq!(all["routes"], curve[0]["means"]["all"]["routes"], "{c}");
        assert!(all["stop"]
            .as_f64()
            .is_some_and(|v| v.is_finite() && v >= 0.0));
    }
    // The full history is the plain `--default-only` run's training set.
    let plain = tmp.path().join("plain.json");
    let (_, whole) = evaluate(&data, &plain, &["--default-only"]);
    assert_eq!(curve[2]["means"]["all"]["stop"], whole["all"]["stop"]);
    // Zero days is refused, naming what measures a station without history.
    let refused = routelore_command()
        .args([
            "evaluate",
            "--default-only",
            "--history-days",
            "0,7",
            "--data",
        ])
        .arg(&data)
        .output()
        .unwrap();
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("leave-station-out"));
}
