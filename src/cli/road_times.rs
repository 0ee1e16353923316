//! `routelore route --osrm-url`: the engine's travel times for the routes that came without
//! a matrix, before they are routed.
//!
//! The client is the service's own (src/service/travel, async over hyper), run on a
//! current-thread tokio runtime: no second HTTP stack in the tree, no thread pool beside
//! rayon's, and each route's blocks still go out concurrently (up to
//! `--osrm-concurrency`) while the routes are fetched one after another.

use super::osrm_args::OsrmArgs;
use routelore::domain::RouteInstance;
use routelore::service::travel::{source_times, OsrmSource, TravelTimeSource};
use std::error::Error;
use std::sync::Arc;

/// Fills in the engine's times where `instances` have none (every instance when no
/// `--osrm-url` is given is left as it is); prints the warnings and a count per source.
pub fn fill(
    args: &OsrmArgs,
    instances: &mut [RouteInstance],
    speed_mps: f64,
) -> Result<(), Box<dyn Error>> {
    let Some(config) = args.config() else {
        return Ok(());
    };
    if let Some(problem) = config.problem() {
        return Err(problem.into());
    }
    let source = Arc::new(OsrmSource::new(config));
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let mut counts = [0usize; 3];
    runtime.block_on(async {
        for instance in instances.iter_mut() {
            let mut warnings = Vec::new();
            let used = source_times(Some(&source), instance, speed_mps, &mut warnings)
                .await
                .map_err(|e| format!("route {}: {e}", instance.route_id()))?;
            for warning in warnings {
                eprintln!("warning: route {}: {warning}", instance.route_id());
            }
            counts[used as usize] += 1;
        }
        Ok::<(), Box<dyn Error>>(())
    })?;
    eprintln!(
        "travel times: {} from the request, {} from OSRM, {} great-circle",
        counts[TravelTimeSource::Request as usize],
        counts[TravelTimeSource::Osrm as usize],
        counts[TravelTimeSource::GreatCircle as usize]
    );
    Ok(())
}
