//! A route's timing for stage 2 and for its schedule: travel times in seconds, the stops'
//! service times, and their windows relative to the departure.
//!
//! Windows are absolute (Unix seconds) on the stops and need the route's departure to mean
//! anything to the solver; a route with windows but no departure is planned without them
//! (and warned about; the service refuses such a request before it gets here).

use super::instance::TravelTimes;
use crate::domain::RouteInstance;
use crate::tsp::{CostMatrix, TimeWindows, TspError};
use serde::{Deserialize, Serialize};

/// How stage 2 treats the stops' time windows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowMode {
    /// Minimise lateness first (the tour's time warp), then stage 2's objective.
    #[default]
    Soft,
    /// Order as if there were no windows; the schedule still reports lateness.
    Ignore,
}

/// The timing of one route.
pub struct RouteTiming {
    pub windows: TimeWindows,
    /// True when some stop's window is in `windows` (the route has a departure).
    pub has_windows: bool,
    /// True when stops have windows but the route no departure to place them.
    pub windows_without_departure: bool,
}

impl RouteTiming {
    pub fn new(instance: &RouteInstance, travel: &TravelTimes) -> Result<Self, TspError> {
        let n = instance.len();
        let times = CostMatrix::from_fn(n, |i, j| travel.get(i, j))?;
        let nodes = instance.nodes();
        let service: Vec<f64> = nodes.iter().map(|s| s.service_time_s.unwrap_or(0.0)).collect();
        let any_window = nodes.iter().skip(1).any(|s| s.time_window.is_some());
        let departure = instance.departure_unix();
        let windows: Vec<Option<(f64, f64)>> = match departure {
            Some(t0) => nodes
                .iter()
                .enumerate()
                .map(|(v, s)| {
                    let w = s.time_window.filter(|_| v > 0)?;
                    Some(((w.start - t0) as f64, (w.end - t0) as f64))
                })
                .collect(),
            None => vec![None; n],
        };
        Ok(RouteTiming {
            windows: TimeWindows::new(times, service, windows, None)?,
            has_windows: any_window && departure.is_some(),
            windows_without_departure: any_window && departure.is_none(),
        })
    }

    /// The windows the solver should keep under `mode` (none when there are none to keep).
    pub fn for_solver(&self, mode: WindowMode) -> Option<&TimeWindows> {
        (mode == WindowMode::Soft && self.has_windows).then_some(&self.windows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::route::tests::three_stop_instance;

    #[test]
    fn windows_are_placed_relative_to_the_departure() {
        let mut r = three_stop_instance();
        r.date = Some("2018-07-27".into());
        r.departure_time = Some("15:00:00".into());
        let t0 = r.departure_unix().unwrap();
        let mut stops: Vec<_> = r.stops().to_vec();
        stops[0] = stops[0].clone().with_time_window(t0 + 600, t0 + 1200).unwrap();
        stops[1] = stops[1].clone().with_service_time(30.0).unwrap();
        let mut with = RouteInstance::new(r.route_id.clone(), r.station.clone(), stops, None).unwrap();
        with.date = r.date.clone();
        with.departure_time = r.departure_time.clone();
        let travel = TravelTimes::new(&with, 10.0);
        let timing = RouteTiming::new(&with, &travel).unwrap();
        assert!(timing.has_windows && !timing.windows_without_departure);
        assert_eq!((timing.windows.open[1], timing.windows.close[1]), (600.0, 1200.0));
        assert_eq!(timing.windows.service[2], 30.0);
        assert!(timing.for_solver(WindowMode::Soft).is_some());
        assert!(timing.for_solver(WindowMode::Ignore).is_none());
        // Without a departure the windows mean nothing to the solver.
        with.departure_time = None;
        let timing = RouteTiming::new(&with, &travel).unwrap();
        assert!(!timing.has_windows && timing.windows_without_departure);
        assert!(timing.for_solver(WindowMode::Soft).is_none());
    }
}
