//! The command-line layer over the core: argument parsing, files, progress bars.

pub mod default_method;
pub mod evaluate;
pub mod healthcheck;
pub mod history_days;
pub mod inspect;
pub mod learning;
pub mod leave_station_out;
// The engine client lives in src/service (tokio, hyper): its flags need `service` too.
#[cfg(feature = "service")]
pub mod osrm_args;
pub mod render;
#[cfg(feature = "service")]
pub mod road_times;
pub mod route;
pub mod score;
// `serve` runs src/service: a CLI built without `service` offers the core's commands only.
#[cfg(feature = "service")]
pub mod serve;
pub mod svg;
pub mod synth;
pub mod train;
pub mod tsp;
pub mod tsp_bench;
pub mod windows_bench;
