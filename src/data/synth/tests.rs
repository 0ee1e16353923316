use super::*;
use crate::domain::time::civil_from_days;
use serde_json::Value;
use std::collections::{HashMap, HashSet};

fn small(seed: u64) -> SynthConfig {
    SynthConfig {
        stations: 2,
        routes_per_station: 3,
        seed,
        mean_stops: 60.0,
        ..SynthConfig::default()
    }
}

fn read_all(dir: &std::path::Path) -> Vec<Vec<u8>> {
    FILE_NAMES
        .iter()
        .map(|name| std::fs::read(dir.join(name)).unwrap())
        .collect()
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let summary = write_dataset(&small(4), a.path()).unwrap();
    write_dataset(&small(4), b.path()).unwrap();
    write_dataset(&small(5), c.path()).unwrap();
    assert_eq!(summary.routes, 6);
    assert_eq!(read_all(a.path()), read_all(b.path()));
    assert_ne!(read_all(a.path()), read_all(c.path()));
    let sizes: Vec<u64> = read_all(a.path()).iter().map(|f| f.len() as u64).collect();
    assert_eq!(sizes, summary.files.iter().map(|f| f.1).collect::<Vec<_>>());
}

#[test]
fn route_generation_does_not_depend_on_order() {
    let synth = Synth::new(small(8)).unwrap();
    let forward: Vec<SynthRoute> = synth.routes().collect();
    assert_eq!(synth.route(4), forward[4]);
    assert_eq!(synth.route(0), forward[0]);
}

fn object(v: &Value) -> &serde_json::Map<String, Value> {
    v.as_object().expect("a JSON object")
}

#[test]
fn written_files_have_the_challenge_shapes_and_agree() {
    let dir = tempfile::tempdir().unwrap();
    write_dataset(&small(11), dir.path()).unwrap();
    let parse = |name: &str| -> Value {
        serde_json::from_slice(&std::fs::read(dir.path().join(name)).unwrap()).unwrap()
    };
    let (routes, actual, travel, packages, invalid) = (
        parse("route_data.json"),
        parse("actual_sequences.json"),
        parse("travel_times.json"),
        parse("package_data.json"),
        parse("invalid_sequence_scores.json"),
    );
    assert_eq!(object(&routes).len(), 6);
    for (route_id, route) in object(&routes) {
        assert!(
            route_id.starts_with("RouteID_") && route_id.len() == 8 + 36,
            "{route_id}"
        );
        assert!(route["station_code"].as_str().unwrap().starts_with("DSY"));
        assert_eq!(route["date_YYYY_MM_DD"].as_str().unwrap().len(), 10);
        assert!(route["date_YYYY_MM_DD"]
            .as_str()
            .unwrap()
            .starts_with("2018-0"));
        assert_eq!(route["departure_time_utc"].as_str().unwrap().len(), 8);
        assert!(route["executor_capacity_cm3"].as_f64().unwrap() > 1e6);
        assert!(["High", "Medium", "Low"].contains(&route["route_score"].as_str().unwrap()));
        let stops = object(&route["stops"]);
        let ids: HashSet<&String> = stops.keys().collect();
        let mut stations = 0;
        for (id, stop) in stops {
            assert!(
                id.len() == 2 && id.bytes().all(|b| b.is_ascii_uppercase()),
                "{id}"
            );
            assert!(stop["lat"].is_f64() && stop["lng"].is_f64());
            match stop["type"].as_str().unwrap() {
                "Station" => {
                    stations += 1;
                    assert!(stop["zone_id"].is_null());
                }
                "Dropoff" => assert!(stop["zone_id"].is_null() || stop["zone_id"].is_string()),
                other => panic!("type {other}"),
            }
        }
        assert_eq!(stations, 1);

        let positions = object(&actual[route_id]["actual"]);
        assert_eq!(positions.keys().collect::<HashSet<_>>(), ids);
        let mut seen: Vec<u64> = positions.values().map(|p| p.as_u64().unwrap()).collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..ids.len() as u64).collect::<Vec<_>>());
        let first = positions
            .iter()
            .find(|(_, p)| p.as_u64() == Some(0))
            .unwrap()
            .0;
        assert_eq!(stops[first]["type"], "Station");

        let matrix = object(&travel[route_id]);
        assert_eq!(matrix.keys().collect::<HashSet<_>>(), ids);
        for (from, row) in matrix {
            let row = object(row);
            assert_eq!(row.keys().collect::<HashSet<_>>(), ids);
            for (to, t) in row {
                let t = t.as_f64().unwrap();
                assert!(
                    if from == to { t == 0.0 } else { t > 0.0 },
                    "{from}->{to}: {t}"
                );
            }
        }

        let per_stop = object(&packages[route_id]);
        assert_eq!(
            per_stop.len(),
            ids.len() - 1,
            "every drop-off, not the station"
        );
        for (stop, parcels) in per_stop {
            assert_eq!(stops[stop]["type"], "Dropoff");
            for parcel in object(parcels).values() {
                assert!(parcel["scan_status"].is_string());
                assert!(parcel["planned_service_time_seconds"].as_f64().unwrap() > 0.0);
                let window = &parcel["time_window"];
                assert_eq!(
                    window["start_time_utc"].is_null(),
                    window["end_time_utc"].is_null()
                );
                for side in ["depth_cm", "height_cm", "width_cm"] {
                    assert!(parcel["dimensions"][side].as_f64().unwrap() > 0.0);
                }
            }
        }
        assert!(invalid[route_id].as_f64().unwrap() > 0.0);
    }
}

