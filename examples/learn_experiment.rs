//! Experiment: train on the first 80% (by date) of each station's routes, score the last
//! 20% per method. Options as `key=value` arguments, e.g.
//! `cargo run --release --example learn_experiment -- stations=DBO1 backoff=hierarchy`.
//! Keys: stations (comma list), backoff (none|hierarchy), loo (true|false),
//! averaged (true|false), e1, e2 (epochs), r1, r2 (rates), iters (TSP iterations when
//! routing), train_iters (when training; default the TrainOptions default), feats (three
//! 0/1 flags: learn the parent-level p, same-parent, neighbouring-id stage-1 features),
//! val (true|false: choose stage 1's rate/epochs on validation), rates, epochs (grids),
//! seed (training seed: shuffle order), val_counts (fit|all: validation routes' counts from the fitting part, or all training
//! routes with leave-one-out), methods (all|sop: only the sop rows).

use rayon::prelude::*;
use routelore::data::dataset::{load_dataset, LoadOptions};
use routelore::domain::HistoricalRoute;
use routelore::learn::model::ModelParams;
use routelore::learn::stage2::PAPER_PENALTIES;
use routelore::learn::{
    train, Backoff, InstanceZones, LearnError, NoProgress, RouteOptions, Router, SolveBudget,
    StopMethod, TrainOptions, Validation, ZoneMethod,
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
    params.zone_model.backoff = match get("backoff", "default").as_str() {
        "hierarchy" => Backoff::Hierarchy,
        "none" => Backoff::None,
        _ => params.zone_model.backoff,
    };
    let budget = SolveBudget {
        iterations: args.get("iters").map(|v| v.parse()).transpose()?,
        millis: None,
    };
    let defaults = TrainOptions::default();
    let train_budget = match args.get("train_iters") {
        Some(v) => SolveBudget {
            iterations: Some(v.parse()?),
            millis: None,
        },
        None => defaults.budget,
    };
    let mut stage1_features = defaults.stage1_features;
    if let Some(feats) = args.get("feats") {
        for (f, c) in stage1_features.iter_mut().zip(feats.chars()) {
            *f = c == '1';
        }
    }
    let validation = match get("val", "default").as_str() {
        "true" => Some(Validation {
            rates: match args.get("rates") {
                Some(v) => v.split(',').map(str::parse).collect::<Result<_, _>>()?,
                None => Validation::default().rates,
            },
            epochs: match args.get("epochs") {
                Some(v) => v.split(',').map(str::parse).collect::<Result<_, _>>()?,
                None => Validation::default().epochs,
            },
            all_counts: get("val_counts", "fit") == "all",
            averaged: match get("avg", "false").as_str() {
                "both" => vec![false, true],
                _ => vec![false],
            },
            ..Validation::default()
        }),
        "false" => None,
        _ => defaults.validation.clone(),
    };
    let options = TrainOptions {
        stage1_epochs: get("e1", "1").parse()?,
        stage2_epochs: get("e2", "1").parse()?,
        stage1_rate: get("r1", "0.001").parse()?,
        stage2_rate: get("r2", "0.001").parse()?,
        averaged: get("averaged", "false").parse()?,
        leave_one_out: get("loo", "true").parse()?,
        budget: train_budget,
        stage1_features,
        validation,
        seed: get("seed", "0").parse()?,
        ..defaults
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
            "  {code}: stage1 {:?} extra {:?} stage2 {:?} chosen {:?}",
            s.weights.stage1, s.weights.stage1_extra, s.weights.stage2, s.stage1_setting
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
    let only_sop = get("methods", "all") == "sop";
    let methods: Vec<_> = methods
        .into_iter()
        .filter(|m| !only_sop || m.0.starts_with("sop"))
        .collect();
    println!("| method | stop score | zone score | seconds | per station stop/zone |");
    println!("| --- | --- | --- | --- | --- |");
    let router = Router::new(&model, &solver);
    for (name, zones, stops) in methods {
        let t = Instant::now();
        let scores: Vec<(String, f64, f64)> = test_set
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
                    r.instance.station.code.clone(),
                    route_score(r.driven(), &plan.order, t),
                    zone_score(r.driven(), &plan.order, &names, t),
                ))
            })
            .collect::<Result<_, LearnError>>()?;
        let n = scores.len() as f64;
        let stop: f64 = scores.iter().map(|s| s.1).sum::<f64>() / n;
        let zone: f64 = scores.iter().map(|s| s.2).sum::<f64>() / n;
        let per_station: Vec<String> = stations
            .iter()
            .map(|code| {
                let own: Vec<_> = scores.iter().filter(|s| &s.0 == code).collect();
                let mean = |f: fn(&(String, f64, f64)) -> f64| {
                    own.iter().map(|s| f(s)).sum::<f64>() / own.len().max(1) as f64
                };
                format!("{code} {:.4}/{:.4}", mean(|s| s.1), mean(|s| s.2))
            })
            .collect();
        println!(
            "| {name} | {stop:.4} | {zone:.4} | {:.1} | {} |",
            t.elapsed().as_secs_f64(),
            per_station.join(", ")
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
