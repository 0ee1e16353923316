use crate::backend_tests;
use crate::helpers::{sample_history, spawn_app, Backend, TestDb};

backend_tests!(
    history_is_idempotent_by_route_id,
    bad_routes_are_rejected_one_by_one
);

async fn history_is_idempotent_by_route_id(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let body = sample_history();
    let first = app.post_json("/history", &body).await;
    assert_eq!(first.status, 200, "{}", first.text());
    let first = first.assert_matches_spec();
    assert_eq!(
        (first["stored"].as_u64(), first["unchanged"].as_u64()),
        (Some(5), Some(0)),
        "{first}"
    );
    assert_eq!(first["rejected"], serde_json::json!([]));
    let again = app.post_json("/history", &body).await.json();
    assert_eq!(
        (again["stored"].as_u64(), again["unchanged"].as_u64()),
        (Some(0), Some(5)),
        "{again}"
    );
    let stats = app.get("/history/stats").await.assert_matches_spec();
    assert_eq!(stats["total_routes"], 5);
    assert_eq!(stats["stations"][0]["station_code"], "DBO1");
    assert_eq!(stats["stations"][0]["with_travel_times"], 5);
    app.stop().await;
}

async fn bad_routes_are_rejected_one_by_one(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let mut body = sample_history();
    let ids: Vec<String> = body["route_data"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    // Route 0: no driven order. Route 1: a stop placed twice.
    body["actual_sequences"]
        .as_object_mut()
        .unwrap()
        .remove(&ids[0]);
    let actual = body["actual_sequences"][&ids[1]]["actual"]
        .as_object_mut()
        .unwrap();
    let first_stop = actual.keys().next().unwrap().clone();
    let second_stop = actual.keys().nth(1).unwrap().clone();
    actual[&second_stop] = actual[&first_stop].clone();
    let r = app.post_json("/history", &body).await.assert_matches_spec();
    assert_eq!(r["stored"], 3, "{r}");
    let rejected = r["rejected"].as_array().unwrap();
    assert_eq!(rejected.len(), 2, "{r}");
    assert!(rejected
        .iter()
        .any(|x| x["route_id"] == ids[0].as_str()
            && x["reason"].as_str().unwrap().contains("actual")));
    assert!(rejected.iter().any(|x| x["route_id"] == ids[1].as_str()));
    app.stop().await;
}
