//! The router's default method on held-out routes: its scores (for `train`, `evaluate` and
//! `evaluate --split leave-station-out`) and `evaluate --default-only`, which trains only
//! what the default needs and prints its scores per station beside stage 2 with the driven
//! zone order.

use super::learning::{progress_bar, train_stations, training_calls, TrainFlags};
use rayon::prelude::*;
use routelore::data::{write_proposed_sequences_file, Sequences};
use routelore::domain::HistoricalRoute;
use routelore::learn::protocol::weight_row_name;
use routelore::learn::stage1::EXTRA_FEATURE_NAMES;
use routelore::learn::{
    HeldOutRoute, LearnError, Model, RouteOptions, Router, SolveBudget, StationModel,
    ZoneDirection, ZoneMethod,
};
use routelore::tsp::DefaultSolver;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::error::Error;
use std::path::Path;
use std::time::Instant;

/// One method's mean scores on held-out routes (for the default method, what `POST /route`
/// returns with the model).
pub struct HeldOutScore {
    pub routes: usize,
    pub stop_score: f64,
    pub zone_score: f64,
    pub seconds_per_route: f64,
}

/// The test routes that can be scored: those with travel times and, with `estimate_speed`
/// (`--estimate-missing-times`, the model's speed), the others on the routing estimate.
pub fn held_out(test: &[HistoricalRoute], estimate_speed: Option<f64>) -> Vec<HeldOutRoute<'_>> {
    test.iter()
        .filter_map(|r| match estimate_speed {
            Some(speed_mps) => HeldOutRoute::or_estimated(r, speed_mps),
            None => HeldOutRoute::new(r),
        })
        .collect()
}

/// Scores the router's default method on held-out routes.
pub fn score_default(
    model: &Model,
    held: &[HeldOutRoute],
    budget: SolveBudget,
) -> Result<HeldOutScore, LearnError> {
    let options = RouteOptions {
        budget,
        ..RouteOptions::default()
    };
    score_method(model, held, &options)
}

/// Scores the method of `options` on held-out routes; a route the router refuses is an
/// error, not a route left out of the mean.
pub fn score_method(
    model: &Model,
    held: &[HeldOutRoute],
    options: &RouteOptions,
) -> Result<HeldOutScore, LearnError> {
    let solver = DefaultSolver::default();
    let router = Router::new(model, &solver);
    let scores: Vec<Scored> = held
        .par_iter()
        .map(|h| route_scores(&router, h, options))
        .collect::<Result<_, _>>()?;
    let n = scores.len().max(1) as f64;
    Ok(HeldOutScore {
        routes: scores.len(),
        stop_score: scores.iter().map(|s| s.stop).sum::<f64>() / n,
        zone_score: scores.iter().map(|s| s.zone).sum::<f64>() / n,
        seconds_per_route: scores.iter().map(|s| s.seconds).sum::<f64>() / n,
    })
}

/// One route's scores under one method, beside the plan they score.
pub(super) struct Scored {
    pub stop: f64,
    pub zone: f64,
    /// Routing time.
    pub seconds: f64,
    /// The plan's node order (station first).
    pub order: Vec<usize>,
}

/// The default method's scores (with `base`'s budget, seed and direction) on one route.
pub(super) fn default_scores(
    router: &Router<'_>,
    held: &HeldOutRoute<'_>,
    base: &RouteOptions,
) -> Result<Scored, LearnError> {
    let default = RouteOptions::default();
    let options = RouteOptions {
        zones: default.zones,
        stops: default.stops,
        ..base.clone()
    };
    route_scores(router, held, &options)
}

/// The scores of the method of `options` on one route.
fn route_scores(
    router: &Router<'_>,
    held: &HeldOutRoute<'_>,
    options: &RouteOptions,
) -> Result<Scored, LearnError> {
    let started = Instant::now();
    let plan = router.route(held.route.instance(), options, None)?;
    let seconds = started.elapsed().as_secs_f64();
    Ok(Scored {
        stop: held.stop_score(&plan.order),
        zone: held.zone_score(&plan.zone_order),
        seconds,
        order: plan.order,
    })
}

/// `--default-only`: the default method per station, the learned stage-1 weights by name.
/// `evaluate --default-only`: what it needs of the command's arguments.
pub struct DefaultOnly<'a> {
    pub train: &'a TrainFlags,
    /// The split's name, for the JSON.
    pub split: String,
    pub budget: SolveBudget,
    pub direction: ZoneDirection,
    pub json: Option<&'a Path>,
    /// `--plans`: where to write the default's plans (`proposed_sequences.json`).
    pub plans: Option<&'a Path>,
}

/// One test route's scores under the default method.
struct Row {
    route_id: String,
    station: String,
    stop: f64,
    zone: f64,
    /// Stop score of stage 2 with the driven zone order.
    given: f64,
    seconds: f64,
    /// Scored on estimated travel times ([`HeldOutRoute::or_estimated`]).
    estimated: bool,
    /// The default's plan: node ids in order, the station's first.
    plan: Vec<String>,
}

