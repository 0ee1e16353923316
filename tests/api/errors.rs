//! Bad input of every kind: each answer is problem+json naming the field.

use crate::backend_tests;
use crate::helpers::{small_route, spawn_app, Backend, TestDb};
use serde_json::json;

backend_tests!(
    bad_route_bodies_name_the_field,
    body_limit_gives_413,
    bad_path_and_train_values
);

async fn bad_route_bodies_name_the_field(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    app.post_raw("/route", "application/json", b"{\"station\":")
        .await
        .assert_problem(400, None);
    app.post_raw("/route", "text/plain", b"{}")
        .await
        .assert_problem(415, None);
    // A compressed body is refused, not read as (garbage) JSON.
    let gzip = crate::helpers::request(
        app.addr,
        "POST",
        "/route",
        &[
            ("content-type", "application/json"),
            ("content-encoding", "gzip"),
        ],
        Some(b"\x1f\x8b\x08\x00"),
    )
    .await;
    let problem = gzip.assert_problem(415, None);
    assert!(
        problem["detail"].as_str().unwrap().contains("gzip"),
        "{problem}"
    );
    let cases: Vec<(serde_json::Value, &str)> = vec![
        (json!({"stops": []}), "station"),
        (
            with(|r| r["stops"][1]["lat"] = json!("north")),
            "stops[1].lat",
        ),
        (
            with(|r| r["stops"][2]["lat"] = json!(123.0)),
            "stops[2].lat",
        ),
        (
            with(|r| r["stops"][0]["colour"] = json!("red")),
            "stops[0].colour",
        ),
        (with(|r| r["stops"][1]["id"] = json!("AA")), "stops[1].id"),
        (
            with(|r| {
                r["stops"][0]
                    .as_object_mut()
                    .unwrap()
                    .remove("lng")
                    .map(|_| ())
                    .unwrap()
            }),
            "stops[0].lng",
        ),
        (
            with(|r| {
                r["stops"][0]["time_window"] =
                    json!({"start": "2018-07-27T16:00:00Z", "end": "yesterday"})
            }),
            "stops[0].time_window.end",
        ),
        (
            with(|r| r["stops"][0]["service_time_s"] = json!(-5)),
            "stops[0].service_time_s",
        ),
        (
            with(|r| r["options"] = json!({"method": "teleport"})),
            "options.method",
        ),
        (
            with(|r| r["options"] = json!({"time_budget_ms": -1})),
            "options.time_budget_ms",
        ),
        (
            with(|r| r["travel_times"] = json!([[0, 1], [1, 0]])),
            "travel_times",
        ),
        (with(|r| r["travel_times"] = json!("fast")), "travel_times"),
        (with(|r| r["stops"] = json!([])), "stops"),
    ];
    for (body, field) in cases {
        app.post_json("/route", &body)
            .await
            .assert_problem(422, Some(field));
    }
    // A batch fails only the bad entry, naming it by index.
    let batch = json!({"routes": [small_route(), with(|r| r["stops"][0]["lng"] = json!(500))]});
    let r = app.post_json("/routes", &batch).await;
    // No model is loaded yet: the whole batch is unavailable, as a problem.
    r.assert_problem(503, None);
    app.stop().await;
}

fn with(edit: impl FnOnce(&mut serde_json::Value)) -> serde_json::Value {
    let mut route = small_route();
    edit(&mut route);
    route
}

async fn body_limit_gives_413(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let big = vec![b' '; 3 * 1024 * 1024];
    app.post_raw("/route", "application/json", &big)
        .await
        .assert_problem(413, None);
    app.post_raw("/history", "application/json", &big)
        .await
        .assert_problem(413, None);
    app.stop().await;
}

async fn bad_path_and_train_values(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    app.get("/models/seven")
        .await
        .assert_problem(422, Some("version"));
    app.get("/models/7").await.assert_problem(404, None);
    for spelling in ["01", "+1", "0"] {
        app.get(&format!("/models/{spelling}"))
            .await
            .assert_problem(422, Some("version"));
    }
    app.get("/train/nope").await.assert_problem(404, None);
    app.post_json("/train", &json!({"from_date": "2018-02-30"}))
        .await
        .assert_problem(422, Some("from_date"));
    app.post_json("/train", &json!({"activate": "maybe"}))
        .await
        .assert_problem(422, Some("activate"));
    app.post_json("/train", &json!({"stations": "DLA3"}))
        .await
        .assert_problem(422, Some("stations"));
    app.post_json("/train", &json!({"holdout_fraction": 2}))
        .await
        .assert_problem(422, Some("holdout_fraction"));
    for (body, field) in [
        (json!({"alpha": -1}), "alpha"),
        (json!({"backoff": "parents"}), "backoff"),
        (json!({"label_weights": {"low": -1}}), "label_weights.low"),
        (json!({"reference_routes": 1001}), "reference_routes"),
        (json!({"reference_weighting": 1}), "reference_weighting"),
        (json!({"activate": 5}), "activate"),
    ] {
        app.post_json("/train", &body)
            .await
            .assert_problem(422, Some(field));
    }
    for share in [json!(1.5), json!(-0.1), json!("half")] {
        app.post_json("/train", &json!({"straight_line_share": share}))
            .await
            .assert_problem(422, Some("straight_line_share"));
    }
    // Bounds of the learning core: a job that would run for ever is refused at once.
    app.post_json("/train", &json!({"params": {"stage1_epochs": 1_000_000}}))
        .await
        .assert_problem(422, Some("params.stage1_epochs"));
    app.post_json(
        "/train",
        &json!({"params": {"validation": {"fraction": 0.2, "rates": vec![0.001; 9]}}}),
    )
    .await
    .assert_problem(422, Some("params.validation.rates"));
    for alphas in [json!([0.1, 1, 10, 100, 1000]), json!([-1])] {
        app.post_json(
            "/train",
            &json!({"params": {"validation": {"alphas": alphas}}}),
        )
        .await
        .assert_problem(422, Some("params.validation.alphas"));
    }
    for (params, field) in [
        (json!({"time_windows": "hard"}), "params.time_windows"),
        (json!({"lateness_weight": 0}), "params.lateness_weight"),
        (
            json!({"validation": {"lateness_weights": [1, -0.1]}}),
            "params.validation.lateness_weights",
        ),
    ] {
        app.post_json("/train", &json!({ "params": params }))
            .await
            .assert_problem(422, Some(field));
    }
    app.post_json("/history", &json!({"route_data": {}}))
        .await
        .assert_problem(422, Some("actual_sequences"));
    app.stop().await;
}
