//! Experiment: train on the first 80% (by date) of each station's routes, score the last
//! 20% per method. Options as `key=value` arguments, e.g.
//! `cargo run --release --example learn_experiment -- stations=DBO1 backoff=hierarchy`.
//! Keys: stations (comma list), backoff (none|hierarchy), loo (true|false),
//! averaged (true|false), e1, e2 (epochs), r1, r2 (rates), iters (TSP iterations).

use rayon::prelude::*;
use routelore::data::dataset::{load_dataset, LoadOptions};
use routelore::domain::HistoricalRoute;
use routelore::learn::model::ModelParams;
use routelore::learn::stage2::PAPER_PENALTIES;
use routelore::learn::{
    train, Backoff, InstanceZones, LearnError, NoProgress, RouteOptions, Router, SolveBudget,
    StopMethod, TrainOptions, ZoneMethod,
};
use routelore::score::{route_score, zone_score};
use routelore::tsp::DefaultSolver;
use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: BTreeMap<String, String> = std::env::args()
        .skip(1)
        .filter_map(|a| a.split_once('=').map(|(k, v)| (k.to_owned(), v.to_owned())))
        .collect();
    let get = |k: &str, d: &str| args.get(k).cloned().unwrap_or_else(|| d.to_owned());
    let stations: Vec<String> = get("stations", "DLA3,DSE2,DBO1")
        .split(',')
        .map(str::to_owned)
        .collect();
    let mut params = ModelParams::default();
    params.zone_model.backoff = match get("backoff", "none").as_str() {
        "hierarchy" => Backoff::Hierarchy,
        _ => Backoff::None,
    };
    let budget = SolveBudget {
        iterations: args.get("iters").map(|v| v.parse()).transpose()?,
        millis: None,
    };
    let options = TrainOptions {
        stage1_epochs: get("e1", "1").parse()?,
        stage2_epochs: get("e2", "1").parse()?,
        stage1_rate: get("r1", "0.001").parse()?,
        stage2_rate: get("r2", "0.001").parse()?,
        averaged: get("averaged", "false").parse()?,
        leave_one_out: get("loo", "true").parse()?,
        budget,
        ..TrainOptions::default()
    };
    let t0 = Instant::now();
    let data = load_dataset(
        Path::new("../shared/data/lmrrc"),
        &LoadOptions {
            stations: Some(stations.clone()),
            travel_times: true,
            package_data: false,
        },
    )?;
    let (train_set, test_set) = split(data.routes);
    eprintln!(
        "loaded {} train / {} test routes in {:.1?}",
        train_set.len(),
        test_set.len(),
        t0.elapsed()
    );
    let solver = DefaultSolver::default();
    let t1 = Instant::now();
    let model = train(&train_set, params, &options, &solver, &NoProgress, None)?;
    eprintln!("trained in {:.1?}", t1.elapsed());
    for (code, s) in &model.stations {
        eprintln!(
            "  {code}: stage1 {:?} stage2 {:?}",
            s.weights.stage1, s.weights.stage2
        );
    }
    let methods: Vec<(&str, ZoneMethod, StopMethod)> = vec![
        ("travel_time", ZoneMethod::Distance, StopMethod::TravelTime),
        (
            "distance+pen",
            ZoneMethod::Distance,
            StopMethod::Penalties(PAPER_PENALTIES),
        ),
        (
            "markov+pen",
            ZoneMethod::Markov,
            StopMethod::Penalties(PAPER_PENALTIES),
        ),
        (
            "markov_distance+pen",
            ZoneMethod::MarkovDistance,
            StopMethod::Penalties(PAPER_PENALTIES),
        ),
        (
            "sop+pen",
            ZoneMethod::Sop,
            StopMethod::Penalties(PAPER_PENALTIES),
        ),
        ("sop+sop", ZoneMethod::Sop, StopMethod::Sop),
        (
            "given+pen",
            ZoneMethod::Distance,
            StopMethod::Penalties(PAPER_PENALTIES),
        ),
    ];
    println!("| method | stop score | zone score | seconds |");
    println!("| --- | --- | --- | --- |");
    let router = Router::new(&model, &solver);
    for (name, zones, stops) in methods {
        let t = Instant::now();
        let scores: Vec<(f64, f64)> = test_set
            .par_iter()
            .filter_map(|r| r.instance.travel().map(|t| (r, t)))
            .map(|(r, t)| {
                let zones = if name.starts_with("given") {
                    ZoneMethod::Given(routelore::learn::model::driven_zone_cycle(r))
                } else {
                    zones.clone()
                };
                let options = RouteOptions {
                    zones,
                    stops: stops.clone(),
                    budget,
                    seed: 0,
                };
                let plan = router.route(&r.instance, &options, None)?;
                let iz = InstanceZones::new(&r.instance);
                let names: Vec<String> = iz
                    .node_zone()
                    .iter()
                    .map(|&z| iz.names()[z].clone())
                    .collect();
                Ok((
                    route_score(r.driven(), &plan.order, t),
                    zone_score(r.driven(), &plan.order, &names, t),
                ))
            })
            .collect::<Result<_, LearnError>>()?;
        let n = scores.len() as f64;
        let stop: f64 = scores.iter().map(|s| s.0).sum::<f64>() / n;
        let zone: f64 = scores.iter().map(|s| s.1).sum::<f64>() / n;
        println!(
            "| {name} | {stop:.4} | {zone:.4} | {:.1} |",
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// Chronological 80/20 split per station.
fn split(routes: Vec<HistoricalRoute>) -> (Vec<HistoricalRoute>, Vec<HistoricalRoute>) {
    let mut by_station: BTreeMap<String, Vec<HistoricalRoute>> = BTreeMap::new();
    for r in routes {
        by_station
            .entry(r.instance.station.code.clone())
            .or_default()
            .push(r);
    }
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for (_, mut rs) in by_station {
        rs.sort_by(|a, b| {
            (&a.instance.date, &a.instance.route_id).cmp(&(&b.instance.date, &b.instance.route_id))
        });
        let cut = rs.len() * 4 / 5;
        test.extend(rs.split_off(cut));
        train.extend(rs);
    }
    (train, test)
}
