//! The `routelore` command line.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;
// The library's test-data helper, for the CLI's unit tests (one function for every test).
#[cfg(test)]
#[path = "testdata.rs"]
mod testdata;

#[derive(Parser)]
#[command(
    name = "routelore",
    version,
    about = "Delivery routes the way experienced drivers drive them"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the HTTP service.
    // A CLI built without the `service` feature has no server to run: no subcommand.
    #[cfg(feature = "service")]
    Serve(cli::serve::ServeArgs),
    /// Solve one TSPLIB instance (.tsp / .atsp) or TSPTW instance (.tsptw).
    Tsp(cli::tsp::TspArgs),
    /// Solve every TSPLIB instance in a directory at several budgets; Markdown table.
    TspBench(cli::tsp_bench::TspBenchArgs),
    /// Write a synthetic data set in the challenge's formats.
    Synth(cli::synth::SynthArgs),
    /// Load a data set and report counts and inconsistencies, or benchmark travel_times parsing.
    Inspect(cli::inspect::InspectArgs),
    /// Score proposed stop sequences against the driven ones (the LMRRC score).
    Score(cli::score::ScoreArgs),
    /// Learn a model from driven routes (optionally the training part of a split).
    Train(cli::train::TrainArgs),
    /// Propose stop sequences for new routes with a model (proposed_sequences.json).
    Route(cli::route::RouteArgs),
    /// Draw one route as an SVG picture: the proposal beside the driven order, by zone.
    Render(cli::render::RenderArgs),
    /// Train on a split's training part and score every method on its test part.
    Evaluate(cli::evaluate::EvaluateArgs),
    /// Time windows on the routes with package data: kept, late, solve time, stop score.
    WindowsBench(cli::windows_bench::WindowsBenchArgs),
    /// GET a health URL and exit 0 on a 2xx answer (the container's HEALTHCHECK).
    Healthcheck(cli::healthcheck::HealthcheckArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), Box<dyn std::error::Error>> = match cli.command {
        #[cfg(feature = "service")]
        Command::Serve(args) => cli::serve::run(args),
        Command::Tsp(args) => cli::tsp::run(args),
        Command::TspBench(args) => cli::tsp_bench::run(args),
        Command::Synth(args) => cli::synth::run(args),
        Command::Inspect(args) => cli::inspect::run(args),
        Command::Score(args) => cli::score::run(args),
        Command::Train(args) => cli::train::run(args),
        Command::Route(args) => cli::route::run(args),
        Command::Render(args) => cli::render::run(args),
        Command::Evaluate(args) => cli::evaluate::run(args),
        Command::WindowsBench(args) => cli::windows_bench::run(args),
        Command::Healthcheck(args) => cli::healthcheck::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
