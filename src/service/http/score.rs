//! `POST /score`: the challenge's score of proposed sequences against actual ones, the
//! `routelore score` command over HTTP (one code path: [`crate::score::ScoreFiles`]).

use crate::data::challenge::{
    actual_positions_from_value, invalid_scores_from_value, proposed_positions_from_value,
    SequenceFile,
};
use crate::data::{travel_times_from_value, DataError};
use crate::score::{FilesError, ScoreFiles, ScoreReport};
use crate::service::dto::ScoreRequest;
use crate::service::error::ApiError;
use crate::service::extract::ApiJson;
use axum::Json;

pub async fn score(ApiJson(request): ApiJson<ScoreRequest>) -> Result<Json<ScoreReport>, ApiError> {
    let files = read_files(request)?;
    // ERP is quadratic per route: a large body must not hold an async worker.
    let scored = tokio::task::spawn_blocking(move || files.score())
        .await
        .map_err(|err| ApiError::Internal(format!("score task: {err}")))?
        .map_err(files_error)?;
    Ok(Json(scored.report))
}

fn read_files(request: ScoreRequest) -> Result<ScoreFiles, ApiError> {
    let actual = actual_positions_from_value(request.actual_sequences)
        .map_err(|e| data_error("actual_sequences", e))?;
    let proposed = proposed_positions_from_value(request.proposed_sequences)
        .map_err(|e| data_error("proposed_sequences", e))?;
    let travel_times = travel_times_from_value(&without_nulls(request.travel_times))
        .map_err(|e| data_error("travel_times", e))?;
    let invalid_scores = match request.invalid_sequence_scores {
        Some(value) => invalid_scores_from_value(value)
            .map_err(|e| data_error("invalid_sequence_scores", e))?,
        None => Default::default(),
    };
    Ok(ScoreFiles {
        actual: SequenceFile::from_positions(actual),
        proposed: SequenceFile::from_positions(proposed),
        travel_times,
        invalid_scores,
    })
}

/// A route whose travel times are `null` has none, as if left out (the API's rule for
/// `null`): it is skipped, where the file reader would read an empty matrix.
fn without_nulls(mut travel_times: serde_json::Value) -> serde_json::Value {
    if let Some(routes) = travel_times.as_object_mut() {
        routes.retain(|_, matrix| !matrix.is_null());
    }
    travel_times
}

/// A reader's error as a 422 on `field` (the reader names its input the same way).
fn data_error(field: &str, err: DataError) -> ApiError {
    let message = err.to_string();
    let detail = message
        .strip_prefix(&format!("{field}: "))
        .unwrap_or(&message);
    ApiError::invalid(field, detail)
}

fn files_error(err: FilesError) -> ApiError {
    let field = match &err {
        FilesError::BadActual { route, .. } => format!("actual_sequences.{route}"),
        other => format!("travel_times.{}", other.route()),
    };
    ApiError::invalid(field, err.to_string())
}
