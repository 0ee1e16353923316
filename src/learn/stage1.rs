//! Stage 1: the zone order. The cost of going from zone a to zone b mixes the distance
//! probability `d'_ab` and the transition probability `p_ab`,
//! `c_ab = -w_d log d'_ab - w_p log p_ab`, and the zone order is the station-anchored
//! tour `TSP(c)`; the structured perceptron's features are
//! `Phi(u, x) = [sum x_ab log d'_ab, sum x_ab log p_ab]` (docs/method.md, "Stage-1 cost"
//! and "Stage-1 perceptron").

use super::instance::closed_arcs;
use crate::domain::{InnerId, SuperZone, ZoneId};
use crate::tsp::{CostMatrix, TspError};
use serde::{Deserialize, Serialize};

/// How the zone order is chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoneMethod {
    /// TSP over the raw zone distances `d_ab` (no history needed).
    Distance,
    /// `w_d = 0, w_p = 1`: the maximum-likelihood zone order.
    Markov,
    /// `w_d = w_p = 1`.
    MarkovDistance,
    /// The station's learned `(w_d, w_p)`.
    Sop,
    /// A given zone order (e.g. the driven one, as a diagnostic of stage 2): zone ids in
    /// visit order, the station's zone node optional. Zones it misses go last.
    Given(Vec<ZoneId>),
}

impl ZoneMethod {
    /// The fixed weights of the weighted methods, `None` for the others.
    pub fn fixed_weights(&self) -> Option<[f64; 2]> {
        match self {
            ZoneMethod::Markov => Some([0.0, 1.0]),
            ZoneMethod::MarkovDistance => Some([1.0, 1.0]),
            _ => None,
        }
    }
}

/// Number of stage-1 features: the paper's two (`log d'`, `log p`) and the
/// [`EXTRA_FEATURES`] beyond it.
pub const STAGE1_FEATURES: usize = 2 + EXTRA_FEATURES;

/// Stage-1 features beyond the paper (the paper's future work), in weight order
/// ([`EXTRA_FEATURE_NAMES`]):
/// - `parent_p`: `log p` of the transition between the zones' parents (`D-16.2C` -> `D-16.2`);
/// - `same_parent`: both zones have the same parent (`D-16.2C`, `D-16.2F`);
/// - `neighbour_id`: inner ids one step apart (`D-16.2C` -> `D-16.2D` or `D-16.3C`);
/// - `same_super`: the same super-zone (`D-16` of `D-16.2C`);
/// - `adjacent_super`: super-zones of one region whose numbers differ by one (`D-16`, `D-17`);
/// - `reference_next`, `reference_before`: the order of the station's most similar driven
///   routes ([`super::reference`]);
/// - `block_step`: the same letter in the next or previous numbered block (`D-16.2C` ->
///   `D-16.3C`), one of the two kinds of `neighbour_id` step. Drivers follow this axis of
///   the inner-id grid: on each of the six stations in `../shared/data/lmrrc/`, such an
///   arc of a route is driven 34-46% of the time, the letter step (`D-16.2C` ->
///   `D-16.2D`) 15-23% (`scripts/research/zone_steps.py`), and `neighbour_id` alone rewards both
///   alike.
///
/// Arc features of the cost `c_ab = -sum_k w_k f_k(a, b)`, all with `w_k >= 0`: each says
/// what drivers are expected to prefer. docs/zones.md, "Steps between consecutive zones",
/// measures the zone-id ones: three zone steps in four stay inside the super-zone with an
/// inner id one step away, and leaving a super-zone almost always goes to the next or
/// previous number.
pub const EXTRA_FEATURES: usize = 8;

/// The names of the [`EXTRA_FEATURES`], in weight order.
pub const EXTRA_FEATURE_NAMES: [&str; EXTRA_FEATURES] = [
    "parent_p",
    "same_parent",
    "neighbour_id",
    "same_super",
    "adjacent_super",
    "reference_next",
    "reference_before",
    "block_step",
];

