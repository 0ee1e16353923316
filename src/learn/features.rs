//! Stage 1's inputs for one route instance from a station's model: what routing and
//! training both build (training with the route's own counts and reference left out).

use super::instance::zone_distances;
use super::model::StationModel;
use super::reference::{reference_features, ReferenceFeatures, ReferenceParams};
use super::stage1::{zone_id_indicators, ZoneFeatures};
use super::zone_model::{RouteTransitions, ZoneModelParams};
use crate::domain::{RouteInstance, RouteZones};

/// What leave-one-out removes when a training route is the example: its own transition
/// counts and its own zone order among the references.
pub(crate) struct LeftOut<'a> {
    pub(crate) transitions: RouteTransitions,
    pub(crate) route_id: &'a str,
}

/// Stage 1's inputs for an instance with the zone-model parameters `params`, mixing the
/// most similar driven routes as `references` says; `left_out` removes a route's own counts
/// and reference (leave-one-out). Without a station, the features that need no history:
/// distances and the zone-id indicators (`log p` and the other history features are 0:
/// with no counts `p` is uniform, a constant per row that no tour can change).
pub(crate) fn zone_features(
    params: &ZoneModelParams,
    references: ReferenceParams,
    instance: &RouteInstance,
    zones: &RouteZones,
    station: Option<&StationModel>,
    left_out: Option<&LeftOut>,
) -> ZoneFeatures {
    let m = zones.len();
    let [same_parent, neighbour, same_super, adjacent_super, block_step] =
        zone_id_indicators(zones.names());
    let none = || vec![0.0; m * m];
    let distances = zone_distances(zones, instance);
    let (log_p, parent_p, reference) = match station {
        None => {
            let reference = ReferenceFeatures {
                next: none(),
                before: none(),
            };
            (none(), none(), reference)
        }
        Some(s) => {
            let exclude = left_out.map(|l| &l.transitions);
            let log_p = s
                .zone_model
                .log_probabilities(zones.names(), params, exclude);
            let parent_p = s
                .zone_model
                .level_log_probabilities(zones.names(), 1, params, exclude);
            let reference = reference_features(
                &s.references,
                zones.names(),
                references,
                left_out.map(|l| l.route_id),
            );
            (log_p, parent_p, reference)
        }
    };
    ZoneFeatures::new(m, distances, log_p).with_extra([
        parent_p,
        same_parent,
        neighbour,
        same_super,
        adjacent_super,
        reference.next,
        reference.before,
        block_step,
    ])
}
