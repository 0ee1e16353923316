use super::*;
use crate::data::dataset::{load_dataset, LoadOptions};
use serde_json::{json, Value};

/// The sample's files, parsed.
fn sample_files() -> [Value; 4] {
    let dir = crate::testdata::shared("data/lmrrc/sample");
    [
        "route_data",
        "actual_sequences",
        "travel_times",
        "package_data",
    ]
    .map(|name| {
        let text = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
        serde_json::from_str(&text).unwrap()
    })
}

/// One route's slices of the sample, stored as the service stores them.
fn stored(files: &[Value; 4], route_id: &str) -> String {
    let [route_data, actual, travel, packages] = files;
    json!({
        "route_data": {route_id: route_data[route_id]},
        "actual_sequences": {route_id: actual[route_id]},
        "travel_times": {route_id: travel[route_id]},
        "package_data": {route_id: packages[route_id]},
    })
    .to_string()
}

#[test]
fn a_stored_route_reads_as_the_files_read_it() {
    let dir = crate::testdata::shared("data/lmrrc/sample");
    let from_files = load_dataset(&dir, &LoadOptions::all()).unwrap();
    let files = sample_files();
    assert!(!from_files.routes.is_empty());
    for route in &from_files.routes {
        let id = route.instance().route_id();
        let read = read_stored_route(id, &stored(&files, id)).unwrap();
        assert_eq!(&read, route, "{id}");
    }
}

#[test]
fn stored_routes_read_together_as_each_alone_in_route_id_order() {
    let files = sample_files();
    let mut ids: Vec<String> = files[0].as_object().unwrap().keys().cloned().collect();
    ids.reverse();
    let contents: Vec<(String, String)> = ids
        .iter()
        .map(|id| (id.clone(), stored(&files, id)))
        .collect();
    let together =
        read_stored_routes(contents.iter().map(|(id, c)| (id.as_str(), c.as_str()))).unwrap();
    let mut alone: Vec<HistoricalRoute> = contents
        .iter()
        .map(|(id, c)| read_stored_route(id, c).unwrap())
        .collect();
    alone.sort_by(|a, b| a.instance().route_id().cmp(b.instance().route_id()));
    assert_eq!(together.routes, alone);
}

#[test]
fn a_route_without_its_driven_order_is_rejected_naming_the_file() {
    let files = sample_files();
    let id = files[0].as_object().unwrap().keys().next().unwrap().clone();
    let mut content: Value = serde_json::from_str(&stored(&files, &id)).unwrap();
    content.as_object_mut().unwrap().remove("actual_sequences");
    let err = read_stored_route(&id, &content.to_string()).unwrap_err();
    assert!(matches!(err, RouteRejected::Problems(_)), "{err:?}");
    assert!(
        err.to_string().starts_with("actual_sequences.json: "),
        "{err}"
    );
}

#[test]
fn a_matrix_the_readers_drop_rejects_the_route() {
    let files = sample_files();
    let id = files[0].as_object().unwrap().keys().next().unwrap().clone();
    let mut content: Value = serde_json::from_str(&stored(&files, &id)).unwrap();
    let rows = content["travel_times"][&id].as_object_mut().unwrap();
    let first = rows.keys().next().unwrap().clone();
    rows.remove(&first);
    let err = read_stored_route(&id, &content.to_string()).unwrap_err();
    assert!(err.to_string().contains("travel_times.json: "), "{err}");
}

#[test]
fn a_corrupt_stored_text_names_its_route() {
    let err = read_stored_route("R1", "[3]").unwrap_err();
    assert!(
        matches!(
            &err,
            RouteRejected::Unreadable(StoredRouteError::Unreadable { route_id, .. }) if route_id == "R1"
        ),
        "{err:?}"
    );
    assert!(err.to_string().starts_with("stored route `R1`: "), "{err}");
}

#[test]
fn missing_and_null_slices_are_empty() {
    let dataset = read_stored_routes([("R1", r#"{"route_data": null}"#), ("R2", "{}")]).unwrap();
    assert!(dataset.routes.is_empty());
}
