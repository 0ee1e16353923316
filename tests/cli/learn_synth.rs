//! End to end on synthetic data: the drivers' hidden zone order is learnable, so `sop`
//! (trained on the chronological training part) beats `distance` by a wide margin on the
//! held-out part, at both stages (measured at seed 11: zone score 0.039 vs 0.200, stop
//! score 0.039 vs 0.093; seeds 12 and 13 give similar ratios).
//!
//! The territory is sized to the data, as `SynthConfig`'s docs ask: 48 zones and about 11
//! zones per route, so the 32 training routes of a station see each preferred zone
//! transition about 7 times.

use routelore::data::synth::{Synth, SynthConfig, TerritoryShape};
use routelore::learn::protocol::{stop_method, zone_method};
use routelore::learn::{
    split_routes, train_model, HeldOutRoute, ModelParams, NoProgress, RouteOptions, Router,
    SolveBudget, SplitSpec, TrainOptions, ZoneMethod,
};
use routelore::tsp::DefaultSolver;

#[test]
fn sop_recovers_the_latent_zone_order_better_than_distance() {
    let config = SynthConfig {
        stations: 3,
        routes_per_station: 40,
        min_stops: 60,
        max_stops: 100,
        mean_stops: 80.0,
        sd_stops: 8.0,
        seed: 11,
        shape: TerritoryShape {
            regions: (1, 1),
            clusters: (2, 2),
            zone_columns: 4,
        },
        ..SynthConfig::default()
    };
    let routes = Synth::new(config).unwrap().historical_routes().unwrap();
    let split = split_routes(
        routes,
        &SplitSpec::Chronological {
            train_fraction: 0.8,
        },
    );
    assert_eq!((split.train.len(), split.test.len()), (96, 24));
    let budget = SolveBudget {
        iterations: Some(40),
        millis: None,
    };
    // The default learning rates: the test checks the method as shipped.
    let options = TrainOptions {
        budget,
        ..TrainOptions::default()
    };
    let solver = DefaultSolver::default();
    let model = train_model(
        &split.train,
        ModelParams::default(),
        &options,
        &solver,
        &NoProgress,
        None,
    )
    .unwrap();
    let router = Router::new(&model, &solver);
    let held: Vec<HeldOutRoute> = split.test.iter().filter_map(HeldOutRoute::new).collect();
    assert_eq!(held.len(), 24);
    let mean =
        |f: &dyn Fn(&HeldOutRoute) -> f64| held.iter().map(f).sum::<f64>() / held.len() as f64;
    let zone = |method: &str| {
        mean(&|h: &HeldOutRoute| {
            let options = RouteOptions {
                zones: zone_method(method).unwrap(),
                budget,
                ..RouteOptions::default()
            };
            let (order, _) = router
                .zone_order(h.route.instance(), &options, None)
                .unwrap();
            h.zone_score(&order)
        })
    };
    let stop = |zones: ZoneMethod| {
        mean(&|h: &HeldOutRoute| {
            let options = RouteOptions {
                zones: zones.clone(),
                stops: stop_method("paper").unwrap(),
                budget,
                ..RouteOptions::default()
            };
            let plan = router.route(h.route.instance(), &options, None).unwrap();
            h.stop_score(&plan.order)
        })
    };
    let (sop, distance) = (zone("sop"), zone("distance"));
    assert!(
        sop < 0.6 * distance,
        "zone score sop {sop} vs distance {distance}"
    );
    let (sop, distance) = (stop(ZoneMethod::Sop), stop(ZoneMethod::Distance));
    assert!(
        sop < 0.6 * distance,
        "stop score sop {sop} vs distance {distance}"
    );
}
