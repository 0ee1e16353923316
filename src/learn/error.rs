//! Why routing or training failed.

use crate::tsp::TspError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum LearnError {
    #[error("TSP solver failed: {0}")]
    Tsp(#[from] TspError),
    #[error("cancelled")]
    Cancelled,
    #[error("no training routes")]
    NoRoutes,
    #[error("route `{route}` is of station `{found}`, not `{expected}`: a station trains on its own routes only")]
    OtherStation {
        route: String,
        expected: String,
        found: String,
    },
    #[error("invalid option `{field}`: {reason}")]
    InvalidOption { field: &'static str, reason: String },
}

impl LearnError {
    /// The reason alone, for a caller that names the field in its own words: an invalid
    /// option's reason, any other error's message.
    pub fn into_reason(self) -> String {
        match self {
            LearnError::InvalidOption { reason, .. } => reason,
            other => other.to_string(),
        }
    }
}
