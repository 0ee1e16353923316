//! `routelore route`: the challenge's model-apply step. Every route of `new_route_data`
//! gets a valid proposal in `proposed_sequences.json`, routed on all cores.

use super::learning::{parse_lateness_weight, progress_bar, solve_budget};
use rayon::prelude::*;
use routelore::data::{load_instances_from_files, write_proposed_sequences_file, Sequences};
use routelore::domain::RouteInstance;
use routelore::learn::{MethodSpec, Model, RouteOptions, Router, WindowMode};
use routelore::tsp::DefaultSolver;
use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct RouteArgs {
    /// A model written by `routelore train`.
    #[arg(long)]
    model: PathBuf,
    /// new_route_data.json (the challenge's format, plain or .gz).
    #[arg(long)]
    route_data: PathBuf,
    /// new_travel_times.json; without it, the engine's times (`--osrm-url`) or
    /// great-circle times at the model's speed.
    #[arg(long)]
    travel_times: Option<PathBuf>,
    /// new_package_data.json: a stop's service time is the sum of its packages' planned
    /// service times, its window the intersection of theirs (an empty one is reported and
    /// dropped); the departure is the route's date and departure_time_utc.
    #[arg(long)]
    package_data: Option<PathBuf>,
    /// `soft`: lateness weighed against the learned costs (zone order and stop order);
    /// `strict`: lateness first, then the learned costs; `ignore`: order as if there were
    /// none. Late stops are warned about (docs/time-windows.md).
    #[arg(long, default_value = "soft")]
    time_windows: WindowMode,
    /// Under `--time-windows soft`: seconds of travel a second of lateness costs (as the
    /// API's `options.lateness_weight`; default: the weight the model chose for the
    /// station, else 1).
    #[arg(long, value_parser = parse_lateness_weight)]
    lateness_weight: Option<f64>,
    /// Where to write proposed_sequences.json.
    #[arg(long)]
    out: PathBuf,
    /// `<stage1>/<weights>` (stage1: distance, markov, markov_distance, sop; weights: mild,
    /// paper, sop) or `travel_time`; the router's default (`sop/sop`) if unset.
    #[arg(long)]
    method: Option<MethodSpec>,
    /// TSP iterations per call (deterministic; default: the router's, 1,000).
    #[arg(long)]
    iterations: Option<u64>,
    /// Millisecond cap per TSP call (two calls per route).
    #[arg(long)]
    budget_ms: Option<u64>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// `--osrm-url` and its settings: routes without travel times get the engine's.
    #[cfg(feature = "service")]
    #[command(flatten)]
    osrm: super::osrm_args::OsrmArgs,
}

pub fn run(args: RouteArgs) -> Result<(), Box<dyn Error>> {
    let model = Model::from_reader(std::io::BufReader::new(
        std::fs::File::open(&args.model).map_err(|e| format!("{}: {e}", args.model.display()))?,
    ))
    .map_err(|e| format!("{}: {e}", args.model.display()))?;
    #[cfg_attr(not(feature = "service"), allow(unused_mut))]
    let mut loaded = load_instances_from_files(
        &args.route_data,
        args.travel_times.as_deref(),
        args.package_data.as_deref(),
    )?;
    for issue in &loaded.issues {
        eprintln!("warning: {issue}");
    }
    #[cfg(feature = "service")]
    super::road_times::fill(&args.osrm, &mut loaded.instances, model.params().speed_mps)?;
    let mut options = RouteOptions {
        budget: solve_budget(args.iterations, args.budget_ms),
        seed: args.seed,
        time_windows: args.time_windows,
        lateness_weight: args.lateness_weight,
        ..RouteOptions::default()
    };
    if let Some(method) = &args.method {
        options.zones = method.zones.clone();
        options.stops = method.stops.clone();
    }
    let started = Instant::now();
    let solver = DefaultSolver::default();
    let router = Router::new(&model, &solver);
    let bar = progress_bar(loaded.instances.len() as u64, "routes");
    let routed: Vec<(String, Vec<String>, Vec<String>)> = loaded
        .instances
        .par_iter()
        .map(|instance| {
            let result = propose(&router, instance, &options);
            bar.inc(1);
            result
        })
        .collect();
    bar.finish_and_clear();
    let mut sequences = Sequences::new();
    for (route, stops, warnings) in routed {
        for warning in warnings {
            eprintln!("warning: route {route}: {warning}");
        }
        sequences.insert(route, stops);
    }
    write_proposed_sequences_file(&args.out, &sequences)?;
    eprintln!(
        "{} route(s) routed in {:.1} s, written to {}",
        sequences.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    Ok(())
}

/// The stop ids in proposed order and the warnings. A route the router fails on keeps its
/// input order (still a valid proposal) with a warning saying why.
fn propose(
    router: &Router<'_>,
    instance: &RouteInstance,
    options: &RouteOptions,
) -> (String, Vec<String>, Vec<String>) {
    let (order, warnings) = match router.route(instance, options, None) {
        Ok(plan) => (
            plan.order,
            plan.warnings.iter().map(ToString::to_string).collect(),
        ),
        Err(err) => (
            (0..instance.len()).collect(),
            vec![format!("routing failed ({err}); proposing the input order")],
        ),
    };
    (
        instance.route_id().to_owned(),
        instance.ids_in_order(&order),
        warnings,
    )
}
