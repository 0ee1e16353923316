//! Validation errors of the domain types. Each names the offending stop or field.

use thiserror::Error;

/// Where in a route a stop's own error sits: the station, or the stop at this index of the
/// route's stops (0-based, the station not counted, as in [`RouteInstance::new`]'s `stops`).
///
/// [`RouteInstance::new`]: crate::domain::RouteInstance::new
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Place {
    Station,
    Stop(usize),
}

/// Why a stop, route, matrix or driven order was rejected.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DomainError {
    #[error("stop `{stop}`: {field} is not a finite number")]
    NonFiniteCoordinate { stop: String, field: &'static str },
    #[error("stop `{stop}`: {field} = {value} is out of range")]
    CoordinateOutOfRange {
        stop: String,
        field: &'static str,
        value: f64,
    },
    #[error("stop id must not be empty (stop at index {index})")]
    EmptyStopId { index: usize },
    /// `index` is the repeat's index among the route's stops.
    #[error("stop `{stop}` appears more than once")]
    DuplicateStop { stop: String, index: usize },
    #[error("the station's id must not be empty")]
    EmptyStationId,
    #[error("stop `{stop}`: service_time_s = {value} must be finite and non-negative")]
    InvalidServiceTime { stop: String, value: f64 },
    #[error("stop `{stop}`: time window ends ({end}) before it starts ({start})")]
    InvalidTimeWindow { stop: String, start: i64, end: i64 },
    #[error("a route needs a station; `{field}` is missing")]
    MissingStation { field: &'static str },
    #[error("node 0 of a route must be the station `{station}` itself, found `{found}`")]
    StationNodeMismatch { station: String, found: String },
    #[error(
        "travel matrix must be square: expected {expected} entries in row {row}, found {found}"
    )]
    MatrixNotSquare {
        expected: usize,
        row: usize,
        found: usize,
    },
    #[error("travel matrix has {found} rows, the route has {expected} nodes (station and stops)")]
    MatrixSizeMismatch { expected: usize, found: usize },
    #[error("travel matrix entry ({row}, {col}) = {value} is not finite")]
    MatrixNonFinite { row: usize, col: usize, value: f64 },
    #[error("travel matrix entry ({row}, {col}) = {value} is negative")]
    MatrixNegative { row: usize, col: usize, value: f64 },
    #[error("driven order must start at the station (node 0), starts at node {first}")]
    OrderNotFromStation { first: usize },
    #[error("driven order visits node {node} (`{stop}`) twice")]
    OrderDuplicate { node: usize, stop: String },
    #[error("driven order misses stop `{stop}`")]
    OrderMissing { stop: String },
    #[error("driven order names node {node}, the route has only {len} nodes")]
    OrderUnknown { node: usize, len: usize },
    /// A stop's or the station's own error with its place in the route. A single stop's
    /// constructor cannot know where the stop goes; the code assembling the route can, and
    /// places the error ([`DomainError::at`]) so that a caller can point at the input.
    /// Displays as the error itself: the stop's id is already in it.
    #[error("{error}")]
    At {
        place: Place,
        error: Box<DomainError>,
    },
}

impl DomainError {
    /// This error, placed at `place` in the route (an error already placed keeps its place).
    pub fn at(self, place: Place) -> Self {
        match self {
            placed @ DomainError::At { .. } => placed,
            error => DomainError::At {
                place,
                error: Box::new(error),
            },
        }
    }
}
