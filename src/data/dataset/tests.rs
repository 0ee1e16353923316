use super::*;
use crate::data::challenge::read_route_data;
use crate::data::travel::travel_times_from_value;
use std::path::PathBuf;

fn lmrrc() -> PathBuf {
    crate::testdata::shared("data/lmrrc")
}

/// A small model-build directory. Route R1 is clean; R2 has a non-square matrix and
/// no packages; R3 has differing stop sets in actual_sequences; R4 has no station;
/// R5 is missing from actual_sequences; R6 has a bad latitude.
fn write_dir(travel_times: Option<&str>) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let stops = r#"{"ST":{"lat":47.0,"lng":-122.0,"type":"Station","zone_id":NaN},
        "NA":{"lat":47.1,"lng":-122.1,"type":"Dropoff","zone_id":"A-1.1A"},
        "BB":{"lat":47.2,"lng":-122.2,"type":"Dropoff"}}"#;
    let route = |score: &str| {
        format!(
            r#"{{"station_code":"DXX1","date_YYYY_MM_DD":"2018-07-27","departure_time_utc":"15:42:12","route_score":{score},"stops":{stops}}}"#
        )
    };
    let route_data = format!(
        r#"{{"R1":{},"R2":{},"R3":{},"R4":{{"station_code":"DXX1","stops":{{"AA":{{"lat":1,"lng":1,"type":"Dropoff"}}}}}},
        "R5":{},"R6":{{"station_code":"DYY1","stops":{{"ST":{{"lat":95,"lng":1,"type":"Station"}}}}}}}}"#,
        route("\"High\""),
        route("NaN"),
        route("\"Low\""),
        route("\"Medium\"")
    );
    let actual = r#"{"R1":{"actual":{"ST":0,"NA":2,"BB":1}},"R2":{"actual":{"ST":0,"NA":1,"BB":2}},
        "R3":{"actual":{"ST":0,"NA":1,"CC":2}},"R4":{"actual":{"AA":0}},"R6":{"actual":{"ST":0}},
        "R9":{"actual":{"ST":0}}}"#;
    let packages = r#"{"R1":{"ST":{},"NA":{"P1":{"scan_status":"DELIVERED","planned_service_time_seconds":30.0,
        "time_window":{"start_time_utc":"2018-07-27 16:00:00","end_time_utc":"2018-07-27 20:00:00"}},
        "P2":{"planned_service_time_seconds":12.5,"time_window":{"start_time_utc":NaN,"end_time_utc":NaN}}},
        "BB":{"P3":{"planned_service_time_seconds":NaN}}}}"#;
    std::fs::write(dir.path().join("route_data.json"), route_data).unwrap();
    std::fs::write(dir.path().join("actual_sequences.json"), actual).unwrap();
    std::fs::write(dir.path().join("package_data.json"), packages).unwrap();
    if let Some(tt) = travel_times {
        std::fs::write(dir.path().join("travel_times.json"), tt).unwrap();
    }
    dir
}

const TRAVEL: &str = r#"{"R1":{"BB":{"BB":0,"NA":5,"ST":7},"NA":{"BB":6,"NA":0,"ST":8},"ST":{"ST":0,"NA":1,"BB":2}},
    "R2":{"ST":{"ST":0,"NA":1,"BB":2},"NA":{"ST":1,"NA":0,"BB":NaN},"BB":{"ST":1,"NA":1,"XX":3}},
    "R7":{"ST":{"ST":0}}}"#;

fn problems_of<'a>(issues: &'a [DataIssue], route: &str) -> Vec<(DataFile, &'a Problem)> {
    issues
        .iter()
        .filter(|i| i.route_id == route)
        .map(|i| (i.file, &i.problem))
        .collect()
}

