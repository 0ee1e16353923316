//! `routelore windows-bench`: time windows on real routes, routed in every window mode.
//! Trains the default model on a split's training part, then routes every route with
//! windows once per mode on one thread and reports, for the driven order and each mode,
//! how many windows are kept, how late the rest are, the solve times, and the stop score on
//! the split's test routes.
//!
//! Two protocols (docs/time-windows.md): the routes' own windows from package data (the
//! default), or `--synthetic-windows F:H:SEED`: the split's test routes with seeded windows
//! of half-width H seconds around the driver's own arrivals on a share F of their stops
//! ([`DriverWindows`]), reported per station and in all, beside the score without windows.

use super::learning::{progress_bar, solve_budget, train_stations, training_calls, TrainFlags};
use routelore::data::synth::DriverWindows;
use routelore::data::{load_dataset, LoadOptions};
use routelore::domain::HistoricalRoute;
use routelore::learn::{
    split_routes, HeldOutRoute, Model, RouteOptions, RouteTiming, Router, SplitSpec, TravelTimes,
    WindowMode, ZoneWindowMethod,
};
use routelore::tsp::{DefaultSolver, Schedule};
use std::collections::{BTreeMap, BTreeSet};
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
    /// Only these station codes (comma-separated).
    #[arg(long, value_delimiter = ',')]
    stations: Option<Vec<String>>,
    /// `FRACTION:HALF_WIDTH_S:SEED`: instead of the routes' own windows, the test routes
    /// with windows centred on the driver's arrivals (e.g. `0.15:1800:0`).
    #[arg(long)]
    synthetic_windows: Option<DriverWindows>,
    /// With `--synthetic-windows`: give the training routes the same kind of windows (each
    /// route's own draws), so that training and validation see windows as the test routes
    /// do; otherwise the history has none.
    #[arg(long, requires = "synthetic_windows")]
    synthetic_history: bool,
    /// The modes to route with (comma-separated): `ignore`, `soft`, `strict`, each also as
    /// `MODE:stops` (stage 1 ignores the windows, stage 2 alone keeps them: the router
    /// before issue 26), and with `:search` or `:detours` at the end, stage 1's zone window
    /// method (default: the station's validated one). `soft@W` sets the lateness weight.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "ignore,soft,strict,strict:stops"
    )]
    modes: Vec<BenchMode>,
    /// The window search's farthest relocation, in positions (default: the solver's).
    #[arg(long)]
    max_relocation: Option<usize>,
    /// The window search's kicks without a new best before it stops (default: the
    /// solver's; 0: never early).
    #[arg(long)]
    patience: Option<u64>,
    /// Also write one JSON line per route here: its station, whether it is a test route,
    /// the driven order and its late stops, and per mode the order, late stops, lateness
    /// and stop score (for analyses beyond the tables).
    #[arg(long)]
    per_route: Option<PathBuf>,
}

/// A window mode, whether stage 1 sees the windows too, and `soft`'s lateness weight
/// (`soft@W`: W seconds of travel per second late).
#[derive(Debug, Clone, Copy, PartialEq)]
struct BenchMode {
    mode: WindowMode,
    zone_windows: bool,
    /// How stage 1 keeps zone windows (`MODE:search`, `MODE:detours`; default: the
    /// station's validated method).
    method: Option<ZoneWindowMethod>,
    weight: Option<f64>,
}

impl std::str::FromStr for BenchMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (spec, method) = match s.rsplit_once(':') {
            Some((rest, name @ ("search" | "detours"))) => {
                let method = ZoneWindowMethod::ALL.into_iter().find(|m| m.name() == name);
                (rest, method)
            }
            _ => (s, None),
        };
        let (rest, zone_windows) = match spec.strip_suffix(":stops") {
            Some(rest) => (rest, false),
            None => (spec, true),
        };
        let (name, weight) = match rest.split_once('@') {
            Some((name, w)) => {
                let w: f64 = w.parse().map_err(|_| format!("`{s}`: bad weight"))?;
                (name, Some(w))
            }
            None => (rest, None),
        };
        Ok(BenchMode {
            mode: name.parse()?,
            zone_windows,
            method,
            weight,
        })
    }
}

