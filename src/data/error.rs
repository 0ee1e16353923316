//! Errors that stop reading a file. Problems of single routes are not errors: they are
//! [`crate::data::dataset::DataIssue`]s, and the other routes still load.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum DataError {
    /// `source_name` is the file path, or the kind of input for in-memory bodies.
    #[error("{source_name}: {error}")]
    Io {
        source_name: String,
        #[source]
        error: std::io::Error,
    },
    #[error("{source_name}: invalid JSON: {error}")]
    Json {
        source_name: String,
        #[source]
        error: serde_json::Error,
    },
    #[error("{source_name}: byte {offset}{}: {message}", route.as_ref().map(|r| format!(" (route {r})")).unwrap_or_default())]
    Syntax {
        source_name: String,
        offset: u64,
        route: Option<String>,
        message: String,
    },
    #[error("{path}: required file is missing (looked for it and for `.gz`)")]
    MissingFile { path: String },
    #[error("{source_name}: {message}")]
    Shape {
        source_name: String,
        message: String,
    },
}

impl DataError {
    pub(crate) fn io(source_name: impl std::fmt::Display, error: std::io::Error) -> Self {
        DataError::Io {
            source_name: source_name.to_string(),
            error,
        }
    }

    pub(crate) fn json(source_name: impl std::fmt::Display, error: serde_json::Error) -> Self {
        if error.is_io() {
            let kind = error.io_error_kind().unwrap_or(std::io::ErrorKind::Other);
            return DataError::Io {
                source_name: source_name.to_string(),
                error: std::io::Error::new(kind, error),
            };
        }
        DataError::Json {
            source_name: source_name.to_string(),
            error,
        }
    }

    /// Renames the input an error is about (a reader-level error gets the file's path).
    pub(crate) fn named(self, name: impl std::fmt::Display) -> Self {
        let name = name.to_string();
        match self {
            DataError::Io { error, .. } => DataError::Io {
                source_name: name,
                error,
            },
            DataError::Json { error, .. } => DataError::Json {
                source_name: name,
                error,
            },
            DataError::Syntax {
                offset,
                route,
                message,
                ..
            } => DataError::Syntax {
                source_name: name,
                offset,
                route,
                message,
            },
            DataError::Shape { message, .. } => DataError::Shape {
                source_name: name,
                message,
            },
            other => other,
        }
    }
}
