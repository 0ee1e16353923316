//! Stage 1's inputs for one route instance from a station's model: what routing and
//! training both build (training with the route's own counts left out).

use super::instance::InstanceZones;
use super::model::StationModel;
use super::stage1::{zone_id_indicators, ZoneFeatures};
use super::zone_model::{RouteTransitions, ZoneModelParams};
use crate::domain::RouteInstance;

/// Stage 1's inputs for an instance with the zone-model parameters `params`; `exclude`
/// removes a route's own counts (leave-one-out). Without a station: distances only.
pub(crate) fn zone_features(
    params: &ZoneModelParams,
    instance: &RouteInstance,
    zones: &InstanceZones,
    station: Option<&StationModel>,
    exclude: Option<&RouteTransitions>,
) -> ZoneFeatures {
    let m = zones.len();
    let Some(s) = station else {
        return ZoneFeatures::new(m, zones.distances(instance), vec![0.0; m * m]);
    };
    let log_p = s
        .zone_model
        .log_probabilities(zones.names(), params, exclude);
    let parent_p = s
        .zone_model
        .level_log_probabilities(zones.names(), 1, params, exclude);
    let [same_parent, neighbour] = zone_id_indicators(zones.names());
    ZoneFeatures::new(m, zones.distances(instance), log_p).with_extra([
        parent_p,
        same_parent,
        neighbour,
    ])
}