impl BenchMode {
    fn name(&self) -> String {
        let mut name = self.mode.name().to_owned();
        if let Some(w) = self.weight {
            name = format!("{name}@{w}");
        }
        if !self.zone_windows {
            name.push_str(":stops");
        }
        if let Some(method) = self.method {
            name = format!("{name}:{}", method.name());
        }
        name
    }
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
        let windowed: BTreeSet<usize> = route.instance().windowed_stops().collect();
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
    let load = LoadOptions {
        stations: args.stations.clone(),
        travel_times: true,
        // Synthetic windows come with their own service times.
        package_data: args.synthetic_windows.is_none(),
    };
    let dataset = load_dataset(&args.data, &load)?;
    let mut split = split_routes(dataset.routes, &args.split);
    if let Some(spec) = args
        .synthetic_windows
        .as_ref()
        .filter(|_| args.synthetic_history)
    {
        for route in &mut split.train {
            if route.instance().travel().is_some() && route.instance().departure_unix().is_some() {
                *route = spec.apply(route)?;
            }
        }
    }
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
    let timed = |r: &&HistoricalRoute| {
        r.instance().travel().is_some() && r.instance().departure_unix().is_some()
    };
    let routes: Vec<HistoricalRoute> = match &args.synthetic_windows {
        Some(spec) => split
            .test
            .iter()
            .filter(timed)
            .map(|r| spec.apply(r))
            .collect::<Result<_, _>>()?,
        None => split
            .train
            .iter()
            .chain(&split.test)
            .filter(timed)
            .filter(|r| r.instance().windowed_stops().next().is_some())
            .cloned()
            .collect(),
    };
    let budget = solve_budget(args.iterations, None);
    let mut solver = DefaultSolver::default();
    if let Some(reach) = args.max_relocation {
        solver.windows.max_relocation = reach;
    }
    if let Some(patience) = args.patience {
        solver.windows.patience = patience;
    }
    let mut per_route = match &args.per_route {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?,
        )),
        None => None,
    };
    let report = measure(
        &model,
        &solver,
        &routes,
        &test_ids,
        budget,
        &args.modes,
        per_route.as_mut().map(|w| w as &mut dyn std::io::Write),
    )?;
    if let Some(mut w) = per_route {
        std::io::Write::flush(&mut w)?;
    }
    let windows = match &args.synthetic_windows {
        Some(spec) if args.synthetic_history => {
            format!("synthetic windows {spec} on the training and test routes")
        }
        Some(spec) => format!("synthetic windows {spec} on the test routes"),
        None => "the routes' own windows".to_owned(),
    };
    let chosen: Vec<String> = model
        .stations()
        .iter()
        .filter_map(|(code, s)| {
            let method = s.zone_window_method.unwrap_or_default().name();
            s.lateness_weight.map(|w| format!("{code} {w} {method}"))
        })
        .collect();
    let chosen = if chosen.is_empty() {
        "none (no windowed validation routes)".to_owned()
    } else {
        chosen.join(", ")
    };
    print!(
        "windows-bench: `{}`, split {}, seed {}, {windows}, model trained in {train_s:.1} s\nlateness weights and zone window methods validation chose: {chosen}\n\n{report}",
        args.data.display(),
        args.split,
        args.train.seed
    );
    Ok(())
}

/// One mode's figures over a group of routes.
#[derive(Default)]
struct ModeFigures {
    tally: Tally,
    ms: Vec<f64>,
    scores: Vec<f64>,
}

/// A group of routes (a station, or all): the driven order's windows and each mode's.
#[derive(Default)]
struct Group {
    routes: usize,
    windows: usize,
    driven: Tally,
    modes: Vec<ModeFigures>,
}

