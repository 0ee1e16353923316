//! Validation errors of the domain types. Each names the offending stop or field.

use thiserror::Error;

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
    #[error("stop `{stop}` appears more than once")]
    DuplicateStop { stop: String },
    #[error("stop `{stop}`: service_time_s = {value} must be finite and non-negative")]
    InvalidServiceTime { stop: String, value: f64 },
    #[error("stop `{stop}`: time window ends ({end}) before it starts ({start})")]
    InvalidTimeWindow { stop: String, start: i64, end: i64 },
    #[error("a route needs a station; `{field}` is missing")]
    MissingStation { field: &'static str },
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
}
