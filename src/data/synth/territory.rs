//! A station's territory: a grid of hierarchical zones and the drivers' hidden preferred
//! zone order over it.
//!
//! Zone ids follow the real data's shape `A-12.3B`: region letter `A`, cluster number `12`
//! inside the region, row `.3` inside the cluster and column letter `B`. Geometrically the
//! territory is a grid of square cells (one per zone); regions are blocks of clusters and
//! clusters are blocks of `ZONE_ROWS` x `zone_columns` cells.

use crate::domain::{LatLng, ZoneId};
use crate::rng::{derive_seed, seeded, Rng};
use rand::Rng as _;

/// Side of one zone's square cell in metres.
pub const ZONE_SIZE_M: f64 = 350.0;
/// Rows of zones inside a cluster (the `.1`, `.2`, `.3` of a zone id).
pub const ZONE_ROWS: usize = 3;
/// Letters for regions and zone columns (`I` and `O` skipped, as in the real ids).
pub(crate) const LETTERS: &[u8] = b"ABCDEFGHJKLMNPQRSTUVWXYZ";
/// Metres per degree of latitude.
const M_PER_DEG: f64 = 111_195.0;
/// How far the station sits from the territory's centre (real stations are 15-20 minutes
/// away from their first stop).
const STATION_DISTANCE_M: f64 = 12_000.0;
/// City centres the synthetic territories are placed at (cycled).
const CITIES: [(f64, f64); 6] = [
    (34.05, -118.25),
    (47.61, -122.33),
    (42.36, -71.06),
    (41.88, -87.63),
    (30.27, -97.74),
    (39.74, -104.99),
];

/// How the territory is divided: regions x clusters x zones.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerritoryShape {
    /// Regions across and down (letters `A`, `B`, ...).
    pub regions: (usize, usize),
    /// Clusters across and down inside each region (numbers 1, 2, ...).
    pub clusters: (usize, usize),
    /// Zone columns inside a cluster (letters); a cluster has `ZONE_ROWS` rows.
    pub zone_columns: usize,
}

impl TerritoryShape {
    /// Zone cells across (columns) and down (rows) the whole territory.
    pub fn grid(&self) -> (usize, usize) {
        (
            self.regions.0 * self.clusters.0 * self.zone_columns,
            self.regions.1 * self.clusters.1 * ZONE_ROWS,
        )
    }
}

/// A straight street inside a zone; addresses lie along it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Street {
    centre: (f64, f64),
    direction: (f64, f64),
    length: f64,
}

/// One zone of a territory.
#[derive(Debug, Clone, PartialEq)]
pub struct Zone {
    pub id: ZoneId,
    /// Cell column and row in the territory grid.
    pub cell: (usize, usize),
    /// Cell centre in local metres (x east, y north of the territory's south-west corner).
    pub centre: (f64, f64),
    /// Multiplies road speed in and out of this zone (arterials fast, dense blocks slow).
    pub speed_factor: f64,
    /// Relative number of addresses: routes draw more stops from denser zones.
    pub density: f64,
    /// Unit vector of the local one-way direction: driving along it is faster than against it.
    pub one_way: (f64, f64),
    streets: Vec<Street>,
}

/// A station with its territory and its drivers' hidden zone preference.
#[derive(Debug, Clone, PartialEq)]
pub struct Territory {
    pub station_code: String,
    /// Lat/lng of the local origin (the territory's south-west corner).
    pub origin: LatLng,
    /// The station in local metres.
    pub station_xy: (f64, f64),
    pub shape: TerritoryShape,
    /// Zones in grid order (`row * columns + column`).
    pub zones: Vec<Zone>,
    /// Rotation of the road grid (radians): distances are Manhattan along it.
    pub road_angle: f64,
    preferred: Vec<usize>,
    rank: Vec<usize>,
}

