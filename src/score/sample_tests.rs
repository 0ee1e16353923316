//! The score on the real sample routes of `../shared/data/lmrrc/sample/`, against values of
//! the independent Python transcription `scripts/tools/score_reference.py` (committed fixture).

use super::*;
use crate::data::input::open_path;
use crate::data::travel::{for_each_travel_times, TravelTimesReader};
use crate::data::{read_actual_sequences, read_proposed_sequences, read_route_data, Sequences};
use crate::domain::{TravelMatrix, ZoneId};
use std::collections::BTreeMap;
use std::path::Path;

const FIXTURE: &str = "tests/fixtures/score";

/// A file of the shared sample routes.
fn sample_file(name: &str) -> String {
    let path = crate::testdata::shared("data/lmrrc/sample").join(name);
    path.to_string_lossy().into_owned()
}

fn open(path: &str) -> Box<dyn std::io::Read> {
    open_path(Path::new(path)).unwrap()
}

struct Sample {
    actual: Sequences,
    travel: BTreeMap<String, (Vec<String>, TravelMatrix)>,
}

fn sample() -> Sample {
    let actual = read_actual_sequences(open(&sample_file("actual_sequences.json"))).unwrap();
    assert!(actual.invalid.is_empty());
    let path = sample_file("travel_times.json");
    let mut reader = TravelTimesReader::new(open(&path), path);
    let mut travel = BTreeMap::new();
    for_each_travel_times(
        &mut reader,
        |_| true,
        |times| {
            let matrix = TravelMatrix::from_flat(times.len(), times.times).unwrap();
            travel.insert(times.route_id, (times.stops, matrix));
            Ok(())
        },
    )
    .unwrap();
    Sample {
        actual: actual.sequences,
        travel,
    }
}

fn fixture_proposals() -> Sequences {
    let path = format!("{FIXTURE}/sample_proposed_sequences.json");
    read_proposed_sequences(open(&path)).unwrap().sequences
}

fn score_sample(
    sample: &Sample,
    proposals: &Sequences,
    invalid: &BTreeMap<String, f64>,
) -> ScoreReport {
    score_all(sample.actual.iter().map(|(route, actual)| {
        let (ids, travel) = &sample.travel[route];
        let input = RouteInput {
            actual,
            proposed: proposals
                .get(route)
                .map(Vec::as_slice)
                .ok_or(InvalidReason::MissingRoute),
            travel,
            travel_ids: ids,
            invalid_score: invalid.get(route).copied(),
        };
        (route.as_str(), input)
    }))
    .unwrap()
}

#[test]
fn random_proposals_match_the_reference_transcription() {
    let sample = sample();
    let expected: BTreeMap<String, f64> =
        serde_json::from_reader(open(&format!("{FIXTURE}/sample_expected_scores.json"))).unwrap();
    let report = score_sample(&sample, &fixture_proposals(), &BTreeMap::new());
    assert_eq!(report.routes.len(), 5);
    for (route, want) in &expected {
        let got = report.routes[route].score.unwrap();
        assert!((got - want).abs() < 1e-9, "{route}: {got} vs {want}");
        assert!((0.5..1.5).contains(&got), "{route}: {got}");
    }
    let mean = expected.values().sum::<f64>() / 5.0;
    assert!((report.mean.unwrap() - mean).abs() < 1e-12);
}

#[test]
fn actual_orders_score_zero_and_one_swap_scores_little() {
    let sample = sample();
    let report = score_sample(&sample, &sample.actual, &BTreeMap::new());
    assert_eq!(report.mean, Some(0.0));
    assert!(report
        .routes
        .values()
        .all(|r| r.valid && r.score == Some(0.0)));
    let mut swapped = sample.actual.clone();
    for order in swapped.values_mut() {
        order.swap(10, 11);
    }
    let report = score_sample(&sample, &swapped, &BTreeMap::new());
    assert!(report.routes.values().all(|r| r.score.unwrap() < 0.01));
    assert!(report.routes.values().all(|r| r.score.unwrap() > 0.0));
}

