//! The Amazon Last Mile Routing Research Challenge score (docs/score.md).
//!
//! - [`route_score`]: one route on node indices (`SD * ERP / E`, the full ERP programme);
//! - [`validate_proposal`]: id-level checks, naming the offending stop;
//! - [`score_all`] / [`score_route`]: a data set, with invalid proposals reported;
//! - [`ScoreFiles`]: the challenge's files once read (`routelore score`, `POST /score`);
//! - [`ZoneTimes`] / [`zone_score`]: the same score on zone sequences.

mod erp;
mod files;
mod report;
mod validate;
mod zone;

pub use erp::{
    erp_with_edits, extended, route_score, score_normalised, sequence_deviation, NormalisedTimes,
    GAP_PENALTY,
};
pub use files::{FilesError, FilesScore, ScoreFiles};
pub use report::{score_all, score_route, RouteInput, RouteScore, ScoreError, ScoreReport};
pub use validate::{validate_proposal, InvalidReason};
pub use zone::{zone_score, ZoneTimes};

#[cfg(test)]
mod sample_tests;
