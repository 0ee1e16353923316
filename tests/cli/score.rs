//! `routelore score` end to end on the bundled example (values from
//! `scripts/tools/score_reference.py`, the independent transcription of docs/score.md).

use crate::{routelore_command, testdata};
use serde_json::{json, Value};
use std::path::Path;

fn score(args: &[&str]) -> (Value, String) {
    let out = routelore_command()
        .arg("score")
        .args(args)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    (
        serde_json::from_str(&stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn example(proposed: &str, extra: &[&str]) -> Value {
    let mut args = vec![
        "--actual",
        "examples/actual_sequences.json",
        "--proposed",
        proposed,
        "--travel-times",
        "examples/travel_times.json",
    ];
    args.extend_from_slice(extra);
    score(&args).0
}

#[test]
fn the_bundled_example_matches_the_reference() {
    let report = example("examples/proposed_sequences.json", &[]);
    let expected = [
        ("RouteID_example-1", 0.19767124712317505),
        ("RouteID_example-2", 0.5747469613575568),
    ];
    for (route, want) in expected {
        let got = &report["routes"][route];
        assert!((got["score"].as_f64().unwrap() - want).abs() < 1e-12);
        assert_eq!(
            (&got["valid"], &got["reason"]),
            (&json!(true), &Value::Null)
        );
    }
    let mean = (expected[0].1 + expected[1].1) / 2.0;
    assert!((report["mean"].as_f64().unwrap() - mean).abs() < 1e-12);
    assert_eq!(report.as_object().unwrap().len(), 2);
}

#[test]
fn invalid_proposals_are_reported_with_their_reason() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, value: Value| {
        let path = dir.path().join(name);
        std::fs::write(&path, value.to_string()).unwrap();
        path.display().to_string()
    };
    // Route 1 misses BB; route 2 has no proposal (and an invalid score).
    let proposed = write(
        "proposed.json",
        json!({"RouteID_example-1": {"proposed": {"ST": 0, "AA": 1, "CC": 2, "DD": 3, "EE": 4}}}),
    );
    let invalid = write("invalid.json", json!({"RouteID_example-2": 0.75}));
    let report = example(&proposed, &["--invalid-scores", &invalid]);
    let one = &report["routes"]["RouteID_example-1"];
    assert_eq!(one["valid"], json!(false));
    assert_eq!(one["score"], Value::Null);
    assert_eq!(one["reason"], json!("stop `BB` is missing"));
    let two = &report["routes"]["RouteID_example-2"];
    assert_eq!(two["score"], json!(0.75));
    assert_eq!(two["reason"], json!("no proposal for this route"));
    assert_eq!(report["mean"], json!(0.75));
    // Positions that do not order the stops are an invalid proposal too, not an error.
    let repeated = write(
        "repeated.json",
        json!({"RouteID_example-1": {"proposed": {"ST": 0, "AA": 1, "BB": 1, "CC": 2, "DD": 3, "EE": 4}}}),
    );
    let report = example(&repeated, &[]);
    let reason = report["routes"]["RouteID_example-1"]["reason"]
        .as_str()
        .unwrap();
    assert!(reason.starts_with("unusable positions"), "{reason}");
}

#[test]
fn real_routes_driven_order_scores_zero() {
    let sample_dir = testdata::shared("data/lmrrc/sample");
    let sample = sample_dir.to_str().unwrap();
    assert!(
        Path::new(sample).is_dir(),
        "the shared data beside the checkout"
    );
    let actual = format!("{sample}/actual_sequences.json");
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(&actual)
        .unwrap()
        .replace("\"actual\"", "\"proposed\"");
    let proposed = dir.path().join("proposed.json");
    std::fs::write(&proposed, text).unwrap();
    let (report, stderr) = score(&[
        "--actual",
        &actual,
        "--proposed",
        proposed.to_str().unwrap(),
        "--travel-times",
        &format!("{sample}/travel_times.json"),
    ]);
    assert_eq!(report["mean"], json!(0.0));
    assert_eq!(report["routes"].as_object().unwrap().len(), 5);
    assert!(stderr.contains("scored 5 routes"), "{stderr}");
}