/// The per-instance inputs of stage 1 over its m zones (station's zone node = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneFeatures {
    m: usize,
    /// Raw zone distances `d_ab`.
    distance: Vec<f64>,
    /// `log d'_ab`.
    log_d: Vec<f64>,
    /// `log p_ab` (all zero when the station has no zone model).
    log_p: Vec<f64>,
    /// The [`EXTRA_FEATURES`] arc matrices (m x m each; all zero unless set).
    extra: [Vec<f64>; EXTRA_FEATURES],
}

impl ZoneFeatures {
    /// From m, the zone distances (m x m, floored off the diagonal) and `log p` (m x m).
    pub fn new(m: usize, distance: Vec<f64>, log_p: Vec<f64>) -> Self {
        let log_d = log_distance_probabilities(&distance, m);
        ZoneFeatures {
            m,
            distance,
            log_d,
            log_p,
            extra: std::array::from_fn(|_| vec![0.0; m * m]),
        }
    }

    /// With the features beyond the paper (each m x m, see [`EXTRA_FEATURES`]).
    pub fn with_extra(mut self, extra: [Vec<f64>; EXTRA_FEATURES]) -> Self {
        debug_assert!(extra.iter().all(|f| f.len() == self.m * self.m));
        self.extra = extra;
        self
    }

    /// Feature k of arc (a, b).
    fn feature(&self, k: usize, index: usize) -> f64 {
        match k {
            0 => self.log_d[index],
            1 => self.log_p[index],
            _ => self.extra[k - 2][index],
        }
    }

    /// `c_ab = -sum_k w_k f_k(a, b)` over all [`STAGE1_FEATURES`].
    pub fn costs_all(&self, w: &[f64; STAGE1_FEATURES]) -> Result<CostMatrix, TspError> {
        let m = self.m;
        CostMatrix::from_fn(m, |a, b| {
            let i = a * m + b;
            -(0..STAGE1_FEATURES)
                .map(|k| w[k] * self.feature(k, i))
                .sum::<f64>()
        })
    }

    /// `Phi(u, x)` over all [`STAGE1_FEATURES`].
    pub fn phi_all(&self, tour: &[usize]) -> [f64; STAGE1_FEATURES] {
        let m = self.m;
        closed_arcs(tour).fold([0.0; STAGE1_FEATURES], |mut acc, (a, b)| {
            for (k, v) in acc.iter_mut().enumerate() {
                *v += self.feature(k, a * m + b);
            }
            acc
        })
    }

    pub fn m(&self) -> usize {
        self.m
    }

    /// `c_ab = -w_d log d'_ab - w_p log p_ab`.
    pub fn costs(&self, w: [f64; 2]) -> Result<CostMatrix, TspError> {
        let m = self.m;
        CostMatrix::from_fn(m, |a, b| {
            -w[0] * self.log_d[a * m + b] - w[1] * self.log_p[a * m + b]
        })
    }

    /// The raw distances as costs (method `distance`).
    pub fn distance_costs(&self) -> Result<CostMatrix, TspError> {
        CostMatrix::new(self.m, self.distance.clone())
    }

    /// `Phi(u, x)` for a zone tour (local zone ids from 0, closed back to the station).
    pub fn phi(&self, tour: &[usize]) -> [f64; 2] {
        let m = self.m;
        closed_arcs(tour).fold([0.0, 0.0], |acc, (a, b)| {
            [
                acc[0] + self.log_d[a * m + b],
                acc[1] + self.log_p[a * m + b],
            ]
        })
    }
}

/// The zone-id indicators of the zones, m x m each (the station's zone node has none):
/// same parent, neighbouring inner id, same super-zone, adjacent super-zone, and the
/// neighbouring inner ids that are a block step (same letter).
pub fn zone_id_indicators(zones: &[ZoneId]) -> [Vec<f64>; 5] {
    let m = zones.len();
    let parts: Vec<Option<InnerId>> = zones.iter().map(ZoneId::inner).collect();
    let parents: Vec<Option<&str>> = zones.iter().map(ZoneId::parent).collect();
    // From the inner ids already parsed, as `ZoneId::super_zone` would give them.
    let supers: Vec<Option<SuperZone>> = parts
        .iter()
        .map(|p| p.as_ref().and_then(InnerId::super_zone_id))
        .collect();
    let mut same = vec![0.0; m * m];
    let mut adjacent = vec![0.0; m * m];
    let mut same_super = vec![0.0; m * m];
    let mut adjacent_super = vec![0.0; m * m];
    let mut block_step = vec![0.0; m * m];
    for a in 0..m {
        for b in (0..m).filter(|&b| b != a) {
            if parents[a].is_some() && parents[a] == parents[b] {
                same[a * m + b] = 1.0;
            }
            if let (Some(x), Some(y)) = (&parts[a], &parts[b]) {
                if x.neighbours(y) {
                    adjacent[a * m + b] = 1.0;
                    if x.same_letter(y) {
                        block_step[a * m + b] = 1.0;
                    }
                }
                if x.super_zone == y.super_zone {
                    same_super[a * m + b] = 1.0;
                }
            }
            if let (Some(x), Some(y)) = (&supers[a], &supers[b]) {
                if x.adjacent(y) {
                    adjacent_super[a * m + b] = 1.0;
                }
            }
        }
    }
    [same, adjacent, same_super, adjacent_super, block_step]
}