impl Territory {
    /// Builds station `index`'s territory (code `DSY<index + 1>`) from the data set's seed.
    /// `deviation_rate` is the share of lines whose preferred order takes a deliberate
    /// detour (two zones swapped).
    pub fn generate(seed: u64, index: usize, shape: TerritoryShape, deviation_rate: f64) -> Self {
        let mut rng = seeded(derive_seed(seed, index as u64));
        let (lat, lng) = CITIES[index % CITIES.len()];
        let origin = LatLng {
            lat: lat + 0.05 * (index / CITIES.len()) as f64,
            lng,
        };
        let (cols, rows) = shape.grid();
        let zones: Vec<Zone> = (0..rows)
            .flat_map(|row| (0..cols).map(move |col| (col, row)))
            .map(|cell| make_zone(&shape, cell, &mut rng))
            .collect();
        let road_angle = rng.gen_range(-0.3..0.3);
        let centre = (
            cols as f64 * ZONE_SIZE_M / 2.0,
            rows as f64 * ZONE_SIZE_M / 2.0,
        );
        let bearing: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
        let station_xy = (
            centre.0 + STATION_DISTANCE_M * bearing.cos(),
            centre.1 + STATION_DISTANCE_M * bearing.sin(),
        );
        let preferred = preferred_order(&shape, station_xy, deviation_rate, &mut rng);
        let mut rank = vec![0; preferred.len()];
        for (position, &zone) in preferred.iter().enumerate() {
            rank[zone] = position;
        }
        Territory {
            station_code: format!("DSY{}", index + 1),
            origin,
            station_xy,
            shape,
            zones,
            road_angle,
            preferred,
            rank,
        }
    }

    /// The drivers' hidden preferred order over all zones of the territory (zone indices).
    /// Each route visits its zones in this order, up to noise.
    pub fn preferred_order(&self) -> &[usize] {
        &self.preferred
    }

    /// The preferred order as zone ids.
    pub fn preferred_zone_ids(&self) -> Vec<ZoneId> {
        self.preferred
            .iter()
            .map(|&z| self.zones[z].id.clone())
            .collect()
    }

    /// Position of a zone in the preferred order.
    pub fn rank(&self, zone: usize) -> usize {
        self.rank[zone]
    }

    /// Zone index of a grid cell.
    pub fn zone_at(&self, col: usize, row: usize) -> usize {
        row * self.shape.grid().0 + col
    }

    /// Grid neighbours (4-connected) of a zone.
    pub fn neighbours(&self, zone: usize) -> impl Iterator<Item = usize> + '_ {
        let (cols, rows) = self.shape.grid();
        let (col, row) = self.zones[zone].cell;
        let candidates = [
            (col.wrapping_sub(1), row),
            (col + 1, row),
            (col, row.wrapping_sub(1)),
            (col, row + 1),
        ];
        candidates
            .into_iter()
            .filter(move |&(c, r)| c < cols && r < rows)
            .map(|(c, r)| self.zone_at(c, r))
    }

    /// A random address in a zone: along one of its streets, a few metres off the centre line.
    pub(crate) fn address(&self, zone: usize, rng: &mut Rng) -> (f64, f64) {
        let z = &self.zones[zone];
        let street = z.streets[rng.gen_range(0..z.streets.len())];
        let along = rng.gen_range(-0.5..0.5) * street.length;
        let across = rng.gen_range(-12.0..12.0);
        (
            street.centre.0 + along * street.direction.0 - across * street.direction.1,
            street.centre.1 + along * street.direction.1 + across * street.direction.0,
        )
    }

    /// Local metres to lat/lng, rounded to 6 decimals as in the challenge's files.
    pub fn to_lat_lng(&self, xy: (f64, f64)) -> LatLng {
        let lat = self.origin.lat + xy.1 / M_PER_DEG;
        let lng = self.origin.lng + xy.0 / (M_PER_DEG * self.origin.lat.to_radians().cos());
        LatLng {
            lat: round6(lat),
            lng: round6(lng),
        }
    }
}

fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

