//! The real engine (learning core, data readers, score): store history, train, poll,
//! activate, route real LMRRC routes with the new version.

use crate::backend_tests;
use crate::helpers::{
    first_route_id, sample_dir, sample_history, spawn_with, test_config, Backend, TestDb,
};
use routelore::service::default_engine;
use routelore::service::store::historical_routes;
use routelore::service::store::HistoryFilter;
use serde_json::{json, Value};
use std::collections::BTreeSet;

backend_tests!(history_train_activate_route_cycle);

/// A sample route as a `POST /route` body, with its travel times as the challenge's map.
fn route_request(history: &Value, route_id: &str) -> (Value, usize) {
    let route = &history["route_data"][route_id];
    let stops = route["stops"].as_object().unwrap();
    let (station_id, station) = stops.iter().find(|(_, s)| s["type"] == "Station").unwrap();
    let dropoffs: Vec<Value> = stops
        .iter()
        .filter(|(_, s)| s["type"] != "Station")
        .map(|(id, s)| json!({"id": id, "lat": s["lat"], "lng": s["lng"], "zone_id": s["zone_id"]}))
        .collect();
    let n = dropoffs.len();
    let body = json!({
        "route_id": route_id,
        "station": {"id": station_id, "code": route["station_code"], "lat": station["lat"], "lng": station["lng"]},
        "stops": dropoffs,
        "travel_times": history["travel_times"][route_id],
        "options": {"time_budget_ms": 400, "seed": 1},
    });
    (body, n)
}

async fn history_train_activate_route_cycle(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_with(test_config(&db.url), default_engine()).await;
    let history = sample_history();
    assert_eq!(app.post_json("/history", &history).await.status, 200);

    // Stored routes read back exactly as the challenge readers read the files.
    let stored = app
        .store
        .load_history(&HistoryFilter::default())
        .await
        .unwrap();
    let (routes, unreadable) = historical_routes(&stored).unwrap();
    let direct =
        routelore::data::load_dataset(&sample_dir(), &routelore::data::LoadOptions::all()).unwrap();
    assert_eq!(unreadable, 0);
    assert_eq!(routes, direct.routes);

    let params = json!({"budget": {"iterations": 300}});
    let r = app
        .post_json(
            "/train",
            &json!({"params": params, "holdout_fraction": 0.4, "seed": 3}),
        )
        .await;
    assert_eq!(r.status, 202, "{}", r.text());
    let id = r.assert_matches_spec()["job_id"]
        .as_str()
        .unwrap()
        .to_owned();
    let done = app
        .poll(&format!("/train/{id}"), |j| {
            j["status"] == "succeeded" || j["status"] == "failed"
        })
        .await;
    assert_eq!(done["status"], "succeeded", "{done}");
    let version = done["model_version"].as_i64().unwrap();
    assert!(
        done["metrics"]["holdout_score"].as_f64().is_some(),
        "{done}"
    );
    assert_eq!(
        done["metrics"]["activated"], true,
        "first model is activated: {done}"
    );
    let model = app
        .get(&format!("/models/{version}"))
        .await
        .assert_matches_spec();
    assert!(model["metadata"]["weights"]["DBO1"].is_object(), "{model}");
    // The activated model reaches the server's own state through the model sync (a
    // notification or the periodic check), a moment after the job says succeeded.
    let ready = app.poll("/readyz", |r| r["ready"] == true).await;
    assert_eq!(ready["model_loaded"], true, "{ready}");

    let route_id = first_route_id(&history);
    let (body, n) = route_request(&history, &route_id);
    let r = app.post_json("/route", &body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let plan = r.assert_matches_spec();
    let sequence: Vec<&str> = plan["sequence"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap())
        .collect();
    assert_eq!(sequence.len(), n + 1);
    assert_eq!(sequence[0], body["station"]["id"]);
    assert_eq!(
        sequence.iter().collect::<BTreeSet<_>>().len(),
        n + 1,
        "each stop once"
    );
    assert_eq!(plan["model_version"], version);
    assert_eq!(plan["method"], "sop");
    assert!(plan["total_travel_time_s"].as_f64().unwrap() > 0.0);
    let arcs: u64 = ["same", "next", "next2", "prev", "prev2", "far"]
        .iter()
        .map(|k| plan["transitions"][k].as_u64().unwrap())
        .sum();
    assert_eq!(
        arcs as usize,
        n + 1,
        "one class per arc of the closed tour: {plan}"
    );
    assert!(plan["zone_sequence"].as_array().unwrap().len() > 1);

    // Deterministic: the iteration budget, not the clock, ends the solves.
    let mut seeded = body.clone();
    seeded["options"] = json!({"iterations": 200, "seed": 5});
    let first = app.post_json("/route", &seeded).await.json();
    let again = app.post_json("/route", &seeded).await.json();
    assert_eq!(first["sequence"], again["sequence"], "{first}\n{again}");
    assert_eq!(first["zone_sequence"], again["zone_sequence"]);
    assert!(
        !first["warnings"]
            .to_string()
            .contains("time budget stopped"),
        "{first}"
    );

    // Other methods, and a batch in order.
    let mut by_time = body.clone();
    by_time["options"]["method"] = json!("travel_time");
    let r = app.post_json("/route", &by_time).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let batch = app
        .post_json("/routes", &json!({"routes": [body, by_time]}))
        .await
        .assert_matches_spec();
    assert_eq!(
        batch["results"][1]["route"]["method"], "travel_time",
        "{batch}"
    );
    app.stop().await;
}
