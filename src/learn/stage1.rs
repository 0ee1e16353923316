//! Stage 1: the zone order. The cost of going from zone a to zone b mixes the distance
//! probability `d'_ab` and the transition probability `p_ab`,
//! `c_ab = -w_d log d'_ab - w_p log p_ab`, and the zone order is the station-anchored
//! tour `TSP(c)`; the structured perceptron's features are
//! `Phi(u, x) = [sum x_ab log d'_ab, sum x_ab log p_ab]` (METHOD.md).

use super::instance::closed_arcs;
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
    Given(Vec<String>),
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
        }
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
}