/// Zone of every node by the generator's ground truth (also for unzoned stops).
fn zone_changes(route: &SynthRoute) -> (usize, usize) {
    let zones: Vec<Option<usize>> = route.driven.iter().map(|&i| route.nodes[i].zone).collect();
    let pairs = zones[1..].windows(2);
    let total = pairs.len();
    let same = pairs.filter(|w| w[0] == w[1]).count();
    (same, total)
}

/// The true zone of every drop-off in driven order (also for unzoned stops).
fn driven_zones(route: &SynthRoute) -> Vec<usize> {
    route.driven[1..]
        .iter()
        .filter_map(|&i| route.nodes[i].zone)
        .collect()
}

#[test]
fn statistics_look_like_the_real_routes() {
    let config = SynthConfig {
        stations: 2,
        routes_per_station: 25,
        seed: 3,
        ..SynthConfig::default()
    };
    let synth = Synth::new(config.clone()).unwrap();
    let (mut same, mut total, mut entries, mut zones) = (0, 0, 0, 0);
    let mut unzoned = 0;
    for route in synth.routes() {
        let drop_offs = route.nodes.len() - 1;
        assert!((config.min_stops..=config.max_stops).contains(&drop_offs));
        let (s, t) = zone_changes(&route);
        same += s;
        total += t;
        let visited = driven_zones(&route);
        let distinct: HashSet<usize> = visited.iter().copied().collect();
        zones += distinct.len();
        entries += 1 + visited.windows(2).filter(|w| w[0] != w[1]).count();
        unzoned += route.nodes[1..]
            .iter()
            .filter(|s| s.zone_id.is_none())
            .count();
    }
    let same_share = same as f64 / total as f64;
    assert!(
        (0.8..0.9).contains(&same_share),
        "same-zone share {same_share}"
    );
    let reentered = (entries - zones) as f64 / zones as f64;
    assert!(
        (0.01..0.1).contains(&reentered),
        "re-entry share {reentered}"
    );
    assert!(unzoned > 0, "a few drop-offs have no zone");
}

#[test]
fn labels_follow_how_far_the_route_strays() {
    let config = SynthConfig {
        stations: 1,
        routes_per_station: 150,
        seed: 21,
        mean_stops: 50.0,
        sd_stops: 10.0,
        ..SynthConfig::default()
    };
    let synth = Synth::new(config).unwrap();
    let mut by_label: HashMap<Quality, Vec<f64>> = HashMap::new();
    for route in synth.routes() {
        by_label.entry(route.label).or_default().push(route.stray);
    }
    let mean = |q: Quality| {
        let v = &by_label[&q];
        v.iter().sum::<f64>() / v.len() as f64
    };
    assert!(
        by_label.values().all(|v| v.len() >= 5),
        "all labels occur: {:?}",
        by_label
            .iter()
            .map(|(k, v)| (k, v.len()))
            .collect::<Vec<_>>()
    );
    assert!(mean(Quality::High) < mean(Quality::Medium));
    assert!(mean(Quality::Medium) < mean(Quality::Low));
    assert!(by_label[&Quality::High].len() > by_label[&Quality::Low].len());
}

#[test]
fn transition_counts_recover_the_preferred_order() {
    let config = SynthConfig {
        stations: 1,
        routes_per_station: 200,
        seed: 2,
        mean_stops: 40.0,
        sd_stops: 5.0,
        min_stops: 30,
        shape: TerritoryShape {
            regions: (1, 1),
            clusters: (2, 2),
            zone_columns: 4,
        },
        ..SynthConfig::default()
    };
    let synth = Synth::new(config).unwrap();
    let territory = &synth.territories()[0];
    let mut counts: HashMap<(usize, usize), usize> = HashMap::new();
    for route in synth.routes() {
        let zones = driven_zones(&route);
        for w in zones.windows(2).filter(|w| w[0] != w[1]) {
            *counts.entry((w[0], w[1])).or_default() += 1;
        }
    }
    let order = territory.preferred_order();
    let mut recovered = 0;
    let mut beats_distance = 0;
    for pair in order.windows(2) {
        let best = (0..territory.zones.len())
            .filter(|&b| b != pair[0])
            .max_by_key(|&b| {
                (
                    counts.get(&(pair[0], b)).copied().unwrap_or(0),
                    std::cmp::Reverse(b),
                )
            })
            .unwrap();
        recovered += usize::from(best == pair[1]);
        let (a, b) = (territory.zones[pair[0]].cell, territory.zones[pair[1]].cell);
        beats_distance += usize::from(a.0.abs_diff(b.0) + a.1.abs_diff(b.1) > 1);
    }
    let share = recovered as f64 / (order.len() - 1) as f64;
    assert!(
        share > 0.8,
        "most frequent successor = preferred successor for {share}"
    );
    assert!(
        beats_distance > 0,
        "the preferred order is not a nearest-cell walk"
    );
}

