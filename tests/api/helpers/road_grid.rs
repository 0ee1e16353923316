//! Places on the synthetic street grid of scripts/tools/osm_grid.py (its constants, the
//! contract between the two): metres east and north of the grid's south-west corner.

use serde_json::{json, Value};

const ORIGIN: (f64, f64) = (34.05, -118.25);
const M_PER_DEG_LAT: f64 = 111_320.0;
/// Intersections are 100 m apart, 20 x 20 of them.
pub const SPACING_M: f64 = 100.0;
/// Street 5 (y = 500 m) is one-way eastbound.
pub const ONEWAY_STREET_Y: f64 = 500.0;
/// The river runs between y = 900 and y = 1000; the only bridge is at x = 1500.
pub const BRIDGE_X: f64 = 1500.0;
/// The river's middle: a path crosses the river where it crosses this line.
pub const RIVER_MID_Y: f64 = 950.0;
/// The island road (joined to nothing) starts 3 km east of the grid's east edge.
pub const ISLAND_X: f64 = 1900.0 + 3000.0;

/// `{"lat", "lng"}` of the point `x` m east and `y` m north of the corner.
pub fn at(x: f64, y: f64) -> (f64, f64) {
    let lat = ORIGIN.0 + y / M_PER_DEG_LAT;
    let lng = ORIGIN.1 + x / (M_PER_DEG_LAT * ORIGIN.0.to_radians().cos());
    (lat, lng)
}

/// The inverse of [`at`]: metres (east, north) of the corner of a GeoJSON `[lon, lat]`.
pub fn grid_xy(position: &serde_json::Value) -> (f64, f64) {
    let (lng, lat) = (position[0].as_f64().unwrap(), position[1].as_f64().unwrap());
    let y = (lat - ORIGIN.0) * M_PER_DEG_LAT;
    let x = (lng - ORIGIN.1) * M_PER_DEG_LAT * ORIGIN.0.to_radians().cos();
    (x, y)
}

/// A `POST /route` body: the station at `station`, then stops named by their id.
pub fn grid_route(station: (f64, f64), stops: &[(&str, f64, f64)]) -> Value {
    let (lat, lng) = at(station.0, station.1);
    let stops: Vec<Value> = stops
        .iter()
        .map(|&(id, x, y)| {
            let (lat, lng) = at(x, y);
            json!({"id": id, "lat": lat, "lng": lng})
        })
        .collect();
    json!({
        "route_id": "grid",
        "station": {"id": "ST", "code": "DGRID", "lat": lat, "lng": lng},
        "stops": stops,
    })
}

/// Where the large-route tests put their station: between two of [`street_places`].
pub const LARGE_STATION: (f64, f64) = (955.0, 300.0);

/// `n` distinct places on streets, 20 m apart along streets 0, 1, ... (95 a street; from
/// street 10 on, over the river): the large-route tests' stops.
pub fn street_places(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|k| ((k % 95) as f64 * 20.0, (k / 95) as f64 * SPACING_M))
        .collect()
}

/// A `POST /route` body of `n` stops `S0`, `S1`, ... at [`street_places`], the station at
/// [`LARGE_STATION`].
pub fn large_grid_route(n: usize) -> Value {
    let ids: Vec<String> = (0..n).map(|k| format!("S{k}")).collect();
    let stops: Vec<(&str, f64, f64)> = ids
        .iter()
        .zip(street_places(n))
        .map(|(id, (x, y))| (id.as_str(), x, y))
        .collect();
    grid_route(LARGE_STATION, &stops)
}

/// A `POST /history` body of `routes` driven routes `G0`, `G1`, ... of `stops` stops each
/// at the station [`LARGE_STATION`], on [`street_places`] (route k takes the places from
/// k x `stops`), driven in the order of their ids, without travel times; dated a day apart
/// (28 days a month, up to 336 routes).
pub fn grid_history(routes: usize, stops: usize) -> Value {
    let (st_lat, st_lng) = at(LARGE_STATION.0, LARGE_STATION.1);
    let places = street_places(routes * stops);
    let mut route_data = serde_json::Map::new();
    let mut actual = serde_json::Map::new();
    for r in 0..routes {
        let id = format!("G{r}");
        let mut nodes = serde_json::Map::new();
        let mut order = serde_json::Map::new();
        nodes.insert(
            "ST".into(),
            json!({"lat": st_lat, "lng": st_lng, "type": "Station", "zone_id": null}),
        );
        order.insert("ST".into(), json!(0));
        for (k, &(x, y)) in places[r * stops..(r + 1) * stops].iter().enumerate() {
            let (lat, lng) = at(x, y);
            let stop = format!("S{k:02}");
            let zone = format!("A-{}.{}A", 1 + k / 4, 1 + r % 3);
            nodes.insert(
                stop.clone(),
                json!({"lat": lat, "lng": lng, "type": "Dropoff", "zone_id": zone}),
            );
            order.insert(stop, json!(k + 1));
        }
        route_data.insert(
            id.clone(),
            json!({
                "station_code": "DGRID",
                "date_YYYY_MM_DD": format!("2026-{:02}-{:02}", 1 + r / 28, 1 + r % 28),
                "departure_time_utc": "08:00:00",
                "route_score": "High",
                "stops": nodes,
            }),
        );
        actual.insert(id, json!({"actual": order}));
    }
    json!({"route_data": route_data, "actual_sequences": actual})
}
