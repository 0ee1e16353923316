//! `POST /score`: the challenge's score over HTTP, on the real sample routes.

use crate::backend_tests;
use crate::helpers::{sample_history, spawn_app, Backend, TestDb};
use serde_json::{json, Map, Value};

backend_tests!(
    scores_identity_and_invalid_proposals,
    bad_score_input_names_its_field
);

/// The sample's actual sequences as a proposal (`{"proposed": positions}` per route).
fn identity_proposal(actual: &Value) -> Map<String, Value> {
    actual
        .as_object()
        .unwrap()
        .iter()
        .map(|(route, entry)| (route.clone(), json!({"proposed": entry["actual"]})))
        .collect()
}

async fn scores_identity_and_invalid_proposals(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let history = sample_history();
    let mut proposed = identity_proposal(&history["actual_sequences"]);
    let body = json!({
        "actual_sequences": history["actual_sequences"],
        "proposed_sequences": proposed,
        "travel_times": history["travel_times"],
    });
    let r = app.post_json("/score", &body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let report = r.assert_matches_spec();
    assert_eq!(report["mean"], json!(0.0), "{report}");
    assert_eq!(report["routes"].as_object().unwrap().len(), 5);

    // A route whose travel times are `null` has none: it is skipped, not an error.
    let mut times = history["travel_times"].clone();
    let first = times.as_object().unwrap().keys().next().unwrap().clone();
    times[&first] = Value::Null;
    let body = json!({
        "actual_sequences": history["actual_sequences"],
        "proposed_sequences": proposed,
        "travel_times": times,
    });
    let report = app.post_json("/score", &body).await.assert_matches_spec();
    assert_eq!(report["routes"].as_object().unwrap().len(), 4, "{report}");
    assert!(report["routes"].get(&first).is_none(), "{report}");

    // Drop one stop of one route: that route is invalid, with a reason and the invalid score.
    let (route, entry) = proposed.iter_mut().next().unwrap();
    let route = route.clone();
    let positions = entry["proposed"].as_object_mut().unwrap();
    let dropped = positions.keys().next_back().unwrap().clone();
    positions.remove(&dropped);
    let body = json!({
        "actual_sequences": history["actual_sequences"],
        "proposed_sequences": proposed,
        "travel_times": history["travel_times"],
        "invalid_sequence_scores": {route.clone(): 0.75},
    });
    let report = app.post_json("/score", &body).await.assert_matches_spec();
    let bad = &report["routes"][&route];
    assert_eq!(bad["valid"], false, "{report}");
    assert_eq!(bad["score"], 0.75);
    assert!(
        bad["reason"].as_str().is_some_and(|r| !r.is_empty()),
        "{bad}"
    );
    assert_eq!(report["mean"], json!(0.75 / 5.0));
    app.stop().await;
}

async fn bad_score_input_names_its_field(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let history = sample_history();
    let good = json!({
        "actual_sequences": history["actual_sequences"],
        "proposed_sequences": identity_proposal(&history["actual_sequences"]),
        "travel_times": history["travel_times"],
    });
    let with = |edit: &dyn Fn(&mut Value)| {
        let mut body = good.clone();
        edit(&mut body);
        body
    };
    let cases = [
        (
            with(&|b| drop(b.as_object_mut().unwrap().remove("proposed_sequences"))),
            "proposed_sequences",
        ),
        (with(&|b| b["travel_times"] = json!([1, 2])), "travel_times"),
        (
            with(&|b| b["actual_sequences"] = json!({"R": {"actual": "first"}})),
            "actual_sequences",
        ),
        (
            with(&|b| b["invalid_sequence_scores"] = json!({"R": "high"})),
            "invalid_sequence_scores",
        ),
        (
            with(&|b| b["actual_sequences"] = json!({"R": {"actual": {"S": 0, "A": 0}}})),
            "actual_sequences.R",
        ),
    ];
    for (body, field) in cases {
        app.post_json("/score", &body)
            .await
            .assert_problem(422, Some(field));
    }
    app.stop().await;
}