#[test]
fn joins_good_routes_and_reports_the_rest() {
    let dir = write_dir(Some(TRAVEL));
    let data = load_dataset(dir.path(), &LoadOptions::all()).unwrap();
    let ids: Vec<&str> = data
        .routes
        .iter()
        .map(|r| r.instance().route_id())
        .collect();
    assert_eq!(ids, vec!["R1", "R2"]);

    let r1 = &data.routes[0];
    let node_ids: Vec<&str> = r1.instance().nodes().iter().map(|s| s.id()).collect();
    assert_eq!(
        node_ids,
        vec!["ST", "BB", "NA"],
        "station first, then stops by id"
    );
    assert_eq!(r1.driven(), &[0, 1, 2]);
    assert_eq!(r1.label(), Some(Quality::High));
    let date = r1.instance().date().map(|d| d.to_string());
    let time = r1.instance().departure_time_of_day();
    assert_eq!(date.as_deref(), Some("2018-07-27"));
    assert_eq!(time.as_deref(), Some("15:42:12"));
    let m = r1.instance().travel().expect("R1 has a matrix");
    // the file's rows are BB, NA, ST: reordered to ST, BB, NA
    assert_eq!(
        (m.get(0, 1), m.get(0, 2), m.get(1, 2), m.get(2, 0)),
        (2.0, 1.0, 5.0, 8.0)
    );
    let na = &r1.instance().nodes()[2];
    assert_eq!(na.service_time_s(), Some(42.5));
    let start = crate::data::challenge::parse_utc_timestamp("2018-07-27 16:00:00").unwrap();
    assert_eq!(
        na.time_window().map(|w| (w.start(), w.end() - w.start())),
        Some((start, 4 * 3600))
    );
    assert_eq!(r1.instance().nodes()[1].service_time_s(), None);
    assert!(
        problems_of(&data.issues, "R1").is_empty(),
        "{:?}",
        data.issues
    );

    let r2 = &data.routes[1];
    assert_eq!(r2.label(), None);
    assert!(
        r2.instance().travel().is_none(),
        "the non-square matrix is dropped"
    );
    assert_eq!(
        problems_of(&data.issues, "R2"),
        vec![
            (DataFile::PackageData, &Problem::MissingRoute),
            (
                DataFile::TravelTimes,
                &Problem::MatrixNotSquare {
                    extra_columns: vec!["XX".into()],
                    duplicate_rows: vec![]
                }
            ),
        ]
    );
    assert_eq!(
        problems_of(&data.issues, "R3")[1],
        (
            DataFile::ActualSequences,
            &Problem::StopSetDiffers {
                missing: vec!["BB".into()],
                extra: vec!["CC".into()]
            }
        )
    );
    assert!(problems_of(&data.issues, "R4").contains(&(DataFile::RouteData, &Problem::NoStation)));
    assert!(problems_of(&data.issues, "R5")
        .contains(&(DataFile::ActualSequences, &Problem::MissingRoute)));
    assert!(matches!(
        problems_of(&data.issues, "R6")[..],
        [
            (DataFile::PackageData, Problem::MissingRoute),
            (DataFile::RouteData, Problem::InvalidStop { .. })
        ]
    ));
    assert_eq!(
        problems_of(&data.issues, "R7"),
        vec![(DataFile::TravelTimes, &Problem::UnknownRoute)]
    );
    assert_eq!(
        problems_of(&data.issues, "R9"),
        vec![(DataFile::ActualSequences, &Problem::UnknownRoute)]
    );
}

#[test]
fn missing_entries_and_missing_matrices_are_issues() {
    let travel =
        r#"{"R1":{"ST":{"ST":0,"NA":1,"BB":2},"NA":{"ST":1,"NA":0},"BB":{"ST":1,"NA":1,"BB":0}}}"#;
    let dir = write_dir(Some(travel));
    let data = load_dataset(dir.path(), &LoadOptions::all()).unwrap();
    assert!(data.routes[0].instance().travel().is_none());
    assert!(problems_of(&data.issues, "R1").contains(&(
        DataFile::TravelTimes,
        &Problem::MissingTravelTimes {
            count: 1,
            from: "NA".into(),
            to: "BB".into()
        }
    )));
    assert!(
        problems_of(&data.issues, "R2").contains(&(DataFile::TravelTimes, &Problem::MissingRoute))
    );
}

#[test]
fn optional_files_may_be_absent_and_required_ones_may_not() {
    let dir = write_dir(None);
    std::fs::remove_file(dir.path().join("package_data.json")).unwrap();
    let data = load_dataset(dir.path(), &LoadOptions::all()).unwrap();
    assert_eq!(data.routes.len(), 2);
    assert!(data.routes.iter().all(|r| r.instance().travel().is_none()));
    assert!(data
        .issues
        .iter()
        .all(|i| i.file != DataFile::TravelTimes && i.file != DataFile::PackageData));
    std::fs::remove_file(dir.path().join("actual_sequences.json")).unwrap();
    assert!(matches!(
        load_dataset(dir.path(), &LoadOptions::all()),
        Err(DataError::MissingFile { .. })
    ));
}

