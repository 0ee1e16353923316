//! A route as a standalone SVG picture: one panel per order (the proposal, the driven
//! order) side by side on the same projection, stops coloured by zone, the path drawn in
//! its zones' colours. The same colours as the web page (`web/app.js`, `zoneColour`).

use routelore::domain::{haversine_m, RouteInstance};
use std::fmt::Write;

/// One order of a route's nodes to draw, with its title and a line under it.
pub struct Panel {
    pub title: String,
    pub caption: String,
    /// Node indices, starting with the station (0).
    pub order: Vec<usize>,
}

const PANEL: f64 = 520.0;
const MARGIN: f64 = 24.0;
const HEADER: f64 = 46.0;

/// The picture: `heading` over the panels.
pub fn route_svg(instance: &RouteInstance, heading: &str, panels: &[Panel]) -> String {
    let nodes = instance.nodes();
    let project = Projection::fit(instance);
    let width = PANEL * panels.len().max(1) as f64;
    let height = PANEL + HEADER;
    let mut svg = String::new();
    let _ = write!(
        svg,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="sans-serif" font-size="13">
<rect width="100%" height="100%" fill="#fafafa"/>
<text x="{MARGIN}" y="20" font-size="15" font-weight="bold">{}</text>
"##,
        escape(heading)
    );
    for (k, panel) in panels.iter().enumerate() {
        let dx = PANEL * k as f64;
        let _ = writeln!(
            svg,
            r##"<g transform="translate({dx} {HEADER})"><rect x="4" y="0" width="{}" height="{}" fill="#eef1f3" stroke="#ccd"/>"##,
            PANEL - 8.0,
            PANEL - 8.0
        );
        let _ = writeln!(
            svg,
            r##"<text x="{MARGIN}" y="-8" font-weight="bold">{}</text><text x="{MARGIN}" y="{}" fill="#555">{}</text>"##,
            escape(&panel.title),
            PANEL - 16.0,
            escape(&panel.caption)
        );
        let points: Vec<(f64, f64)> = panel
            .order
            .iter()
            .filter_map(|&i| nodes.get(i))
            .map(|s| project.point(s.location().lat, s.location().lng))
            .collect();
        // Runs of consecutive stops in one zone, wide and in the zone's colour, under the path.
        let mut start = 0;
        for end in 1..=panel.order.len() {
            let zone = |at: usize| {
                nodes
                    .get(panel.order[at])
                    .and_then(|s| s.zone().map(|z| z.as_str()))
            };
            if end == panel.order.len() || zone(end) != zone(start) {
                if end - start > 1 {
                    let _ = writeln!(
                        svg,
                        r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="7" stroke-opacity="0.55" stroke-linejoin="round" stroke-linecap="round"/>"#,
                        polyline(&points[start..end]),
                        zone_colour(zone(start))
                    );
                }
                start = end;
            }
        }
        let _ = writeln!(
            svg,
            r##"<polyline points="{}" fill="none" stroke="#1f3b4d" stroke-width="1.5"/>"##,
            polyline(&points)
        );
        for (i, stop) in nodes.iter().enumerate() {
            let (x, y) = project.point(stop.location().lat, stop.location().lng);
            if i == 0 {
                let _ = writeln!(
                    svg,
                    r##"<rect x="{:.1}" y="{:.1}" width="12" height="12" fill="#000"><title>station {}</title></rect>"##,
                    x - 6.0,
                    y - 6.0,
                    escape(stop.id())
                );
                let _ = writeln!(
                    svg,
                    r##"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="{}">station, {:.0} km from the first stop</text>"##,
                    x,
                    y - 10.0,
                    if x > PANEL / 2.0 { "end" } else { "start" },
                    station_km(instance, &panel.order)
                );
            } else {
                let _ = writeln!(
                    svg,
                    r##"<circle cx="{x:.1}" cy="{y:.1}" r="4" fill="{}" stroke="#fff" stroke-width="1"><title>{} ({})</title></circle>"##,
                    zone_colour(stop.zone().map(|z| z.as_str())),
                    escape(stop.id()),
                    escape(stop.zone().map(|z| z.as_str()).unwrap_or("no zone"))
                );
            }
        }
        svg.push_str("</g>\n");
    }
    svg.push_str("</svg>\n");
    svg
}

/// Great-circle kilometres from the station to the order's first stop.
fn station_km(instance: &RouteInstance, order: &[usize]) -> f64 {
    let nodes = instance.nodes();
    match (nodes.first(), order.get(1).and_then(|&i| nodes.get(i))) {
        (Some(station), Some(first)) => haversine_m(station.location(), first.location()) / 1000.0,
        _ => 0.0,
    }
}

fn polyline(points: &[(f64, f64)]) -> String {
    let mut text = String::new();
    for (x, y) in points {
        let _ = write!(text, "{x:.1},{y:.1} ");
    }
    text.trim_end().to_owned()
}

/// Longitude scaled by the cosine of the mean latitude (an equirectangular view, true to
/// shape at a route's few kilometres), fitted into a panel.
struct Projection {
    lat0: f64,
    lng0: f64,
    scale: f64,
    kx: f64,
    offset: (f64, f64),
}

