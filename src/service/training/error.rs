//! Why a training job (its planning, a task, or its publication) failed, and why its
//! request was refused ([`SpecError`]). Each [`JobError`] variant says what the job was
//! doing; its cause stays attached as the error's source, so the stored message and the
//! log line name it ([`JobError::message`]).

use crate::data::stored::StoredRouteError;
use crate::learn::ModelError;
use crate::service::engine::EngineError;
use crate::service::store::StoreError;

/// Why a job's request is refused: the field it names (its path in the request) and
/// what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {detail}")]
pub struct SpecError {
    pub field: String,
    pub detail: String,
}

impl SpecError {
    pub(super) fn new(field: impl Into<String>, detail: impl Into<String>) -> SpecError {
        SpecError {
            field: field.into(),
            detail: detail.into(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error("stored job is unreadable")]
    JobUnreadable(#[source] serde_json::Error),
    #[error("stored job spec is unreadable")]
    SpecUnreadable(#[source] serde_json::Error),
    #[error("stored job spec has format_version {found}; this build reads {reads}")]
    SpecVersion { found: u64, reads: u32 },
    #[error("stored request is unreadable")]
    RequestUnreadable(#[source] serde_json::Error),
    /// The request body an older build stored fails today's checks (the message is the
    /// field's, as `POST /train` would refuse it).
    #[error(transparent)]
    RequestInvalid(#[from] SpecError),
    #[error("the job has no plan")]
    NoPlan,
    #[error("stored plan is unreadable")]
    PlanUnreadable(#[source] serde_json::Error),
    #[error("stored plan has format_version {found}; this build reads {oldest} to {newest}")]
    PlanVersion {
        found: u32,
        oldest: u32,
        newest: u32,
    },
    #[error("station {station}: stored result is unreadable")]
    ResultUnreadable {
        station: String,
        #[source]
        source: serde_json::Error,
    },
    #[error("no stored history matches the requested stations and dates")]
    NoHistory,
    #[error("none of the {stored} stored routes could be read")]
    NoReadableRoutes { stored: usize },
    #[error("no stored route has stops")]
    NoStops,
    #[error("no stored route of station {station} to train on")]
    NoStationRoutes { station: String },
    #[error("scoring the new model")]
    Scoring(#[source] EngineError),
    #[error(
        "the active model (version {version}) is unreadable, so its other stations cannot be \
         kept; train with keep_other_stations false to replace it"
    )]
    ActiveModelUnreadable {
        version: i64,
        #[source]
        source: ModelError,
    },
    #[error("serialising the model artifact")]
    Artifact(#[source] ModelError),
    #[error("the model artifact is not UTF-8")]
    ArtifactText(#[source] std::string::FromUtf8Error),
    #[error("serialising the {what}")]
    Serialise {
        what: &'static str,
        #[source]
        source: serde_json::Error,
    },
    /// A stored route the core's reader cannot read at all (a corrupt row).
    #[error(transparent)]
    StoredRoutes(#[from] StoredRouteError),
    /// The engine's own words (training a station): kept as they are.
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl JobError {
    /// The error and its causes, outermost first, joined by ": ": what a failed job
    /// stores and logs.
    pub fn message(&self) -> String {
        let mut message = self.to_string();
        let mut cause = std::error::Error::source(self);
        while let Some(err) = cause {
            let text = err.to_string();
            // Some errors (the store's, sqlx's) print their cause in their own message
            // too: say it once.
            if !message.contains(&text) {
                message.push_str(": ");
                message.push_str(&text);
            }
            cause = err.source();
        }
        message
    }

    /// A serialisation into a row failed.
    pub fn serialise(what: &'static str) -> impl FnOnce(serde_json::Error) -> JobError {
        move |source| JobError::Serialise { what, source }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failures_message_names_its_cause() {
        let cause = serde_json::from_str::<u32>("{").unwrap_err();
        let detail = cause.to_string();
        let err = JobError::PlanUnreadable(cause);
        assert_eq!(err.to_string(), "stored plan is unreadable");
        assert_eq!(
            err.message(),
            format!("stored plan is unreadable: {detail}")
        );
        // Two levels: the engine's words under the job's.
        let err = JobError::Scoring(EngineError::Failed("the solver ran dry".into()));
        assert_eq!(err.message(), "scoring the new model: the solver ran dry");
        // A cause its error already prints is said once.
        let err = JobError::Store(StoreError::Corrupt {
            what: "plan".into(),
            detail: "cut short".into(),
        });
        assert_eq!(err.message(), "stored plan is corrupt: cut short");
    }
}
