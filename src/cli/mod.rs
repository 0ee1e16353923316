//! The command-line layer over the core: argument parsing, files, progress bars.

pub mod healthcheck;
pub mod inspect;
pub mod score;
pub mod serve;
pub mod synth;
pub mod tsp;
pub mod tsp_bench;