impl DefaultOnly<'_> {
    /// Trains on `train`, plans and scores `held`, prints the tables; returns the means per
    /// group (`all` and each station: routes, stop, zone, true zone order, ms per route).
    pub fn run(
        &self,
        train: &[HistoricalRoute],
        held: &[HeldOutRoute],
        started: Instant,
    ) -> Result<Map<String, Value>, Box<dyn Error>> {
        let train_started = Instant::now();
        let options = self.train.options();
        let bar = progress_bar(training_calls(train, &options), "training TSP calls");
        let model = train_stations(train, self.train.params()?, &options, &bar)?;
        bar.finish_and_clear();
        let train_seconds = train_started.elapsed().as_secs_f64();
        let solver = DefaultSolver::default();
        let router = Router::new(&model, &solver);
        let base = RouteOptions {
            budget: self.budget,
            direction: self.direction,
            ..RouteOptions::default()
        };
        let rows: Vec<Row> = held
            .par_iter()
            .map(|h| {
                let scored = default_scores(&router, h, &base)?;
                let given = RouteOptions {
                    zones: ZoneMethod::Given(h.driven_zones().to_vec()),
                    direction: ZoneDirection::AsPredicted,
                    ..base.clone()
                };
                let plan = router.route(h.route.instance(), &given, None)?;
                Ok(Row {
                    route_id: h.route.instance().route_id().to_owned(),
                    station: h.route.instance().station().code().to_owned(),
                    stop: scored.stop,
                    zone: scored.zone,
                    given: h.stop_score(&plan.order),
                    seconds: scored.seconds,
                    estimated: h.estimated(),
                    plan: h.route.instance().ids_in_order(&scored.order),
                })
            })
            .collect::<Result<_, LearnError>>()?;
        if let Some(path) = self.plans {
            let plans: Sequences = rows
                .iter()
                .map(|r| (r.route_id.clone(), r.plan.clone()))
                .collect();
            write_proposed_sequences_file(path, &plans)?;
            eprintln!("{} plan(s) written to {}", plans.len(), path.display());
        }
        self.report(&model, &rows, train_seconds, started)
    }

    fn report(
        &self,
        model: &Model,
        rows: &[Row],
        train_seconds: f64,
        started: Instant,
    ) -> Result<Map<String, Value>, Box<dyn Error>> {
        let mut groups: BTreeMap<String, Vec<&Row>> = BTreeMap::new();
        for r in rows {
            let (all, station) = match r.estimated {
                false => ("all".to_owned(), r.station.clone()),
                true => (
                    "all, estimated times".to_owned(),
                    format!("{} (estimated times)", r.station),
                ),
            };
            groups.entry(all).or_default().push(r);
            groups.entry(station).or_default().push(r);
        }
        println!("| stations | routes | stop (default) | zone (default) | stop, true zone order | ms per route |");
        println!("| --- | --- | --- | --- | --- | --- |");
        let mut doc = Map::new();
        for (name, rows) in &groups {
            let n = rows.len().max(1) as f64;
            let mean = |f: fn(&Row) -> f64| rows.iter().map(|r| f(r)).sum::<f64>() / n;
            let (stop, zone, given, ms) = (
                mean(|r| r.stop),
                mean(|r| r.zone),
                mean(|r| r.given),
                1e3 * mean(|r| r.seconds),
            );
            println!(
                "| {name} | {} | {stop:.4} | {zone:.4} | {given:.4} | {ms:.1} |",
                rows.len()
            );
            doc.insert(
            name.clone(),
            json!({"routes": rows.len(), "stop": stop, "zone": zone, "true_zone_order": given, "ms_per_route": ms}),
        );
        }
        println!(
            "\nStage-1 weights (w_d, w_p, {}):",
            EXTRA_FEATURE_NAMES.join(", ")
        );
        for (code, s) in model.stations() {
            let w: Vec<String> = s
                .weights
                .stage1_all()
                .iter()
                .map(|v| format!("{v:.4}"))
                .collect();
            println!(
                "- {code}: {} ({})",
                w.join(", "),
                validation_choice(s, true)
            );
        }
        println!(
            "\nTraining {train_seconds:.1} s; total {:.1} s.",
            started.elapsed().as_secs_f64()
        );
        let means = doc.clone();
        if let Some(path) = self.json {
            let mut doc = Value::Object(doc);
            doc["train_seconds"] = json!(train_seconds);
            doc["split"] = json!(self.split);
            // Per route, so that two runs can be compared route by route.
            doc["per_route"] = rows
                .iter()
                .map(|r| json!({"route_id": r.route_id, "station": r.station, "stop": r.stop, "zone": r.zone, "true_zone_order": r.given, "estimated_times": r.estimated}))
                .collect();
            std::fs::write(path, serde_json::to_string_pretty(&doc)?)
                .map_err(|e| format!("{}: {e}", path.display()))?;
        }
        Ok(means)
    }
}

/// What validation chose for a station, e.g. `stage 1 rate 0.001 x 3; stage 2 paper kept`.
pub(super) fn validation_choice(station: &StationModel, with_stage2: bool) -> String {
    let Some(s1) = station.stage1_setting else {
        return "(no validation)".into();
    };
    let mut text = format!("stage 1 rate {} x {}", s1.rate, s1.epochs);
    if let Some(alpha) = s1.alpha {
        text += &format!(", alpha {alpha}");
    }
    if let (true, Some(s2)) = (with_stage2, station.stage2_setting) {
        let start = weight_row_name(&s2.start).unwrap_or("custom");
        if s2.rate > 0.0 {
            text += &format!("; stage 2 {start} + perceptron rate {}", s2.rate);
        } else {
            text += &format!("; stage 2 {start} kept");
        }
    }
    text
}
