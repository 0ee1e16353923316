//! Zones of a route: the nearest-zone rule and zone sequences (the id hierarchy is
//! [`super::zone_id`]).

use super::geo::haversine_m;
use super::route::RouteInstance;
use super::zone_id::ZoneId;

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

/// The zone sequence of a node order: zones in order of first visit, station zone first.
/// (Consecutive duplicates collapse; a re-entered zone keeps its first position.)
pub fn zone_sequence(zones: &[ZoneId], order: &[usize]) -> Vec<ZoneId> {
    let mut seen = std::collections::HashSet::with_capacity(order.len());
    order
        .iter()
        .map(|&node| &zones[node])
        .filter(|zone| seen.insert(zone.as_str()))
        .cloned()
        .collect()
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