/// `log d'_ab` with `d'_ab = (1/d_ab) / sum_k (1/d_ak)` over the instance's zones.
pub fn log_distance_probabilities(distance: &[f64], m: usize) -> Vec<f64> {
    let mut out = vec![0.0; m * m];
    for a in 0..m {
        let row = &distance[a * m..(a + 1) * m];
        let total: f64 = (0..m).filter(|&b| b != a).map(|b| 1.0 / row[b]).sum();
        for b in (0..m).filter(|&b| b != a) {
            out[a * m + b] = (1.0 / row[b] / total).ln();
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_probabilities_are_normalised_inverse_distances() {
        let d = vec![0.0, 1.0, 3.0, 2.0, 0.0, 2.0, 1.0, 1.0, 0.0];
        let ld = log_distance_probabilities(&d, 3);
        // Row 0: 1/1 and 1/3 -> 0.75 and 0.25.
        assert!((ld[1].exp() - 0.75).abs() < 1e-12);
        assert!((ld[2].exp() - 0.25).abs() < 1e-12);
        assert!((ld[3].exp() - 0.5).abs() < 1e-12);
        assert_eq!(ld[0], 0.0);
    }

    #[test]
    fn features_sum_the_logs_along_the_closed_tour_and_costs_mix_them() {
        let d = vec![0.0, 1.0, 3.0, 2.0, 0.0, 2.0, 1.0, 1.0, 0.0];
        let lp: Vec<f64> = (0..9).map(|k| -(k as f64)).collect();
        let f = ZoneFeatures::new(3, d.clone(), lp);
        let ld = log_distance_probabilities(&d, 3);
        let phi = f.phi(&[0, 2, 1]);
        assert!((phi[0] - (ld[2] + ld[7] + ld[3])).abs() < 1e-12);
        assert_eq!(phi[1], -(2.0 + 7.0 + 3.0));
        let c = f.costs([2.0, 0.5]).unwrap();
        assert!((c.cost(0, 2) - (-2.0 * ld[2] + 0.5 * 2.0)).abs() < 1e-12);
        assert!((c.tour_cost(&[0, 2, 1]) + 2.0 * phi[0] + 0.5 * phi[1]).abs() < 1e-9);
        assert_eq!(f.distance_costs().unwrap().cost(0, 2), 3.0);
    }

    #[test]
    fn extra_features_enter_costs_and_phi_with_their_weights() {
        let d = vec![0.0, 1.0, 3.0, 2.0, 0.0, 2.0, 1.0, 1.0, 0.0];
        let lp: Vec<f64> = (0..9).map(|k| -(k as f64)).collect();
        let parent: Vec<f64> = (0..9).map(|k| -0.5 * k as f64).collect();
        let same = vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0];
        let plain = ZoneFeatures::new(3, d.clone(), lp.clone());
        let mut extra: [Vec<f64>; EXTRA_FEATURES] = std::array::from_fn(|_| vec![0.0; 9]);
        extra[0] = parent;
        extra[1] = same;
        extra[6] = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0];
        extra[7] = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0];
        let f = plain.clone().with_extra(extra);
        let tour = [0, 1, 2];
        let phi = f.phi_all(&tour);
        assert_eq!(&phi[..2], &plain.phi(&tour)[..]);
        assert_eq!(phi[2], -0.5 * (1.0 + 5.0 + 6.0));
        assert_eq!(phi[3], 1.0);
        assert_eq!(phi[4], 0.0);
        assert_eq!(phi[8], 0.5);
        assert_eq!(phi[9], 0.25);
        let w = [1.0, 2.0, 0.5, 3.0, 7.0, 0.0, 0.0, 0.0, 4.0, 8.0];
        let c = f.costs_all(&w).unwrap();
        let dot: f64 = w.iter().zip(&phi).map(|(w, p)| w * p).sum();
        assert!((c.tour_cost(&tour) + dot).abs() < 1e-9);
        // With zero extra weights the costs are the paper's.
        let paper = f
            .costs_all(&[1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        assert!((paper.cost(1, 2) - plain.costs([1.0, 2.0]).unwrap().cost(1, 2)).abs() < 1e-12);
    }

    #[test]
    fn zone_id_indicators_mark_siblings_and_neighbouring_inner_ids() {
        let zones: Vec<ZoneId> = [
            "station:X",
            "D-16.2C",
            "D-16.2D",
            "D-16.3C",
            "D-16.2F",
            "E-1.2C",
        ]
        .iter()
        .map(|z| ZoneId::from(*z))
        .collect();
        let [same, adjacent, same_super, adjacent_super, block] = zone_id_indicators(&zones);
        let m = zones.len();
        let at = |v: &[f64], a: usize, b: usize| v[a * m + b];
        assert_eq!(at(&same, 1, 2), 1.0);
        assert_eq!(at(&same, 1, 4), 1.0);
        assert_eq!(at(&same, 1, 3), 0.0);
        assert_eq!(at(&same, 0, 1), 0.0);
        assert_eq!(at(&adjacent, 1, 2), 1.0);
        assert_eq!(at(&adjacent, 2, 1), 1.0);
        assert_eq!(at(&adjacent, 1, 3), 1.0);
        assert_eq!(at(&adjacent, 2, 3), 0.0);
        assert_eq!(at(&adjacent, 1, 4), 0.0);
        assert_eq!(at(&adjacent, 1, 5), 0.0);
        assert_eq!(at(&adjacent, 0, 1), 0.0);
        assert!((0..m).all(|a| at(&same, a, a) == 0.0 && at(&adjacent, a, a) == 0.0));
        // D-16.2C / D-16.3C / D-16.2F share super-zone D-16; E-1 is another region.
        assert_eq!(at(&same_super, 1, 3), 1.0);
        assert_eq!(at(&same_super, 4, 1), 1.0);
        assert_eq!(at(&same_super, 1, 5), 0.0);
        assert_eq!(at(&same_super, 0, 1), 0.0);
        assert!(adjacent_super.iter().all(|&v| v == 0.0));
        // Of the neighbours, only D-16.2C ~ D-16.3C is a block step (same letter), both ways.
        assert_eq!(at(&block, 1, 3), 1.0);
        assert_eq!(at(&block, 3, 1), 1.0);
        let blocks = block.iter().filter(|&&v| v == 1.0).count();
        assert_eq!(blocks, 2);
        assert!((0..m * m).all(|k| block[k] <= adjacent[k]));
    }

    #[test]
    fn adjacent_super_zones_are_one_number_apart_in_one_region() {
        let zones: Vec<ZoneId> = ["station:X", "D-16.2C", "D-17.1A", "D-18.1A", "E-17.1A"]
            .iter()
            .map(|z| ZoneId::from(*z))
            .collect();
        let [_, _, same_super, adjacent_super, _] = zone_id_indicators(&zones);
        let m = zones.len();
        let at = |v: &[f64], a: usize, b: usize| v[a * m + b];
        assert_eq!(at(&adjacent_super, 1, 2), 1.0);
        assert_eq!(at(&adjacent_super, 2, 1), 1.0);
        assert_eq!(at(&adjacent_super, 2, 3), 1.0);
        assert_eq!(at(&adjacent_super, 1, 3), 0.0);
        assert_eq!(at(&adjacent_super, 2, 4), 0.0);
        assert_eq!(at(&adjacent_super, 0, 1), 0.0);
        assert!(same_super.iter().all(|&v| v == 0.0));
    }
}
