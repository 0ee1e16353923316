//! `routelore synth`: writes a synthetic data set in the challenge's formats.
//!
//! Routes are rendered in parallel chunks (rayon) while the previous chunk is written, so
//! a challenge-size set (6,000 routes, GBs of travel times) streams with bounded memory.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use routelore::data::synth::{DatasetWriter, RouteJson, Synth, SynthConfig};
use std::path::PathBuf;
use std::time::Instant;

/// Routes rendered per parallel batch: large enough to keep both cores busy, small enough
/// to bound memory (a 250-stop route renders to about 0.7 MB of travel times).
const CHUNK: usize = 64;
/// Show the progress bar from this many routes on.
const PROGRESS_FROM: usize = 200;

#[derive(clap::Args)]
pub struct SynthArgs {
    /// Output directory (created; the five files in it are overwritten).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of stations (DSY1, DSY2, ...).
    #[arg(long, default_value_t = 2)]
    pub stations: usize,
    /// Routes per station.
    #[arg(long, default_value_t = 50)]
    pub routes_per_station: usize,
    /// Seed: the same seed gives the same bytes.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Fewest drop-offs per route.
    #[arg(long)]
    pub min_stops: Option<usize>,
    /// Most drop-offs per route.
    #[arg(long)]
    pub max_stops: Option<usize>,
    /// Mean drop-offs per route (before clamping to min..max).
    #[arg(long)]
    pub mean_stops: Option<f64>,
}

impl SynthArgs {
    fn config(&self) -> SynthConfig {
        let defaults = SynthConfig::default();
        SynthConfig {
            stations: self.stations,
            routes_per_station: self.routes_per_station,
            seed: self.seed,
            min_stops: self.min_stops.unwrap_or(defaults.min_stops),
            max_stops: self.max_stops.unwrap_or(defaults.max_stops),
            mean_stops: self.mean_stops.unwrap_or(defaults.mean_stops),
            ..defaults
        }
    }
}

pub fn run(args: SynthArgs) -> Result<(), Box<dyn std::error::Error>> {
    let started = Instant::now();
    let synth = Synth::new(args.config())?;
    let mut writer = DatasetWriter::create(&args.out)?;
    let progress = progress_bar(synth.len());
    let render = |range: std::ops::Range<usize>| -> Vec<RouteJson> {
        range
            .into_par_iter()
            .map(|i| synth.route(i).to_json())
            .collect()
    };
    let chunk = |k: usize| k * CHUNK..((k + 1) * CHUNK).min(synth.len());
    let chunks = synth.len().div_ceil(CHUNK);
    let mut pending = render(chunk(0));
    for k in 1..=chunks {
        let next = if k < chunks { chunk(k) } else { 0..0 };
        let (written, rendered) = rayon::join(
            || pending.iter().try_for_each(|route| writer.push(route)),
            || render(next),
        );
        written?;
        progress.inc(pending.len() as u64);
        pending = rendered;
    }
    progress.finish_and_clear();
    let summary = writer.finish()?;
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "wrote {} routes to {} in {seconds:.1} s",
        summary.routes,
        args.out.display()
    );
    for (name, bytes) in &summary.files {
        println!("  {name:<30} {:>12.1} MB", *bytes as f64 / 1e6);
    }
    println!(
        "  {:<30} {:>12.1} MB ({:.0} MB/s)",
        "total",
        summary.total_bytes() as f64 / 1e6,
        summary.total_bytes() as f64 / 1e6 / seconds.max(1e-9)
    );
    Ok(())
}

fn progress_bar(routes: usize) -> ProgressBar {
    if routes < PROGRESS_FROM {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(routes as u64), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} routes ({eta} left)")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}