fn make_zone(shape: &TerritoryShape, cell: (usize, usize), rng: &mut Rng) -> Zone {
    let centre = (
        (cell.0 as f64 + 0.5) * ZONE_SIZE_M,
        (cell.1 as f64 + 0.5) * ZONE_SIZE_M,
    );
    let angle: f64 = rng.gen_range(0.0..std::f64::consts::TAU);
    let streets = (0..rng.gen_range(2..=4))
        .map(|_| {
            let horizontal = rng.gen_bool(0.5);
            Street {
                centre: (
                    centre.0 + rng.gen_range(-0.2..0.2) * ZONE_SIZE_M,
                    centre.1 + rng.gen_range(-0.2..0.2) * ZONE_SIZE_M,
                ),
                direction: if horizontal { (1.0, 0.0) } else { (0.0, 1.0) },
                length: rng.gen_range(0.3..0.6) * ZONE_SIZE_M,
            }
        })
        .collect();
    Zone {
        id: zone_id(shape, cell),
        cell,
        centre,
        speed_factor: rng.gen_range(0.75..1.3),
        density: rng.gen_range(0.4..1.6),
        one_way: (angle.cos(), angle.sin()),
        streets,
    }
}

/// `A-12.3B` for a grid cell.
fn zone_id(shape: &TerritoryShape, (col, row): (usize, usize)) -> ZoneId {
    let cluster_w = shape.zone_columns;
    let region_w = shape.clusters.0 * cluster_w;
    let region_h = shape.clusters.1 * ZONE_ROWS;
    let region = (row / region_h) * shape.regions.0 + col / region_w;
    let cluster =
        ((row % region_h) / ZONE_ROWS) * shape.clusters.0 + (col % region_w) / cluster_w + 1;
    ZoneId::new(format!(
        "{}-{}.{}{}",
        LETTERS[region] as char,
        cluster,
        row % ZONE_ROWS + 1,
        LETTERS[col % cluster_w] as char
    ))
}

/// The station's preferred order, a fixed sweep that drivers learn and distance alone never
/// picks. The territory is cut into lines (grid columns or rows, station-specific), and the
/// lines are taken from the side farthest from the station towards it: drivers drive out
/// to the far edge and work their way back. Each line is swept out and back: out on every
/// other zone, back on the zones skipped (a tour about twice the length of a plain pass;
/// think of a street delivered one side out and the other side back), from a
/// station-specific end. A share `deviation_rate` of lines swap two zones two apart: a
/// deliberate detour that only the drivers' history reveals.
fn preferred_order(
    shape: &TerritoryShape,
    station_xy: (f64, f64),
    deviation_rate: f64,
    rng: &mut Rng,
) -> Vec<usize> {
    let (cols, rows) = shape.grid();
    let along_columns = rng.gen_bool(0.5);
    let flip_lines = rng.gen_bool(0.5);
    let (lines, length) = if along_columns {
        (cols, rows)
    } else {
        (rows, cols)
    };
    // Lines are columns (x = line) or rows (y = line); start from the one farthest away.
    let station_line = if along_columns {
        station_xy.0
    } else {
        station_xy.1
    } / ZONE_SIZE_M;
    let station_past_last_line = station_line > lines as f64 / 2.0;
    let mut order = Vec::with_capacity(cols * rows);
    for k in 0..lines {
        let line = if station_past_last_line {
            k
        } else {
            lines - 1 - k
        };
        let mut local: Vec<usize> = out_and_back(length)
            .into_iter()
            .map(|step| if flip_lines { length - 1 - step } else { step })
            .map(|step| {
                if along_columns {
                    step * cols + line
                } else {
                    line * cols + step
                }
            })
            .collect();
        if local.len() >= 3 && rng.gen_bool(deviation_rate.clamp(0.0, 1.0)) {
            let at = rng.gen_range(0..local.len() - 2);
            local.swap(at, at + 2);
        }
        order.extend(local);
    }
    order
}

