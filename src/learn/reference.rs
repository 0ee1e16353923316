//! Reference routes: a station's driven zone orders, kept in its model, so that a new route
//! can follow the most similar past routes. Drivers repeat themselves: of the zone pairs a
//! route shares with the earlier route of its station whose zone set overlaps most, about
//! 80% are visited in the same order (docs/zones.md, "A reference route"). The challenge
//! winner (Cook, Held, Helsgaun) turned that route into hard precedences; here its order
//! becomes two stage-1 arc features that the perceptron weighs like the others. Measured on
//! the shared stations (docs/research/2026-12-18-session-6-closer-to-the-driver.md):
//! learned, they improve the default's stop score; trusted as near-hard precedences, they
//! make it worse, since the station's transition counts already hold most of what one
//! route says.

use crate::domain::ZoneId;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};

/// How many of the most similar routes the reference features average (by default).
pub const DEFAULT_REFERENCES: usize = 5;

/// The most driven zone orders a station keeps as references: its latest. The counts keep
/// all of a station's history; the references are searched route by route (each a
/// zone-set overlap) and stored in the model, so without a cap a busy station's model and
/// its routing time would grow with every day of history. A thousand is several weeks of a
/// large station and four times the shared stations' largest history (255 routes), where
/// the cap changes nothing.
pub const MAX_REFERENCES: usize = 1000;

/// How the chosen references' orders are mixed into the two features.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceWeighting {
    /// Each reference by its share of the chosen references' total overlap: the features
    /// are as strong for a route whose best past route shares a tenth of its zones as for
    /// one that shares them all (what a model file without `reference_weighting` uses).
    Share,
    /// The share times the largest overlap (Jaccard index) among the chosen: a route whose
    /// past routes are alike gets strong reference features, one with no close past route
    /// weak ones, so the single learned weight means "trust the references as far as they
    /// resemble this route". Measured on the shared stations, slightly better than `share`
    /// on all four protocols (docs/research/2026-12-18-session-7-station-without-history.md,
    /// "Reference confidence").
    Confidence,
}

impl std::str::FromStr for ReferenceWeighting {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "share" => Ok(ReferenceWeighting::Share),
            "confidence" => Ok(ReferenceWeighting::Confidence),
            other => Err(format!(
                "unknown reference weighting `{other}` (share, confidence)"
            )),
        }
    }
}

/// Which references the features use and how they are mixed (a model's parameters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReferenceParams {
    /// How many of the most similar routes.
    pub count: usize,
    pub weighting: ReferenceWeighting,
}

/// One driven route's zone order (first visits, the station's zone node left out).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceRoute {
    pub route_id: String,
    pub zones: Vec<ZoneId>,
}

/// The reference features of one instance (m x m each, local zone ids, station = 0),
/// each a similarity-weighted mean over the chosen references (scaled by the largest
/// similarity with [`ReferenceWeighting::Confidence`]):
/// - `next[a][b]`: b directly follows a in the reference's zone order restricted to the
///   instance's zones (the station first and last, so its arcs count too);
/// - `before[a][b]`: a comes before b in the reference (both zones, the station excluded).
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceFeatures {
    pub next: Vec<f64>,
    pub before: Vec<f64>,
}

/// The `k` references whose zone sets overlap most with `zones` (Jaccard index, ties to
/// the earlier one in `references`: the station model keeps them by route id), each with
/// its index; `exclude` leaves one route out (the example itself in training). Only
/// references that share a zone are chosen.
pub fn most_similar<'r>(
    references: &'r [ReferenceRoute],
    zones: &[ZoneId],
    k: usize,
    exclude: Option<&str>,
) -> Vec<(f64, &'r ReferenceRoute)> {
    // The station's zone node is in every route: it says nothing of overlap.
    let own: HashSet<&str> = zones
        .iter()
        .filter(|z| !z.is_station())
        .map(ZoneId::as_str)
        .collect();
    let mut scored: Vec<(f64, usize)> = references
        .iter()
        .enumerate()
        .filter(|(_, r)| Some(r.route_id.as_str()) != exclude)
        .filter_map(|(i, r)| {
            let shared = r.zones.iter().filter(|z| own.contains(z.as_str())).count();
            let union = own.len() + r.zones.len() - shared;
            (shared > 0).then(|| (shared as f64 / union as f64, i))
        })
        .collect();
    // Highest overlap first; equal overlaps keep the references' order (deterministic).
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    scored
        .into_iter()
        .take(k)
        .map(|(s, i)| (s, &references[i]))
        .collect()
}

