//! A route's timing for stage 2 and for its schedule: travel times in seconds, the stops'
//! service times, and their windows relative to the departure.
//!
//! Windows are absolute (Unix seconds) on the stops and need the route's departure to mean
//! anything to the solver; a route with windows but no departure is planned without them
//! (and warned about; the service refuses such a request before it gets here).

use super::instance::TravelTimes;
use crate::domain::RouteInstance;
use crate::tsp::{CostMatrix, TimeWindows, TspError};
use std::borrow::Cow;

/// How many seconds of travel a second of lateness costs under [`WindowMode::Soft`], by
/// default (docs/time-windows.md, "Soft windows").
pub const LATENESS_WEIGHT: f64 = 1.0;
use serde::{Deserialize, Serialize};

/// How routing treats the stops' time windows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowMode {
    /// Lateness weighed against the learned costs, in the zone order and the stop order.
    #[default]
    Soft,
    /// Lateness first (the tour's time warp), then the learned costs: for windows that are
    /// hard. Stage 1 orders the zones the same way.
    Strict,
    /// Order as if there were no windows; the schedule still reports lateness.
    Ignore,
}

impl WindowMode {
    /// The names the CLI and the API accept, with what each means.
    pub const NAMES: [(&'static str, WindowMode); 3] = [
        ("soft", WindowMode::Soft),
        ("strict", WindowMode::Strict),
        ("ignore", WindowMode::Ignore),
    ];

    pub fn name(self) -> &'static str {
        Self::NAMES
            .iter()
            .find(|(_, m)| *m == self)
            .map_or("soft", |(n, _)| n)
    }
}

impl std::str::FromStr for WindowMode {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == s)
            .map(|(_, m)| *m)
            .ok_or_else(|| format!("unknown mode `{s}` (expected soft, strict or ignore)"))
    }
}

/// Whether a route's windows reach the solver: a stop has one and the route has a
/// departure to place it ([`RouteTiming::has_windows`]).
pub fn keeps_windows(instance: &RouteInstance) -> bool {
    instance.departure_unix().is_some() && instance.windowed_stops().next().is_some()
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
        let service: Vec<f64> = nodes
            .iter()
            .map(|s| s.service_time_s().unwrap_or(0.0))
            .collect();
        let any_window = instance.windowed_stops().next().is_some();
        let departure = instance.departure_unix();
        let windows: Vec<Option<(f64, f64)>> = match departure {
            Some(t0) => nodes
                .iter()
                .enumerate()
                .map(|(v, s)| {
                    let w = s.time_window().filter(|_| v > 0)?;
                    Some(((w.start() - t0) as f64, (w.end() - t0) as f64))
                })
                .collect(),
            None => vec![None; n],
        };
        Ok(RouteTiming {
            windows: TimeWindows::new(times, service, windows, None)?,
            has_windows: keeps_windows(instance),
            windows_without_departure: any_window && departure.is_none(),
        })
    }

    /// The windows the solver should keep under `mode` (none when there are none to keep).
    /// Under [`WindowMode::Soft`] the caller still weighs them ([`weighed`]).
    pub fn for_solver(&self, mode: WindowMode) -> Option<&TimeWindows> {
        (mode != WindowMode::Ignore && self.has_windows).then_some(&self.windows)
    }
}

/// [`weighed`] of windows that may be absent.
pub fn weigh<'w>(
    windows: Option<&'w TimeWindows>,
    costs: &CostMatrix,
    mode: WindowMode,
    weight: f64,
) -> Result<Option<Cow<'w, TimeWindows>>, TspError> {
    windows.map(|w| weighed(w, costs, mode, weight)).transpose()
}

