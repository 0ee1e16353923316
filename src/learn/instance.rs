//! What the learning code derives from one route instance beyond its zones
//! ([`RouteZones`]): zone centroids, zone distances and travel times. Built once per route.

use crate::domain::{haversine_m, LatLng, RouteInstance, RouteZones, TravelMatrix};
use std::borrow::Cow;

/// Zone distances below this (metres or seconds) count as this, so that `1/d` stays finite.
pub const MIN_ZONE_DISTANCE: f64 = 1.0;

/// Zone centroids: the mean lat/lng of the zone's stops (flat-earth mean, as in the paper);
/// the station's own coordinates for the station's zone node.
pub fn zone_centroids(zones: &RouteZones, instance: &RouteInstance) -> Vec<LatLng> {
    let nodes = instance.nodes();
    let mut out: Vec<LatLng> = zones
        .members()
        .iter()
        .map(|members| {
            let k = members.len().max(1) as f64;
            let (lat, lng) = members.iter().fold((0.0, 0.0), |(la, ln), &i| {
                (la + nodes[i].location().lat, ln + nodes[i].location().lng)
            });
            LatLng {
                lat: lat / k,
                lng: lng / k,
            }
        })
        .collect();
    if let Some(first) = out.first_mut() {
        *first = instance.station().location();
    }
    out
}

/// The m x m zone distance `d_ab` (row-major, diagonal 0): the mean travel time from a's
/// nodes to b's nodes when the route has a matrix, else the great-circle distance between
/// centroids in metres. Floored at [`MIN_ZONE_DISTANCE`] off the diagonal.
pub fn zone_distances(zones: &RouteZones, instance: &RouteInstance) -> Vec<f64> {
    let m = zones.len();
    let mut d = match instance.travel() {
        Some(matrix) => zones.mean_times(|i, j| matrix.get(i, j)),
        None => {
            let c = zone_centroids(zones, instance);
            (0..m * m)
                .map(|k| haversine_m(c[k / m], c[k % m]))
                .collect()
        }
    };
    for (k, v) in d.iter_mut().enumerate() {
        *v = if k / m == k % m {
            0.0
        } else {
            v.max(MIN_ZONE_DISTANCE)
        };
    }
    d
}

/// Travel times between the nodes of a route in seconds: the route's matrix, or the
/// great-circle distance over a speed when it has none.
#[derive(Debug, Clone, PartialEq)]
pub struct TravelTimes {
    n: usize,
    seconds: Vec<f64>,
    mean: f64,
}

/// Default speed for routes without a matrix: 8 m/s (29 km/h) over great-circle distance,
/// i.e. about 11 m/s of urban road speed with a typical 1.35 detour factor. Only the
/// reported travel time depends on it: stage 2 divides by the mean travel time.
pub const DEFAULT_SPEED_MPS: f64 = 8.0;

impl TravelTimes {
    pub fn new(instance: &RouteInstance, speed_mps: f64) -> Self {
        let n = instance.len();
        let seconds = match instance.travel() {
            Some(matrix) => matrix.as_slice().to_vec(),
            None => {
                let nodes = instance.nodes();
                let speed = if speed_mps > 0.0 {
                    speed_mps
                } else {
                    DEFAULT_SPEED_MPS
                };
                (0..n * n)
                    .map(|k| haversine_m(nodes[k / n].location(), nodes[k % n].location()) / speed)
                    .collect()
            }
        };
        let mean = if n < 2 {
            0.0
        } else {
            let diag: f64 = (0..n).map(|i| seconds[i * n + i]).sum();
            (seconds.iter().sum::<f64>() - diag) / (n * (n - 1)) as f64
        };
        TravelTimes { n, seconds, mean }
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// The instance's travel matrix, or for an instance without one the great-circle
    /// estimate at `speed_mps` that routing plans it with (`None` only for an empty
    /// instance).
    pub fn matrix_or_estimate(
        instance: &RouteInstance,
        speed_mps: f64,
    ) -> Option<Cow<'_, TravelMatrix>> {
        match instance.travel() {
            Some(matrix) => Some(Cow::Borrowed(matrix)),
            None => {
                let estimate = TravelTimes::new(instance, speed_mps);
                TravelMatrix::from_flat(estimate.n, estimate.seconds)
                    .ok()
                    .map(Cow::Owned)
            }
        }
    }

    /// Seconds from node i to node j.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.seconds[i * self.n + j]
    }

    /// Mean off-diagonal travel time in seconds.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// Travel time divided by the mean off-diagonal travel time (one typical hop = 1).
    #[inline]
    pub fn normalised(&self, i: usize, j: usize) -> f64 {
        let scale = if self.mean > 0.0 { self.mean } else { 1.0 };
        self.get(i, j) / scale
    }

    /// Seconds along a closed tour (back to its first node).
    pub fn tour_seconds(&self, tour: &[usize]) -> f64 {
        closed_arcs(tour).map(|(i, j)| self.get(i, j)).sum()
    }
}

/// The arcs of a closed tour, the return to its first node included.
pub fn closed_arcs(tour: &[usize]) -> impl Iterator<Item = (usize, usize)> + '_ {
    let back = match (tour.last(), tour.first()) {
        (Some(&last), Some(&first)) if tour.len() > 1 => Some((last, first)),
        _ => None,
    };
    tour.windows(2).map(|w| (w[0], w[1])).chain(back)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::route::tests::three_stop_instance;

    #[test]
    fn centroid_is_the_mean_of_the_zone_stops_and_the_station_keeps_its_own() {
        let r = three_stop_instance();
        let c = zone_centroids(&RouteZones::of(&r), &r);
        assert_eq!(c[0], r.station().location());
        assert!((c[1].lat - 47.015).abs() < 1e-12);
        assert!((c[2].lat - 47.03).abs() < 1e-12);
    }

    #[test]
    fn travel_times_without_matrix_use_the_speed_and_the_mean_normalises() {
        let r = three_stop_instance();
        let t = TravelTimes::new(&r, 10.0);
        let metres = haversine_m(r.nodes()[0].location(), r.nodes()[1].location());
        assert!((t.get(0, 1) - metres / 10.0).abs() < 1e-9);
        let mean: f64 = (0..4)
            .flat_map(|i| (0..4).map(move |j| (i, j)))
            .filter(|(i, j)| i != j)
            .map(|(i, j)| t.normalised(i, j))
            .sum::<f64>()
            / 12.0;
        assert!((mean - 1.0).abs() < 1e-12);
        assert_eq!(
            closed_arcs(&[0, 2, 1]).collect::<Vec<_>>(),
            [(0, 2), (2, 1), (1, 0)]
        );
    }
}
