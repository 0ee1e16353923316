//! Scores over a data set: per-route results with validity, and their mean.

use super::erp::route_score;
use super::validate::{validate_proposal, InvalidReason};
use crate::domain::TravelMatrix;
use serde::{Serialize, Serializer};
use std::collections::{BTreeMap, HashMap};
use thiserror::Error;

/// One route of a data set to score.
#[derive(Debug, Clone)]
pub struct RouteInput<'a> {
    /// The driven order of stop ids, station first.
    pub actual: &'a [String],
    /// The proposed order, station first, or why there is none to check (the file lacks
    /// the route: [`InvalidReason::MissingRoute`]; its positions are unusable).
    pub proposed: Result<&'a [String], InvalidReason>,
    /// The route's travel times; row/column k is the stop `travel_ids[k]`.
    pub travel: &'a TravelMatrix,
    pub travel_ids: &'a [String],
    /// The challenge's score for an invalid proposal of this route, when supplied.
    pub invalid_score: Option<f64>,
}

/// The result for one route.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RouteScore {
    /// The score; for an invalid proposal the supplied invalid score, or `None` without one.
    pub score: Option<f64>,
    pub valid: bool,
    /// Why the proposal is invalid (`None` when valid); serialised as its message.
    #[serde(serialize_with = "reason_message")]
    pub reason: Option<InvalidReason>,
}

/// Per-route results and their unweighted mean.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScoreReport {
    /// Mean over the routes that have a score; `None` when none has.
    pub mean: Option<f64>,
    pub routes: BTreeMap<String, RouteScore>,
}

/// Input that cannot be scored at all: the actual order and the matrix disagree. (An
/// invalid *proposal* is not an error; it is reported in its [`RouteScore`].)
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ScoreError {
    #[error("route `{route}`: the travel matrix has {matrix} nodes, the actual order {actual}")]
    SizeMismatch {
        route: String,
        matrix: usize,
        actual: usize,
    },
    #[error("route `{route}`: travel matrix ids and actual order disagree: {reason}")]
    ActualNotInMatrix {
        route: String,
        reason: InvalidReason,
    },
}

impl ScoreReport {
    /// The report of per-route results, with their mean.
    pub fn new(routes: BTreeMap<String, RouteScore>) -> Self {
        let scores: Vec<f64> = routes.values().filter_map(|r| r.score).collect();
        let mean = (!scores.is_empty()).then(|| scores.iter().sum::<f64>() / scores.len() as f64);
        ScoreReport { mean, routes }
    }

    /// Number of routes whose proposal is invalid.
    pub fn invalid_count(&self) -> usize {
        self.routes.values().filter(|r| !r.valid).count()
    }
}

/// Scores one route: validates the proposal against the actual order, then scores it.
pub fn score_route(route_id: &str, input: &RouteInput) -> Result<RouteScore, ScoreError> {
    let actual = actual_in_matrix(route_id, input)?;
    let checked = input
        .proposed
        .clone()
        .and_then(|proposed| validate_proposal(input.actual, proposed));
    Ok(match checked {
        Ok(positions) => {
            let proposed: Vec<usize> = positions.iter().map(|&k| actual[k]).collect();
            RouteScore {
                score: Some(route_score(&actual, &proposed, input.travel)),
                valid: true,
                reason: None,
            }
        }
        Err(reason) => RouteScore {
            score: input.invalid_score,
            valid: false,
            reason: Some(reason),
        },
    })
}

/// Scores every route and takes the mean.
pub fn score_all<'a>(
    routes: impl IntoIterator<Item = (&'a str, RouteInput<'a>)>,
) -> Result<ScoreReport, ScoreError> {
    let scored = routes
        .into_iter()
        .map(|(id, input)| Ok((id.to_owned(), score_route(id, &input)?)))
        .collect::<Result<BTreeMap<_, _>, ScoreError>>()?;
    Ok(ScoreReport::new(scored))
}

/// The actual order as matrix indices; it must list every node of the matrix once.
fn actual_in_matrix(route: &str, input: &RouteInput) -> Result<Vec<usize>, ScoreError> {
    let matrix = input.travel.len();
    if matrix != input.actual.len() || matrix != input.travel_ids.len() {
        return Err(ScoreError::SizeMismatch {
            route: route.to_owned(),
            matrix,
            actual: input.actual.len(),
        });
    }
    let index: HashMap<&str, usize> = input
        .travel_ids
        .iter()
        .enumerate()
        .map(|(k, id)| (id.as_str(), k))
        .collect();
    let mut out = Vec::with_capacity(matrix);
    let mut seen = vec![false; matrix];
    for id in input.actual {
        let problem = match index.get(id.as_str()) {
            None => Some(InvalidReason::UnknownStop { stop: id.clone() }),
            Some(&k) if std::mem::replace(&mut seen[k], true) => {
                Some(InvalidReason::DuplicateStop { stop: id.clone() })
            }
            Some(&k) => {
                out.push(k);
                None
            }
        };
        if let Some(reason) = problem {
            return Err(ScoreError::ActualNotInMatrix {
                route: route.to_owned(),
                reason,
            });
        }
    }
    Ok(out)
}

fn reason_message<S: Serializer>(reason: &Option<InvalidReason>, s: S) -> Result<S::Ok, S::Error> {
    match reason {
        Some(reason) => s.collect_str(reason),
        None => s.serialize_none(),
    }
}