impl Projection {
    /// Fitted to the stops: a station often lies far out of their area (a depot on the
    /// edge of town), and fitting it too would shrink the stops to a corner; it is drawn
    /// on the panel's edge in its direction instead ([`Projection::clamped`]).
    fn fit(instance: &RouteInstance) -> Self {
        let nodes = match instance.stops() {
            [] => instance.nodes(),
            stops => stops,
        };
        let n = nodes.len().max(1) as f64;
        let mean_lat = nodes.iter().map(|s| s.location().lat).sum::<f64>() / n;
        let kx = mean_lat.to_radians().cos();
        let (mut min_x, mut max_x, mut min_y, mut max_y) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for s in nodes {
            let (x, y) = (s.location().lng * kx, -s.location().lat);
            min_x = min_x.min(x);
            max_x = max_x.max(x);
            min_y = min_y.min(y);
            max_y = max_y.max(y);
        }
        let inner = PANEL - 2.0 * MARGIN - 24.0;
        let span = (max_x - min_x).max(max_y - min_y).max(1e-9);
        let scale = inner / span;
        // Centred in the panel, leaving room for the caption at the bottom.
        let offset = (
            MARGIN + (inner - (max_x - min_x) * scale) / 2.0,
            MARGIN + (inner - (max_y - min_y) * scale) / 2.0,
        );
        Projection {
            lat0: -min_y,
            lng0: min_x / kx.max(1e-9),
            scale,
            kx,
            offset,
        }
    }

    fn point(&self, lat: f64, lng: f64) -> (f64, f64) {
        let (x, y) = (
            self.offset.0 + (lng - self.lng0) * self.kx * self.scale,
            self.offset.1 + (self.lat0 - lat) * self.scale,
        );
        Self::clamped(x, y)
    }

    /// A point outside the panel moved to its frame, along the line from the centre.
    fn clamped(x: f64, y: f64) -> (f64, f64) {
        let (lo, hi) = (MARGIN / 2.0, PANEL - MARGIN / 2.0 - 24.0);
        let centre = (lo + hi) / 2.0;
        let (dx, dy) = (x - centre, y - centre);
        let half = (hi - lo) / 2.0;
        let reach = dx.abs().max(dy.abs());
        if reach <= half {
            (x, y)
        } else {
            (centre + dx * half / reach, centre + dy * half / reach)
        }
    }
}

/// A zone's colour: FNV-1a of its id, the hue spread by the golden angle (as `web/app.js`).
pub fn zone_colour(zone: Option<&str>) -> String {
    let Some(zone) = zone.filter(|z| !z.is_empty()) else {
        return "#888".into();
    };
    let mut h: u32 = 0x811c_9dc5;
    // UTF-16 code units, as the page's `charCodeAt` sees the id.
    for unit in zone.encode_utf16() {
        h ^= u32::from(unit);
        h = h.wrapping_mul(0x0100_0193);
    }
    let hue = ((f64::from(h % 1000) * 137.508).round() as u64) % 360;
    format!("hsl({hue}, 65%, 42%)")
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use routelore::domain::{Station, Stop};

    fn instance() -> RouteInstance {
        let station = Station::new("ST", "DXX1", 47.0, -122.0).unwrap();
        let stops = vec![
            Stop::new("A<1", 47.01, -122.0, Some("A-1.1A".into())).unwrap(),
            Stop::new("B", 47.02, -122.01, Some("A-1.1A".into())).unwrap(),
            Stop::new("C", 47.0, -122.02, Some("B-2.1C".into())).unwrap(),
        ];
        RouteInstance::new("R1", station, stops, None).unwrap()
    }

    #[test]
    fn every_node_is_drawn_once_per_panel_in_its_order() {
        let panels = [
            Panel {
                title: "proposed".into(),
                caption: "c".into(),
                order: vec![0, 1, 2, 3],
            },
            Panel {
                title: "driven".into(),
                caption: "c".into(),
                order: vec![0, 3, 2, 1],
            },
        ];
        let svg = route_svg(&instance(), "R1 & co", &panels);
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
        assert_eq!(svg.matches("<circle").count(), 6);
        assert_eq!(
            svg.matches("<rect x=").count(),
            4,
            "2 panel frames, 2 stations"
        );
        assert!(svg.contains("A&lt;1") && svg.contains("R1 &amp; co"));
        // One full path per panel, with one point per node.
        let paths: Vec<&str> = svg
            .lines()
            .filter(|l| l.contains(r##"stroke="#1f3b4d""##))
            .collect();
        assert_eq!(paths.len(), 2);
        for path in paths {
            let points = path.split('"').nth(1).unwrap();
            assert_eq!(points.split(' ').count(), 4, "{path}");
        }
    }

    #[test]
    fn zone_colours_match_the_page() {
        // Values of web/app.js's zoneColour for the same ids.
        assert_eq!(zone_colour(None), "#888");
        assert_eq!(zone_colour(Some("A-1.1A")), "hsl(7, 65%, 42%)");
        assert_eq!(zone_colour(Some("D-16.2C")), "hsl(71, 65%, 42%)");
    }
}
