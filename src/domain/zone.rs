//! Zones of a route: the nearest-zone rule, the route's zones interned to local ids, and
//! zone sequences (the id hierarchy is [`super::zone_id`]).

use super::geo::haversine_m;
use super::route::RouteInstance;
use super::zone_id::ZoneId;
use std::collections::HashMap;

/// The zone of every node of a route, node 0 being the station's zone node.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneAssignment {
    /// One zone per node, in node order.
    pub zones: Vec<ZoneId>,
    /// Nodes that had no zone and took the nearest zoned stop's zone.
    pub filled: Vec<usize>,
}

/// Applies the rule of docs/method.md, "Stops without a zone": a stop without a zone takes
/// the zone of the nearest stop that has one (by travel time from it when the route has a
/// matrix, else great-circle distance). No stop is ever dropped. When no stop has a zone,
/// all take [`UNZONED`].
pub fn assign_zones(instance: &RouteInstance) -> ZoneAssignment {
    let nodes = instance.nodes();
    let zoned: Vec<usize> = (1..nodes.len())
        .filter(|&i| nodes[i].zone().is_some())
        .collect();
    let mut zones = Vec::with_capacity(nodes.len());
    let mut filled = Vec::new();
    zones.push(ZoneId::station(instance.station().code()));
    for (i, stop) in nodes.iter().enumerate().skip(1) {
        if let Some(zone) = stop.zone() {
            zones.push(zone.clone());
            continue;
        }
        filled.push(i);
        let distance = |j: usize| match instance.travel() {
            Some(t) => t.get(i, j),
            None => haversine_m(stop.location(), nodes[j].location()),
        };
        // Ties go to the lower index so the rule is deterministic.
        let nearest = zoned
            .iter()
            .copied()
            .min_by(|&a, &b| distance(a).total_cmp(&distance(b)).then(a.cmp(&b)));
        zones.push(match nearest.and_then(|j| nodes[j].zone().cloned()) {
            Some(zone) => zone,
            None => ZoneId::unzoned(),
        });
    }
    ZoneAssignment { zones, filled }
}

/// A route's zones interned to local ids `0..len()`, numbered in order of their first node,
/// so the station's zone node (node 0's zone) is local 0. Built once per route, so that no
/// inner loop of learning or scoring hashes a zone string.
#[derive(Debug, Clone, PartialEq)]
pub struct RouteZones {
    names: Vec<ZoneId>,
    index: HashMap<ZoneId, usize>,
    node_zone: Vec<usize>,
    members: Vec<Vec<usize>>,
    filled: Vec<usize>,
}

impl RouteZones {
    /// The zones of a route instance by the nearest-zone rule ([`assign_zones`]).
    pub fn of(instance: &RouteInstance) -> Self {
        let assignment = assign_zones(instance);
        RouteZones {
            filled: assignment.filled,
            ..RouteZones::new(&assignment.zones)
        }
    }

    /// Interns the zone of every node (node 0 the station's zone node), as given.
    pub fn new(zones: &[ZoneId]) -> Self {
        let mut index: HashMap<ZoneId, usize> = HashMap::new();
        let mut names: Vec<ZoneId> = Vec::new();
        let mut members: Vec<Vec<usize>> = Vec::new();
        let mut node_zone = Vec::with_capacity(zones.len());
        for (node, zone) in zones.iter().enumerate() {
            let z = match index.get(zone.as_str()) {
                Some(&z) => z,
                None => {
                    index.insert(zone.clone(), names.len());
                    names.push(zone.clone());
                    members.push(Vec::new());
                    names.len() - 1
                }
            };
            members[z].push(node);
            node_zone.push(z);
        }
        RouteZones {
            names,
            index,
            node_zone,
            members,
            filled: Vec::new(),
        }
    }

    /// Number of zones, the station's zone node included.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Zone names by local id (index 0 is the station's zone node).
    pub fn names(&self) -> &[ZoneId] {
        &self.names
    }

    /// Local zone id of every node (node 0, the station, has zone 0).
    pub fn node_zone(&self) -> &[usize] {
        &self.node_zone
    }

    /// Nodes of each zone.
    pub fn members(&self) -> &[Vec<usize>] {
        &self.members
    }

    /// Nodes that had no zone and took the nearest zoned stop's zone ([`RouteZones::of`];
    /// none for zones given to [`RouteZones::new`]).
    pub fn filled(&self) -> &[usize] {
        &self.filled
    }

    /// Local zone id of a zone name.
    pub fn local_id(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }

