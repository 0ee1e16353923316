//! Id-level validation of a proposal against the actual order (docs/score.md, "Invalid
//! proposals").

use std::collections::HashMap;
use thiserror::Error;

/// Why a proposal is invalid. Each names the offending stop.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum InvalidReason {
    #[error("no proposal for this route")]
    MissingRoute,
    #[error("stop `{stop}` is listed more than once")]
    DuplicateStop { stop: String },
    #[error("stop `{stop}` is missing")]
    MissingStop { stop: String },
    #[error("stop `{stop}` is not a stop of this route")]
    UnknownStop { stop: String },
    #[error("the proposal starts at `{first}`, not at the station")]
    NotFromStation { first: String },
    /// The proposal's positions do not order its stops (missing, fractional, repeated).
    #[error("unusable positions: {problem}")]
    BadPositions { problem: String },
}

/// Checks `proposed` against the actual order `actual_ids` (station first, ids distinct)
/// and returns the proposal as positions in `actual_ids`, so the actual order itself is
/// `0..actual_ids.len()`.
///
/// Checks in this order: unknown and repeated stops (first offender in proposal order),
/// the start at the station, then missing stops (first in actual order). An empty proposal
/// misses the station.
pub fn validate_proposal<A, P>(
    actual_ids: &[A],
    proposed: &[P],
) -> Result<Vec<usize>, InvalidReason>
where
    A: AsRef<str>,
    P: AsRef<str>,
{
    let position: HashMap<&str, usize> = actual_ids
        .iter()
        .enumerate()
        .map(|(k, id)| (id.as_ref(), k))
        .collect();
    let mut seen = vec![false; actual_ids.len()];
    let mut out = Vec::with_capacity(proposed.len());
    for id in proposed {
        let id = id.as_ref();
        let Some(&k) = position.get(id) else {
            return Err(InvalidReason::UnknownStop {
                stop: id.to_owned(),
            });
        };
        if std::mem::replace(&mut seen[k], true) {
            return Err(InvalidReason::DuplicateStop {
                stop: id.to_owned(),
            });
        }
        out.push(k);
    }
    if let Some(&first) = out.first() {
        if first != 0 {
            return Err(InvalidReason::NotFromStation {
                first: actual_ids[first].as_ref().to_owned(),
            });
        }
    }
    if let Some(missing) = seen.iter().position(|&s| !s) {
        return Err(InvalidReason::MissingStop {
            stop: actual_ids[missing].as_ref().to_owned(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ACTUAL: [&str; 4] = ["ST", "AA", "NA", "CC"];

    fn check(proposed: &[&str]) -> Result<Vec<usize>, InvalidReason> {
        validate_proposal(&ACTUAL, proposed)
    }

    #[test]
    fn a_permutation_from_the_station_maps_to_actual_positions() {
        assert_eq!(check(&["ST", "CC", "AA", "NA"]), Ok(vec![0, 3, 1, 2]));
        assert_eq!(check(&ACTUAL), Ok(vec![0, 1, 2, 3]));
    }

    #[test]
    fn each_kind_of_invalid_proposal_is_named() {
        let stop = |s: &str| s.to_owned();
        assert_eq!(
            check(&["ST", "AA", "AA", "CC"]),
            Err(InvalidReason::DuplicateStop { stop: stop("AA") })
        );
        assert_eq!(
            check(&["ST", "AA", "CC"]),
            Err(InvalidReason::MissingStop { stop: stop("NA") })
        );
        assert_eq!(
            check(&["ST", "AA", "NA", "CC", "ZZ"]),
            Err(InvalidReason::UnknownStop { stop: stop("ZZ") })
        );
        assert_eq!(
            check(&["AA", "ST", "NA", "CC"]),
            Err(InvalidReason::NotFromStation { first: stop("AA") })
        );
        assert_eq!(
            check(&[]),
            Err(InvalidReason::MissingStop { stop: stop("ST") })
        );
    }

    #[test]
    fn reasons_read_well() {
        assert_eq!(
            InvalidReason::NotFromStation { first: "AA".into() }.to_string(),
            "the proposal starts at `AA`, not at the station"
        );
    }
}
