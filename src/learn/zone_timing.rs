//! Stage 1's view of time: the zone tour timed as a tour of zones, so that the zone order
//! can see the stops' windows (issue 26; docs/time-windows.md, "Zone windows").
//!
//! Each zone becomes one node of a [`TimeWindows`] over the route's local zones (the
//! station's zone node 0 first, as in stage 1's cost matrix):
//! - its *service* is the time spent inside it: its stops' service times plus a path through
//!   them, estimated as `(k - 1)` times the mean travel time from each of its `k` stops to
//!   the nearest other one;
//! - travel between two zones is the mean travel time from one zone's stops to the
//!   other's (the zone distance stage 1 already uses, in seconds);
//! - its *window*, on the time the zone is entered, is the intersection of its stops'
//!   windows each moved back by half the zone's time (a windowed stop is assumed to be
//!   served half-way through its zone). When the stops' windows do not overlap, the window
//!   is the earliest end alone: being late for that stop is what the tour is charged.

use crate::domain::RouteZones;
use crate::tsp::windows::detour_late_stops;
use crate::tsp::{CostMatrix, TimeWindows, TspError};
use serde::{Deserialize, Serialize};

/// How stage 1 keeps the zone windows (docs/time-windows.md, "Zone detours").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZoneWindowMethod {
    /// The zone tour is searched against the windows: they may re-order every zone, as
    /// windows centred on where the driver was at that hour call for.
    #[default]
    Search,
    /// The zone tour is ordered without the windows, then only its late zones move, one at
    /// a time, to where lateness and cost weigh least: the drivers' detour for a stop that
    /// closes early. The search instead tends to turn the whole tour around, since stage
    /// 1's costs barely tell a tour from its reverse.
    Detours,
}

impl ZoneWindowMethod {
    /// Both methods, in the order validation tries them (ties keep the earlier).
    pub const ALL: [ZoneWindowMethod; 2] = [ZoneWindowMethod::Search, ZoneWindowMethod::Detours];

    pub fn name(self) -> &'static str {
        match self {
            ZoneWindowMethod::Search => "search",
            ZoneWindowMethod::Detours => "detours",
        }
    }

    /// The zone tour for `costs` under `windows` (already weighed): `solve` with them, or
    /// `solve` without them and then its late zones detoured.
    pub fn keep<E>(
        self,
        costs: &CostMatrix,
        windows: Option<&TimeWindows>,
        solve: impl FnOnce(Option<&TimeWindows>) -> Result<Vec<usize>, E>,
    ) -> Result<Vec<usize>, E> {
        match (self, windows) {
            (ZoneWindowMethod::Detours, Some(w)) => Ok(detour_late_stops(&solve(None)?, costs, w)),
            (_, w) => solve(w),
        }
    }
}

/// The zone-level timing of a route: `None` when no zone has a window.
pub fn zone_windows(
    stop_windows: &TimeWindows,
    zones: &RouteZones,
) -> Result<Option<TimeWindows>, TspError> {
    let m = zones.len();
    let times = stop_windows.times();
    let members = zones.members();
    let inside: Vec<f64> = members
        .iter()
        .enumerate()
        .map(|(z, nodes)| {
            if z == 0 {
                return 0.0;
            }
            let service: f64 = nodes.iter().map(|&v| stop_windows.service[v]).sum();
            service + path_estimate(nodes, |i, j| times.cost(i, j))
        })
        .collect();
    let mut any = false;
    let windows: Vec<Option<(f64, f64)>> = members
        .iter()
        .enumerate()
        .map(|(z, nodes)| {
            if z == 0 {
                return None;
            }
            let half = inside[z] / 2.0;
            let (mut open, mut close) = (f64::NEG_INFINITY, f64::INFINITY);
            for &v in nodes {
                if stop_windows.close[v].is_finite() {
                    open = open.max(stop_windows.open[v] - half);
                    close = close.min(stop_windows.close[v] - half);
                }
            }
            if !close.is_finite() {
                return None;
            }
            any = true;
            Some((open.min(close), close))
        })
        .collect();
    if !any {
        return Ok(None);
    }
    let travel = zones.mean_times(|i, j| times.cost(i, j));
    let zone_times = CostMatrix::from_fn(m, |a, b| if a == b { 0.0 } else { travel[a * m + b] })?;
    TimeWindows::new(zone_times, inside, windows, None).map(Some)
}

