//! Stage 2's travel term: a stop pair's driving time over the route's mean, mixed with
//! their great-circle distance over its mean.
//!
//! Why the straight line: with an even mix instead of driving times alone, stage 2 given
//! the driven zone order came closer to the drivers on the shared stations, and so did the
//! default method, on every station
//! (docs/research/2026-12-18-session-10-stage-2-on-foot.md). The cause is not measured; one
//! reading is that drivers park and walk between nearby stops, which a driving-time matrix
//! (one-way streets, turns, the way round a block) does not see. The reported travel time
//! and the schedule stay in driving seconds: only the order stage 2 chooses changes.

use super::instance::TravelTimes;
use crate::domain::{haversine_m, RouteInstance};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The weight of the great-circle distance in stage 2's travel term, in [0, 1]: 0 is the
/// driving time alone (docs/method.md, "Stage-2 cost"; model files before format 5), 1 the
/// straight line alone.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Serialize, Deserialize)]
#[serde(try_from = "f64", into = "f64")]
pub struct StraightLineShare(f64);

/// A share outside [0, 1] or not a number.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("straight-line share must be a number in [0, 1], got {0}")]
pub struct InvalidShare(pub f64);

impl StraightLineShare {
    /// Driving time alone: the paper's travel term, and what model files before format 5
    /// plan with.
    pub const NONE: StraightLineShare = StraightLineShare(0.0);
    /// The default for new models: the middle of a smooth optimum on the shared stations,
    /// where every share from 0.25 to 0.75 beat both ends (0 and 1) and 0.5 scored best
    /// (docs/research/2026-12-18-session-10-stage-2-on-foot.md).
    pub const DEFAULT: StraightLineShare = StraightLineShare(0.5);

    pub fn get(self) -> f64 {
        self.0
    }

    /// [`Self::NONE`], as a function: the serde default of the documents (model files, job
    /// plans) written before the share existed, whose stage 2 planned on driving times.
    pub fn written_before_the_share() -> Self {
        Self::NONE
    }
}

impl Default for StraightLineShare {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl TryFrom<f64> for StraightLineShare {
    type Error = InvalidShare;

    fn try_from(value: f64) -> Result<Self, Self::Error> {
        if (0.0..=1.0).contains(&value) {
            Ok(StraightLineShare(value))
        } else {
            Err(InvalidShare(value))
        }
    }
}

impl From<StraightLineShare> for f64 {
    fn from(share: StraightLineShare) -> f64 {
        share.0
    }
}

impl std::str::FromStr for StraightLineShare {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let value: f64 = text
            .parse()
            .map_err(|_| format!("`{text}` is not a number"))?;
        StraightLineShare::try_from(value).map_err(|e| e.to_string())
    }
}

/// Stage 2's travel term of every stop pair (n x n, row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct StopTravel {
    n: usize,
    cost: Vec<f64>,
}