/// Positions 0..n out on the even ones and back on the odd ones: `0, 2, 4, 5, 3, 1`.
fn out_and_back(n: usize) -> Vec<usize> {
    (0..n).step_by(2).chain((1..n).step_by(2).rev()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape() -> TerritoryShape {
        TerritoryShape {
            regions: (2, 2),
            clusters: (2, 3),
            zone_columns: 4,
        }
    }

    #[test]
    fn zone_ids_are_hierarchical_and_unique() {
        let t = Territory::generate(7, 0, shape(), 0.3);
        assert_eq!(t.zones.len(), 2 * 2 * 4 * 2 * 3 * 3);
        assert_eq!(t.zones[0].id, "A-1.1A");
        let (cols, _) = shape().grid();
        assert_eq!(t.zones[cols - 1].id, "B-2.1D");
        assert_eq!(t.zones.last().unwrap().id, "D-6.3D");
        let ids: std::collections::HashSet<_> = t.zones.iter().map(|z| &z.id).collect();
        assert_eq!(ids.len(), t.zones.len());
        assert_eq!(t.zones[5].id.ancestors(), vec!["A-2.1", "A-2", "A"]);
    }

    #[test]
    fn preferred_order_is_a_permutation_and_differs_between_stations() {
        let a = Territory::generate(7, 0, shape(), 0.3);
        let b = Territory::generate(7, 1, shape(), 0.3);
        let mut sorted = a.preferred_order().to_vec();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..a.zones.len()).collect::<Vec<_>>());
        assert_ne!(a.preferred_order(), b.preferred_order());
        assert_eq!(a.station_code, "DSY1");
        assert_eq!(b.station_code, "DSY2");
        for (position, &zone) in a.preferred_order().iter().enumerate() {
            assert_eq!(a.rank(zone), position);
        }
    }

    #[test]
    fn lines_are_swept_out_and_back() {
        assert_eq!(out_and_back(6), vec![0, 2, 4, 5, 3, 1]);
        assert_eq!(out_and_back(3), vec![0, 2, 1]);
        assert_eq!(out_and_back(1), vec![0]);
    }

    fn centre_distance(a: (f64, f64), b: (f64, f64)) -> f64 {
        (a.0 - b.0).hypot(a.1 - b.1)
    }

    /// Length of a zone walk over cell centres (no station legs).
    fn walk_length(t: &Territory, order: &[usize]) -> f64 {
        order
            .windows(2)
            .map(|w| centre_distance(t.zones[w[0]].centre, t.zones[w[1]].centre))
            .sum()
    }

    #[test]
    fn preferred_order_starts_far_from_the_station_and_is_much_longer_than_a_plain_sweep() {
        for index in 0..6 {
            let t = Territory::generate(7, index, shape(), 0.3);
            let order = t.preferred_order();
            let from_station = |z: usize| centre_distance(t.zones[z].centre, t.station_xy);
            let (first, last) = (order[0], order[order.len() - 1]);
            assert!(from_station(first) > from_station(last), "station {index}");
            // A plain serpentine over all cells (row by row, turning back each row) is at
            // most one cell per step: the preferred walk is far longer.
            let (cols, rows) = shape().grid();
            let plain = (cols * rows - 1) as f64 * ZONE_SIZE_M;
            let preferred = walk_length(&t, order);
            assert!(
                preferred > 1.6 * plain,
                "station {index}: {preferred} vs {plain}"
            );
        }
    }

    #[test]
    fn addresses_fall_near_their_zone() {
        let t = Territory::generate(3, 0, shape(), 0.3);
        let mut rng = seeded(1);
        for zone in [0, 17, t.zones.len() - 1] {
            for _ in 0..50 {
                let (x, y) = t.address(zone, &mut rng);
                let c = t.zones[zone].centre;
                assert!((x - c.0).abs() < ZONE_SIZE_M && (y - c.1).abs() < ZONE_SIZE_M);
            }
        }
    }
}
