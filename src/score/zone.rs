//! The zone score: the route score applied to zone sequences, with the mean stop-to-stop
//! travel time between two zones standing in for `t` (docs/score.md, "The zone score").

use super::erp::{score_normalised, NormalisedTimes};
use super::validate::{validate_proposal, InvalidReason};
use crate::domain::{RouteZones, TravelMatrix, ZoneId};

/// A route's zone-level travel times, built once and reused for every proposal.
#[derive(Debug, Clone)]
pub struct ZoneTimes {
    /// The route's zones (local ids in order of first appearance by node index, the
    /// station's first).
    zones: RouteZones,
    matrix: TravelMatrix,
    normalised: NormalisedTimes,
}

impl ZoneTimes {
    /// From the zone of every node (node 0 the station's zone node) and the route's matrix.
    ///
    /// Entry (a, b) is the mean of `t(i, j)` over nodes i in zone a and j in zone b, i != j;
    /// a zone of one node has 0 on the diagonal (no stop-to-stop pair inside it).
    ///
    /// # Panics
    /// When `zones` and `t` differ in length.
    pub fn new(zones: &[ZoneId], t: &TravelMatrix) -> Self {
        Self::of(RouteZones::new(zones), t)
    }

    /// As [`ZoneTimes::new`], from zones already interned.
    ///
    /// # Panics
    /// When `zones` and `t` differ in length.
    pub fn of(zones: RouteZones, t: &TravelMatrix) -> Self {
        assert_eq!(
            zones.node_zone().len(),
            t.len(),
            "one zone per node of the matrix"
        );
        let means = zones.mean_times(|i, j| t.get(i, j));
        // Means of finite non-negative times are finite and non-negative: always a valid matrix.
        let matrix = match TravelMatrix::from_flat(zones.len(), means) {
            Ok(matrix) => matrix,
            Err(err) => unreachable!("mean travel times form a valid matrix: {err}"),
        };
        let normalised = NormalisedTimes::new(&matrix);
        ZoneTimes {
            zones,
            matrix,
            normalised,
        }
    }

    /// The route's zones; row/column k of [`Self::matrix`] is `zones()[k]`.
    pub fn zones(&self) -> &[ZoneId] {
        self.zones.names()
    }

    /// The zone-level mean travel times.
    pub fn matrix(&self) -> &TravelMatrix {
        &self.matrix
    }

    /// The zone score of two node orders (station first, each a permutation of the nodes):
    /// the route score of their zone sequences (zones in order of first visit).
    ///
    /// # Panics
    /// When an order names a node outside the route.
    pub fn score_orders(&self, actual_order: &[usize], proposed_order: &[usize]) -> f64 {
        let actual = self.zones.sequence(actual_order);
        let proposed = self.zones.sequence(proposed_order);
        score_normalised(&actual, &proposed, &self.normalised)
    }

    /// The zone score of two zone sequences given as ids (stage 1's output). The proposal
    /// must list the actual sequence's zones, each once, station zone first.
    pub fn score_sequences<A, P>(&self, actual: &[A], proposed: &[P]) -> Result<f64, InvalidReason>
    where
        A: AsRef<str>,
        P: AsRef<str>,
    {
        let positions = validate_proposal(actual, proposed)?;
        let actual_index = actual
            .iter()
            .map(|zone| {
                self.zones
                    .local_id(zone.as_ref())
                    .ok_or_else(|| InvalidReason::UnknownStop {
                        stop: zone.as_ref().to_owned(),
                    })
            })
            .collect::<Result<Vec<usize>, _>>()?;
        let proposed_index: Vec<usize> = positions.iter().map(|&k| actual_index[k]).collect();
        Ok(score_normalised(
            &actual_index,
            &proposed_index,
            &self.normalised,
        ))
    }
}

/// The zone score of two node orders with the route's zones per node and travel matrix.
/// Builds the zone matrix each call; keep a [`ZoneTimes`] to score many proposals.
pub fn zone_score(
    actual_order: &[usize],
    proposed_order: &[usize],
    zones: &[ZoneId],
    t: &TravelMatrix,
) -> f64 {
    ZoneTimes::new(zones, t).score_orders(actual_order, proposed_order)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zones(ids: &[&str]) -> Vec<ZoneId> {
        ids.iter().map(|z| ZoneId::from(*z)).collect()
    }

    /// Station s, then stops in zones a, a, b. t(i, j) = 10 i + j off the diagonal.
    fn route() -> (Vec<ZoneId>, TravelMatrix) {
        let t = TravelMatrix::from_flat(
            4,
            (0..16)
                .map(|k| {
                    if k / 4 == k % 4 {
                        0.0
                    } else {
                        (10 * (k / 4) + k % 4) as f64
                    }
                })
                .collect(),
        )
        .unwrap();
        (zones(&["s", "a", "a", "b"]), t)
    }

    #[test]
    fn zone_matrix_is_the_mean_stop_to_stop_time() {
        let (zones, t) = route();
        let zt = ZoneTimes::new(&zones, &t);
        assert_eq!(zt.zones(), &["s", "a", "b"]);
        let m = zt.matrix();
        // s -> a: t(0,1), t(0,2) = 1, 2; a -> a: t(1,2), t(2,1) = 12, 21; a -> b: 13, 23.
        assert_eq!((m.get(0, 1), m.get(1, 1), m.get(1, 2)), (1.5, 16.5, 18.0));
        // One-node zones have no inner pair.
        assert_eq!((m.get(0, 0), m.get(2, 2)), (0.0, 0.0));
        assert_eq!((m.get(2, 0), m.get(2, 1)), (30.0, 31.5));
    }

    #[test]
    fn zone_score_compares_first_visit_zone_sequences() {
        let (zones, t) = route();
        // Same zone sequence (s, a, b) whatever the order inside zone a.
        assert_eq!(zone_score(&[0, 1, 2, 3], &[0, 2, 1, 3], &zones, &t), 0.0);
        // Three zones: two drop-off zones, n = 2 gives SD = 0 whatever the order.
        assert_eq!(zone_score(&[0, 1, 2, 3], &[0, 3, 1, 2], &zones, &t), 0.0);
        let four = TravelMatrix::from_flat(5, (0..25).map(|k| (k % 7) as f64).collect()).unwrap();
        let zones = self::zones(&["s", "a", "b", "c", "a"]);
        let zt = ZoneTimes::new(&zones, &four);
        let score = zt.score_orders(&[0, 1, 4, 2, 3], &[0, 2, 1, 3, 4]);
        let by_ids = zt.score_sequences(&["s", "a", "b", "c"], &["s", "b", "a", "c"]);
        assert!(score > 0.0);
        assert_eq!(by_ids, Ok(score));
        assert_eq!(
            zt.score_sequences(&["s", "a", "b", "c"], &["s", "b", "c"]),
            Err(InvalidReason::MissingStop { stop: "a".into() })
        );
    }
}
