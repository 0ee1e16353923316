//! `routelore evaluate`: the paper's tables on a held-out split. Trains what each method
//! needs on the training part (counts and stage-1 weights for each training-label set,
//! both stages with all labels), routes the test part with every method on all cores and
//! scores it with the challenge score.

use super::default_method::{default_scores, held_out, validation_choice, DefaultOnly};
use super::learning::{
    load_split, progress_bar, solve_budget, train_stations, training_calls, DataArgs, TrainFlags,
};
use rayon::prelude::*;
use routelore::domain::{HistoricalRoute, ZoneId};
use routelore::learn::protocol::{stop_method, zone_method, STAGE1_METHODS, WEIGHT_ROWS};
use routelore::learn::{
    HeldOutRoute, LearnError, Model, RouteOptions, Router, SolveBudget, SplitSpec, StopMethod,
    TrainingLabels, ZoneDirection, ZoneMethod,
};
use routelore::tsp::DefaultSolver;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

/// The diagnostic column: stage 2 with the driven zone order.
const GIVEN: &str = "true_zone_order";

#[derive(clap::Args)]
pub struct EvaluateArgs {
    #[command(flatten)]
    data: DataArgs,
    /// `chronological:F`, `random:F:SEED`, or `leave-station-out[:F]` (each station held
    /// out in turn: the others' pooled weights, its own counts and references from its
    /// first F, default 0.8, scored on the rest).
    #[arg(long, default_value = "chronological:0.8")]
    split: EvaluateSplit,
    #[command(flatten)]
    train: TrainFlags,
    /// TSP iterations per routing call on the test part (default: the router's, 1,000).
    #[arg(long)]
    iterations: Option<u64>,
    /// Millisecond cap per routing call on the test part.
    #[arg(long)]
    budget_ms: Option<u64>,
    /// Which way round stage 2 follows stage 1's zone tour: `as_predicted` (the paper),
    /// `lower_objective` (solve both directions, keep the lower stage-2 objective) or
    /// `lower_travel_time` (keep the shorter). The true-zone-order column always follows
    /// the driven direction.
    #[arg(long, default_value = "as_predicted", value_parser = parse_direction)]
    direction: ZoneDirection,
    /// Also write the means as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Only the default method (`sop/sop`, trained on all labels) and the driven zone order
    /// through it: a third of the training, for comparing training options.
    #[arg(long)]
    default_only: bool,
    /// With `--default-only` or `--split leave-station-out`: also score the test routes that
    /// have no travel times, on great-circle times at the model's speed (the estimate routing
    /// plans them with). Their stations are reported apart, marked `(estimated times)`, and
    /// left out of `all`: such scores compare methods on stations whose data holds drivers'
    /// orders alone, and are not comparable with scores on real travel times.
    #[arg(long)]
    estimate_missing_times: bool,
    /// With `--default-only`: also write the default's plan of every scored test route
    /// here, as `proposed_sequences.json` (what `routelore score --proposed` reads), to
    /// look at or re-score the plans the figures come from.
    #[arg(long)]
    plans: Option<PathBuf>,
    /// With `--default-only`: train once per value D (comma-separated days), each station
    /// on its last D days of training routes only, and score the same test routes: how
    /// much history a station needs. Each D is at least 1: a new station's line is
    /// `--split leave-station-out` (the other stations' pooled weights). Ends with a table of
    /// the stop score against D (`--json` writes it).
    #[arg(long, value_delimiter = ',', requires = "default_only")]
    history_days: Option<Vec<u32>>,
}

/// Every score of one test route.
struct RouteResult {
    station: String,
    /// `"<labels>/<stage1>"` -> zone score of stage 1's zone order.
    zone: BTreeMap<String, f64>,
    /// `"travel_time"` or `"<stage1>/<weights>"` -> stop score.
    stop: BTreeMap<String, f64>,
    default_stop: f64,
    default_zone: f64,
    default_seconds: f64,
    seconds: f64,
}