    /// Local zone ids in order of first visit along a node order (starting at the station).
    pub fn sequence(&self, order: &[usize]) -> Vec<usize> {
        let mut seen = vec![false; self.names.len()];
        order
            .iter()
            .map(|&node| self.node_zone[node])
            .filter(|&z| !std::mem::replace(&mut seen[z], true))
            .collect()
    }

    /// [`RouteZones::sequence`] as zone names.
    pub fn sequence_names(&self, order: &[usize]) -> Vec<ZoneId> {
        self.sequence(order)
            .into_iter()
            .map(|z| self.names[z].clone())
            .collect()
    }

    /// The m x m mean zone-to-zone times (row-major): entry (a, b) is the mean of `t(i, j)`
    /// over nodes i of zone a and j of zone b, i != j; 0 where there is no such pair (the
    /// diagonal of a one-node zone).
    pub fn mean_times(&self, t: impl Fn(usize, usize) -> f64) -> Vec<f64> {
        let m = self.len();
        let mut sum = vec![0.0; m * m];
        let mut pairs = vec![0usize; m * m];
        for (i, &a) in self.node_zone.iter().enumerate() {
            for (j, &b) in self.node_zone.iter().enumerate() {
                if i != j {
                    sum[a * m + b] += t(i, j);
                    pairs[a * m + b] += 1;
                }
            }
        }
        sum.iter()
            .zip(&pairs)
            .map(|(&s, &p)| if p == 0 { 0.0 } else { s / p as f64 })
            .collect()
    }
}

/// The zone sequence of a node order: zones in order of first visit, station zone first.
/// (Consecutive duplicates collapse; a re-entered zone keeps its first position.)
pub fn zone_sequence(zones: &[ZoneId], order: &[usize]) -> Vec<ZoneId> {
    RouteZones::new(zones).sequence_names(order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::route::tests::three_stop_instance;
    use crate::domain::zone_ancestors;

    #[test]
    fn stops_without_zone_take_the_nearest_zoned_stop() {
        let r = three_stop_instance();
        let a = assign_zones(&r);
        // NA (47.02) is equidistant from AA (47.01) and CC (47.03): the lower index wins.
        assert_eq!(a.zones, vec!["station:DXX1", "A-1.1A", "A-1.1A", "A-1.2A"]);
        assert_eq!(a.filled, vec![2]);
    }

    #[test]
    fn zones_are_interned_with_the_station_first_and_the_nearest_zone_rule_applied() {
        let r = three_stop_instance();
        let z = RouteZones::of(&r);
        assert_eq!(z.names(), ["station:DXX1", "A-1.1A", "A-1.2A"]);
        // NA (node 2) had no zone and took AA's (the nearer stop, ties to the lower index).
        assert_eq!(z.node_zone(), [0, 1, 1, 2]);
        assert_eq!(z.filled(), [2]);
        assert_eq!(z.sequence(&[0, 3, 1, 2]), vec![0, 2, 1]);
    }

    #[test]
    fn zone_distance_is_the_mean_travel_time_between_their_nodes_with_a_matrix() {
        let z = RouteZones::of(&three_stop_instance());
        let t = |i: usize, j: usize| (10 * i + j) as f64;
        let d = z.mean_times(t);
        // zone 1 = nodes {1, 2}, zone 2 = node {3}: (13 + 23) / 2.
        assert_eq!(d[3 + 2], 18.0);
        assert_eq!(d[2 * 3 + 1], (31.0 + 32.0) / 2.0);
    }

    #[test]
    fn zone_sequence_is_first_visit_order() {
        let zones: Vec<ZoneId> = ["s", "a", "b", "a", "c"]
            .iter()
            .map(|z| ZoneId::from(*z))
            .collect();
        assert_eq!(
            zone_sequence(&zones, &[0, 1, 2, 3, 4]),
            vec!["s", "a", "b", "c"]
        );
        assert_eq!(
            zone_sequence(&zones, &[0, 4, 3, 1, 2]),
            vec!["s", "c", "a", "b"]
        );
    }

    #[test]
    fn hierarchy_of_zone_ids() {
        assert_eq!(zone_ancestors("D-16.2C"), vec!["D-16.2", "D-16", "D"]);
        assert_eq!(zone_ancestors("A-12.3B"), vec!["A-12.3", "A-12", "A"]);
        assert_eq!(zone_ancestors("D"), Vec::<&str>::new());
        assert_eq!(zone_ancestors("station:DLA3"), Vec::<&str>::new());
    }
}
