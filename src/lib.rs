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
//! sits on top of them: [`service`] (HTTP, database, async runtime).

pub mod data;
pub mod domain;
pub mod learn;
pub mod rng;
pub mod score;
pub mod service;
pub mod tsp;