/// The protocols of `--split`: a train/test split of every station, or each station held
/// out in turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EvaluateSplit {
    Split(SplitSpec),
    LeaveStationOut { train_fraction: f64 },
}

impl std::str::FromStr for EvaluateSplit {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let Some(rest) = text.trim().strip_prefix("leave-station-out") else {
            return text
                .parse()
                .map(EvaluateSplit::Split)
                .map_err(|e: routelore::learn::split::SplitError| e.to_string());
        };
        let train_fraction = match rest.strip_prefix(':') {
            None if rest.is_empty() => 0.8,
            Some(f) => f
                .parse::<f64>()
                .ok()
                .filter(|f| *f > 0.0 && *f < 1.0)
                .ok_or_else(|| {
                    format!("split `{text}`: the fraction must be a number in (0, 1)")
                })?,
            None => return Err(format!("split `{text}`: expected `leave-station-out[:F]`")),
        };
        Ok(EvaluateSplit::LeaveStationOut { train_fraction })
    }
}

impl std::fmt::Display for EvaluateSplit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EvaluateSplit::Split(spec) => spec.fmt(f),
            EvaluateSplit::LeaveStationOut { train_fraction } => {
                write!(f, "leave-station-out:{train_fraction}")
            }
        }
    }
}

pub fn run(args: EvaluateArgs) -> Result<(), Box<dyn Error>> {
    let started = Instant::now();
    // Refused before any data is read, as `train` refuses them.
    let params = args.train.params()?;
    let one_split = matches!(args.split, EvaluateSplit::Split(_));
    if args.plans.is_some() && !(args.default_only && one_split) {
        return Err("--plans needs --default-only and a train/test split (one plan per test route: the default's)".into());
    }
    let spec = match args.split {
        EvaluateSplit::Split(spec) => spec,
        EvaluateSplit::LeaveStationOut { train_fraction } => {
            let budget = solve_budget(args.iterations, args.budget_ms);
            return super::leave_station_out::run(
                &args.data,
                &args.train,
                train_fraction,
                budget,
                args.estimate_missing_times,
                args.json.as_deref(),
            );
        }
    };
    if args.estimate_missing_times && !args.default_only {
        return Err("--estimate-missing-times needs --default-only or --split leave-station-out (the full tables mix no estimated routes)".into());
    }
    let split = load_split(&args.data, Some(&spec))?;
    let estimate_speed = args.estimate_missing_times.then_some(params.speed_mps);
    let held = held_out(&split.test, estimate_speed);
    let estimated = held.iter().filter(|h| h.estimated()).count();
    eprintln!(
        "split {}: {} training route(s), {} test route(s), {} with travel times and {estimated} on estimated times (scored); loaded in {:.1} s",
        args.split,
        split.train.len(),
        split.test.len(),
        held.len() - estimated,
        started.elapsed().as_secs_f64()
    );
    if let Some(days) = &args.history_days {
        if days.contains(&0) {
            return Err("--history-days: each value is at least 1 day (a station with no history is what `--split leave-station-out` measures)".into());
        }
        let run = DefaultOnly {
            train: &args.train,
            split: args.split.to_string(),
            budget: solve_budget(args.iterations, args.budget_ms),
            direction: args.direction,
            json: None,
            plans: None,
        };
        let mut curve = Vec::new();
        for &d in days {
            let train = super::history_days::last_days(&split.train, d);
            println!(
                "\n### The last {d} days of history: {} training routes\n",
                train.len()
            );
            let means = run.run(&train, &held, started)?;
            curve.push(json!({"days": d, "training_routes": train.len(), "means": means}));
        }
        print_history_curve(&curve);
        if let Some(path) = &args.json {
            let doc = json!({"split": args.split.to_string(), "history_days": curve});
            std::fs::write(path, serde_json::to_string_pretty(&doc)?)
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
        return Ok(());
    }
    if args.default_only {
        let run = DefaultOnly {
            train: &args.train,
            split: args.split.to_string(),
            budget: solve_budget(args.iterations, args.budget_ms),
            direction: args.direction,
            json: args.json.as_deref(),
            plans: args.plans.as_deref(),
        };
        run.run(&split.train, &held, started)?;
        return Ok(());
    }
    let train_started = Instant::now();
    let models = train_models(&split.train, &args.train)?;
    let train_seconds = train_started.elapsed().as_secs_f64();
    eprintln!("trained {} model(s) in {train_seconds:.1} s", models.len());
    let budget = solve_budget(args.iterations, args.budget_ms);
    let route_started = Instant::now();
    let bar = progress_bar(held.len() as u64, "test routes");
    let results: Vec<RouteResult> = held
        .par_iter()
        .map(|h| {
            let result = evaluate_route(&models, h, budget, args.direction);
            bar.inc(1);
            result
        })
        .collect::<Result<_, _>>()?;
    bar.finish_and_clear();
    let route_seconds = route_started.elapsed().as_secs_f64();
    let all: Vec<&RouteResult> = results.iter().collect();
    print_tables("all stations", &all);
    let mut per_station: BTreeMap<&str, Vec<&RouteResult>> = BTreeMap::new();
    for r in &results {
        per_station.entry(r.station.as_str()).or_default().push(r);
    }
    for (code, rs) in &per_station {
        print_tables(code, rs);
    }
    print_weights(&models);
    println!(
        "\nTraining {train_seconds:.1} s; routing and scoring {route_seconds:.1} s wall ({} threads); total {:.1} s.",
        rayon::current_num_threads(),
        started.elapsed().as_secs_f64()
    );
    if let Some(path) = &args.json {
        let mut doc = summary_json(&all);
        doc["per_station"] = Value::Object(
            per_station
                .iter()
                .map(|(code, rs)| (code.to_string(), summary_json(rs)))
                .collect::<Map<String, Value>>(),
        );
        doc["weights"] = weights_json(&models);
        doc["train_seconds"] = json!(train_seconds);
        doc["split"] = json!(args.split.to_string());
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

/// The stop score against the days of history, one row per D, a column per group.
fn print_history_curve(curve: &[Value]) {
    let Some(groups) = curve.first().and_then(|c| c["means"].as_object()) else {
        return;
    };
    let names: Vec<&String> = groups.keys().collect();
    let head: Vec<String> = names.iter().map(|n| format!("stop {n}")).collect();
    println!("\n### Stop score against days of history\n");
    println!("| days | training routes | {} |", head.join(" | "));
    println!("| ---: | ---: |{}", " ---: |".repeat(names.len()));
    for c in curve {
        let cells: Vec<String> = names
            .iter()
            .map(|n| match c["means"][n.as_str()]["stop"].as_f64() {
                Some(v) => format!("{v:.4}"),
                None => "-".to_owned(),
            })
            .collect();
        println!(
            "| {} | {} | {} |",
            c["days"],
            c["training_routes"],
            cells.join(" | ")
        );
    }
}

/// One model per training-label set: all labels train both stages, the others stage 1
/// (their counts and stage-1 weights are all the zone-score table needs).
fn train_models(
    train: &[HistoricalRoute],
    flags: &TrainFlags,
) -> Result<Vec<(TrainingLabels, Model)>, Box<dyn Error>> {
    let jobs: Vec<(TrainingLabels, Vec<HistoricalRoute>, _)> = TrainingLabels::ALL
        .iter()
        .map(|&labels| {
            let routes: Vec<HistoricalRoute> = train
                .iter()
                .filter(|r| labels.admits(r.label()))
                .cloned()
                .collect();
            let mut options = flags.options();
            if labels != TrainingLabels::All {
                options.stage2_epochs = 0;
            }
            (labels, routes, options)
        })
        .collect();
    let calls = jobs
        .iter()
        .map(|(_, routes, options)| training_calls(routes, options))
        .sum();
    let bar = progress_bar(calls, "training TSP calls");
    let mut models = Vec::new();
    for (labels, routes, options) in jobs {
        if routes.is_empty() {
            return Err(format!("no training route has labels {}", labels.name()).into());
        }
        models.push((
            labels,
            train_stations(&routes, flags.params()?, &options, &bar)?,
        ));
    }
    bar.finish_and_clear();
    Ok(models)
}

fn evaluate_route(
    models: &[(TrainingLabels, Model)],
    held: &HeldOutRoute<'_>,
    budget: SolveBudget,
    direction: ZoneDirection,
) -> Result<RouteResult, LearnError> {
    let started = Instant::now();
    let solver = DefaultSolver::default();
    let instance = held.route.instance();
    let base = RouteOptions {
        budget,
        direction,
        ..RouteOptions::default()
    };
    let mut zone = BTreeMap::new();
    let mut zone_orders: Vec<(&str, Vec<ZoneId>)> = Vec::new();
    for (labels, model) in models {
        let router = Router::new(model, &solver);
        for name in STAGE1_METHODS {
            let options = RouteOptions {
                zones: zone_method(name).unwrap_or(ZoneMethod::Distance),
                ..base.clone()
            };
            let (order, _) = router.zone_order(instance, &options, None)?;
            zone.insert(format!("{}/{name}", labels.name()), held.zone_score(&order));
            if *labels == TrainingLabels::All {
                zone_orders.push((name, order));
            }
        }
    }
    zone_orders.push((GIVEN, held.driven_zones().to_vec()));
    let model = models
        .iter()
        .find(|(labels, _)| *labels == TrainingLabels::All)
        .map(|(_, m)| m)
        .ok_or(LearnError::NoRoutes)?;
    let router = Router::new(model, &solver);
    let mut stop = BTreeMap::new();
    let mut stop_score = |key: String, zones: ZoneMethod, stops: StopMethod| {
        // The driven zone order is the truth: it is not turned round.
        let direction = if key.starts_with(GIVEN) {
            ZoneDirection::AsPredicted
        } else {
            base.direction
        };
        let options = RouteOptions {
            zones,
            stops,
            direction,
            ..base.clone()
        };
        let plan = router.route(instance, &options, None)?;
        stop.insert(key, held.stop_score(&plan.order));
        Ok::<(), LearnError>(())
    };
    stop_score(
        "travel_time".into(),
        ZoneMethod::Distance,
        StopMethod::TravelTime,
    )?;
    for (name, order) in &zone_orders {
        for w in WEIGHT_ROWS {
            let stops = stop_method(w).unwrap_or(StopMethod::Sop);
            stop_score(
                format!("{name}/{w}"),
                ZoneMethod::Given(order.clone()),
                stops,
            )?;
        }
    }
    let default = default_scores(&router, held, &base)?;
    Ok(RouteResult {
        station: instance.station().code().to_owned(),
        zone,
        stop,
        default_stop: default.stop,
        default_zone: default.zone,
        default_seconds: default.seconds,
        seconds: started.elapsed().as_secs_f64(),
    })
}

fn mean(results: &[&RouteResult], value: impl Fn(&RouteResult) -> f64) -> f64 {
    results.iter().map(|r| value(r)).sum::<f64>() / results.len().max(1) as f64
}

fn mean_of(results: &[&RouteResult], key: &str, stop: bool) -> f64 {
    mean(results, |r| {
        let map = if stop { &r.stop } else { &r.zone };
        map.get(key).copied().unwrap_or(f64::NAN)
    })
}

fn print_tables(title: &str, results: &[&RouteResult]) {
    println!("\n### {title}: {} test route(s)\n", results.len());
    println!("Zone score of stage 1's zone order, by training labels:\n");
    println!("| training labels | {} |", STAGE1_METHODS.join(" | "));
    println!("| --- |{}", " --- |".repeat(STAGE1_METHODS.len()));
    for labels in TrainingLabels::ALL {
        let cells: Vec<String> = STAGE1_METHODS
            .iter()
            .map(|m| {
                format!(
                    "{:.4}",
                    mean_of(results, &format!("{}/{m}", labels.name()), false)
                )
            })
            .collect();
        println!("| {} | {} |", labels.name(), cells.join(" | "));
    }
    let columns: Vec<&str> = STAGE1_METHODS.iter().copied().chain([GIVEN]).collect();
    println!("\nStop score, stage-2 weights x stage-1 method (all labels):\n");
    println!("| weights | {} |", columns.join(" | "));
    println!("| --- |{}", " --- |".repeat(columns.len()));
    for w in WEIGHT_ROWS {
        let cells: Vec<String> = columns
            .iter()
            .map(|m| format!("{:.4}", mean_of(results, &format!("{m}/{w}"), true)))
            .collect();
        println!("| {} | {} |", weights_label(w), cells.join(" | "));
    }
    println!(
        "\n`travel_time` (no zones): {:.4}. Default method (sop/sop): stop {:.4}, zone {:.4}, {:.4} s per route; all methods {:.3} s per route.",
        mean_of(results, "travel_time", true),
        mean(results, |r| r.default_stop),
        mean(results, |r| r.default_zone),
        mean(results, |r| r.default_seconds),
        mean(results, |r| r.seconds),
    );
}

fn weights_label(row: &str) -> &'static str {
    match row {
        "mild" => "mild (2,1,1.5,2,1.5,2,2)",
        "paper" => "paper (2,1,2,4,2,4,6)",
        _ => "sop (learned)",
    }
}

fn print_weights(models: &[(TrainingLabels, Model)]) {
    println!("\nLearned weights:\n");
    println!("| labels | station | training routes | stage 1 (w_d, w_p) | stage 2 (w0, same, next, next2, prev, prev2, far) | validation chose |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (labels, model) in models {
        for (code, s) in model.stations() {
            let w = s.weights;
            let stage2: Vec<String> = w.stage2.iter().map(|v| format!("{v:.3}")).collect();
            let stage2 = if *labels == TrainingLabels::All {
                stage2.join(", ")
            } else {
                "(not trained)".into()
            };
            println!(
                "| {} | {code} | {} | {:.3}, {:.3} | {stage2} | {} |",
                labels.name(),
                s.routes,
                w.stage1[0],
                w.stage1[1],
                validation_choice(s, *labels == TrainingLabels::All)
            );
        }
    }
}

fn summary_json(results: &[&RouteResult]) -> Value {
    let keys = |stop: bool| -> Vec<String> {
        results
            .first()
            .map(|r| if stop { &r.stop } else { &r.zone })
            .map(|m| m.keys().cloned().collect())
            .unwrap_or_default()
    };
    let zone_all: Map<String, Value> = STAGE1_METHODS
        .iter()
        .map(|m| {
            (
                m.to_string(),
                json!(mean_of(results, &format!("all/{m}"), false)),
            )
        })
        .collect();
    let zone_by_labels: Map<String, Value> = keys(false)
        .into_iter()
        .map(|k| {
            let v = mean_of(results, &k, false);
            (k, json!(v))
        })
        .collect();
    let stop: Map<String, Value> = keys(true)
        .into_iter()
        .map(|k| {
            let v = mean_of(results, &k, true);
            (k, json!(v))
        })
        .collect();
    json!({
        "zone_score": zone_all,
        "zone_score_by_labels": zone_by_labels,
        "stop_score": stop,
        "default": {
            "zone_score": mean(results, |r| r.default_zone),
            "stop_score": mean(results, |r| r.default_stop),
        },
        "routes_scored": results.len(),
        "seconds_per_route": mean(results, |r| r.default_seconds),
    })
}

fn weights_json(models: &[(TrainingLabels, Model)]) -> Value {
    let mut out = Map::new();
    for (labels, model) in models {
        let stations: Map<String, Value> = model
            .stations()
            .iter()
            .map(|(code, s)| (code.clone(), json!(s.weights)))
            .collect();
        out.insert(labels.name().to_string(), Value::Object(stations));
    }
    Value::Object(out)
}

/// `--direction`'s values, named as in the model and API (snake case).
pub fn parse_direction(text: &str) -> Result<ZoneDirection, String> {
    serde_json::from_value(serde_json::Value::String(text.to_owned())).map_err(|_| {
        format!("`{text}`: expected as_predicted, lower_objective or lower_travel_time")
    })
}
