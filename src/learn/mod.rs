//! The zone model, the two-stage router and the structured perceptron (docs/method.md).
//!
//! - [`zone_model`]: label-weighted zone transition counts per station, smoothed
//!   probabilities with optional backoff through the zone-id hierarchy, leave-one-out;
//! - [`instance`]: a route's zone centroids, zone distances and travel times (its zones
//!   interned are [`crate::domain::RouteZones`]);
//! - [`stage1`], [`features`]: the zone order (distance, markov, markov+distance, sop) and
//!   its features from a station's model;
//! - [`reference`]: a station's driven zone orders and the features of the most similar;
//! - [`stage2`]: the stop order with zone-order penalties and its features; [`stop_travel`]:
//!   its travel term, driving time mixed with the straight line;
//! - [`router`]: both stages for one route instance; [`timing`]: its service times and
//!   time windows for stage 2 and the schedule;
//! - [`weights`], [`model`]: the learned weights and the versioned JSON model artifact;
//! - [`training`]: one station's training ([`train_station`]), a model from station
//!   results ([`assemble_model`]); its parts: [`options`] and [`bounds`] (every knob and
//!   its limits), `validation` (the settings chosen per station), `fit` and
//!   [`perceptron`] (the perceptron's loops and its update), [`progress`];
//! - [`split`], [`protocol`]: the evaluation protocol (train/test split, method names, scoring).
//!
//! Training and routing take the TSP oracle as `&dyn TspSolver`: the method treats it as
//! a black box.

pub mod bounds;
pub mod error;
pub mod features;
mod fit;
pub mod instance;
pub mod model;
pub mod options;
pub mod perceptron;
pub mod progress;
pub mod protocol;
pub mod reference;
pub mod router;
pub mod solve;
pub mod split;
pub mod stage1;
pub mod stage2;
pub mod stop_travel;
pub mod timing;
pub mod training;
mod validation;
pub mod weights;
pub mod zone_model;
pub mod zone_timing;

#[cfg(test)]
pub(crate) mod testutil;

pub use error::LearnError;
pub use instance::TravelTimes;
pub use model::{routes_by_station, Model, ModelError, ModelParams, StationModel, TrainingSummary};
pub use options::{Stage1Setting, Stage2Setting, TrainOptions, Validation, TRAIN_ITERATIONS};
pub use progress::{NoProgress, Phase, Progress, StationProgress, Totals};
pub use protocol::{HeldOutRoute, MethodSpec, TrainingLabels, METHOD_ALIASES};
pub use router::{
    RouteOptions, RoutePlan, RouteWarning, Router, StopMethod, ZoneDirection, MAX_LATE_WARNINGS,
};
pub use solve::SolveBudget;
pub use split::{chronological_cut, split_routes, Split, SplitSpec};
pub use stage1::ZoneMethod;
pub use stage2::{ArcClass, ClassCounts};
pub use stop_travel::{StopTravel, StraightLineShare};
pub use timing::{RouteTiming, WindowMode, LATENESS_WEIGHT};
pub use training::{assemble_model, planned_totals, train_model, train_station, StationResult};
pub use validation::CHALLENGER_Z;
pub use weights::Weights;
pub use zone_model::{Backoff, LabelWeights, ZoneModel, ZoneModelParams};
pub use zone_timing::ZoneWindowMethod;
