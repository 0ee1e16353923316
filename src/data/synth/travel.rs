//! Road-like travel times: Manhattan-ish distance along a rotated road grid, speeds that
//! depend on the zones and grow with trip length, a one-way component that makes the matrix
//! asymmetric, and per-arc noise.

use super::territory::Territory;
use crate::rng::Rng;
use rand::Rng as _;

/// Seconds lost on every hop (parking, walking to the door is service time, not this).
const HOP_OVERHEAD_S: f64 = 12.0;
/// Street speed in m/s for short hops, and the extra reached on long trips (arterials).
const STREET_SPEED: f64 = 5.5;
const ARTERIAL_EXTRA_SPEED: f64 = 10.0;
/// Trip length (m) at which half the arterial speed-up is reached.
const ARTERIAL_HALF_M: f64 = 4_000.0;
/// Relative slow-down when driving against the local one-way direction (and speed-up with it).
const ONE_WAY_STRENGTH: f64 = 0.25;
/// Standard deviation of the per-arc multiplicative noise.
const ARC_NOISE: f64 = 0.22;

/// A node of a route as the travel model sees it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Place {
    pub xy: (f64, f64),
    /// Zone index; `None` for the station.
    pub zone: Option<usize>,
}

/// The route's full travel-time matrix, row-major, seconds rounded to 0.1 (as written to
/// the files), zero diagonal.
pub(crate) fn travel_matrix(territory: &Territory, places: &[Place], rng: &mut Rng) -> Vec<f64> {
    let n = places.len();
    let (sin, cos) = territory.road_angle.sin_cos();
    let mut out = Vec::with_capacity(n * n);
    for a in places {
        let (speed_a, one_way) = match a.zone {
            Some(z) => (territory.zones[z].speed_factor, territory.zones[z].one_way),
            None => (1.0, (0.0, 0.0)),
        };
        for b in places {
            if std::ptr::eq(a, b) {
                out.push(0.0);
                continue;
            }
            let speed_b = b.zone.map_or(1.0, |z| territory.zones[z].speed_factor);
            let (dx, dy) = (b.xy.0 - a.xy.0, b.xy.1 - a.xy.1);
            let along = dx * cos + dy * sin;
            let across = dy * cos - dx * sin;
            let straight = dx.hypot(dy);
            let road = 0.8 * (along.abs() + across.abs()) + 0.2 * straight + 20.0;
            let speed = (STREET_SPEED + ARTERIAL_EXTRA_SPEED * road / (road + ARTERIAL_HALF_M))
                * 0.5
                * (speed_a + speed_b);
            // cos of the angle between the trip and the one-way direction, without trig.
            let heading = (dx * one_way.0 + dy * one_way.1) / straight.max(1.0);
            let one_way_factor = 1.0 - ONE_WAY_STRENGTH * heading;
            let noise = (1.0 + ARC_NOISE * standard_normal(rng)).max(0.6);
            let seconds = HOP_OVERHEAD_S + road / speed * one_way_factor * noise;
            out.push((seconds * 10.0).round() / 10.0);
        }
    }
    out
}

/// An approximately standard normal draw (Irwin-Hall with 4 uniforms, rescaled): cheap,
/// and the tails do not matter here.
pub(crate) fn standard_normal(rng: &mut Rng) -> f64 {
    let sum: f64 = (0..4).map(|_| rng.gen::<f64>()).sum();
    (sum - 2.0) * 3f64.sqrt()
}

#[cfg(test)]
mod tests {
    use super::super::territory::TerritoryShape;
    use super::*;
    use crate::rng::seeded;

    #[test]
    fn matrix_is_positive_asymmetric_with_zero_diagonal_and_far_station() {
        let shape = TerritoryShape {
            regions: (1, 1),
            clusters: (2, 2),
            zone_columns: 4,
        };
        let t = Territory::generate(5, 0, shape, 0.2);
        let mut rng = seeded(9);
        let mut places = vec![Place {
            xy: t.station_xy,
            zone: None,
        }];
        for zone in 0..t.zones.len() {
            places.push(Place {
                xy: t.address(zone, &mut rng),
                zone: Some(zone),
            });
        }
        let n = places.len();
        let m = travel_matrix(&t, &places, &mut rng);
        assert_eq!(m.len(), n * n);
        let mut asymmetric = 0;
        for i in 0..n {
            assert_eq!(m[i * n + i], 0.0);
            for j in 0..n {
                if i != j {
                    assert!(m[i * n + j] > HOP_OVERHEAD_S * 0.5, "{}", m[i * n + j]);
                    asymmetric += usize::from(m[i * n + j] != m[j * n + i]);
                }
            }
        }
        assert!(asymmetric > n * (n - 1) / 2);
        let from_station = m[1..n].iter().sum::<f64>() / (n - 1) as f64;
        let between_stops = m[n + 2..2 * n].iter().sum::<f64>() / (n - 2) as f64;
        assert!(
            from_station > 3.0 * between_stops,
            "{from_station} {between_stops}"
        );
    }
}
