//! `routelore score`: the challenge's score of proposed sequences against actual ones.

use routelore::data::challenge::{read_invalid_scores, InvalidScores};
use routelore::data::input::open_path;
use routelore::data::travel::{for_each_travel_times, RouteTravelTimes, TravelTimesReader};
use routelore::data::{read_actual_sequences, read_proposed_sequences, SequenceFile};
use routelore::score::{FilesError, RouteScore, ScoreFiles, ScoreReport};
use std::error::Error;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct ScoreArgs {
    /// actual_sequences.json (gzip or plain): the driven orders.
    #[arg(long)]
    actual: PathBuf,
    /// proposed_sequences.json: the orders to score.
    #[arg(long)]
    proposed: PathBuf,
    /// travel_times.json (gzip or plain); routes of the actual file without a matrix are
    /// skipped (and counted on stderr).
    #[arg(long)]
    travel_times: PathBuf,
    /// invalid_sequence_scores.json: the score an invalid proposal gets, per route.
    #[arg(long)]
    invalid_scores: Option<PathBuf>,
    /// Print one JSON object `{"mean", "routes": {id: {score, valid, reason}}}` on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: ScoreArgs) -> Result<(), Box<dyn Error>> {
    let started = Instant::now();
    let actual = read_actual_sequences(open_path(&args.actual)?)?;
    let files = ScoreFiles {
        proposed: read_proposed_sequences(open_path(&args.proposed)?)?,
        invalid_scores: match &args.invalid_scores {
            Some(path) => read_invalid_scores(open_path(path)?)?,
            None => InvalidScores::new(),
        },
        travel_times: read_travel_times(&args.travel_times, &actual)?,
        actual,
    };
    let loading = started.elapsed();
    let scoring_started = Instant::now();
    let scored = files.score().map_err(|err| match err {
        FilesError::BadActual { .. } => format!("{}: {err}", args.actual.display()),
        other => format!("{}: {other}", args.travel_times.display()),
    })?;
    let scoring = scoring_started.elapsed();
    if args.json {
        println!("{}", serde_json::to_string(&scored.report)?);
    } else {
        print_table(&scored.report);
    }
    eprintln!(
        "{}",
        timing_note(&scored.report, scored.skipped, loading, scoring)
    );
    Ok(())
}

/// The matrices of the actual file's routes (the others are skipped unparsed).
fn read_travel_times(
    path: &Path,
    actual: &SequenceFile,
) -> Result<Vec<RouteTravelTimes>, Box<dyn Error>> {
    let mut reader = TravelTimesReader::new(open_path(path)?, path.display().to_string());
    let mut raw = Vec::new();
    for_each_travel_times(
        &mut reader,
        |route| actual.sequences.contains_key(route),
        |times| {
            raw.push(times);
            Ok(())
        },
    )?;
    Ok(raw)
}

fn print_table(report: &ScoreReport) {
    let width = report
        .routes
        .keys()
        .map(String::len)
        .max()
        .unwrap_or(5)
        .max(5);
    println!("{:<width$}  {:>8}  valid  reason", "route", "score");
    for (route, result) in &report.routes {
        println!("{:<width$}  {}", route, table_row(result));
    }
    let mean = report.mean.map_or("-".to_owned(), |m| format!("{m:.6}"));
    println!("{:<width$}  {mean:>8}", "mean");
}

fn table_row(result: &RouteScore) -> String {
    let score = result.score.map_or("-".to_owned(), |s| format!("{s:.6}"));
    let valid = if result.valid { "yes" } else { "no" };
    let reason = result.reason.as_ref().map(ToString::to_string);
    format!("{score:>8}  {valid:<5}  {}", reason.unwrap_or_default())
        .trim_end()
        .to_owned()
}

fn timing_note(
    report: &ScoreReport,
    skipped: usize,
    loading: Duration,
    scoring: Duration,
) -> String {
    let mut note = format!(
        "scored {} routes ({} invalid) in {:.1} ms after loading for {:.2} s",
        report.routes.len(),
        report.invalid_count(),
        scoring.as_secs_f64() * 1e3,
        loading.as_secs_f64()
    );
    if skipped > 0 {
        note.push_str(&format!(
            "; skipped {skipped} routes of the actual file without travel times"
        ));
    }
    note
}
