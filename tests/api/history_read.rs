//! `GET /history` (pages of stored routes) and `GET /history/{route_id}` (one route as a
//! `POST /route` request with its driven order), on both databases.

use crate::backend_tests;
use crate::helpers::{first_route_id, sample_history, spawn_app, Backend, TestDb};
use serde_json::{json, Value};
use std::collections::BTreeSet;

backend_tests!(
    history_pages_cover_every_route_once,
    history_lists_newest_first_across_pages_of_equal_dates,
    history_filters_by_station_and_date,
    bad_history_queries_name_the_parameter,
    a_stored_route_comes_back_as_a_route_request,
);

fn ids(page: &Value) -> Vec<String> {
    page["routes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["route_id"].as_str().unwrap().to_owned())
        .collect()
}

async fn history_pages_cover_every_route_once(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let empty = app.get("/history").await.assert_matches_spec();
    assert_eq!(
        (ids(&empty).len(), &empty["next_cursor"]),
        (0, &Value::Null)
    );
    let body = sample_history();
    assert_eq!(app.post_json("/history", &body).await.status, 200);
    let all = app.get("/history").await.assert_matches_spec();
    let stored: BTreeSet<String> = body["route_data"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(ids(&all).into_iter().collect::<BTreeSet<_>>(), stored);
    assert_eq!(all["next_cursor"], Value::Null, "{all}");
    let first = &all["routes"][0];
    assert_eq!(first["station_code"], "DBO1");
    assert_eq!(first["has_travel_times"], true);
    let expected_nodes = body["route_data"][first["route_id"].as_str().unwrap()]["stops"]
        .as_object()
        .unwrap()
        .len();
    assert_eq!(first["stop_count"], expected_nodes);
    // Two at a time: 2, 2, 1, in the same order as the one page, then no cursor.
    let mut paged = Vec::new();
    let mut cursor: Option<String> = None;
    let mut sizes = Vec::new();
    loop {
        let path = match &cursor {
            Some(c) => format!("/history?limit=2&cursor={c}"),
            None => "/history?limit=2".to_owned(),
        };
        let page = app.get(&path).await.assert_matches_spec();
        sizes.push(ids(&page).len());
        paged.extend(ids(&page));
        match page["next_cursor"].as_str() {
            Some(next) => cursor = Some(next.to_owned()),
            None => break,
        }
    }
    assert_eq!(sizes, [2, 2, 1]);
    assert_eq!(paged, ids(&all));
    app.stop().await;
}

/// The sample's routes and copies of its first one under other ids and dates: three on one
/// day, two on the next, one earlier, two without a date; ids that sort apart from dates
/// (and alike in any collation: upper case and digits of one length).
fn dated_history() -> (Value, Vec<(Option<String>, String)>) {
    let mut body = sample_history();
    let first = first_route_id(&body);
    let copies = [
        ("H05", Some("2018-07-20")),
        ("H01", Some("2018-07-20")),
        ("H09", Some("2018-07-20")),
        ("H02", Some("2018-07-21")),
        ("H08", Some("2018-07-21")),
        ("H03", Some("2018-07-19")),
        ("H07", None),
        ("H04", None),
    ];
    let mut keys: Vec<(Option<String>, String)> = body["route_data"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(id, entry)| {
            (
                entry["date_YYYY_MM_DD"].as_str().map(str::to_owned),
                id.clone(),
            )
        })
        .collect();
    for (id, date) in copies {
        let mut entry = body["route_data"][&first].clone();
        entry["date_YYYY_MM_DD"] = json!(date);
        body["route_data"][id] = entry;
        for part in ["actual_sequences", "travel_times", "package_data"] {
            body[part][id] = body[part][&first].clone();
        }
        keys.push((date.map(str::to_owned), id.to_owned()));
    }
    // The documented order: date descending, then route id; undated routes last.
    keys.sort_by(|a, b| match (&a.0, &b.0) {
        (Some(x), Some(y)) => y.cmp(x).then(a.1.cmp(&b.1)),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.1.cmp(&b.1),
    });
    (body, keys)
}

async fn history_lists_newest_first_across_pages_of_equal_dates(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let (body, expected) = dated_history();
    let r = app.post_json("/history", &body).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let expected_ids: Vec<String> = expected.iter().map(|(_, id)| id.clone()).collect();
    let all = app.get("/history?limit=500").await.assert_matches_spec();
    assert_eq!(ids(&all), expected_ids);
    let dates: Vec<Option<&str>> = all["routes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["date"].as_str())
        .collect();
    assert_eq!(
        dates,
        expected
            .iter()
            .map(|(d, _)| d.as_deref())
            .collect::<Vec<_>>(),
        "{all}"
    );
    // Pages of 1, 2 and 3 cut through the days of equal dates and the undated routes at
    // every place: concatenated, each is the whole list, none repeated, none missing.
    for limit in [1, 2, 3] {
        let mut paged = Vec::new();
        let mut path = format!("/history?limit={limit}");
        loop {
            let page = app.get(&path).await.assert_matches_spec();
            assert!(ids(&page).len() <= limit);
            paged.extend(ids(&page));
            match page["next_cursor"].as_str() {
                Some(next) => path = format!("/history?limit={limit}&cursor={next}"),
                None => break,
            }
        }
        assert_eq!(paged, expected_ids, "limit {limit}");
    }
    // A cursor keeps its place under a filter: the routes of 2018-07-20 after H01.
    let first = app
        .get("/history?from_date=2018-07-20&to_date=2018-07-20&limit=1")
        .await
        .assert_matches_spec();
    assert_eq!(ids(&first), ["H01"]);
    let cursor = first["next_cursor"].as_str().unwrap();
    let rest = app
        .get(&format!(
            "/history?from_date=2018-07-20&to_date=2018-07-20&cursor={cursor}"
        ))
        .await
        .assert_matches_spec();
    assert_eq!(ids(&rest), ["H05", "H09"]);
    // A cursor of the old listing (a route id) is refused, naming it.
    app.get("/history?cursor=H05")
        .await
        .assert_problem(422, Some("cursor"));
    app.stop().await;
}

async fn history_filters_by_station_and_date(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let body = sample_history();
    assert_eq!(app.post_json("/history", &body).await.status, 200);
    let station = app.get("/history?station=DBO1").await.assert_matches_spec();
    assert_eq!(ids(&station).len(), 5);
    let other = app.get("/history?station=DXX9").await.assert_matches_spec();
    assert_eq!(ids(&other).len(), 0);
    // Each route's own date finds exactly the routes of that date.
    let all = app.get("/history").await.assert_matches_spec();
    for route in all["routes"].as_array().unwrap() {
        let date = route["date"].as_str().unwrap();
        let same_day: BTreeSet<&str> = all["routes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["date"] == date)
            .map(|r| r["route_id"].as_str().unwrap())
            .collect();
        let path = format!("/history?station=DBO1&from_date={date}&to_date={date}");
        let page = app.get(&path).await.assert_matches_spec();
        let found: Vec<String> = ids(&page);
        assert_eq!(
            found.iter().map(String::as_str).collect::<BTreeSet<_>>(),
            same_day,
            "{path}"
        );
    }
    let after = app
        .get("/history?from_date=2100-01-01")
        .await
        .assert_matches_spec();
    assert_eq!(ids(&after).len(), 0);
    let before = app
        .get("/history?to_date=1999-12-31")
        .await
        .assert_matches_spec();
    assert_eq!(ids(&before).len(), 0);
    app.stop().await;
}

async fn bad_history_queries_name_the_parameter(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    for (query, field) in [
        ("limit=0", "limit"),
        ("limit=501", "limit"),
        ("limit=ten", "limit"),
        ("limit=2.5", "limit"),
        ("from_date=2018-02-30", "from_date"),
        ("to_date=2018-7-1", "to_date"),
        ("from_date=2018-07-02&to_date=2018-07-01", "to_date"),
        ("station=", "station"),
        ("cursor=", "cursor"),
        ("cursor=RouteID_x", "cursor"),
        ("cursor=n1.2018-13-01.52", "cursor"),
        ("station=A&station=B", "station"),
        ("colour=red", "colour"),
    ] {
        let r = app.get(&format!("/history?{query}")).await;
        r.assert_problem(422, Some(field));
    }
    // The biggest page is allowed.
    let r = app.get("/history?limit=500").await;
    assert_eq!(r.status, 200, "{}", r.text());
    app.stop().await;
}

async fn a_stored_route_comes_back_as_a_route_request(backend: Backend) {
    let db = TestDb::new(backend).await;
    let app = spawn_app(&db).await;
    let body = sample_history();
    assert_eq!(app.post_json("/history", &body).await.status, 200);
    let route_id = first_route_id(&body);
    let r = app.get(&format!("/history/{route_id}")).await;
    assert_eq!(r.status, 200, "{}", r.text());
    let route = r.assert_matches_spec();
    let uploaded = &body["route_data"][&route_id];
    assert_eq!(route["route_id"], route_id.as_str());
    assert_eq!(route["date"], uploaded["date_YYYY_MM_DD"]);
    assert_eq!(route["departure_time"], uploaded["departure_time_utc"]);
    let departure = format!(
        "{}T{}Z",
        uploaded["date_YYYY_MM_DD"].as_str().unwrap(),
        uploaded["departure_time_utc"].as_str().unwrap()
    );
    assert_eq!(route["request"]["departure_time"], departure.as_str());
    let request = &route["request"];
    let stops = uploaded["stops"].as_object().unwrap();
    let (station_id, station) = stops.iter().find(|(_, s)| s["type"] == "Station").unwrap();
    assert_eq!(request["station"]["id"], station_id.as_str());
    assert_eq!(request["station"]["code"], uploaded["station_code"]);
    assert_eq!(request["station"]["lat"], station["lat"]);
    let sent = request["stops"].as_array().unwrap();
    assert_eq!(sent.len(), stops.len() - 1);
    for stop in sent {
        let id = stop["id"].as_str().unwrap();
        assert_eq!(stop["lat"], stops[id]["lat"], "{id}");
        assert_eq!(stop["lng"], stops[id]["lng"], "{id}");
        assert_eq!(stop["zone_id"], stops[id]["zone_id"], "{id}");
    }
    // The travel times by node id, as uploaded.
    let travel = &body["travel_times"][&route_id];
    for (from, row) in travel.as_object().unwrap() {
        for (to, seconds) in row.as_object().unwrap() {
            if from != to {
                assert_eq!(
                    request["travel_times"][from][to].as_f64(),
                    seconds.as_f64(),
                    "{from}->{to}"
                );
            }
        }
    }
    // The driven order: the uploaded positions, station first.
    let positions = body["actual_sequences"][&route_id]["actual"]
        .as_object()
        .unwrap();
    let mut driven: Vec<(&String, u64)> = positions
        .iter()
        .map(|(id, p)| (id, p.as_f64().unwrap() as u64))
        .collect();
    driven.sort_by_key(|(_, p)| *p);
    let driven: Vec<&str> = driven.iter().map(|(id, _)| id.as_str()).collect();
    let actual: Vec<&str> = route["actual_sequence"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(actual, driven);
    // It is a request POST /route accepts as it is.
    app.activate_counts_model().await;
    let routed = app.post_json("/route", request).await;
    assert_eq!(routed.status, 200, "{}", routed.text());
    let routed = routed.assert_matches_spec();
    // With its departure, the route is scheduled: one entry per node and the return.
    assert_eq!(
        routed["schedule"].as_array().unwrap().len(),
        sent.len() + 2,
        "{routed}"
    );
    app.get("/history/no-such-route")
        .await
        .assert_problem(404, None);
    app.stop().await;
}
