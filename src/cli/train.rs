//! `routelore train`: learn a model from driven routes (the training part of a split, or all
//! of them), with the held-out metrics stored in the model file.

use super::default_method::{held_out, score_default};
use super::learning::{
    load_split, progress_bar, train_stations, training_calls, DataArgs, TrainFlags,
};
use routelore::learn::SplitSpec;
use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct TrainArgs {
    #[command(flatten)]
    data: DataArgs,
    /// Where to write the model (versioned JSON).
    #[arg(long)]
    out: PathBuf,
    /// Train on the training part only and store the held-out metrics, e.g.
    /// `chronological:0.8` or `random:0.8:42`; without it, train on every route.
    #[arg(long)]
    split: Option<SplitSpec>,
    #[command(flatten)]
    train: TrainFlags,
    /// TSP iterations per call when scoring the held-out part.
    #[arg(long)]
    iterations: Option<u64>,
    /// Millisecond cap per TSP call when scoring the held-out part.
    #[arg(long)]
    budget_ms: Option<u64>,
}

pub fn run(args: TrainArgs) -> Result<(), Box<dyn Error>> {
    let params = args.train.params()?;
    let split = load_split(&args.data, args.split.as_ref())?;
    let options = args.train.options();
    eprintln!(
        "training on {} route(s), {} held out",
        split.train.len(),
        split.test.len()
    );
    let started = Instant::now();
    let bar = progress_bar(training_calls(&split.train, &options), "TSP calls");
    let mut model = train_stations(&split.train, params, &options, &bar)?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    eprintln!("trained in {seconds:.1} s");
    for (code, station) in model.stations() {
        let w = station.weights;
        eprintln!("  {code}: stage1 {:?} stage2 {:?}", w.stage1, w.stage2);
    }
    if !split.test.is_empty() {
        let budget = super::learning::solve_budget(args.iterations, args.budget_ms);
        let held = score_default(&model, &held_out(&split.test, None), budget)?;
        eprintln!(
            "held out: {} route(s) scored, stop score {:.4}, zone score {:.4}, {:.3} s per route",
            held.routes, held.stop_score, held.zone_score, held.seconds_per_route
        );
        model.set_metric("default.stop_score", held.stop_score);
        model.set_metric("default.zone_score", held.zone_score);
        model.set_metric("default.routes_scored", held.routes as f64);
    }
    let file =
        std::fs::File::create(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    model.to_writer(std::io::BufWriter::new(file))?;
    eprintln!("model written to {}", args.out.display());
    Ok(())
}