/// `(k - 1)` times the mean over the `k` nodes of the travel time to the nearest other one:
/// a path through them without solving one.
fn path_estimate(nodes: &[usize], t: impl Fn(usize, usize) -> f64) -> f64 {
    let k = nodes.len();
    if k < 2 {
        return 0.0;
    }
    let nearest: f64 = nodes
        .iter()
        .map(|&i| {
            nodes
                .iter()
                .filter(|&&j| j != i)
                .map(|&j| t(i, j).min(t(j, i)))
                .fold(f64::INFINITY, f64::min)
        })
        .sum();
    nearest / k as f64 * (k - 1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn detours_solve_without_the_windows_then_move_only_late_zones() {
        // Zones on a line (costs), any zone 10 s from any other (travel); zone 4 closes at
        // 15 s, so only first place keeps it.
        let n = 5;
        let costs = CostMatrix::from_fn(n, |i, j| (i as f64 - j as f64).abs()).unwrap();
        let times = CostMatrix::from_fn(n, |i, j| if i == j { 0.0 } else { 10.0 }).unwrap();
        let mut spec = vec![None; n];
        spec[4] = Some((0.0, 15.0));
        let w = TimeWindows::new(times, vec![0.0; n], spec, None).unwrap();
        let mut seen = Vec::new();
        let mut solve = |w: Option<&TimeWindows>| {
            seen.push(w.is_some());
            Ok::<_, TspError>((0..n).collect::<Vec<usize>>())
        };
        let detoured = ZoneWindowMethod::Detours
            .keep(&costs, Some(&w), &mut solve)
            .unwrap();
        assert_eq!(detoured, vec![0, 4, 1, 2, 3]);
        let searched = ZoneWindowMethod::Search
            .keep(&costs, Some(&w), &mut solve)
            .unwrap();
        assert_eq!(searched, vec![0, 1, 2, 3, 4]);
        // Without windows both just solve.
        ZoneWindowMethod::Detours
            .keep(&costs, None, &mut solve)
            .unwrap();
        assert_eq!(seen, vec![false, true, false]);
    }
    use crate::domain::{RouteInstance, Station, Stop, TravelMatrix, ZoneId};

    /// The station and four stops: a, b in zone X; c, d in zone Y.
    fn instance() -> RouteInstance {
        let station = Station::new("ST", "DXX1", 47.0, -122.0).unwrap();
        let stop = |id: &str, zone: &str| {
            Stop::new(id, 47.01, -122.0, Some(ZoneId::new(zone.to_owned()))).unwrap()
        };
        let stops = vec![
            stop("a", "A-1.1A"),
            stop("b", "A-1.1A"),
            stop("c", "A-1.2A"),
            stop("d", "A-1.2A"),
        ];
        // Node 0 the station; travel 100 s from the station, 10 s inside a zone, 50 s
        // between the zones (symmetric).
        let rows: Vec<Vec<f64>> = (0..5)
            .map(|i| {
                (0..5)
                    .map(|j| match (i, j) {
                        _ if i == j => 0.0,
                        (0, _) | (_, 0) => 100.0,
                        (1, 2) | (2, 1) | (3, 4) | (4, 3) => 10.0,
                        _ => 50.0,
                    })
                    .collect()
            })
            .collect();
        let matrix = TravelMatrix::from_rows_for(5, rows).unwrap();
        RouteInstance::new("R", station, stops, Some(matrix)).unwrap()
    }

    fn stop_windows(windows: Vec<Option<(f64, f64)>>) -> TimeWindows {
        let r = instance();
        let t = r.travel().unwrap();
        let times = CostMatrix::from_fn(5, |i, j| t.get(i, j)).unwrap();
        TimeWindows::new(times, vec![0.0, 30.0, 30.0, 60.0, 60.0], windows, None).unwrap()
    }

    #[test]
    fn zone_times_windows_and_travel_by_hand() {
        let r = instance();
        let zones = RouteZones::of(&r);
        // b in X has [1000, 2000]; c and d in Y have [3000, 5000] and [4000, 4500].
        let w = stop_windows(vec![
            None,
            None,
            Some((1000.0, 2000.0)),
            Some((3000.0, 5000.0)),
            Some((4000.0, 4500.0)),
        ]);
        let z = zone_windows(&w, &zones).unwrap().unwrap();
        let x = zones.local_id("A-1.1A").unwrap();
        let y = zones.local_id("A-1.2A").unwrap();
        // X: services 30 + 30, path (2 - 1) * mean nearest 10 = 10: 70 s inside; Y: 130 s.
        assert_eq!((z.service[x], z.service[y]), (70.0, 130.0));
        // X's window is b's moved back by 35 s; Y's the intersection moved back by 65 s.
        assert_eq!((z.open[x], z.close[x]), (965.0, 1965.0));
        assert_eq!((z.open[y], z.close[y]), (3935.0, 4435.0));
        // Station to a zone: 100 s; X to Y: the mean of 50 s over the four pairs.
        assert_eq!(z.times().cost(0, x), 100.0);
        assert_eq!(z.times().cost(x, y), 50.0);
        assert_eq!(z.times().cost(y, 0), 100.0);
    }

    #[test]
    fn disjoint_windows_keep_the_earliest_end_and_no_window_no_timing() {
        let r = instance();
        let zones = RouteZones::of(&r);
        let w = stop_windows(vec![
            None,
            Some((0.0, 500.0)),
            Some((1000.0, 2000.0)),
            None,
            None,
        ]);
        let z = zone_windows(&w, &zones).unwrap().unwrap();
        let x = zones.local_id("A-1.1A").unwrap();
        let y = zones.local_id("A-1.2A").unwrap();
        assert_eq!((z.open[x], z.close[x]), (465.0, 465.0));
        assert!(z.close[y].is_infinite());
        let none = stop_windows(vec![None; 5]);
        assert!(zone_windows(&none, &zones).unwrap().is_none());
    }
}
