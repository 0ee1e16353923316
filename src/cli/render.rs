//! `routelore render`: one route as an SVG picture, the proposal (a model's, or a
//! proposed_sequences.json's) beside the driven order, stops coloured by zone.

use super::learning::solve_budget;
use super::svg::{route_svg, Panel};
use routelore::data::challenge::{read_actual_sequences_file, read_proposed_sequences_file};
use routelore::data::load_instances_from_files;
use routelore::domain::{check_order, RouteInstance};
use routelore::learn::{MethodSpec, Model, RouteOptions, Router};
use routelore::score::route_score;
use routelore::tsp::DefaultSolver;
use std::error::Error;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("proposal").args(["model", "proposed"])))]
pub struct RenderArgs {
    /// route_data.json (the challenge's format, plain or .gz).
    #[arg(long)]
    route_data: PathBuf,
    /// travel_times.json: routes with a model on them, and the score and travel times in
    /// the captions; without it, great-circle times at the model's speed and no score.
    #[arg(long)]
    travel_times: Option<PathBuf>,
    /// Route the route with this model (written by `routelore train`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Or draw the route's order from this proposed_sequences.json.
    #[arg(long)]
    proposed: Option<PathBuf>,
    /// actual_sequences.json: draw the driven order beside the proposal.
    #[arg(long)]
    actual: Option<PathBuf>,
    /// The route to draw.
    #[arg(long)]
    route: String,
    /// With --model: `<stage1>/<weights>` or `travel_time`, as `routelore route --method`.
    #[arg(long)]
    method: Option<MethodSpec>,
    /// With --model: TSP iterations per call (deterministic; default the router's).
    #[arg(long)]
    iterations: Option<u64>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where to write the SVG.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: RenderArgs) -> Result<(), Box<dyn Error>> {
    if args.model.is_none() && args.proposed.is_none() && args.actual.is_none() {
        return Err("nothing to draw: give --model or --proposed, and/or --actual".into());
    }
    let instance = load_route(&args)?;
    let mut panels = Vec::new();
    let actual = match &args.actual {
        Some(path) => Some(file_order(&instance, path, Sequences::Actual)?),
        None => None,
    };
    if let Some((title, order)) = proposal(&args, &instance)? {
        let mut caption = summary(&instance, &order);
        if let (Some(driven), Some(travel)) = (&actual, instance.travel()) {
            caption.push_str(&format!(
                ", score vs driven {:.4}",
                route_score(driven, &order, travel)
            ));
        }
        panels.push(Panel {
            title,
            caption,
            order,
        });
    }
    if let Some(order) = actual {
        panels.push(Panel {
            title: "driven".into(),
            caption: summary(&instance, &order),
            order,
        });
    }
    let heading = format!(
        "{} ({}, {}, {} stops)",
        instance.route_id(),
        instance.station().code(),
        instance
            .date()
            .map_or_else(|| "no date".to_owned(), |d| d.to_string()),
        instance.stops().len()
    );
    std::fs::write(&args.out, route_svg(&instance, &heading, &panels))
        .map_err(|e| format!("{}: {e}", args.out.display()))?;
    eprintln!("{} drawn to {}", instance.route_id(), args.out.display());
    Ok(())
}

fn load_route(args: &RenderArgs) -> Result<RouteInstance, Box<dyn Error>> {
    let loaded = load_instances_from_files(&args.route_data, args.travel_times.as_deref(), None)?;
    for issue in loaded.issues.iter().filter(|i| i.route_id == args.route) {
        eprintln!("warning: {issue}");
    }
    let instance = loaded
        .instances
        .into_iter()
        .find(|i| i.route_id() == args.route)
        .ok_or_else(|| format!("{}: no route `{}`", args.route_data.display(), args.route))?;
    Ok(instance)
}

/// A proposal's panel title and its order (node indices).
type Proposal = (String, Vec<usize>);

/// The proposal's panel title and order, if one was asked for.
fn proposal(
    args: &RenderArgs,
    instance: &RouteInstance,
) -> Result<Option<Proposal>, Box<dyn Error>> {
    if let Some(path) = &args.proposed {
        let order = file_order(instance, path, Sequences::Proposed)?;
        return Ok(Some(("proposed".into(), order)));
    }
    let Some(path) = &args.model else {
        return Ok(None);
    };
    let model = Model::from_reader(std::io::BufReader::new(
        std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?,
    ))
    .map_err(|e| format!("{}: {e}", path.display()))?;
    let mut options = RouteOptions {
        budget: solve_budget(args.iterations, None),
        seed: args.seed,
        ..RouteOptions::default()
    };
    let mut name = "learned".to_owned();
    if let Some(method) = &args.method {
        options.zones = method.zones.clone();
        options.stops = method.stops.clone();
        name = method.name().replace('_', " ");
    }
    let solver = DefaultSolver::default();
    let plan = Router::new(&model, &solver).route(instance, &options, None)?;
    for warning in &plan.warnings {
        eprintln!("warning: {warning}");
    }
    Ok(Some((format!("proposed: {name}"), plan.order)))
}

#[derive(Clone, Copy)]
enum Sequences {
    Actual,
    Proposed,
}

/// The route's order from an actual or proposed sequences file, as node indices.
fn file_order(
    instance: &RouteInstance,
    path: &Path,
    which: Sequences,
) -> Result<Vec<usize>, Box<dyn Error>> {
    let file = match which {
        Sequences::Actual => read_actual_sequences_file(path)?,
        Sequences::Proposed => read_proposed_sequences_file(path)?,
    };
    let route = instance.route_id();
    if let Some(problem) = file.invalid.get(route) {
        return Err(format!("{}: route `{route}`: {problem}", path.display()).into());
    }
    let ids = file
        .sequences
        .get(route)
        .ok_or_else(|| format!("{}: no route `{route}`", path.display()))?;
    let order = ids
        .iter()
        .map(|id| {
            instance
                .index_of(id)
                .ok_or_else(|| format!("{}: route `{route}` has no stop `{id}`", path.display()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    check_order(instance, &order)
        .map_err(|e| format!("{}: route `{route}`: {e}", path.display()))?;
    Ok(order)
}

/// `N stops, travel time H:MM` (the closed tour's, when the route has travel times).
fn summary(instance: &RouteInstance, order: &[usize]) -> String {
    let stops = instance.stops().len();
    match instance.travel() {
        Some(t) => {
            let back = order.last().map_or(0.0, |&last| t.get(last, 0));
            let seconds: f64 = order.windows(2).map(|w| t.get(w[0], w[1])).sum::<f64>() + back;
            let minutes = (seconds / 60.0).round() as u64;
            format!("{stops} stops, tour {}:{:02} h", minutes / 60, minutes % 60)
        }
        None => format!("{stops} stops"),
    }
}
