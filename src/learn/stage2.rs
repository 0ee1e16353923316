//! Stage 2: the stop order. Every arc i -> j gets a class from the zone order of stage 1
//! (`k = O_j - O_i`: same, next, next2, prev, prev2, far) and the cost
//! `c_ij = w0 t_ij + w1 [same] + ... + w6 [far]`, with `t_ij` the travel term of
//! [`super::stop_travel`]: the travel time over the instance's mean (docs/method.md,
//! "Stage-2 cost"), mixed with the great-circle distance over its mean. The station has
//! `O = 0` leaving and `O = m + 1` entering.

use super::instance::{closed_arcs, TravelTimes};
use super::stop_travel::StopTravel;
use crate::tsp::{CostMatrix, TspError};
use serde::{Deserialize, Serialize};

/// The paper's first penalty row (w0..w6).
pub const PAPER_PENALTIES_MILD: [f64; 7] = [2.0, 1.0, 1.5, 2.0, 1.5, 2.0, 2.0];
/// The paper's best starting weights (docs/method.md, "The paper's starting weights"), also
/// the perceptron's default start.
pub const PAPER_PENALTIES: [f64; 7] = [2.0, 1.0, 2.0, 4.0, 2.0, 4.0, 6.0];

/// The class of an arc relative to the zone order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArcClass {
    Same,
    Next,
    Next2,
    Prev,
    Prev2,
    Far,
}

impl ArcClass {
    pub const ALL: [ArcClass; 6] = [
        ArcClass::Same,
        ArcClass::Next,
        ArcClass::Next2,
        ArcClass::Prev,
        ArcClass::Prev2,
        ArcClass::Far,
    ];

    /// The class of a jump `k = O_j - O_i` in the zone order.
    pub fn of_jump(k: i64) -> ArcClass {
        match k {
            0 => ArcClass::Same,
            1 => ArcClass::Next,
            2 => ArcClass::Next2,
            -1 => ArcClass::Prev,
            -2 => ArcClass::Prev2,
            _ => ArcClass::Far,
        }
    }

    /// Index 0..6 (weight index minus one).
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Number of arcs of each class along a tour, in [`ArcClass::ALL`] order.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassCounts {
    pub same: usize,
    pub next: usize,
    pub next2: usize,
    pub prev: usize,
    pub prev2: usize,
    pub far: usize,
}

impl ClassCounts {
    fn add(&mut self, class: ArcClass) {
        let slot = match class {
            ArcClass::Same => &mut self.same,
            ArcClass::Next => &mut self.next,
            ArcClass::Next2 => &mut self.next2,
            ArcClass::Prev => &mut self.prev,
            ArcClass::Prev2 => &mut self.prev2,
            ArcClass::Far => &mut self.far,
        };
        *slot += 1;
    }

    pub fn as_array(&self) -> [usize; 6] {
        [
            self.same, self.next, self.next2, self.prev, self.prev2, self.far,
        ]
    }
}

/// The arc classes of one instance for one zone order.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneOrderIndex {
    /// Position 1..=m of every local zone in the zone order (the station's zone: 0).
    position: Vec<i64>,
    node_zone: Vec<usize>,
    /// Number of zones in the order, the station's excluded.
    m: i64,
}

impl ZoneOrderIndex {
    /// From a zone tour (local zone ids starting with the station's 0) and the local zone
    /// of every node. Zones missing from the tour are placed after it, in id order.
    pub fn new(zone_tour: &[usize], node_zone: &[usize], zones: usize) -> Self {
        let mut position = vec![-1i64; zones];
        let mut next = 0i64;
        let missing: Vec<usize> = (0..zones).filter(|z| !zone_tour.contains(z)).collect();
        for &z in zone_tour.iter().filter(|&&z| z != 0).chain(&missing) {
            if z != 0 && position[z] < 0 {
                next += 1;
                position[z] = next;
            }
        }
        if let Some(station) = position.first_mut() {
            *station = 0;
        }
        ZoneOrderIndex {
            position,
            node_zone: node_zone.to_vec(),
            m: next,
        }
    }

