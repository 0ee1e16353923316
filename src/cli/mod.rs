//! The command-line layer over the core: argument parsing, files, progress bars.

pub mod evaluate;
pub mod healthcheck;
pub mod inspect;
pub mod learning;
pub mod route;
pub mod score;
pub mod serve;
pub mod synth;
pub mod train;
pub mod tsp;
pub mod tsp_bench;
