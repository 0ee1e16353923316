//! Where a route's travel times come from (docs/road-networks.md): the request's own
//! matrix, a road-routing engine (OSRM's `/table`), or great-circle distance over the
//! model's speed; and the road path of its planned order (OSRM's `/route`). The core only ever sees a [`crate::domain::TravelMatrix`] or none: this
//! module, in the service layer, is the only one that talks to an engine.

pub mod blocks;
pub mod breaker;
pub mod cache;
pub mod config;
pub mod geometry;
pub mod http;
pub mod osrm;
pub mod retry;
pub mod sourcing;
pub mod table;

pub use config::{EngineFallback, OsrmConfig};
pub use osrm::{OsrmSource, RoadMatrix, RoadPath, SourceError};
pub use sourcing::{source_geometry, source_times};

use serde::Serialize;

/// `travel_time_source` of a route answer (openapi.yaml).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TravelTimeSource {
    /// The request's `travel_times`.
    Request,
    /// The OSRM engine's `/table` (`serve --osrm-url`).
    Osrm,
    /// Great-circle distance over the model's speed: no matrix and no engine, or the
    /// engine failed under `--engine-fallback great-circle`.
    GreatCircle,
}

impl TravelTimeSource {
    /// The name on the wire, in metrics and in the log.
    pub fn as_str(self) -> &'static str {
        match self {
            TravelTimeSource::Request => "request",
            TravelTimeSource::Osrm => "osrm",
            TravelTimeSource::GreatCircle => "great_circle",
        }
    }
}
