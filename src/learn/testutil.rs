//! Test fixtures: an exact brute-force TSP solver for tiny instances and a small history.

use crate::domain::{Date, HistoricalRoute, Quality, RouteInstance, Station, Stop, ZoneId};
use crate::tsp::{CostMatrix, Solution, SolveRequest, SolveStats, TspError, TspSolver};

/// Tries every tour from node 0 (n <= 9); ties go to the lexicographically first tour.
pub(crate) struct BruteForce;

impl TspSolver for BruteForce {
    fn solve(&self, request: &SolveRequest<'_>) -> Result<Solution, TspError> {
        let costs = request.costs;
        let n = costs.n();
        if n == 0 {
            return Err(TspError::Empty);
        }
        assert!(n <= 10, "brute force is for tiny instances");
        let mut rest: Vec<usize> = (1..n).collect();
        let mut best = (f64::INFINITY, Vec::new());
        permute(&mut rest, 0, costs, &mut best);
        let tour: Vec<usize> = std::iter::once(0).chain(best.1).collect();
        Ok(Solution {
            cost: costs.tour_cost(&tour),
            tour,
            stats: SolveStats {
                proven_optimal: true,
                ..SolveStats::default()
            },
        })
    }
}

fn permute(rest: &mut Vec<usize>, k: usize, costs: &CostMatrix, best: &mut (f64, Vec<usize>)) {
    if k == rest.len() {
        let tour: Vec<usize> = std::iter::once(0).chain(rest.iter().copied()).collect();
        let cost = costs.tour_cost(&tour);
        if cost < best.0 - 1e-12 || (cost <= best.0 + 1e-12 && best.1.as_slice() > rest.as_slice())
        {
            *best = (cost, rest.clone());
        }
        return;
    }
    for i in k..rest.len() {
        rest.swap(k, i);
        permute(rest, k + 1, costs, best);
        rest.swap(k, i);
    }
}

/// Zone centres: a 2 x 2 grid north-west of the station.
pub(crate) const ZONES: [(&str, f64, f64); 4] = [
    ("A-1.1A", 47.010, -122.000),
    ("A-1.1B", 47.020, -122.000),
    ("A-1.2A", 47.010, -122.012),
    ("A-1.2B", 47.020, -122.012),
];

/// The drivers' zone order, which crosses itself: not what distance alone would choose.
pub(crate) const DRIVEN_ZONES: [usize; 4] = [0, 3, 1, 2];

/// One route of the fixture: two stops per zone (jittered by `day`), driven zone by zone
/// in [`DRIVEN_ZONES`] order. Stop `N0` of route 0 has no zone (it sits in A-1.1A).
pub(crate) fn route(day: usize) -> HistoricalRoute {
    let station = Station::new(format!("ST{day}"), "DTS1", 47.0, -122.0).unwrap();
    let mut stops = Vec::new();
    for (z, &(zone, lat, lng)) in ZONES.iter().enumerate() {
        for k in 0..2 {
            let jitter = 0.0004 * (k as f64) + 0.0001 * day as f64;
            let zone = if day == 0 && z == 0 && k == 1 {
                None
            } else {
                Some(ZoneId::from(zone))
            };
            let id = if zone.is_none() {
                "N0".to_string()
            } else {
                format!("S{z}{k}")
            };
            stops.push(Stop::new(id, lat + jitter, lng - jitter, zone).unwrap());
        }
    }
    let mut instance = RouteInstance::new(format!("R{day}"), station, stops, None).unwrap();
    instance.set_date(Some(Date::parse(&format!("2018-07-0{}", day + 1)).unwrap()));
    let mut driven = vec![0];
    for &z in &DRIVEN_ZONES {
        driven.extend([1 + 2 * z, 2 + 2 * z]);
    }
    let label = if day == 3 {
        Quality::Medium
    } else {
        Quality::High
    };
    HistoricalRoute::new(instance, driven, Some(label)).unwrap()
}

/// `instance` under another route id and, when given, another station (stops, matrix and
/// departure kept): the domain types are immutable, so a variant is built anew.
pub(crate) fn renamed(
    instance: &RouteInstance,
    route_id: &str,
    station: Option<Station>,
) -> RouteInstance {
    let station = station.unwrap_or_else(|| instance.station().clone());
    let stops = instance.stops().to_vec();
    let mut out = RouteInstance::new(route_id, station, stops, instance.travel().cloned()).unwrap();
    match instance.departure_unix() {
        Some(unix) => out.set_departure(unix),
        None => out.set_date(instance.date()),
    }
    out
}

pub(crate) fn history() -> Vec<HistoricalRoute> {
    (0..4).map(route).collect()
}
