//! The schedule of a tour, by the rules routelore reports (and `openapi.yaml` states):
//! arrival = previous departure + travel time; a stop reached before its window opens waits
//! until it opens; departure = arrival + wait + service time; late = max(0, arrival -
//! window end). The vehicle leaves the depot at 0; the depot has no service time; the
//! return is late by how far it arrives after the return deadline, if there is one.

use super::TimeWindows;
use serde::{Deserialize, Serialize};

/// One node's times, in seconds after the departure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Visit {
    pub node: usize,
    pub arrival_s: f64,
    pub wait_s: f64,
    pub departure_s: f64,
    pub late_s: f64,
}

/// A tour's schedule: one visit per node in tour order (the depot first, at 0), then the
/// return to the depot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub visits: Vec<Visit>,
    pub back: Visit,
    /// Arrival back at the depot.
    pub duration_s: f64,
    /// Stops (not the return) reached after their window's end.
    pub late_stops: usize,
    /// Lateness summed over the stops and the return.
    pub total_late_s: f64,
}

impl Schedule {
    /// The schedule of `tour` (starting at the depot, node 0) under `w`.
    pub fn of(tour: &[usize], w: &TimeWindows) -> Schedule {
        let mut visits = Vec::with_capacity(tour.len());
        let mut clock = 0.0;
        let mut previous = None;
        for &v in tour {
            let arrival = previous.map_or(0.0, |p| clock + w.times.cost(p, v));
            let (wait, service, late) = if v == 0 {
                (0.0, 0.0, 0.0)
            } else {
                let wait = (w.open[v] - arrival).max(0.0);
                (wait, w.service[v], (arrival - w.close[v]).max(0.0))
            };
            clock = arrival + wait + service;
            visits.push(Visit {
                node: v,
                arrival_s: arrival,
                wait_s: wait,
                departure_s: clock,
                late_s: late,
            });
            previous = Some(v);
        }
        let arrival = previous.map_or(0.0, |p| clock + w.times.cost(p, 0));
        let back = Visit {
            node: 0,
            arrival_s: arrival,
            wait_s: 0.0,
            departure_s: arrival,
            late_s: (arrival - w.return_by).max(0.0),
        };
        let late_stops = visits.iter().filter(|v| v.late_s > 0.0).count();
        let total_late_s = visits.iter().map(|v| v.late_s).sum::<f64>() + back.late_s;
        Schedule {
            visits,
            back,
            duration_s: arrival,
            late_stops,
            total_late_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tsp::CostMatrix;

    /// Depot 0 and stops 1, 2, 3; every arc takes 10 s except 1 -> 2 (30 s) and 3 -> 0 (5 s).
    fn problem(windows: Vec<Option<(f64, f64)>>, return_by: Option<f64>) -> TimeWindows {
        let times = CostMatrix::from_fn(4, |i, j| match (i, j) {
            (1, 2) => 30.0,
            (3, 0) => 5.0,
            _ => 10.0,
        })
        .unwrap();
        // The depot's 99 s of service must be ignored.
        TimeWindows::new(times, vec![99.0, 5.0, 0.0, 2.0], windows, return_by).unwrap()
    }

    fn times(s: &Schedule) -> Vec<(f64, f64, f64, f64)> {
        s.visits
            .iter()
            .chain([&s.back])
            .map(|v| (v.arrival_s, v.wait_s, v.departure_s, v.late_s))
            .collect()
    }

    #[test]
    fn waiting_service_lateness_and_the_return_by_hand() {
        // Stop 1 opens at 20: arrive 10, wait 10, serve 5, leave 25. Stop 2 closes at 50:
        // arrive 55, 5 late, leave 55. Stop 3: arrive 65, serve 2, leave 67. Back at 72.
        let w = problem(
            vec![None, Some((20.0, 100.0)), Some((0.0, 50.0)), None],
            None,
        );
        let s = Schedule::of(&[0, 1, 2, 3], &w);
        assert_eq!(
            times(&s),
            vec![
                (0.0, 0.0, 0.0, 0.0),
                (10.0, 10.0, 25.0, 0.0),
                (55.0, 0.0, 55.0, 5.0),
                (65.0, 0.0, 67.0, 0.0),
                (72.0, 0.0, 72.0, 0.0),
            ]
        );
        assert_eq!(s.duration_s, 72.0);
        assert_eq!(s.late_stops, 1);
        assert_eq!(s.total_late_s, 5.0);
        assert_eq!(s.visits.iter().map(|v| v.node).collect::<Vec<_>>(), [0, 1, 2, 3]);
    }

    #[test]
    fn a_late_return_counts_in_the_total_but_not_as_a_late_stop() {
        // No waiting now: 10 + 5, + 30, + 10, + 2, + 5 = back at 62.
        let w = problem(vec![None; 4], Some(60.0));
        let s = Schedule::of(&[0, 1, 2, 3], &w);
        assert_eq!(s.back.arrival_s, 62.0);
        assert_eq!(s.back.late_s, 2.0);
        assert_eq!((s.late_stops, s.total_late_s), (0, 2.0));
    }

    #[test]
    fn lateness_is_measured_at_arrival_not_after_waiting() {
        // A window entirely before the arrival: late by arrival - end, no wait.
        let w = problem(vec![None, Some((0.0, 4.0)), None, None], None);
        let s = Schedule::of(&[0, 1, 2, 3], &w);
        assert_eq!(times(&s)[1], (10.0, 0.0, 15.0, 6.0));
    }

    #[test]
    fn a_lone_depot_is_back_at_once() {
        let w = TimeWindows::new(CostMatrix::new(1, vec![0.0]).unwrap(), vec![0.0], vec![None], None)
            .unwrap();
        let s = Schedule::of(&[0], &w);
        assert_eq!(s.duration_s, 0.0);
        assert_eq!(s.visits.len(), 1);
    }
}