/// What stage 1 learns from: the zone transitions of a station's later routes must mostly
/// have been driven in its earlier ones (the learner counts them per station); at the
/// default size, 32 routes of a station.
#[test]
fn earlier_routes_cover_the_zone_transitions_of_later_ones() {
    let config = SynthConfig {
        stations: 1,
        routes_per_station: 40,
        seed: 6,
        ..SynthConfig::default()
    };
    let synth = Synth::new(config).unwrap();
    let transitions = |route: &SynthRoute| -> Vec<(usize, usize)> {
        driven_zones(route)
            .windows(2)
            .filter(|w| w[0] != w[1])
            .map(|w| (w[0], w[1]))
            .collect()
    };
    let routes: Vec<SynthRoute> = synth.routes().collect();
    let seen: HashSet<(usize, usize)> = routes[..32].iter().flat_map(transitions).collect();
    let later: Vec<(usize, usize)> = routes[32..].iter().flat_map(transitions).collect();
    let covered = later.iter().filter(|t| seen.contains(t)).count() as f64 / later.len() as f64;
    // Measured 0.80 at this seed: the rest are the noise's one-off swaps and re-entries.
    assert!(covered > 0.75, "covered share {covered}");
}

#[test]
fn routes_convert_to_valid_domain_routes() {
    let synth = Synth::new(small(13)).unwrap();
    let routes = synth.historical_routes().unwrap();
    assert_eq!(routes.len(), 6);
    let first = &routes[0];
    let source = synth.route(0);
    assert_eq!(first.instance().station().code(), "DSY1");
    assert_eq!(first.instance().len(), source.nodes.len());
    assert_eq!(first.driven(), source.driven.as_slice());
    assert_eq!(
        first.instance().date().map(|d| d.to_string()).as_deref(),
        Some(source.date().as_str())
    );
    assert!(first.instance().travel().unwrap().mean_off_diagonal() > 0.0);
}

#[test]
fn bad_configs_name_the_field() {
    let err = Synth::new(SynthConfig {
        min_stops: 300,
        ..SynthConfig::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("min_stops"), "{err}");
    let err = Synth::new(SynthConfig {
        stations: 0,
        ..SynthConfig::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("stations"), "{err}");
    let err = Synth::new(SynthConfig {
        unzoned_rate: 2.0,
        ..SynthConfig::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("unzoned_rate"), "{err}");
}

#[test]
fn calendar_dates() {
    assert_eq!(civil_from_days(0), (1970, 1, 1));
    assert_eq!(civil_from_days(SEASON_START_DAY), (2018, 7, 1));
    assert_eq!(civil_from_days(17_760), (2018, 8, 17));
    assert_eq!(civil_from_days(11_016), (2000, 2, 29));
}

#[test]
fn a_written_set_loads_back_through_the_challenge_readers_without_issues() {
    let dir = tempfile::tempdir().unwrap();
    let config = small(17);
    write_dataset(&config, dir.path()).unwrap();
    let loaded = crate::data::load_dataset(dir.path(), &crate::data::LoadOptions::all()).unwrap();
    assert!(loaded.issues.is_empty(), "{:?}", loaded.issues);
    let synth = Synth::new(config).unwrap();
    let mut expected: Vec<SynthRoute> = synth.routes().collect();
    expected.sort_by(|a, b| a.route_id.cmp(&b.route_id));
    assert_eq!(loaded.routes.len(), expected.len());
    for (got, want) in loaded.routes.iter().zip(&expected) {
        let mine = want.to_historical().unwrap();
        assert_eq!(got.instance().route_id(), want.route_id);
        assert_eq!(got.instance().station(), mine.instance().station());
        assert_eq!(got.instance().travel(), mine.instance().travel());
        assert_eq!(got.driven(), mine.driven());
        assert_eq!(got.label(), mine.label());
        assert_eq!(got.instance().date(), mine.instance().date());
        assert_eq!(
            got.instance().departure_unix(),
            mine.instance().departure_unix()
        );
        for ((a, b), node) in got
            .instance()
            .nodes()
            .iter()
            .zip(mine.instance().nodes())
            .zip(&want.nodes)
            .skip(1)
        {
            assert_eq!(
                (a.id(), a.location(), &a.zone(), a.time_window()),
                (b.id(), b.location(), &b.zone(), b.time_window())
            );
            // The reader sums the packages' planned service times; the generator writes
            // the stop's planned time on each package, as the real files do.
            let summed = b.service_time_s().unwrap() * node.packages.len() as f64;
            assert!(
                (a.service_time_s().unwrap() - summed).abs() < 1e-6,
                "{}",
                a.id()
            );
        }
    }
    let file = std::fs::File::open(dir.path().join("invalid_sequence_scores.json")).unwrap();
    let scores = crate::data::read_invalid_scores(file).unwrap();
    for route in &expected {
        assert_eq!(scores[&route.route_id], Some(route.invalid_score));
    }
}
