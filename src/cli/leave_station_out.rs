//! `routelore evaluate --split leave-station-out[:F]`: the protocol closest to a new
//! deployment. For each station in turn, the model is trained on the other stations only;
//! the held-out station brings its own counts and reference routes from the first F of
//! its routes (chronological, default 0.8) and routes its last routes with the weights
//! pooled over the others ([`Model::pooled_station`]). Beside it, in the same run, the
//! same station trained on its own first F (the chronological protocol), so the two
//! columns compare as a ratio. Two more columns route the same test routes as a station
//! with no history at all: with the pooled weights on the features that need none
//! (distances, zone ids; what the router does for a station its model has not seen), and
//! by zone distance alone (what the router does when its model trained no station).

use super::default_method::{held_out, score_default, score_method};
use super::learning::{load_split, progress_bar, train_stations, training_calls, TrainFlags};
use routelore::domain::HistoricalRoute;
use routelore::learn::stage1::EXTRA_FEATURE_NAMES;
use routelore::learn::{
    routes_by_station, split_routes, HeldOutRoute, RouteOptions, SolveBudget, SplitSpec, ZoneMethod,
};
use serde_json::{json, Map, Value};
use std::error::Error;
use std::path::Path;
use std::time::Instant;

/// One held-out station's result.
struct Row {
    code: String,
    /// Scored on estimated travel times (`--estimate-missing-times`).
    estimated: bool,
    routes: usize,
    pooled: (f64, f64),
    own: (f64, f64),
    /// No history: pooled weights on distances and zone ids, then zone distance alone.
    unseen: (f64, f64),
    by_distance: (f64, f64),
}

pub fn run(
    data: &super::learning::DataArgs,
    train: &TrainFlags,
    fraction: f64,
    budget: SolveBudget,
    estimate_missing_times: bool,
    json_path: Option<&Path>,
) -> Result<(), Box<dyn Error>> {
    let started = Instant::now();
    let all = load_split(data, None)?.train;
    let stations: Vec<String> = routes_by_station(&all)
        .into_keys()
        .map(str::to_owned)
        .collect();
    if stations.len() < 2 {
        return Err("leave-station-out needs routes of at least two stations".into());
    }
    let params = train.params()?;
    let options = train.options();
    let mut rows = Vec::new();
    for code in &stations {
        let (own_routes, others): (Vec<HistoricalRoute>, Vec<HistoricalRoute>) = all
            .iter()
            .cloned()
            .partition(|r| r.instance().station().code() == code);
        let split = split_routes(
            own_routes,
            &SplitSpec::Chronological {
                train_fraction: fraction,
            },
        );
        let held = held_out(
            &split.test,
            estimate_missing_times.then_some(params.speed_mps),
        );
        if held.is_empty() {
            eprintln!(
                "{code}: no test route with travel times; skipped (see --estimate-missing-times)"
            );
            continue;
        }
        // A station's test routes all have travel times or none do in the shared data; a
        // station with both kinds is reported as estimated.
        let estimated = held.iter().any(HeldOutRoute::estimated);
        let calls = training_calls(&others, &options) + training_calls(&split.train, &options);
        let bar = progress_bar(calls, &format!("{code}: training TSP calls"));
        let mut pooled = train_stations(&others, params, &options, &bar)?;
        let own = train_stations(&split.train, params, &options, &bar)?;
        bar.finish_and_clear();
        let unseen = score_default(&pooled, &held, budget)?;
        // The router's answer for an unseen station when its model has no pooled weights:
        // stage 1 by zone distance, stage 2 the fallback weights.
        let distance = RouteOptions {
            budget,
            zones: ZoneMethod::Distance,
            ..RouteOptions::default()
        };
        let by_distance = score_method(&pooled, &held, &distance)?;
        let history: Vec<&HistoricalRoute> = split.train.iter().collect();
        pooled.add_pooled_station(code.clone(), &history);
        let p = score_default(&pooled, &held, budget)?;
        let o = score_default(&own, &held, budget)?;
        eprintln!(
            "{code}: pooled {:.4} / own {:.4} stop score ({} routes)",
            p.stop_score, o.stop_score, p.routes
        );
        println!(
            "- {code}: pooled stage-1 weights (w_d, w_p, {}): {}",
            EXTRA_FEATURE_NAMES.join(", "),
            pooled
                .fallback()
                .stage1_all()
                .map(|w| format!("{w:.4}"))
                .join(", ")
        );
        rows.push(Row {
            code: code.clone(),
            estimated,
            routes: p.routes,
            pooled: (p.stop_score, p.zone_score),
            own: (o.stop_score, o.zone_score),
            unseen: (unseen.stop_score, unseen.zone_score),
            by_distance: (by_distance.stop_score, by_distance.zone_score),
        });
    }
    print_rows(&rows, fraction);
    println!(
        "\nTotal {:.1} s (each station: the others' training, its own, both scored).",
        started.elapsed().as_secs_f64()
    );
    if let Some(path) = json_path {
        let doc = Value::Object(
            rows.iter()
                .map(|r| {
                    (
                        r.code.clone(),
                        json!({"routes": r.routes, "estimated_times": r.estimated, "pooled_stop": r.pooled.0, "pooled_zone": r.pooled.1,
                               "own_stop": r.own.0, "own_zone": r.own.1,
                               "no_history_stop": r.unseen.0, "no_history_zone": r.unseen.1,
                               "by_distance_stop": r.by_distance.0, "by_distance_zone": r.by_distance.1}),
                    )
                })
                .collect::<Map<String, Value>>(),
        );
        std::fs::write(path, serde_json::to_string_pretty(&doc)?)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

fn print_rows(rows: &[Row], fraction: f64) {
    println!("\n### leave-station-out (held-out station: counts and references from its first {fraction}, scored on the rest)\n");
    println!("| held-out station | test routes | stop, pooled weights | stop, own weights | zone, pooled | zone, own | stop, no history: pooled | stop, no history: by distance | zone, no history: pooled / by distance |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for r in rows {
        println!(
            "| {}{} | {} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} / {:.4} |",
            r.code,
            if r.estimated {
                " (estimated times)"
            } else {
                ""
            },
            r.routes,
            r.pooled.0,
            r.own.0,
            r.pooled.1,
            r.own.1,
            r.unseen.0,
            r.by_distance.0,
            r.unseen.1,
            r.by_distance.1
        );
    }
    for (name, estimated) in [("all", false), ("all, estimated times", true)] {
        let group: Vec<&Row> = rows.iter().filter(|r| r.estimated == estimated).collect();
        if !group.is_empty() {
            print_total(name, &group);
        }
    }
}

/// The route-weighted means of a group of rows, as one table row.
fn print_total(name: &str, rows: &[&Row]) {
    let n: usize = rows.iter().map(|r| r.routes).sum();
    let weighted = |f: fn(&Row) -> f64| {
        rows.iter().map(|r| f(r) * r.routes as f64).sum::<f64>() / n.max(1) as f64
    };
    println!(
        "| {name} | {n} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} / {:.4} |",
        weighted(|r| r.pooled.0),
        weighted(|r| r.own.0),
        weighted(|r| r.pooled.1),
        weighted(|r| r.own.1),
        weighted(|r| r.unseen.0),
        weighted(|r| r.by_distance.0),
        weighted(|r| r.unseen.1),
        weighted(|r| r.by_distance.1)
    );
}
