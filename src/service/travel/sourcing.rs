//! A route's travel times from the engine when the request brought none, and the road
//! path of its planned order when the request asks for it: the one place that turns an
//! engine's answer (or its silence) into a [`TravelMatrix`] or a line, warnings and a
//! [`TravelTimeSource`].

use super::config::EngineFallback;
use super::geometry::Position;
use super::osrm::{OsrmSource, RoadMatrix, SourceError};
use super::TravelTimeSource;
use crate::domain::{haversine_m, LatLng, RouteInstance, TravelMatrix};
use crate::learn::instance::DEFAULT_SPEED_MPS;
use crate::service::error::ApiError;
use std::sync::Arc;

/// How many stops (or pairs) a warning names before it counts the rest.
const NAMED: usize = 10;

/// Gives `instance` the engine's travel times when it has none and an engine is
/// configured; says where its times come from. `speed_mps` (the model's) times the
/// great-circle fallbacks, as the core times a route without a matrix.
pub async fn source_times(
    engine: Option<&Arc<OsrmSource>>,
    instance: &mut RouteInstance,
    speed_mps: f64,
    warnings: &mut Vec<String>,
) -> Result<TravelTimeSource, ApiError> {
    if instance.travel().is_some() {
        return Ok(TravelTimeSource::Request);
    }
    let Some(engine) = engine else {
        return Ok(TravelTimeSource::GreatCircle);
    };
    let speed_mps = fallback_speed(speed_mps);
    match engine_times(engine, instance, speed_mps, warnings).await? {
        Ok(matrix) => {
            instance
                .set_travel(matrix)
                .map_err(|e| ApiError::Internal(format!("engine matrix: {e}")))?;
            Ok(TravelTimeSource::Osrm)
        }
        Err(err) => match engine.config().fallback {
            EngineFallback::GreatCircle => {
                warnings.push(format!(
                    "the road-routing engine (OSRM) gave no travel times ({err}): planned with great-circle times at {speed_mps} m/s instead"
                ));
                Ok(TravelTimeSource::GreatCircle)
            }
            EngineFallback::Error => Err(unavailable(engine, &err)),
        },
    }
}

/// As the core does for a route without a matrix (`learn::instance::TravelTimes`): a
/// speed that cannot time anything is the default one.
pub fn fallback_speed(speed_mps: f64) -> f64 {
    if speed_mps > 0.0 {
        speed_mps
    } else {
        DEFAULT_SPEED_MPS
    }
}

/// The engine's matrix over `instance`'s nodes (its own times ignored), with the warnings
/// of its unreachable pairs (timed at `speed_mps`) and far-snapped nodes; or why the engine
/// gave none (`Ok(Err)`: the caller's fallback decides). `Err` is a server fault.
pub async fn engine_times(
    engine: &Arc<OsrmSource>,
    instance: &RouteInstance,
    speed_mps: f64,
    warnings: &mut Vec<String>,
) -> Result<Result<TravelMatrix, SourceError>, ApiError> {
    let points: Vec<_> = instance.nodes().iter().map(|s| s.location()).collect();
    match engine.matrix(&points).await {
        Ok(road) => road_matrix(
            instance,
            &road,
            speed_mps,
            engine.config().snap_warn_m,
            warnings,
        )
        .map(Ok),
        Err(err) => Ok(Err(err)),
    }
}

/// The 503 of `--engine-fallback error`: `Retry-After` the breaker's pause (1 to 60 s).
pub fn unavailable(engine: &OsrmSource, err: &SourceError) -> ApiError {
    ApiError::EngineUnavailable {
        detail: format!("the road-routing engine (OSRM) gave no travel times: {err}"),
        retry_after_s: u32::try_from(err.retry_after(engine.config()).as_secs())
            .unwrap_or(60)
            .clamp(1, 60),
    }
}

/// The road path through `points` (the planned order, back to the station) for an answer
/// that asked for one (`options.geometry`), or none with a warning saying why. Never an
/// error, whatever `--engine-fallback` says: the route is answered without its path.
pub async fn source_geometry(
    engine: Option<&Arc<OsrmSource>>,
    points: &[LatLng],
    warnings: &mut Vec<String>,
) -> Option<Vec<Position>> {
    let Some(engine) = engine else {
        warnings.push(
            "no geometry: this server has no road-routing engine (serve --osrm-url), so it has no road path to draw; the route is planned without one".into(),
        );
        return None;
    };
    match engine.route_geometry(points).await {
        Ok(path) => Some(path.line),
        Err(err) => {
            warnings.push(format!(
                "no geometry: the road-routing engine (OSRM) gave no road path for the planned order ({err})"
            ));
            None
        }
    }
}

/// The engine's matrix over the route's nodes. A pair the engine has no route for (`null`)
/// gets the great-circle time at `speed_mps`, never 0: a large penalty instead would not
/// keep the tour off the pair (every stop must be visited) but would inflate the mean
/// travel time stage 2 divides by, and so distort every other arc. The warning names the
/// pairs and says so, as it names the stops snapped farther than `snap_warn_m` from
/// their coordinates.
fn road_matrix(
    instance: &RouteInstance,
    road: &RoadMatrix,
    speed_mps: f64,
    snap_warn_m: f64,
    warnings: &mut Vec<String>,
) -> Result<TravelMatrix, ApiError> {
    let nodes = instance.nodes();
    let n = nodes.len();
    let mut unreachable = Vec::new();
    let mut seconds = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            seconds.push(match road.get(i, j) {
                _ if i == j => 0.0,
                Some(s) => s,
                None => {
                    unreachable.push((i, j));
                    haversine_m(nodes[i].location(), nodes[j].location()) / speed_mps
                }
            });
        }
    }
    if !unreachable.is_empty() {
        let named: Vec<String> = unreachable
            .iter()
            .take(NAMED)
            .map(|&(i, j)| format!("{} -> {}", nodes[i].id(), nodes[j].id()))
            .collect();
        warnings.push(format!(
            "no road route for {} node pairs (OSRM answered null), planned with great-circle times at {speed_mps} m/s instead: {}{}",
            unreachable.len(),
            named.join(", "),
            more(unreachable.len())
        ));
    }
    let far: Vec<usize> = (0..n).filter(|&i| road.snap_m[i] > snap_warn_m).collect();
    if !far.is_empty() {
        let named: Vec<String> = far
            .iter()
            .take(NAMED)
            .map(|&i| format!("{} ({:.0} m)", nodes[i].id(), road.snap_m[i]))
            .collect();
        warnings.push(format!(
            "{} nodes lie more than {snap_warn_m} m from the nearest road, and their travel times start where OSRM put them on it: {}{}",
            far.len(),
            named.join(", "),
            more(far.len())
        ));
    }
    TravelMatrix::from_flat(n, seconds)
        .map_err(|e| ApiError::Internal(format!("engine matrix: {e}")))
}

fn more(count: usize) -> String {
    if count > NAMED {
        format!(" and {} more", count - NAMED)
    } else {
        String::new()
    }
}
