//! `routelore windows-bench`: time windows on the real routes that have package data. Trains
//! the default model on a split's training part, then routes every route with windows
//! twice on one thread, ignoring the windows and keeping them (`soft`), and reports for the
//! driven order and both plans how many windows are kept, how late the rest are, the solve
//! times, and the stop score of both plans on the split's test routes.

use super::learning::{progress_bar, solve_budget, train_stations, training_calls, TrainFlags};
use routelore::data::{load_dataset, LoadOptions};
use routelore::domain::HistoricalRoute;
use routelore::learn::{
    split_routes, HeldOutRoute, Model, RouteOptions, RouteTiming, Router, SplitSpec, TravelTimes,
    WindowMode,
};
use routelore::tsp::{DefaultSolver, Schedule};
use std::collections::BTreeSet;
use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct WindowsBenchArgs {
    /// A challenge data directory with route_data, travel_times and package_data.
    #[arg(long)]
    data: PathBuf,
    /// `chronological:F` or `random:F:SEED`: the model trains on the first part; the stop
    /// scores are of the test part's routes with windows.
    #[arg(long, default_value = "chronological:0.8")]
    split: SplitSpec,
    #[command(flatten)]
    train: TrainFlags,
    /// TSP iterations per routing call (default: the router's, 1,000).
    #[arg(long)]
    iterations: Option<u64>,
}

/// One plan's windows: kept, late stops, routes with a late stop, lateness.
#[derive(Default)]
struct Tally {
    met: usize,
    late: usize,
    late_routes: usize,
    late_s: f64,
}

impl Tally {
    fn add(&mut self, route: &HistoricalRoute, schedule: &Schedule) {
        let windowed: BTreeSet<usize> = (1..route.instance().len())
            .filter(|&v| route.instance().nodes()[v].time_window().is_some())
            .collect();
        let late = schedule
            .visits
            .iter()
            .filter(|v| windowed.contains(&v.node) && v.late_s > 0.0)
            .count();
        self.met += windowed.len() - late;
        self.late += late;
        self.late_routes += usize::from(late > 0);
        self.late_s += schedule.total_late_s;
    }
}

pub fn run(args: WindowsBenchArgs) -> Result<(), Box<dyn Error>> {
    let params = args.train.params()?;
    let dataset = load_dataset(&args.data, &LoadOptions::all())?;
    let split = split_routes(dataset.routes, &args.split);
    let test_ids: BTreeSet<String> = split
        .test
        .iter()
        .map(|r| r.instance().route_id().to_owned())
        .collect();
    let options = args.train.options();
    let bar = progress_bar(training_calls(&split.train, &options), "TSP calls");
    let trained = Instant::now();
    let model = train_stations(&split.train, params, &options, &bar)?;
    bar.finish_and_clear();
    let train_s = trained.elapsed().as_secs_f64();
    let timed: Vec<&HistoricalRoute> = split
        .train
        .iter()
        .chain(&split.test)
        .filter(|r| r.instance().travel().is_some())
        .filter(|r| {
            r.instance()
                .stops()
                .iter()
                .any(|s| s.time_window().is_some())
        })
        .filter(|r| r.instance().departure_unix().is_some())
        .collect();
    let budget = solve_budget(args.iterations, None);
    let report = measure(&model, &timed, &test_ids, budget)?;
    print!(
        "windows-bench: `{}`, split {}, seed {}, model trained in {train_s:.1} s\n\n{report}",
        args.data.display(),
        args.split,
        args.train.seed
    );
    Ok(())
}

fn measure(
    model: &Model,
    routes: &[&HistoricalRoute],
    test_ids: &BTreeSet<String>,
    budget: routelore::learn::SolveBudget,
) -> Result<String, Box<dyn Error>> {
    let solver = DefaultSolver::default();
    let router = Router::new(model, &solver);
    let (mut driven, mut ignore, mut soft) = (Tally::default(), Tally::default(), Tally::default());
    let (mut ms_ignore, mut ms_soft) = (Vec::new(), Vec::new());
    let (mut score_ignore, mut score_soft) = (Vec::new(), Vec::new());
    let mut windows = 0;
    for route in routes {
        let instance = route.instance();
        let timing = RouteTiming::new(
            instance,
            &TravelTimes::new(instance, model.params.speed_mps),
        )?;
        driven.add(route, &timing.windows.schedule(route.driven()));
        windows += instance
            .stops()
            .iter()
            .filter(|s| s.time_window().is_some())
            .count();
        let mut plans = Vec::new();
        for (mode, tally, ms) in [
            (WindowMode::Ignore, &mut ignore, &mut ms_ignore),
            (WindowMode::Soft, &mut soft, &mut ms_soft),
        ] {
            let options = RouteOptions {
                budget,
                time_windows: mode,
                ..RouteOptions::default()
            };
            let started = Instant::now();
            let plan = router.route(instance, &options, None)?;
            ms.push(started.elapsed().as_secs_f64() * 1e3);
            tally.add(route, &plan.schedule);
            plans.push(plan.order);
        }
        if test_ids.contains(instance.route_id()) {
            if let Some(held) = HeldOutRoute::new(route) {
                score_ignore.push(held.stop_score(&plans[0]));
                score_soft.push(held.stop_score(&plans[1]));
            }
        }
    }
    let mut out = format!(
        "{} routes with windows, {windows} stops with a window; {} of them test routes\n\n",
        routes.len(),
        score_ignore.len()
    );
    out.push_str(
        "| order | windows met | late stops | routes with a late stop | total lateness h |\n",
    );
    out.push_str("| --- | ---: | ---: | ---: | ---: |\n");
    for (name, t) in [
        ("driven", &driven),
        ("default, `ignore`", &ignore),
        ("default, `soft`", &soft),
    ] {
        let _ = writeln!(
            out,
            "| {name} | {} ({:.1}%) | {} | {} | {:.2} |",
            t.met,
            100.0 * t.met as f64 / windows.max(1) as f64,
            t.late,
            t.late_routes,
            t.late_s / 3600.0
        );
    }
    let (mi, pi) = (
        percentile(&mut ms_ignore, 0.5),
        percentile(&mut ms_ignore, 0.99),
    );
    let (ms, ps) = (
        percentile(&mut ms_soft, 0.5),
        percentile(&mut ms_soft, 0.99),
    );
    let _ = writeln!(
        out,
        "\nsolve ms, one thread: `ignore` median {mi:.1} / p99 {pi:.1}; `soft` median {ms:.1} / p99 {ps:.1}; ratio {:.2} / {:.2}",
        ms / mi.max(1e-9),
        ps / pi.max(1e-9)
    );
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    let _ = writeln!(
        out,
        "stop score on the {} test routes with windows: `ignore` {:.4}, `soft` {:.4}",
        score_ignore.len(),
        mean(&score_ignore),
        mean(&score_soft)
    );
    Ok(out)
}

/// The q-quantile (nearest rank) of `xs`, sorting it.
fn percentile(xs: &mut [f64], q: f64) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(f64::total_cmp);
    let rank = ((q * xs.len() as f64).ceil() as usize).clamp(1, xs.len());
    xs[rank - 1]
}