fn measure(
    model: &Model,
    solver: &DefaultSolver,
    routes: &[HistoricalRoute],
    test_ids: &BTreeSet<String>,
    budget: routelore::learn::SolveBudget,
    modes: &[BenchMode],
    mut per_route: Option<&mut dyn std::io::Write>,
) -> Result<String, Box<dyn Error>> {
    let router = Router::new(model, solver);
    let mut groups: BTreeMap<String, Group> = BTreeMap::new();
    for route in routes {
        let instance = route.instance();
        let timing = RouteTiming::new(
            instance,
            &TravelTimes::new(instance, model.params().speed_mps),
        )?;
        let driven = timing.windows.schedule(route.driven());
        let windows = instance.windowed_stops().count();
        let held = test_ids
            .contains(instance.route_id())
            .then(|| HeldOutRoute::new(route))
            .flatten();
        let mut figures = Vec::new();
        for &mode in modes {
            let options = RouteOptions {
                budget,
                time_windows: mode.mode,
                zone_windows: mode.zone_windows,
                zone_window_method: mode.method,
                lateness_weight: mode.weight,
                ..RouteOptions::default()
            };
            let started = Instant::now();
            let plan = router.route(instance, &options, None)?;
            let ms = started.elapsed().as_secs_f64() * 1e3;
            let score = held.as_ref().map(|h| h.stop_score(&plan.order));
            figures.push((ms, plan.schedule, score, plan.order));
        }
        if let Some(out) = per_route.as_mut() {
            let line = route_line(route, &driven, test_ids, modes, &figures);
            writeln!(out, "{line}")?;
        }
        for key in [instance.station().code().to_owned(), "all".to_owned()] {
            let group = groups.entry(key).or_default();
            group.routes += 1;
            group.windows += windows;
            group.driven.add(route, &driven);
            group.modes.resize_with(modes.len(), ModeFigures::default);
            for (m, (ms, schedule, score, _)) in group.modes.iter_mut().zip(&figures) {
                m.tally.add(route, schedule);
                m.ms.push(*ms);
                m.scores.extend(*score);
            }
        }
    }
    let mut out = String::new();
    let all = groups.remove("all").unwrap_or_default();
    for (name, group) in groups.iter().chain([(&"all".to_owned(), &all)]) {
        write_group(&mut out, name, group, modes);
    }
    Ok(out)
}

/// The `--per-route` line of one route.
fn route_line(
    route: &HistoricalRoute,
    driven: &Schedule,
    test_ids: &BTreeSet<String>,
    modes: &[BenchMode],
    figures: &[(f64, Schedule, Option<f64>, Vec<usize>)],
) -> serde_json::Value {
    let instance = route.instance();
    let late = |s: &Schedule| -> Vec<usize> {
        s.visits
            .iter()
            .filter(|v| v.late_s > 0.0 && v.node > 0)
            .map(|v| v.node)
            .collect()
    };
    let windowed: Vec<usize> = instance.windowed_stops().collect();
    serde_json::json!({
        "route_id": instance.route_id(),
        "station": instance.station().code(),
        "test": test_ids.contains(instance.route_id()),
        "windowed": windowed,
        "driven": route.driven(),
        "driven_late": late(driven),
        "modes": modes.iter().zip(figures).map(|(m, (ms, schedule, score, order))| serde_json::json!({
            "mode": m.name(),
            "order": order,
            "late": late(schedule),
            "late_s": schedule.total_late_s,
            "score": score,
            "ms": ms,
        })).collect::<Vec<_>>(),
    })
}

fn write_group(out: &mut String, name: &str, g: &Group, modes: &[BenchMode]) {
    let tested = g.modes.first().map_or(0, |m| m.scores.len());
    let _ = writeln!(
        out,
        "### {name}: {} routes, {} stops with a window, {tested} test routes\n",
        g.routes, g.windows
    );
    out.push_str(
        "| order | windows met | late stops | routes with a late stop | lateness h | stop score (test) | solve ms median | p99 |\n",
    );
    out.push_str("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n");
    let met = |t: &Tally| 100.0 * t.met as f64 / g.windows.max(1) as f64;
    let _ = writeln!(
        out,
        "| driven | {} ({:.1}%) | {} | {} | {:.2} | | | |",
        g.driven.met,
        met(&g.driven),
        g.driven.late,
        g.driven.late_routes,
        g.driven.late_s / 3600.0
    );
    let mean = |xs: &[f64]| match xs.len() {
        0 => "-".to_owned(),
        n => format!("{:.4}", xs.iter().sum::<f64>() / n as f64),
    };
    for (mode, m) in modes.iter().zip(&g.modes) {
        let mut ms = m.ms.clone();
        let _ = writeln!(
            out,
            "| `{}` | {} ({:.1}%) | {} | {} | {:.2} | {} | {:.1} | {:.1} |",
            mode.name(),
            m.tally.met,
            met(&m.tally),
            m.tally.late,
            m.tally.late_routes,
            m.tally.late_s / 3600.0,
            mean(&m.scores),
            percentile(&mut ms, 0.5),
            percentile(&mut ms, 0.99)
        );
    }
    out.push('\n');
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
