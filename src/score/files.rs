//! Scoring the challenge's files (actual and proposed sequences, travel times, invalid
//! scores) once they are read: the one code path of `routelore score` and `POST /score`.

use super::{score_all, InvalidReason, RouteInput, ScoreError, ScoreReport};
use crate::data::challenge::{InvalidScores, SequenceFile, SequenceProblem};
use crate::data::travel::RouteTravelTimes;
use crate::domain::{DomainError, TravelMatrix};
use thiserror::Error;

/// The challenge's score inputs, parsed.
#[derive(Debug, Clone, Default)]
pub struct ScoreFiles {
    pub actual: SequenceFile,
    pub proposed: SequenceFile,
    /// Routes of `actual` without a matrix here are skipped (the score needs one).
    pub travel_times: Vec<RouteTravelTimes>,
    pub invalid_scores: InvalidScores,
}

/// The report, and how many routes of the actual sequences had no travel times.
#[derive(Debug, Clone, PartialEq)]
pub struct FilesScore {
    pub report: ScoreReport,
    pub skipped: usize,
}

/// Input that cannot be scored: the reference side (actual orders, matrices) is broken.
/// An invalid *proposal* is not an error; it is reported per route.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FilesError {
    #[error("actual sequence of route `{route}`: {problem}")]
    BadActual {
        route: String,
        problem: SequenceProblem,
    },
    #[error("travel times of route `{route}`: {error}")]
    BadMatrix { route: String, error: DomainError },
    #[error(transparent)]
    Score(#[from] ScoreError),
}

impl FilesError {
    /// The route the error is about.
    pub fn route(&self) -> &str {
        match self {
            FilesError::BadActual { route, .. } | FilesError::BadMatrix { route, .. } => route,
            FilesError::Score(ScoreError::SizeMismatch { route, .. })
            | FilesError::Score(ScoreError::ActualNotInMatrix { route, .. }) => route,
        }
    }
}

impl ScoreFiles {
    /// Scores every route of the actual sequences that has travel times.
    pub fn score(self) -> Result<FilesScore, FilesError> {
        if let Some((route, problem)) = self.actual.invalid.iter().next() {
            return Err(FilesError::BadActual {
                route: route.clone(),
                problem: problem.clone(),
            });
        }
        let matrices = self.matrices()?;
        let inputs = matrices.iter().filter_map(|(times, travel)| {
            let route = times.route_id.as_str();
            let actual = self.actual.sequences.get(route)?;
            let input = RouteInput {
                actual,
                proposed: proposal(&self.proposed, route),
                travel,
                travel_ids: &times.stops,
                invalid_score: self.invalid_scores.get(route).copied().flatten(),
            };
            Some((route, input))
        });
        let report = score_all(inputs)?;
        let skipped = self.actual.sequences.len() - report.routes.len();
        Ok(FilesScore { report, skipped })
    }

    /// The matrices of the actual routes, validated, in input order.
    fn matrices(&self) -> Result<Vec<(&RouteTravelTimes, TravelMatrix)>, FilesError> {
        self.travel_times
            .iter()
            .filter(|times| self.actual.sequences.contains_key(&times.route_id))
            .map(|times| {
                TravelMatrix::from_flat(times.len(), times.times.clone())
                    .map(|matrix| (times, matrix))
                    .map_err(|error| FilesError::BadMatrix {
                        route: times.route_id.clone(),
                        error,
                    })
            })
            .collect()
    }
}

fn proposal<'a>(proposed: &'a SequenceFile, route: &str) -> Result<&'a [String], InvalidReason> {
    if let Some(problem) = proposed.invalid.get(route) {
        return Err(InvalidReason::BadPositions {
            problem: problem.to_string(),
        });
    }
    proposed
        .sequences
        .get(route)
        .map(Vec::as_slice)
        .ok_or(InvalidReason::MissingRoute)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::challenge::actual_positions_from_value;
    use crate::data::travel_times_from_value;
    use serde_json::json;

    fn files(proposed: serde_json::Value) -> ScoreFiles {
        let actual = json!({"R": {"actual": {"S": 0, "A": 1, "B": 2}}, "X": {"actual": {"S": 0}}});
        let times = json!({"R": {"S": {"S": 0, "A": 5, "B": 9}, "A": {"S": 5, "A": 0, "B": 4}, "B": {"S": 9, "A": 4, "B": 0}}});
        ScoreFiles {
            actual: SequenceFile::from_positions(actual_positions_from_value(actual).unwrap()),
            proposed: SequenceFile::from_positions(
                crate::data::challenge::proposed_positions_from_value(proposed).unwrap(),
            ),
            travel_times: travel_times_from_value(&times).unwrap(),
            invalid_scores: InvalidScores::from([("R".to_owned(), Some(1.0))]),
        }
    }

    #[test]
    fn identity_scores_zero_and_routes_without_times_are_skipped() {
        let scored = files(json!({"R": {"proposed": {"S": 0, "A": 1, "B": 2}}}))
            .score()
            .unwrap();
        assert_eq!(scored.report.mean, Some(0.0));
        assert_eq!(scored.skipped, 1);
    }

    #[test]
    fn a_proposal_missing_a_stop_gets_the_invalid_score_and_a_reason() {
        let scored = files(json!({"R": {"proposed": {"S": 0, "B": 1}}}))
            .score()
            .unwrap();
        let route = &scored.report.routes["R"];
        assert!(!route.valid);
        assert_eq!(route.score, Some(1.0));
        assert!(route.reason.is_some());
    }

    #[test]
    fn a_broken_actual_sequence_names_its_route() {
        let mut bad = files(json!({}));
        bad.actual = SequenceFile::from_positions(
            actual_positions_from_value(json!({"R": {"actual": {"S": 0, "A": 0}}})).unwrap(),
        );
        assert_eq!(bad.score().unwrap_err().route(), "R");
    }
}
