//! routelore: delivery routes the way experienced drivers drive them.
//!
//! The crate is a pure core usable as a library and from the CLI:
//! - [`domain`]: stops, routes, travel matrices, zones (validated at construction);
//! - [`data`]: the Amazon Last Mile Routing Research Challenge files in and out, and `synth`;
//! - [`score`]: the challenge's route score;
//! - [`tsp`]: the TSP oracle both stages call;
//! - [`learn`]: the zone model, the two-stage router and the structured perceptron.
//!
//! None of these modules knows about HTTP, databases or async runtimes; the service layer
//! sits on top of them: `service` (HTTP, database, async runtime), behind the `service`
//! feature (on by default). The core builds without it (`default-features = false`), and CI
//! checks that it does, so the core's independence is enforced by the compiler.
//!
//! End to end: synthetic driving history, a trained model, a planned route and its score.
//!
//! ```
//! use routelore::data::synth::{Synth, SynthConfig};
//! use routelore::learn::{train_model, ModelParams, NoProgress, RouteOptions, Router, TrainOptions};
//! use routelore::score::route_score;
//! use routelore::tsp::DefaultSolver;
//!
//! let config = SynthConfig { stations: 1, routes_per_station: 12, min_stops: 20, max_stops: 30,
//!                            mean_stops: 25.0, sd_stops: 3.0, ..SynthConfig::default() };
//! let history = Synth::new(config)?.historical_routes()?;
//! let (driven, past) = history.split_last().expect("twelve routes");
//! let solver = DefaultSolver::default();
//! let options = TrainOptions { validation: None, ..TrainOptions::default() };
//! let model = train_model(past, ModelParams::default(), &options, &solver, &NoProgress, None)?;
//! let plan = Router::new(&model, &solver).route(&driven.instance(), &RouteOptions::default(), None)?;
//! assert_eq!(plan.order[0], 0); // the station first
//! let matrix = driven.instance().travel().expect("synthetic routes carry travel times");
//! let score = route_score(driven.driven(), &plan.order, matrix);
//! assert!((0.0..2.0).contains(&score), "{score}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod data;
pub mod domain;
pub mod learn;
pub mod rng;
pub mod score;
#[cfg(feature = "service")]
pub mod service;
#[cfg(test)]
mod testdata;
pub mod tsp;
