use crate::backend_tests;
use crate::helpers::{
    parse_response, sample_history, spawn_app, spawn_with, test_config, Backend, TestDb, TestEngine,
};
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

backend_tests!(
    history_is_idempotent_by_route_id,
    bad_routes_are_rejected_one_by_one,
    routes_training_would_drop_are_rejected_at_upload,
    impossible_values_are_rejected_with_their_reason,
    uploads_beyond_the_limit_are_refused_before_their_body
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
    let ids = route_ids(&body);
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

/// A route the challenge readers would drop at training is rejected at upload, with the
/// readers' reason; the rest is stored, each with travel times only if training gets them.
async fn routes_training_would_drop_are_rejected_at_upload(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let mut body = sample_history();
    let ids = route_ids(&body);
    // Copies under new ids: one with a coordinate of the wrong type, two to keep valid.
    for (from, to) in [(0, "R-wrong-type"), (1, "R-no-matrix"), (2, "R-valid")] {
        for part in ["route_data", "actual_sequences", "travel_times"] {
            let copy = body[part][&ids[from]].clone();
            body[part][to] = copy;
        }
    }
    let stops = |body: &Value, id: &str| -> Vec<String> {
        let actual = body["actual_sequences"][id]["actual"].as_object().unwrap();
        actual.keys().cloned().collect()
    };
    let dropoff = |body: &Value, id: &str| -> String {
        let stops = body["route_data"][id]["stops"].as_object().unwrap();
        let (stop, _) = stops.iter().find(|(_, s)| s["type"] != "Station").unwrap();
        stop.clone()
    };
    // 0: the driven order misses a stop.
    let missing = stops(&body, &ids[0])[1].clone();
    actual_mut(&mut body, &ids[0]).remove(&missing);
    // 1: the driven order names a stop the route does not have (instead of one it has).
    let renamed = stops(&body, &ids[1])[1].clone();
    let position = actual_mut(&mut body, &ids[1]).remove(&renamed).unwrap();
    actual_mut(&mut body, &ids[1]).insert("ZZ".into(), position);
    // 2: two stops driven at the same position.
    let [first, second] = [0, 1].map(|k| stops(&body, &ids[2])[k].clone());
    let shared = body["actual_sequences"][&ids[2]]["actual"][&first].clone();
    actual_mut(&mut body, &ids[2]).insert(second, shared);
    // 3: a stop without a latitude (not a finite number).
    let stop = dropoff(&body, &ids[3]);
    body["route_data"][&ids[3]]["stops"][&stop]["lat"] = Value::Null;
    // 4: a label that is not High, Medium or Low.
    body["route_data"][&ids[4]]["route_score"] = json!("Excellent");
    // A latitude that is not a number: the readers reject the file it is in.
    let stop = dropoff(&body, "R-wrong-type");
    body["route_data"]["R-wrong-type"]["stops"][&stop]["lat"] = json!("north");
    // A matrix without one stop's row: the readers would use the route without travel
    // times, but the client meant them, so the route is refused (as POST /route would).
    let row = dropoff(&body, "R-no-matrix");
    body["travel_times"]["R-no-matrix"]
        .as_object_mut()
        .unwrap()
        .remove(&row);

    let r = app.post_json("/history", &body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let r = r.json();
    let reason = |id: &str| -> String {
        let rejected = r["rejected"].as_array().unwrap();
        let found = rejected.iter().find(|x| x["route_id"] == id);
        found.unwrap_or_else(|| panic!("{id} not rejected: {r}"))["reason"]
            .as_str()
            .unwrap()
            .to_owned()
    };
    assert!(
        reason(&ids[0]).contains(&format!("missing [\"{missing}\"]")),
        "{r}"
    );
    assert!(reason(&ids[1]).contains("extra [\"ZZ\"]"), "{r}");
    assert!(reason(&ids[2]).contains("is given to both"), "{r}");
    assert!(
        reason(&ids[3]).contains("lat is not a finite number"),
        "{r}"
    );
    assert!(reason(&ids[4]).contains("Excellent"), "{r}");
    assert!(reason("R-wrong-type").contains("route_data"), "{r}");
    assert!(reason("R-no-matrix").contains("travel_times.json"), "{r}");
    assert_eq!(r["rejected"].as_array().unwrap().len(), 7, "{r}");
    assert_eq!(r["stored"], 1, "{r}");
    let stats = app.get("/history/stats").await.json();
    assert_eq!(stats["total_routes"], 1, "{stats}");
    assert_eq!(stats["stations"][0]["with_travel_times"], 1, "{stats}");
    app.stop().await;
}

/// Values the readers would keep but no route can have: a date not in the calendar, a
/// departure time not of a day, a negative travel time, a matrix missing an entry. Each is
/// rejected with a reason naming it; only the valid route is stored and counted.
async fn impossible_values_are_rejected_with_their_reason(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let mut body = sample_history();
    let ids = route_ids(&body);
    // ids[0] stays valid.
    body["route_data"][&ids[1]]["date_YYYY_MM_DD"] = json!("2018-02-30");
    body["route_data"][&ids[2]]["departure_time_utc"] = json!("25:99:00");
    let (from, to) = two_stops(&body, &ids[3]);
    body["travel_times"][&ids[3]][&from][&to] = json!(-5.0);
    let (from, to) = two_stops(&body, &ids[4]);
    body["travel_times"][&ids[4]][&from]
        .as_object_mut()
        .unwrap()
        .remove(&to);
    assert_eq!(ids.len(), 5, "the sample has five routes");

    let r = app.post_json("/history", &body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let r = r.assert_matches_spec();
    let reason = |id: &str| -> String {
        let rejected = r["rejected"].as_array().unwrap();
        let found = rejected.iter().find(|x| x["route_id"] == id);
        found.unwrap_or_else(|| panic!("{id} not rejected: {r}"))["reason"]
            .as_str()
            .unwrap()
            .to_owned()
    };
    let date = reason(&ids[1]);
    assert!(
        date.contains("date_YYYY_MM_DD") && date.contains("2018-02-30"),
        "{r}"
    );
    let time = reason(&ids[2]);
    assert!(
        time.contains("departure_time_utc") && time.contains("25:99:00"),
        "{r}"
    );
    let negative = reason(&ids[3]);
    assert!(
        negative.contains("travel_times") && negative.contains("negative"),
        "{r}"
    );
    let missing = reason(&ids[4]);
    assert!(
        missing.contains("travel_times") && missing.contains("missing"),
        "{r}"
    );
    assert_eq!(r["rejected"].as_array().unwrap().len(), 4, "{r}");
    assert_eq!(
        (r["stored"].as_u64(), r["unchanged"].as_u64()),
        (Some(1), Some(0)),
        "{r}"
    );
    let stats = app.get("/history/stats").await.assert_matches_spec();
    assert_eq!(stats["total_routes"], 1, "{stats}");
    assert_eq!(stats["stations"][0]["routes"], 1, "{stats}");
    assert_eq!(stats["stations"][0]["with_travel_times"], 1, "{stats}");
    app.stop().await;
}

/// Two different stops of a route's travel-time map (row, column).
fn two_stops(body: &Value, id: &str) -> (String, String) {
    let rows = body["travel_times"][id].as_object().unwrap();
    let mut keys = rows.keys();
    let from = keys.next().unwrap().clone();
    let to = keys.next().unwrap().clone();
    (from, to)
}

fn route_ids(body: &Value) -> Vec<String> {
    body["route_data"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect()
}

fn actual_mut<'a>(body: &'a mut Value, id: &str) -> &'a mut serde_json::Map<String, Value> {
    body["actual_sequences"][id]["actual"]
        .as_object_mut()
        .unwrap()
}

/// With one upload slot, an upload whose body is still arriving holds it: another upload
/// is answered 503 with `Retry-After` at once (its body unread), and once the first is
/// done (200) the slot is free for the next.
async fn uploads_beyond_the_limit_are_refused_before_their_body(backend: Backend) {
    let db = TestDb::new(backend).await;
    let mut config = test_config(&db.url);
    config.limits.max_concurrent_uploads = 1;
    let app = spawn_with(config, Arc::new(TestEngine::default())).await;
    let body = serde_json::to_vec(&sample_history()).unwrap();
    let (first_half, second_half) = body.split_at(body.len() / 2);
    let mut stalled = TcpStream::connect(app.addr).await.unwrap();
    let head = format!(
        "POST /history HTTP/1.1\r\nhost: {}\r\nconnection: close\r\n\
         content-type: application/json\r\ncontent-length: {}\r\n\r\n",
        app.addr,
        body.len()
    );
    stalled.write_all(head.as_bytes()).await.unwrap();
    stalled.write_all(first_half).await.unwrap();
    stalled.flush().await.unwrap();
    // The stalled upload takes its slot once its headers are read (at once, on loopback);
    // a probe that came first would get 200 and store nothing. Each probe waits first, so
    // none is likely to hold the slot just as the stalled upload's headers arrive.
    let small = json!({"route_data": {}, "actual_sequences": {}});
    let started = Instant::now();
    let refused = loop {
        tokio::time::sleep(Duration::from_millis(200)).await;
        let r = app.post_json("/history", &small).await;
        if r.status == 503 || started.elapsed() > Duration::from_secs(10) {
            break r;
        }
        assert_eq!(r.status, 200, "{}", r.text());
    };
    let problem = refused.assert_problem(503, None);
    assert!(
        problem["detail"].as_str().unwrap().contains("upload"),
        "{problem}"
    );
    let retry_after: u64 = refused
        .header("retry-after")
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no Retry-After: {:?}", refused.headers));
    assert!(retry_after >= 1);

    stalled.write_all(second_half).await.unwrap();
    let mut raw = Vec::new();
    stalled.read_to_end(&mut raw).await.unwrap();
    let first = parse_response("POST", "/history", &raw);
    assert_eq!(first.status, 200, "{}", first.text());
    assert_eq!(first.assert_matches_spec()["stored"], 5);

    let third = app.post_json("/history", &sample_history()).await;
    assert_eq!(third.status, 200, "{}", third.text());
    assert_eq!(third.assert_matches_spec()["unchanged"], 5);
    app.stop().await;
}