    /// The class of arc i -> j (node indices). Leaving the station counts from `O = 0`,
    /// entering it counts to `O = m + 1`.
    #[inline]
    pub fn class(&self, i: usize, j: usize) -> ArcClass {
        let from = if i == 0 {
            0
        } else {
            self.position[self.node_zone[i]]
        };
        let to = if j == 0 {
            self.m + 1
        } else {
            self.position[self.node_zone[j]]
        };
        ArcClass::of_jump(to - from)
    }

    /// Class counts along a closed tour.
    pub fn class_counts(&self, tour: &[usize]) -> ClassCounts {
        let mut counts = ClassCounts::default();
        for (i, j) in closed_arcs(tour) {
            counts.add(self.class(i, j));
        }
        counts
    }

    /// `c_ij = w0 t_ij + w[class(i, j)]`, with `t_ij` stage 2's travel term.
    pub fn costs(&self, travel: &StopTravel, w: &[f64; 7]) -> Result<CostMatrix, TspError> {
        CostMatrix::from_fn(travel.n(), |i, j| {
            w[0] * travel.get(i, j) + w[1 + self.class(i, j).index()]
        })
    }

    /// A start tour that follows the zone order: the station, then each zone's stops in
    /// zone order, each zone walked by nearest neighbour under `costs` from where the last
    /// one ended. Local search from the solver's own construction must first undo its
    /// zone-order breaks, which cost several kicks each; from here it starts at a tour
    /// with no penalty above `next` and the solver keeps whichever start is cheaper.
    pub fn zone_ordered_tour(&self, costs: &CostMatrix) -> Vec<usize> {
        let n = self.node_zone.len();
        let mut by_position: Vec<Vec<usize>> = vec![Vec::new(); self.m as usize + 1];
        for node in 1..n {
            let p = self.position[self.node_zone[node]].max(1) as usize;
            by_position[p].push(node);
        }
        let mut tour = Vec::with_capacity(n);
        tour.push(0);
        let mut last = 0;
        for mut zone in by_position {
            while !zone.is_empty() {
                let (k, _) = zone
                    .iter()
                    .enumerate()
                    .min_by(|a, b| costs.cost(last, *a.1).total_cmp(&costs.cost(last, *b.1)))
                    .unwrap_or((0, &0));
                last = zone.swap_remove(k);
                tour.push(last);
            }
        }
        tour
    }

    /// `Phi(u, x)` = [sum of the travel term, #same, #next, #next2, #prev, #prev2, #far].
    pub fn phi(&self, travel: &StopTravel, tour: &[usize]) -> [f64; 7] {
        let mut phi = [0.0; 7];
        for (i, j) in closed_arcs(tour) {
            phi[0] += travel.get(i, j);
            phi[1 + self.class(i, j).index()] += 1.0;
        }
        phi
    }
}