#[test]
fn invalid_proposals_are_reported_with_the_supplied_score() {
    let sample = sample();
    let mut proposals = fixture_proposals();
    let routes: Vec<String> = proposals.keys().cloned().collect();
    proposals.remove(&routes[0]);
    proposals.get_mut(&routes[1]).unwrap().pop();
    let invalid = BTreeMap::from([(routes[0].clone(), 0.9), (routes[3].clone(), 1.1)]);
    let report = score_sample(&sample, &proposals, &invalid);
    let missing = &report.routes[&routes[0]];
    assert_eq!(
        (missing.valid, missing.score, missing.reason.clone()),
        (false, Some(0.9), Some(InvalidReason::MissingRoute))
    );
    let short = &report.routes[&routes[1]];
    assert!(!short.valid && short.score.is_none());
    assert!(matches!(
        short.reason,
        Some(InvalidReason::MissingStop { .. })
    ));
    assert_eq!(report.invalid_count(), 2);
    // The mean is over the four routes that have a score.
    let scored: Vec<f64> = report.routes.values().filter_map(|r| r.score).collect();
    assert_eq!(scored.len(), 4);
    assert!((report.mean.unwrap() - scored.iter().sum::<f64>() / 4.0).abs() < 1e-12);
    let json = serde_json::to_value(&report).unwrap();
    assert_eq!(
        json["routes"][&routes[0]]["reason"],
        "no proposal for this route"
    );
    assert_eq!(
        json["routes"][&routes[2]]["reason"],
        serde_json::Value::Null
    );
}

#[test]
fn an_actual_order_that_disagrees_with_the_matrix_is_an_error() {
    let sample = sample();
    let (route, actual) = sample.actual.iter().next().unwrap();
    let (ids, travel) = &sample.travel[route];
    let mut wrong = actual.clone();
    wrong[3] = "??".into();
    let input = RouteInput {
        actual: &wrong,
        proposed: Ok(actual),
        travel,
        travel_ids: ids,
        invalid_score: None,
    };
    assert!(matches!(
        score_route(route, &input),
        Err(ScoreError::ActualNotInMatrix { .. })
    ));
    let input = RouteInput {
        actual: &actual[..actual.len() - 1],
        ..input
    };
    assert!(matches!(
        score_route(route, &input),
        Err(ScoreError::SizeMismatch { .. })
    ));
}

#[test]
fn zone_scores_of_sample_routes() {
    let sample = sample();
    let routes = read_route_data(open(&sample_file("route_data.json"))).unwrap();
    let proposals = fixture_proposals();
    for (route, (ids, travel)) in &sample.travel {
        // Zones per matrix node; a stop without a zone (the station too) is its own zone.
        let zones: Vec<ZoneId> = ids
            .iter()
            .map(|id| {
                ZoneId::new(
                    routes[route].stops[id]
                        .zone_id
                        .clone()
                        .unwrap_or(format!("#{id}")),
                )
            })
            .collect();
        let node = |id: &String| ids.iter().position(|x| x == id).unwrap();
        let actual: Vec<usize> = sample.actual[route].iter().map(node).collect();
        let proposed: Vec<usize> = proposals[route].iter().map(node).collect();
        let zone_times = ZoneTimes::new(&zones, travel);
        assert_eq!(zone_times.score_orders(&actual, &actual), 0.0);
        let score = zone_score(&actual, &proposed, &zones, travel);
        assert!(score > 0.1 && score < 2.0, "{route}: {score}");
        let sequence = |order: &[usize]| crate::domain::zone_sequence(&zones, order);
        let by_ids = zone_times.score_sequences(&sequence(&actual), &sequence(&proposed));
        assert_eq!(by_ids, Ok(score));
    }
}
