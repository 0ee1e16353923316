//! A model file written by an earlier build routes exactly as it did then: the fixture in
//! `tests/fixtures/model-compat/` (its README says which build wrote it and how). A
//! refactoring that changes a proposal, or stops reading the model file, fails here.

use crate::routelore;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/model-compat")
        .join(name)
}

/// Routes the fixture's new routes with its model and `extra` flags, and compares the
/// proposals with `expected` byte for byte.
fn routes_as_before(expected: &str, extra: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("proposed.json");
    let mut args: Vec<OsString> = vec![
        "route".into(),
        "--model".into(),
        fixture("model.json").into(),
        "--route-data".into(),
        fixture("new_route_data.json").into(),
        "--out".into(),
        out.clone().into(),
    ];
    for flag in extra {
        // File arguments name fixture files; the rest are flags and values as they are.
        let path = fixture(flag);
        args.push(if flag.ends_with(".json") {
            path.into()
        } else {
            (*flag).into()
        });
    }
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(OsString::as_os_str).collect();
    routelore(&refs);
    let got = std::fs::read_to_string(&out).unwrap();
    let want = std::fs::read_to_string(fixture(expected)).unwrap();
    assert!(
        got == want,
        "{expected}: the earlier build's model routes differently now\n got: {got}\nwant: {want}"
    );
}

#[test]
fn an_earlier_model_routes_as_before_with_travel_times() {
    routes_as_before(
        "expected_default.json",
        &["--travel-times", "new_travel_times.json"],
    );
}

#[test]
fn an_earlier_model_routes_as_before_with_time_windows() {
    routes_as_before(
        "expected_windows.json",
        &[
            "--travel-times",
            "new_travel_times.json",
            "--package-data",
            "new_package_data.json",
        ],
    );
}

#[test]
fn an_earlier_model_routes_as_before_on_great_circle_times() {
    routes_as_before("expected_great_circle.json", &["--time-windows", "ignore"]);
}

#[test]
fn an_earlier_model_routes_as_before_by_travel_time() {
    routes_as_before(
        "expected_travel_time.json",
        &[
            "--travel-times",
            "new_travel_times.json",
            "--method",
            "travel_time",
        ],
    );
}

/// The windows reach the plan: otherwise the windows case would prove nothing.
#[test]
fn the_fixture_windows_change_the_plans() {
    let read = |name: &str| std::fs::read_to_string(fixture(name)).unwrap();
    assert_ne!(read("expected_default.json"), read("expected_windows.json"));
}