/// `windows` as the search for `costs` should keep them under `mode`: lateness first
/// (`strict`), or weighed (`soft`) at `weight` seconds of travel per second late, turned into
/// the cost matrix's units by the ratio of its mean arc to the mean travel time.
pub fn weighed<'w>(
    windows: &'w TimeWindows,
    costs: &CostMatrix,
    mode: WindowMode,
    weight: f64,
) -> Result<Cow<'w, TimeWindows>, TspError> {
    if mode != WindowMode::Soft {
        return Ok(Cow::Borrowed(windows));
    }
    let mean = |m: &CostMatrix| {
        let n = m.n();
        let sum: f64 = m.as_slice().iter().map(|x| x.abs()).sum();
        let diagonal: f64 = (0..n).map(|i| m.cost(i, i).abs()).sum();
        (sum - diagonal) / (n * n).saturating_sub(n).max(1) as f64
    };
    let (cost, time) = (mean(costs), mean(windows.times()));
    if !(cost > 0.0 && time > 0.0) {
        return Ok(Cow::Borrowed(windows));
    }
    let per_second = weight * cost / time;
    // Travel times near zero (stops all but on top of each other) make the ratio overflow:
    // a second late then outweighs any cost, which is the lexicographic objective.
    if !(per_second.is_finite() && per_second > 0.0) {
        return Ok(Cow::Borrowed(windows));
    }
    Ok(Cow::Owned(
        windows.clone().with_lateness_weight(per_second)?,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::route::tests::three_stop_instance;
    use crate::domain::Date;

    #[test]
    fn soft_weighs_lateness_in_the_costs_units_and_falls_back_to_lateness_first() {
        let window = vec![None, Some((0.0, 50.0)), None];
        let flat = |v: f64| CostMatrix::from_fn(3, |i, j| if i == j { 0.0 } else { v }).unwrap();
        let windows = TimeWindows::new(flat(100.0), vec![0.0; 3], window.clone(), None).unwrap();
        // A mean arc of 2 cost units per 100 s: a second late at weight 1 costs 0.02.
        let soft = weighed(&windows, &flat(2.0), WindowMode::Soft, 1.0).unwrap();
        assert_eq!(soft.lateness_weight(), Some(0.02));
        let strict = weighed(&windows, &flat(2.0), WindowMode::Strict, 1.0).unwrap();
        assert_eq!(strict.lateness_weight(), None);
        // Travel times that make the ratio overflow (found by schemathesis: stops a few
        // 1e-150 degrees apart) give the lexicographic objective, not an error.
        let tiny = TimeWindows::new(flat(1e-320), vec![0.0; 3], window, None).unwrap();
        let overflow = weighed(&tiny, &flat(1e300), WindowMode::Soft, 1.0).unwrap();
        assert_eq!(overflow.lateness_weight(), None);
    }

    #[test]
    fn windows_are_placed_relative_to_the_departure() {
        let mut r = three_stop_instance();
        r.set_schedule(Date::parse("2018-07-27").ok(), Some(15 * 3600));
        let t0 = r.departure_unix().unwrap();
        let mut stops: Vec<_> = r.stops().to_vec();
        stops[0] = stops[0]
            .clone()
            .with_time_window(t0 + 600, t0 + 1200)
            .unwrap();
        stops[1] = stops[1].clone().with_service_time(30.0).unwrap();
        let mut with =
            RouteInstance::new(r.route_id().to_owned(), r.station().clone(), stops, None).unwrap();
        with.set_departure(t0);
        let travel = TravelTimes::new(&with, 10.0);
        let timing = RouteTiming::new(&with, &travel).unwrap();
        assert!(timing.has_windows && !timing.windows_without_departure);
        assert_eq!(
            (timing.windows.open[1], timing.windows.close[1]),
            (600.0, 1200.0)
        );
        assert_eq!(timing.windows.service[2], 30.0);
        assert!(timing.for_solver(WindowMode::Soft).is_some());
        assert!(timing.for_solver(WindowMode::Ignore).is_none());
        // Without a departure the windows mean nothing to the solver.
        with.set_date(with.date());
        let timing = RouteTiming::new(&with, &travel).unwrap();
        assert!(!timing.has_windows && timing.windows_without_departure);
        assert!(timing.for_solver(WindowMode::Soft).is_none());
    }
}

#[cfg(test)]
mod schedule_properties {
    use crate::domain::{RouteInstance, Station, Stop, TravelMatrix, ZoneId};
    use crate::learn::{Model, ModelParams, RouteOptions, Router, WindowMode};
    use crate::tsp::DefaultSolver;
    use proptest::prelude::*;
    use rand::seq::SliceRandom as _;
    use rand::Rng as _;

    /// A random route of `n` stops in two zones with a matrix, service times and windows
    /// (absolute Unix seconds) on some stops.
    fn random_route(n: usize, seed: u64) -> RouteInstance {
        let mut rng = crate::rng::seeded(seed);
        let t0 = 1_532_703_600; // 2018-07-27 15:00:00 UTC
        let station = Station::new("ST", "DXX1", 47.0, -122.0).unwrap();
        let stops: Vec<Stop> = (0..n)
            .map(|k| {
                let zone = ZoneId::new(format!("A-1.{}A", k % 2 + 1));
                let mut s = Stop::new(
                    format!("S{k}"),
                    47.0 + rng.gen_range(0.0..0.05),
                    -122.0,
                    Some(zone),
                )
                .unwrap()
                .with_service_time(rng.gen_range(0.0..60.0))
                .unwrap();
                if rng.gen_bool(0.4) {
                    let start = t0 + rng.gen_range(0..3_000);
                    s = s
                        .with_time_window(start, start + rng.gen_range(0..2_000))
                        .unwrap();
                }
                s
            })
            .collect();
        let rows: Vec<Vec<f64>> = (0..=n)
            .map(|i| {
                (0..=n)
                    .map(|j| {
                        if i == j {
                            0.0
                        } else {
                            rng.gen_range(30.0..400.0)
                        }
                    })
                    .collect()
            })
            .collect();
        let matrix = TravelMatrix::from_rows_for(n + 1, rows).unwrap();
        let mut r = RouteInstance::new("R", station, stops, Some(matrix)).unwrap();
        r.set_schedule(
            crate::domain::Date::parse("2018-07-27").ok(),
            Some(15 * 3600),
        );
        r
    }

    /// The schedule of `order` recomputed from the instance's own fields, in absolute time.
    fn recompute(r: &RouteInstance, order: &[usize]) -> Vec<(f64, f64, f64, f64)> {
        let t0 = r.departure_unix().unwrap() as f64;
        let m = r.travel().unwrap();
        let (mut clock, mut out) = (t0, Vec::new());
        let mut prev: Option<usize> = None;
        for &v in order.iter().chain([&0]) {
            let arrival = prev.map_or(t0, |p| clock + m.get(p, v));
            let node = &r.nodes()[v];
            let (wait, late) = match node.time_window().filter(|_| v != 0) {
                Some(w) => (
                    ((w.start() as f64) - arrival).max(0.0),
                    (arrival - w.end() as f64).max(0.0),
                ),
                None => (0.0, 0.0),
            };
            let service = if v == 0 {
                0.0
            } else {
                node.service_time_s().unwrap_or(0.0)
            };
            clock = arrival + wait + service;
            out.push((arrival - t0, wait, clock - t0, late));
            prev = Some(v);
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        #[test]
        fn the_plans_schedule_is_the_rules_applied_to_its_order(n in 1usize..30, seed in 0u64..1000, mode in 0usize..3) {
            let r = random_route(n, seed);
            let model = Model::empty(ModelParams::default());
            let options = RouteOptions {
                time_windows: WindowMode::NAMES[mode].1,
                ..RouteOptions::default()
            };
            let plan = Router::new(&model, &DefaultSolver::default()).route(&r, &options, None).unwrap();
            let reported: Vec<(f64, f64, f64, f64)> = plan
                .schedule
                .visits
                .iter()
                .chain([&plan.schedule.back])
                .map(|v| (v.arrival_s, v.wait_s, v.departure_s, v.late_s))
                .collect();
            let expected = recompute(&r, &plan.order);
            prop_assert_eq!(reported.len(), expected.len());
            // The recomputation adds in absolute Unix seconds (about 1.5e9, where one f64
            // step is 2.4e-7 s), so each stop's sum rounds by up to that much and the
            // rounding accumulates along the route: 1e-6 s was too tight (a 24-stop route
            // differed by 9.5e-7 s); a tenth of a millisecond still catches any rule error.
            let close = |x: f64, y: f64| (x - y).abs() < 1e-4;
            for (a, b) in reported.iter().zip(&expected) {
                prop_assert!(close(a.0, b.0) && close(a.1, b.1) && close(a.2, b.2) && close(a.3, b.3),
                    "{:?} vs {:?}", a, b);
            }
            let late = expected[..expected.len() - 1].iter().filter(|e| e.3 > 0.0).count();
            prop_assert_eq!(plan.schedule.late_stops, late);
        }

        /// `strict` leaves no stop late where some order keeps every window: windows are put
        /// around a hidden random order's own arrivals, as the driver-centred protocol does.
        #[test]
        fn strict_keeps_every_window_when_an_order_does(n in 3usize..40, seed in 0u64..1000, slack in 60i64..900) {
            let r = random_route(n, seed);
            let mut rng = crate::rng::seeded(seed ^ 0x5eed);
            let mut hidden: Vec<usize> = (1..=n).collect();
            hidden.shuffle(&mut rng);
            hidden.insert(0, 0);
            let m = r.travel().unwrap();
            let t0 = r.departure_unix().unwrap();
            let (mut clock, mut arrival) = (0.0, vec![0.0; n + 1]);
            for pair in hidden.windows(2) {
                let service = r.nodes()[pair[0]].service_time_s().unwrap_or(0.0);
                clock += if pair[0] == 0 { 0.0 } else { service } + m.get(pair[0], pair[1]);
                arrival[pair[1]] = clock;
            }
            let stops: Vec<Stop> = r.stops().iter().enumerate().map(|(k, s)| {
                let at = t0 + arrival[k + 1].round() as i64;
                let fresh = Stop::new(s.id(), s.location().lat, s.location().lng, s.zone().cloned()).unwrap()
                    .with_service_time(s.service_time_s().unwrap_or(0.0)).unwrap();
                if k % 3 == 0 { fresh.with_time_window(at - slack, at + slack).unwrap() } else { fresh }
            }).collect();
            let mut windowed = RouteInstance::new("R", r.station().clone(), stops, Some(m.clone())).unwrap();
            windowed.set_departure(t0);
            let model = Model::empty(ModelParams::default());
            let options = RouteOptions { time_windows: WindowMode::Strict, ..RouteOptions::default() };
            let plan = Router::new(&model, &DefaultSolver::default()).route(&windowed, &options, None).unwrap();
            prop_assert_eq!(plan.schedule.late_stops, 0, "late {} s", plan.schedule.total_late_s);
        }
    }
}
