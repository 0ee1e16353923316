//! A stored route: the four challenge slices that a store keeps for one driven route (its
//! entries of `route_data.json`, `actual_sequences.json`, and optionally `travel_times.json`
//! and `package_data.json`, as one JSON object), read back into a [`HistoricalRoute`] by the
//! same rules as the files ([`crate::data::dataset`]). The one reader of a stored route: the
//! service's upload checks, its planning and its training tasks all call it.

use super::challenge::{
    actual_positions_from_value, package_data_from_value, route_data_from_value, PackageData,
    RouteData, SequencePositions,
};
use super::dataset::{dataset_from_parts, DataFile, Dataset};
use super::error::DataError;
use super::travel::travel_times_from_value;
use crate::domain::HistoricalRoute;
use serde_json::{Map, Value};

/// Why a stored route is not read.
#[derive(Debug, thiserror::Error)]
pub enum StoredRouteError {
    /// The stored text is not a JSON object (a corrupt row, never an upload's).
    #[error("stored route `{route_id}`: {source}")]
    Unreadable {
        route_id: String,
        #[source]
        source: serde_json::Error,
    },
    /// A slice the challenge readers refuse as a whole.
    #[error(transparent)]
    Data(#[from] DataError),
}

/// Why one stored route would not train: what an upload checks before storing it.
#[derive(Debug, thiserror::Error)]
pub enum RouteRejected {
    #[error(transparent)]
    Unreadable(#[from] StoredRouteError),
    /// The readers' problems with the route, `file: problem`, joined by `; `.
    #[error("{}", .0.join("; "))]
    Problems(Vec<String>),
    #[error("the challenge readers do not accept this route")]
    NotAccepted,
}

/// Reads stored routes, each given as `(route_id, content)`, as the challenge files holding
/// all of them would be read: the same join, the same per-route issues (a route the readers
/// reject is an issue, not an error), routes in route-id order.
pub fn read_stored_routes<'a>(
    stored: impl IntoIterator<Item = (&'a str, &'a str)>,
) -> Result<Dataset, StoredRouteError> {
    let mut route_data = RouteData::new();
    let mut actual = SequencePositions::new();
    let mut travel = Map::new();
    let mut packages = PackageData::new();
    for (route_id, content) in stored {
        let mut content: Map<String, Value> =
            serde_json::from_str(content).map_err(|source| StoredRouteError::Unreadable {
                route_id: route_id.to_owned(),
                source,
            })?;
        // Each slice is typed as its file's entries are (a missing or `null` one is empty),
        // then merged: the same maps the files holding all these routes would give.
        let mut slice = |name: &str| match content.remove(name) {
            Some(Value::Object(entries)) => Value::Object(entries),
            _ => Value::Object(Map::new()),
        };
        route_data.extend(route_data_from_value(slice("route_data"))?);
        actual.extend(actual_positions_from_value(slice("actual_sequences"))?);
        if let Value::Object(entries) = slice("travel_times") {
            travel.extend(entries);
        }
        packages.extend(package_data_from_value(slice("package_data"))?);
    }
    // The matrices stay JSON until here: the matrix reader's in-memory entry reads them.
    let travel = travel_times_from_value(&Value::Object(travel))?;
    Ok(dataset_from_parts(
        &route_data,
        &actual,
        travel,
        Some(&packages),
    ))
}

/// One stored route as training will read it, or why training would drop it.
///
/// A travel matrix the readers drop (missing or NaN entries, negative times, other stops)
/// also refuses the route: the readers would keep the route without its matrix, but a
/// client that sent travel times means them, so storing the route would quietly train on
/// great-circle guesses. Problems in `package_data` drop only a stop's extras, not the route.
pub fn read_stored_route(route_id: &str, content: &str) -> Result<HistoricalRoute, RouteRejected> {
    let dataset = read_stored_routes([(route_id, content)])?;
    let reasons: Vec<String> = dataset
        .issues
        .iter()
        .filter(|issue| {
            matches!(
                issue.file,
                DataFile::RouteData | DataFile::ActualSequences | DataFile::TravelTimes
            )
        })
        .map(|issue| format!("{}: {}", issue.file.file_name(), issue.problem))
        .collect();
    match dataset.routes.into_iter().next() {
        Some(route) if reasons.is_empty() => Ok(route),
        _ if reasons.is_empty() => Err(RouteRejected::NotAccepted),
        _ => Err(RouteRejected::Problems(reasons)),
    }
}

#[cfg(test)]
mod tests;