impl StopTravel {
    /// `(1 - s) t_ij / mean(t) + s h_ij / mean(h)` for share s, with `t` the route's travel
    /// times and `h` the great-circle distance between its nodes (means off the diagonal).
    /// A route without a matrix is already planned on great-circle times, whose normalised
    /// value is `h / mean(h)`: its term is the same whatever s is, and is not recomputed.
    pub fn new(instance: &RouteInstance, travel: &TravelTimes, share: StraightLineShare) -> Self {
        let n = travel.n();
        let normalised = || {
            (0..n * n)
                .map(|k| travel.normalised(k / n, k % n))
                .collect()
        };
        let s = share.get();
        if s == 0.0 || instance.travel().is_none() || n < 2 {
            return StopTravel {
                n,
                cost: normalised(),
            };
        }
        let nodes = instance.nodes();
        let metres: Vec<f64> = (0..n * n)
            .map(|k| haversine_m(nodes[k / n].location(), nodes[k % n].location()))
            .collect();
        // The diagonal is 0 in both terms, so the sum over all pairs is the off-diagonal sum.
        let mean_m = metres.iter().sum::<f64>() / (n * (n - 1)) as f64;
        if mean_m <= 0.0 {
            // Every node at one point: the straight line says nothing.
            return StopTravel {
                n,
                cost: normalised(),
            };
        }
        let cost = metres
            .iter()
            .enumerate()
            .map(|(k, m)| (1.0 - s) * travel.normalised(k / n, k % n) + s * m / mean_m)
            .collect();
        StopTravel { n, cost }
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// The term of arc i -> j.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.cost[i * self.n + j]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{RouteInstance, Station, Stop, TravelMatrix};

    /// The station and three stops on a line, 0.001 degrees of latitude apart, with a
    /// driving matrix where 1 -> 2 is a long way round (one-way street).
    fn instance(with_matrix: bool) -> RouteInstance {
        let station = Station::new("S", "D", 0.0, 0.0).unwrap();
        let stops = (1..=3)
            .map(|k| Stop::new(format!("s{k}"), 0.001 * k as f64, 0.0, None).unwrap())
            .collect();
        let matrix = with_matrix.then(|| {
            let mut rows = vec![vec![10.0; 4]; 4];
            for (i, row) in rows.iter_mut().enumerate() {
                row[i] = 0.0;
            }
            rows[1][2] = 70.0;
            TravelMatrix::from_rows(rows).unwrap()
        });
        RouteInstance::new("r", station, stops, matrix).unwrap()
    }

    #[test]
    fn the_share_mixes_the_normalised_driving_time_with_the_normalised_straight_line() {
        let r = instance(true);
        let travel = TravelTimes::new(&r, 8.0);
        // Driving: 11 arcs of 10 s and one of 70 s, mean 15 s.
        assert_eq!(travel.mean(), 15.0);
        let none = StopTravel::new(&r, &travel, StraightLineShare::NONE);
        assert!((none.get(1, 2) - 70.0 / 15.0).abs() < 1e-12);
        let half = StopTravel::new(&r, &travel, StraightLineShare::DEFAULT);
        let metres =
            |i: usize, j: usize| haversine_m(r.nodes()[i].location(), r.nodes()[j].location());
        let mean_m: f64 = (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| metres(i, j))
            .sum::<f64>()
            / 12.0;
        for (i, j) in [(1, 2), (2, 1), (0, 3)] {
            let expected = 0.5 * travel.normalised(i, j) + 0.5 * metres(i, j) / mean_m;
            assert!((half.get(i, j) - expected).abs() < 1e-12, "({i}, {j})");
        }
        // The one-way street costs less once walking counts: 1 -> 2 is the nearest pair.
        assert!(half.get(1, 2) < none.get(1, 2));
        assert_eq!(half.get(2, 2), 0.0);
        let line = StopTravel::new(&r, &travel, StraightLineShare::try_from(1.0).unwrap());
        assert!((line.get(1, 2) - line.get(2, 1)).abs() < 1e-12);
    }

    #[test]
    fn a_route_without_a_matrix_plans_on_the_straight_line_whatever_the_share() {
        let r = instance(false);
        let travel = TravelTimes::new(&r, 8.0);
        let none = StopTravel::new(&r, &travel, StraightLineShare::NONE);
        let half = StopTravel::new(&r, &travel, StraightLineShare::DEFAULT);
        assert_eq!(none, half);
        assert!((none.get(0, 1) - travel.normalised(0, 1)).abs() < 1e-12);
    }

    #[test]
    fn shares_outside_zero_to_one_are_refused_at_the_edge() {
        for bad in [-0.1, 1.5, f64::NAN, f64::INFINITY] {
            assert!(StraightLineShare::try_from(bad).is_err(), "{bad}");
        }
        assert_eq!("0.25".parse::<StraightLineShare>().unwrap().get(), 0.25);
        assert!("x".parse::<StraightLineShare>().is_err());
        assert!("2"
            .parse::<StraightLineShare>()
            .unwrap_err()
            .contains("[0, 1]"));
        let json: Result<StraightLineShare, _> = serde_json::from_str("1.2");
        assert!(json.is_err());
        let ok: StraightLineShare = serde_json::from_str("0.5").unwrap();
        assert_eq!(ok, StraightLineShare::DEFAULT);
        assert_eq!(serde_json::to_string(&ok).unwrap(), "0.5");
    }
}
