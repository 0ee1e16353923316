//! The `routelore` command line.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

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
    /// Load a data set and report counts and inconsistencies, or benchmark travel_times parsing.
    Inspect(cli::inspect::InspectArgs),
    /// Score proposed stop sequences against the driven ones (the LMRRC score).
    Score(cli::score::ScoreArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), Box<dyn std::error::Error>> = match cli.command {
        Command::Inspect(args) => cli::inspect::run(args),
        Command::Score(args) => cli::score::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err}");
            ExitCode::FAILURE
        }
    }
}
