//! The HTTP API: the router, its middleware, and the handlers by resource.

mod health;
pub(crate) mod history;
mod history_cursor;
mod history_read;
mod history_times;
mod models;
mod page;
mod route;
mod score;
mod train;
mod train_spec;

use super::error::ApiError;
use super::extract::{BodyLimit, BodyTimeout};
use super::state::AppState;
use super::telemetry::track_requests;
use axum::extract::DefaultBodyLimit;
use axum::http::Request;
use axum::routing::{get, post, MethodRouter};
use axum::{middleware, Extension, Router};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::{DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::Level;

/// Every route as (path, methods, handler). The router is built from this list, and a test
/// checks its paths and methods against `openapi.yaml`.
pub fn routes() -> Vec<(
    &'static str,
    &'static [&'static str],
    MethodRouter<AppState>,
)> {
    vec![
        ("/healthz", &["get"], get(health::healthz)),
        ("/readyz", &["get"], get(health::readyz)),
        ("/metrics", &["get"], get(health::metrics)),
        ("/openapi.yaml", &["get"], get(health::openapi)),
        ("/", &["get"], get(page::index)),
        ("/ui/{asset}", &["get"], get(page::asset)),
        ("/route", &["post"], post(route::route_one)),
        ("/routes", &["post"], post(route::route_batch)),
        ("/score", &["post"], post(score::score)),
        (
            "/history",
            &["get", "post"],
            get(history_read::list).post(history::store),
        ),
        ("/history/stats", &["get"], get(history::stats)),
        ("/history/{route_id}", &["get"], get(history_read::show)),
        ("/models", &["get"], get(models::list)),
        ("/models/{version}", &["get"], get(models::show)),
        (
            "/models/{version}/activate",
            &["post"],
            post(models::activate),
        ),
        ("/train", &["post"], post(train::create)),
        (
            "/train/{id}",
            &["get", "delete"],
            get(train::show).delete(train::cancel),
        ),
    ]
}

pub fn router(state: AppState) -> Router {
    let limit = state.config.limits.max_body_bytes;
    let body_timeout = state.config.connections.body_read_timeout;
    let trace = TraceLayer::new_for_http()
        .make_span_with(|request: &Request<_>| {
            let request_id = request
                .headers()
                .get("x-request-id")
                .and_then(|v| v.to_str().ok())
                .unwrap_or("");
            tracing::info_span!("request", method = %request.method(), uri = %request.uri(), request_id)
        })
        .on_response(DefaultOnResponse::new().level(Level::INFO))
        .on_failure(DefaultOnFailure::new().level(Level::WARN));
    let router = routes()
        .into_iter()
        .fold(Router::new(), |router, (path, _, handler)| {
            router.route(path, handler)
        });
    router
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(middleware::from_fn(track_requests))
        .layer(DefaultBodyLimit::max(limit))
        .layer(Extension(BodyLimit(limit)))
        .layer(Extension(BodyTimeout(body_timeout)))
        .layer(trace)
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
        .with_state(state)
}

async fn not_found() -> ApiError {
    ApiError::NotFound("no such endpoint; see GET /openapi.yaml".into())
}

async fn method_not_allowed() -> ApiError {
    ApiError::MethodNotAllowed
}

/// Parses a path segment, naming it in the error.
/// A path's version number as the spec has it (`minimum: 1`): a positive integer written
/// the one canonical way, so that one version has one URL (`/models/01` and `/models/+1`
/// are not `/models/1`) and `/models/0` is a bad value (422), not a missing model (404).
fn path_number(name: &str, text: &str) -> Result<i64, ApiError> {
    let canonical = text.bytes().all(|b| b.is_ascii_digit()) && !text.starts_with('0');
    match text.parse::<i64>() {
        Ok(number) if canonical && number >= 1 => Ok(number),
        _ => Err(ApiError::invalid(
            name,
            format!("`{text}` is not a positive integer (1, 2, ...; no sign, no leading zero)"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    #[test]
    fn a_version_in_a_path_has_one_spelling() {
        assert_eq!(path_number("version", "1").ok(), Some(1));
        assert_eq!(path_number("version", "120").ok(), Some(120));
        for bad in [
            "0",
            "01",
            "+1",
            "-1",
            "",
            "1.0",
            " 1",
            "99999999999999999999",
        ] {
            let err = path_number("version", bad).unwrap_err();
            assert_eq!(err.problem().field.as_deref(), Some("version"), "{bad:?}");
        }
    }

    /// (path, method) pairs of `openapi.yaml`, from its parsed `paths`.
    fn spec_operations() -> BTreeSet<(String, String)> {
        let spec: serde_json::Value =
            serde_yaml_ng::from_str(health::OPENAPI_YAML).expect("openapi.yaml parses");
        let paths = spec["paths"].as_object().expect("openapi.yaml has paths");
        paths
            .iter()
            .flat_map(|(path, item)| {
                let methods = item.as_object().into_iter().flat_map(|m| m.keys());
                methods
                    .filter(|m| ["get", "post", "put", "patch", "delete"].contains(&m.as_str()))
                    .map(move |m| (path.clone(), m.clone()))
            })
            .collect()
    }

    #[test]
    fn router_and_spec_have_the_same_operations() {
        let ours: BTreeSet<(String, String)> = routes()
            .into_iter()
            .flat_map(|(path, methods, _)| {
                methods
                    .iter()
                    .map(move |m| (path.to_owned(), (*m).to_owned()))
            })
            .collect();
        assert_eq!(ours, spec_operations());
    }
}