/// The reference features of an instance's zones (`zones[0]` is the station's zone node).
pub fn reference_features(
    references: &[ReferenceRoute],
    zones: &[ZoneId],
    params: ReferenceParams,
    exclude: Option<&str>,
) -> ReferenceFeatures {
    let m = zones.len();
    let mut next = vec![0.0; m * m];
    let mut before = vec![0.0; m * m];
    let chosen = most_similar(references, zones, params.count, exclude);
    let total: f64 = chosen.iter().map(|(s, _)| s).sum();
    if total <= 0.0 {
        return ReferenceFeatures { next, before };
    }
    // `most_similar` sorts by overlap: the first is the largest.
    let scale = match params.weighting {
        ReferenceWeighting::Share => 1.0,
        ReferenceWeighting::Confidence => chosen.first().map_or(0.0, |(s, _)| *s),
    };
    let local: HashMap<&str, usize> = zones
        .iter()
        .enumerate()
        .skip(1)
        .map(|(i, z)| (z.as_str(), i))
        .collect();
    for (similarity, reference) in chosen {
        let share = scale * similarity / total;
        let mut order: Vec<usize> = Vec::with_capacity(reference.zones.len());
        for z in &reference.zones {
            if let Some(&i) = local.get(z.as_str()) {
                if !order.contains(&i) {
                    order.push(i);
                }
            }
        }
        let mut previous = 0;
        for &z in order.iter().chain(std::iter::once(&0)) {
            next[previous * m + z] += share;
            previous = z;
        }
        for (p, &a) in order.iter().enumerate() {
            for &b in &order[p + 1..] {
                before[a * m + b] += share;
            }
        }
    }
    ReferenceFeatures { next, before }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ids(z: &[&str]) -> Vec<ZoneId> {
        z.iter().map(|s| ZoneId::from(*s)).collect()
    }

    fn share(count: usize) -> ReferenceParams {
        ReferenceParams {
            count,
            weighting: ReferenceWeighting::Share,
        }
    }

    fn reference(id: &str, z: &[&str]) -> ReferenceRoute {
        ReferenceRoute {
            route_id: id.into(),
            zones: ids(z),
        }
    }

    #[test]
    fn the_most_similar_route_is_the_largest_zone_overlap_and_can_be_left_out() {
        let refs = vec![
            reference("r1", &["A-1.1A", "A-1.1B"]),
            reference("r2", &["A-1.1A", "A-1.1B", "A-1.2A", "B-2.1A"]),
            reference("r3", &["C-3.1A"]),
            reference("r4", &["A-1.1B", "A-1.1A", "A-1.2A"]),
        ];
        let zones = ids(&["station:X", "A-1.1A", "A-1.1B", "A-1.2A"]);
        let chosen = most_similar(&refs, &zones, 2, None);
        // r4: 3 shared of 3 (1.0); r2: 3 of 4 (0.75); r1 2 of 3; r3 shares nothing.
        let names: Vec<&str> = chosen.iter().map(|(_, r)| r.route_id.as_str()).collect();
        assert_eq!(names, ["r4", "r2"]);
        assert_eq!(chosen[0].0, 1.0);
        assert_eq!(chosen[1].0, 0.75);
        let without: Vec<&str> = most_similar(&refs, &zones, 2, Some("r4"))
            .iter()
            .map(|(_, r)| r.route_id.as_str())
            .collect();
        assert_eq!(without, ["r2", "r1"]);
        assert!(most_similar(&refs, &ids(&["station:X", "Z-9.9Z"]), 3, None).is_empty());
    }

    #[test]
    fn features_follow_the_references_order_on_the_instances_zones_station_arcs_included() {
        // One reference visits B, (Q, not in the instance), A, C.
        let refs = vec![reference("r", &["B-1.1B", "Q-1.1A", "A-1.1A", "C-1.1C"])];
        let zones = ids(&["station:X", "A-1.1A", "B-1.1B", "C-1.1C"]);
        let f = reference_features(&refs, &zones, share(5), None);
        let m = 4;
        let at = |v: &[f64], a: usize, b: usize| v[a * m + b];
        // Projected order: station, B(2), A(1), C(3), station.
        assert_eq!(at(&f.next, 0, 2), 1.0);
        assert_eq!(at(&f.next, 2, 1), 1.0);
        assert_eq!(at(&f.next, 1, 3), 1.0);
        assert_eq!(at(&f.next, 3, 0), 1.0);
        assert_eq!(f.next.iter().sum::<f64>(), 4.0);
        assert_eq!(at(&f.before, 2, 1), 1.0);
        assert_eq!(at(&f.before, 2, 3), 1.0);
        assert_eq!(at(&f.before, 1, 3), 1.0);
        assert_eq!(at(&f.before, 1, 2), 0.0);
        assert!((0..m).all(|z| at(&f.before, 0, z) == 0.0 && at(&f.before, z, 0) == 0.0));
    }

    #[test]
    fn several_references_are_weighted_by_their_overlap() {
        let refs = vec![
            reference("r1", &["A-1.1A", "B-1.1B"]),
            reference("r2", &["B-1.1B", "A-1.1A", "C-1.1C"]),
        ];
        let zones = ids(&["station:X", "A-1.1A", "B-1.1B"]);
        // r1: Jaccard 1, r2: 2/3; shares 0.6 and 0.4.
        let f = reference_features(&refs, &zones, share(5), None);
        let m = 3;
        assert!((f.next[m + 2] - 0.6).abs() < 1e-12);
        assert!((f.next[2 * m + 1] - 0.4).abs() < 1e-12);
        assert!((f.before[m + 2] - 0.6).abs() < 1e-12);
        let one = reference_features(&refs, &zones, share(1), None);
        assert_eq!(one.next[m + 2], 1.0);
        assert_eq!(one.next[2 * m + 1], 0.0);
        let none = reference_features(&[], &zones, share(5), None);
        assert!(none.next.iter().chain(&none.before).all(|&v| v == 0.0));
    }

    #[test]
    fn confidence_scales_the_features_by_the_largest_overlap() {
        let refs = vec![
            reference("r1", &["A-1.1A", "B-1.1B", "D-1.1D", "E-1.1E"]),
            reference(
                "r2",
                &["B-1.1B", "A-1.1A", "C-1.1C", "D-1.1D", "E-1.1E", "F-1.1F"],
            ),
        ];
        let zones = ids(&["station:X", "A-1.1A", "B-1.1B"]);
        let confidence = |count| ReferenceParams {
            count,
            weighting: ReferenceWeighting::Confidence,
        };
        // r1: 2 shared of 4 (0.5), r2: 2 of 6 (1/3); shares 0.6 and 0.4, times 0.5.
        let f = reference_features(&refs, &zones, confidence(5), None);
        let m = 3;
        assert!((f.next[m + 2] - 0.3).abs() < 1e-12);
        assert!((f.next[2 * m + 1] - 0.2).abs() < 1e-12);
        assert!((f.before[m + 2] - 0.3).abs() < 1e-12);
        // The station arcs too: r1 leaves to A, r2 to B.
        assert!((f.next[1] - 0.3).abs() < 1e-12);
        assert!((f.next[2] - 0.2).abs() < 1e-12);
        // A route whose references cover it exactly keeps `share`'s values.
        let same = reference_features(
            &refs[..1],
            &ids(&["station:X", "A-1.1A", "B-1.1B", "D-1.1D", "E-1.1E"]),
            confidence(5),
            None,
        );
        let plain = reference_features(
            &refs[..1],
            &ids(&["station:X", "A-1.1A", "B-1.1B", "D-1.1D", "E-1.1E"]),
            share(5),
            None,
        );
        assert_eq!(same, plain);
        assert_eq!("confidence".parse(), Ok(ReferenceWeighting::Confidence));
        assert_eq!("share".parse(), Ok(ReferenceWeighting::Share));
        assert!("mean".parse::<ReferenceWeighting>().is_err());
    }
}