#[test]
fn station_filter_keeps_only_those_routes_without_extra_issues() {
    let dir = write_dir(Some(TRAVEL));
    let options = LoadOptions {
        stations: Some(vec!["DYY1".into()]),
        ..LoadOptions::all()
    };
    let data = load_dataset(dir.path(), &options).unwrap();
    assert!(data.routes.is_empty());
    assert!(data
        .issues
        .iter()
        .all(|i| ["R6", "R7", "R9"].contains(&i.route_id.as_str())));
}

#[test]
fn apply_time_instances_without_scores_or_scan_status() {
    let route_data = read_route_data(
        &br#"{"N1":{"station_code":"DXX1","stops":{"ST":{"lat":1,"lng":2,"type":"Station"},
            "AA":{"lat":1.1,"lng":2.1,"type":"Dropoff","zone_id":"A-1.1A"}}}}"#[..],
    )
    .unwrap();
    let value: serde_json::Value =
        serde_json::from_str(r#"{"N1":{"AA":{"AA":0,"ST":3},"ST":{"ST":0,"AA":4}}}"#).unwrap();
    let mut matrices = travel_times_from_value(&value).unwrap().into_iter().map(Ok);
    let out = load_instances(&route_data, Some(&mut matrices), None).unwrap();
    assert!(out.issues.is_empty(), "{:?}", out.issues);
    let m = out.instances[0].travel().unwrap();
    assert_eq!((m.get(0, 1), m.get(1, 0)), (4.0, 3.0));
}

#[test]
fn sample_routes_load_completely() {
    let data = load_dataset(&lmrrc().join("sample"), &LoadOptions::all()).unwrap();
    assert_eq!(data.routes.len(), 5);
    assert!(data.issues.is_empty(), "{:?}", data.issues);
    for route in &data.routes {
        assert_eq!(route.instance().station().code(), "DBO1");
        assert!(route.instance().travel().is_some());
        assert!(route
            .instance()
            .stops()
            .iter()
            .all(|s| s.service_time_s().is_some()));
    }
}

#[test]
fn the_real_data_set_loads_with_only_missing_file_issues() {
    let data = load_dataset(&lmrrc(), &LoadOptions::all()).unwrap();
    assert_eq!(data.routes.len(), 1069);
    let with_travel = data
        .routes
        .iter()
        .filter(|r| r.instance().travel().is_some())
        .count();
    assert_eq!(with_travel, 467);
    let by_kind = |file, problem: &Problem| {
        data.issues
            .iter()
            .filter(|i| i.file == file && &i.problem == problem)
            .count()
    };
    assert_eq!(
        by_kind(DataFile::TravelTimes, &Problem::MissingRoute),
        1069 - 467
    );
    assert_eq!(
        by_kind(DataFile::PackageData, &Problem::MissingRoute),
        1069 - 214
    );
    let other: Vec<&DataIssue> = data
        .issues
        .iter()
        .filter(|i| i.problem != Problem::MissingRoute)
        .collect();
    assert!(other.is_empty(), "{other:?}");
    let na_routes = data
        .routes
        .iter()
        .filter(|r| r.instance().index_of("NA").is_some())
        .count();
    assert!(
        na_routes > 0,
        "the stop id NA is a stop, not a missing value"
    );
    assert_eq!(
        data.routes.iter().filter(|r| r.label().is_none()).count(),
        6
    );
}

#[test]
fn disjoint_package_windows_keep_the_service_time_and_report() {
    let window = |start: &str, end: &str| PackageRecord {
        planned_service_time_seconds: Some(10.0),
        time_window: Some(crate::data::challenge::TimeWindowRecord {
            start_time_utc: Some(start.into()),
            end_time_utc: Some(end.into()),
        }),
        ..PackageRecord::default()
    };
    let packages: BTreeMap<String, PackageRecord> = [
        (
            "P1".to_string(),
            window("2018-07-27 08:00:00", "2018-07-27 09:00:00"),
        ),
        (
            "P2".to_string(),
            window("2018-07-27 10:00:00", "2018-07-27 11:00:00"),
        ),
    ]
    .into();
    let stop = Stop::new("AA", 1.0, 1.0, None).unwrap();
    let (stop, problem) = with_packages(stop, &packages);
    assert_eq!(stop.service_time_s(), Some(20.0));
    assert_eq!(stop.time_window(), None);
    assert!(problem.unwrap().contains("time window"));
    let bad = [("P".to_string(), window("yesterday", "2018-07-27 11:00:00"))].into();
    let (_, problem) = with_packages(Stop::new("AA", 1.0, 1.0, None).unwrap(), &bad);
    assert!(problem.unwrap().contains("unreadable"));
}