/// Normalised travel time as the only cost (method `travel_time`).
pub fn travel_costs(travel: &TravelTimes) -> Result<CostMatrix, TspError> {
    CostMatrix::from_fn(travel.n(), |i, j| travel.normalised(i, j))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Station (node 0, zone 0), then nodes 1..=6 in zones 1, 1, 2, 3, 4, 5; zone order
    /// 1, 2, 3, 4, 5 (positions equal to the ids).
    fn index() -> ZoneOrderIndex {
        ZoneOrderIndex::new(&[0, 1, 2, 3, 4, 5], &[0, 1, 1, 2, 3, 4, 5], 6)
    }

    #[test]
    fn every_arc_has_the_class_of_its_jump_including_the_station_arcs() {
        let ix = index();
        use ArcClass::*;
        // Leaving the station (O = 0): to zone 1 is next, to zone 2 next2, beyond far.
        assert_eq!(ix.class(0, 1), Next);
        assert_eq!(ix.class(0, 3), Next2);
        assert_eq!(ix.class(0, 4), Far);
        // Entering the station (O = m + 1 = 6): from the last zone (5) is next.
        assert_eq!(ix.class(6, 0), Next);
        assert_eq!(ix.class(5, 0), Next2);
        assert_eq!(ix.class(1, 0), Far);
        // Between stops.
        assert_eq!(ix.class(1, 2), Same);
        assert_eq!(ix.class(2, 3), Next);
        assert_eq!(ix.class(2, 4), Next2);
        assert_eq!(ix.class(3, 1), Prev);
        assert_eq!(ix.class(4, 2), Prev2);
        assert_eq!(ix.class(6, 1), Far);
        assert_eq!(ix.class(1, 5), Far);
        for k in -5..=5 {
            let expected = match k {
                0 => Same,
                1 => Next,
                2 => Next2,
                -1 => Prev,
                -2 => Prev2,
                _ => Far,
            };
            assert_eq!(ArcClass::of_jump(k), expected);
        }
    }

    #[test]
    fn positions_follow_the_zone_order_not_the_ids() {
        // Zone order 2, 1: node 1 (zone 1) is second.
        let ix = ZoneOrderIndex::new(&[0, 2, 1], &[0, 1, 2], 3);
        assert_eq!(ix.class(0, 2), ArcClass::Next);
        assert_eq!(ix.class(2, 1), ArcClass::Next);
        assert_eq!(ix.class(1, 0), ArcClass::Next);
        assert_eq!(ix.class(0, 1), ArcClass::Next2);
        // A zone missing from the order goes last.
        let ix = ZoneOrderIndex::new(&[0, 2], &[0, 1, 2], 3);
        assert_eq!(ix.class(2, 1), ArcClass::Next);
    }

    #[test]
    fn the_zone_ordered_start_visits_every_node_once_in_zone_order() {
        // Zone order 3, 1, 2 over nodes in zones [0, 1, 2, 3, 1, 3].
        let ix = ZoneOrderIndex::new(&[0, 3, 1, 2], &[0, 1, 2, 3, 1, 3], 4);
        // Costs: |i - j| so that nearest neighbour is predictable.
        let costs = CostMatrix::from_fn(6, |i, j| (i as f64 - j as f64).abs()).unwrap();
        let tour = ix.zone_ordered_tour(&costs);
        assert_eq!(tour, vec![0, 3, 5, 4, 1, 2]);
        let counts = ix.class_counts(&tour);
        assert_eq!(counts.as_array(), [2, 4, 0, 0, 0, 0]);
    }

    #[test]
    fn features_count_classes_and_costs_match_the_weighted_features() {
        let ix = index();
        let tour = [0, 1, 3, 2, 4, 5, 6];
        let counts = ix.class_counts(&tour);
        // 0->1 next, 1->3 next, 3->2 prev, 2->4 next2, 4->5 next, 5->6 next, 6->0 next.
        assert_eq!(counts.as_array(), [0, 5, 1, 1, 0, 0]);
        let station = crate::domain::Station::new("S", "D", 0.0, 0.0).unwrap();
        let stops = (1..=6)
            .map(|k| {
                crate::domain::Stop::new(format!("s{k}"), 0.001 * k as f64, 0.0, None).unwrap()
            })
            .collect();
        let r = crate::domain::RouteInstance::new("r", station, stops, None).unwrap();
        let times = TravelTimes::new(&r, 8.0);
        let travel = StopTravel::new(&r, &times, crate::learn::StraightLineShare::DEFAULT);
        let phi = ix.phi(&travel, &tour);
        assert_eq!(&phi[1..], &[0.0, 5.0, 1.0, 1.0, 0.0, 0.0]);
        let w = [2.0, 1.0, 2.0, 4.0, 2.0, 4.0, 6.0];
        let cost = ix.costs(&travel, &w).unwrap().tour_cost(&tour);
        let dot: f64 = w.iter().zip(&phi).map(|(a, b)| a * b).sum();
        assert!((cost - dot).abs() < 1e-9);
    }
}
