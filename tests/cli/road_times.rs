//! `routelore route --osrm-url`: routes without travel times get the engine's, through the
//! engine `scripts/ci/osrm.sh start` runs on the street grid (and `stop` ends by its PID).
//! Skips, saying so, without the engine, unless ROUTELORE_REQUIRE_OSRM=1 (as in CI).

use super::routelore;
use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

fn osrm_script(what: &str) -> Result<String, String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/ci/osrm.sh");
    let out = Command::new("bash")
        .arg(script)
        .arg(what)
        .output()
        .map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

/// The model the API tests serve: counts from the five sample routes.
fn sample_model(dir: &Path) -> std::path::PathBuf {
    let sample = crate::testdata::shared("data/lmrrc/sample");
    let dataset =
        routelore::data::load_dataset(&sample, &routelore::data::LoadOptions::all()).unwrap();
    let model = routelore::learn::Model::from_history(
        &dataset.routes,
        routelore::learn::ModelParams::default(),
    );
    let path = dir.join("model.json");
    model
        .to_writer(std::fs::File::create(&path).unwrap())
        .unwrap();
    path
}

/// Stops the engine `osrm.sh start` started, however the test ends.
struct Started;

impl Drop for Started {
    fn drop(&mut self) {
        let _ = osrm_script("stop");
    }
}

#[test]
fn route_takes_travel_times_from_osrm_for_routes_without_them() {
    let url = match osrm_script("start") {
        Ok(url) => url,
        Err(why) => {
            assert!(
                std::env::var("ROUTELORE_REQUIRE_OSRM").as_deref() != Ok("1"),
                "ROUTELORE_REQUIRE_OSRM=1 but the engine did not start: {why}"
            );
            eprintln!("osrm test SKIPPED: {why}");
            return;
        }
    };
    let started = Started;
    let tmp = tempfile::tempdir().unwrap();
    // The grid's south-west corner (34.05, -118.25) and two stops on its streets.
    let stop = |lat: f64, lng: f64, kind: &str| serde_json::json!({"lat": lat, "lng": lng, "type": kind, "zone_id": null});
    let route_data = serde_json::json!({"RouteID_grid": {
        "station_code": "DGRID", "date_YYYY_MM_DD": "2018-08-05",
        "departure_time_utc": "12:00:00", "route_score": null,
        "stops": {
            "ST": stop(34.05, -118.25, "Station"),
            "AA": stop(34.05, -118.245, "Dropoff"),
            "BB": stop(34.054, -118.245, "Dropoff"),
        }
    }});
    let data = tmp.path().join("new_route_data.json");
    std::fs::write(&data, route_data.to_string()).unwrap();
    let out_file = tmp.path().join("proposed_sequences.json");
    let model = sample_model(tmp.path());
    let s = OsStr::new;
    let out = routelore(&[
        s("route"),
        s("--iterations"),
        s("20"),
        s("--model"),
        model.as_os_str(),
        s("--route-data"),
        data.as_os_str(),
        s("--out"),
        out_file.as_os_str(),
        s("--osrm-url"),
        s(&url),
    ]);
    drop(started);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("0 from the request, 1 from OSRM, 0 great-circle"),
        "{stderr}"
    );
    let proposed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_file).unwrap()).unwrap();
    let order = proposed["RouteID_grid"]["proposed"].as_object().unwrap();
    assert_eq!(order.len(), 3);
    assert_eq!(order["ST"], 0);
}
