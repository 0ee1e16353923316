//! The one error type of the HTTP layer. Every failure becomes an RFC 9457
//! `application/problem+json` body that names the bad field when there is one.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// Media type of every error body.
pub const PROBLEM_JSON: &str = "application/problem+json";

/// What went wrong, in terms a client can act on.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// The body is not JSON at all (syntax error, truncated).
    #[error("{detail}")]
    MalformedJson {
        field: Option<String>,
        detail: String,
    },
    /// Well-formed JSON with a wrong, missing or unknown field, or a value out of range.
    #[error("{field}: {detail}")]
    InvalidField { field: String, detail: String },
    #[error("the request body is larger than the limit of {limit} bytes")]
    PayloadTooLarge { limit: usize },
    #[error("expected `Content-Type: application/json`")]
    UnsupportedMediaType,
    /// A compressed body: read as plain JSON it would be garbage, and inflating it would
    /// need a limit of its own (a small body can inflate to gigabytes).
    #[error("`Content-Encoding: {0}` is not supported: send the JSON body uncompressed")]
    UnsupportedEncoding(String),
    #[error("the request body did not arrive within {seconds} s")]
    BodyTimeout { seconds: f64 },
    #[error("{0}")]
    NotFound(String),
    #[error("method not allowed on this path")]
    MethodNotAllowed,
    #[error("{0}")]
    Conflict(String),
    /// Too much work in flight; the client should retry after the given seconds.
    #[error("{detail}")]
    Overloaded { detail: String, retry_after_s: u32 },
    /// The road-routing engine gave no travel times under `--engine-fallback error`.
    #[error("{detail}")]
    EngineUnavailable { detail: String, retry_after_s: u32 },
    /// The service cannot do this now (no model loaded, engine missing, draining).
    #[error("{0}")]
    Unavailable(String),
    /// A bug or an infrastructure failure; the detail is logged, not sent.
    #[error("internal error: {0}")]
    Internal(String),
}

/// The problem document (RFC 9457) with one extension member, `field`.
#[derive(Debug, Serialize)]
pub struct Problem {
    #[serde(rename = "type")]
    pub kind: String,
    pub title: &'static str,
    pub status: u16,
    pub detail: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

impl ApiError {
    /// A 422 naming `field` (a path such as `stops[3].lat`).
    pub fn invalid(field: impl Into<String>, detail: impl Into<String>) -> Self {
        ApiError::InvalidField {
            field: field.into(),
            detail: detail.into(),
        }
    }

    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::MalformedJson { .. } => StatusCode::BAD_REQUEST,
            ApiError::InvalidField { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::PayloadTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::UnsupportedMediaType | ApiError::UnsupportedEncoding(_) => {
                StatusCode::UNSUPPORTED_MEDIA_TYPE
            }
            ApiError::BodyTimeout { .. } => StatusCode::REQUEST_TIMEOUT,
            ApiError::NotFound(_) => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::Conflict(_) => StatusCode::CONFLICT,
            ApiError::Overloaded { .. }
            | ApiError::EngineUnavailable { .. }
            | ApiError::Unavailable(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    fn slug_and_title(&self) -> (&'static str, &'static str) {
        match self {
            ApiError::MalformedJson { .. } => ("malformed-json", "Malformed JSON body"),
            ApiError::InvalidField { .. } => ("invalid-field", "Invalid field"),
            ApiError::PayloadTooLarge { .. } => ("payload-too-large", "Request body too large"),
            ApiError::UnsupportedMediaType | ApiError::UnsupportedEncoding(_) => {
                ("unsupported-media-type", "Unsupported media type")
            }
            ApiError::BodyTimeout { .. } => ("request-timeout", "Request body too slow"),
            ApiError::NotFound(_) => ("not-found", "Not found"),
            ApiError::MethodNotAllowed => ("method-not-allowed", "Method not allowed"),
            ApiError::Conflict(_) => ("conflict", "Conflict"),
            ApiError::Overloaded { .. } => ("overloaded", "Too many requests in flight"),
            ApiError::EngineUnavailable { .. } => (
                "travel-times-unavailable",
                "The road-routing engine is unavailable",
            ),
            ApiError::Unavailable(_) => ("unavailable", "Service unavailable"),
            ApiError::Internal(_) => ("internal", "Internal server error"),
        }
    }

    /// The problem document this error is sent as.
    pub fn problem(&self) -> Problem {
        let (slug, title) = self.slug_and_title();
        let field = match self {
            ApiError::InvalidField { field, .. } => Some(field.clone()),
            ApiError::MalformedJson { field, .. } => field.clone(),
            _ => None,
        };
        let detail = match self {
            ApiError::Internal(_) => "the server failed; the request id is in the logs".into(),
            ApiError::InvalidField { detail, .. } => detail.clone(),
            other => other.to_string(),
        };
        Problem {
            kind: format!("urn:routelore:problem:{slug}"),
            title,
            status: self.status().as_u16(),
            detail,
            field,
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        if let ApiError::Internal(detail) = &self {
            tracing::error!(error = %detail, "internal error");
        }
        let status = self.status();
        let body = serde_json::to_vec(&self.problem()).unwrap_or_default();
        let mut response = (status, body).into_response();
        let headers = response.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        if let ApiError::Overloaded { retry_after_s, .. }
        | ApiError::EngineUnavailable { retry_after_s, .. } = self
        {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(retry_after_s));
        }
        response
    }
}

impl From<sqlx::Error> for ApiError {
    fn from(err: sqlx::Error) -> Self {
        ApiError::Internal(format!("database: {err}"))
    }
}

impl From<crate::service::store::StoreError> for ApiError {
    fn from(err: crate::service::store::StoreError) -> Self {
        ApiError::Internal(err.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_field_names_the_field_and_is_422() {
        let err = ApiError::invalid("stops[3].lat", "must be within [-90, 90]");
        let p = err.problem();
        assert_eq!(p.status, 422);
        assert_eq!(p.field.as_deref(), Some("stops[3].lat"));
        assert_eq!(p.kind, "urn:routelore:problem:invalid-field");
    }

    #[test]
    fn overloaded_sets_retry_after_and_problem_content_type() {
        let response = ApiError::Overloaded {
            detail: "busy".into(),
            retry_after_s: 2,
        }
        .into_response();
        assert_eq!(response.status(), StatusCode::SERVICE_UNAVAILABLE);
        assert_eq!(response.headers()[header::RETRY_AFTER], "2");
        assert_eq!(response.headers()[header::CONTENT_TYPE], PROBLEM_JSON);
    }

    #[test]
    fn internal_details_are_not_sent() {
        let p = ApiError::Internal("password=hunter2".into()).problem();
        assert!(!p.detail.contains("hunter2"));
    }
}
