//! Time windows that tell where the driver was: issue 26's protocol for measuring how a
//! planner uses windows that carry information about the driver's order.
//!
//! For one driven route with a travel matrix and a departure: every stop gets a seeded
//! service time in [`SERVICE_S`], the driver's own order is timed with them (no waiting),
//! and a seeded `fraction` of the stops gets a window of `half_width_s` either side of the
//! driver's arrival (the route's own windows and service times give way). The driven order
//! therefore meets every window, and the windows say at what hour the driver reached each
//! of those stops.

use crate::domain::{DomainError, HistoricalRoute, RouteInstance, Stop};
use crate::rng::{derive_seed, name_stream, seeded};
use rand::seq::SliceRandom as _;
use rand::Rng as _;
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// The range of the seeded service times, seconds.
pub const SERVICE_S: std::ops::RangeInclusive<f64> = 20.0..=120.0;

/// `FRACTION:HALF_WIDTH_S:SEED`, e.g. `0.15:1800:0` (15% of the stops, one-hour windows).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverWindows {
    pub fraction: f64,
    pub half_width_s: i64,
    pub seed: u64,
}

#[derive(Debug, Error, PartialEq)]
pub enum DriverWindowsError {
    #[error("expected FRACTION:HALF_WIDTH_S:SEED (e.g. 0.15:1800:0), got `{0}`")]
    Spec(String),
    #[error("route {0} has no travel matrix to time the driver's order")]
    NoTravel(String),
    #[error("route {0} has no departure time")]
    NoDeparture(String),
    #[error(transparent)]
    Domain(#[from] DomainError),
}

impl FromStr for DriverWindows {
    type Err = DriverWindowsError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || DriverWindowsError::Spec(s.to_owned());
        let [f, h, seed] = s.split(':').collect::<Vec<_>>()[..] else {
            return Err(bad());
        };
        let fraction: f64 = f.parse().map_err(|_| bad())?;
        let half_width_s: i64 = h.parse().map_err(|_| bad())?;
        let seed: u64 = seed.parse().map_err(|_| bad())?;
        if !(0.0..=1.0).contains(&fraction) || half_width_s < 0 {
            return Err(bad());
        }
        Ok(DriverWindows {
            fraction,
            half_width_s,
            seed,
        })
    }
}

impl fmt::Display for DriverWindows {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.fraction, self.half_width_s, self.seed)
    }
}

impl DriverWindows {
    /// The route with seeded service times on every stop and windows around the driver's
    /// arrivals on a seeded `fraction` of them (rounded to the nearest count). The draws
    /// depend on the seed and the route id only.
    pub fn apply(&self, route: &HistoricalRoute) -> Result<HistoricalRoute, DriverWindowsError> {
        let instance = route.instance();
        let id = instance.route_id();
        let travel = instance
            .travel()
            .ok_or_else(|| DriverWindowsError::NoTravel(id.to_owned()))?;
        let t0 = instance
            .departure_unix()
            .ok_or_else(|| DriverWindowsError::NoDeparture(id.to_owned()))?;
        let mut rng = seeded(derive_seed(self.seed, name_stream(id)));
        let n = instance.len();
        let service: Vec<f64> = (0..n)
            .map(|v| {
                if v == 0 {
                    0.0
                } else {
                    rng.gen_range(SERVICE_S)
                }
            })
            .collect();
        let mut stops: Vec<usize> = (1..n).collect();
        stops.shuffle(&mut rng);
        let count = ((n - 1) as f64 * self.fraction).round() as usize;
        let mut windowed = vec![false; n];
        for &v in &stops[..count.min(stops.len())] {
            windowed[v] = true;
        }
        let mut arrival = vec![0.0; n];
        let mut clock = 0.0;
        for pair in route.driven().windows(2) {
            let (a, b) = (pair[0], pair[1]);
            clock += service[a] + travel.get(a, b);
            arrival[b] = clock;
        }
        let nodes = instance.stops().iter().enumerate().map(|(k, stop)| {
            let v = k + 1;
            // A fresh stop: the route's own windows and service times, if any, give way.
            let at = stop.location();
            let stop = Stop::new(stop.id(), at.lat, at.lng, stop.zone().cloned())?
                .with_service_time(service[v])?;
            if !windowed[v] {
                return Ok(stop);
            }
            let at = t0 as f64 + arrival[v];
            let start = (at - self.half_width_s as f64).floor() as i64;
            let end = (at + self.half_width_s as f64).ceil() as i64;
            stop.with_time_window(start, end)
        });
        let stops = nodes.collect::<Result<Vec<_>, DomainError>>()?;
        let mut timed = RouteInstance::new(
            id.to_owned(),
            instance.station().clone(),
            stops,
            Some(travel.clone()),
        )?;
        timed.set_departure(t0);
        Ok(route.clone().with_instance(timed)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learn::{RouteTiming, TravelTimes};

    fn sample_route() -> HistoricalRoute {
        let dir = crate::testdata::shared("data/lmrrc/sample");
        let data = crate::data::load_dataset(&dir, &crate::data::LoadOptions::all()).unwrap();
        data.routes
            .into_iter()
            .next()
            .expect("the sample has routes")
    }

    #[test]
    fn parses_and_rejects_specs() {
        let w: DriverWindows = "0.15:1800:7".parse().unwrap();
        assert_eq!((w.fraction, w.half_width_s, w.seed), (0.15, 1800, 7));
        assert_eq!(w.to_string(), "0.15:1800:7");
        for bad in [
            "",
            "0.15:1800",
            "1.5:1800:0",
            "0.1:-1:0",
            "x:1:0",
            "0.1:1:0:0",
        ] {
            assert!(bad.parse::<DriverWindows>().is_err(), "{bad}");
        }
    }

    #[test]
    fn the_driven_order_meets_every_window_and_the_draws_are_seeded() {
        let route = sample_route();
        let spec: DriverWindows = "0.15:1800:0".parse().unwrap();
        let timed = spec.apply(&route).unwrap();
        let stops = timed.instance().stops();
        let windows = stops.iter().filter(|s| s.time_window().is_some()).count();
        assert_eq!(windows, (stops.len() as f64 * 0.15).round() as usize);
        assert!(stops
            .iter()
            .all(|s| s.service_time_s().is_some_and(|t| SERVICE_S.contains(&t))));
        let timing =
            RouteTiming::new(timed.instance(), &TravelTimes::new(timed.instance(), 8.0)).unwrap();
        let schedule = timing.windows.schedule(timed.driven());
        assert_eq!(schedule.late_stops, 0);
        assert_eq!(schedule.total_late_s, 0.0);
        assert_eq!(spec.apply(&route).unwrap(), timed);
        let other: DriverWindows = "0.15:1800:1".parse().unwrap();
        assert_ne!(other.apply(&route).unwrap(), timed);
    }
}
