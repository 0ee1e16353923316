//! End to end on synthetic data: the drivers' hidden zone order is learnable, so `sop`
//! (trained on the chronological training part) beats `distance` by a wide margin on the
//! held-out part, at both stages.

use routelore::data::synth::{Synth, SynthConfig};
use routelore::learn::protocol::{stop_method, zone_method};
use routelore::learn::{
    split_routes, train, HeldOutRoute, ModelParams, NoProgress, RouteOptions, Router, SolveBudget,
    SplitSpec, TrainOptions, ZoneMethod,
};
use routelore::tsp::DefaultSolver;

#[test]
fn sop_recovers_the_latent_zone_order_better_than_distance() {
    let config = SynthConfig {
        stations: 3,
        routes_per_station: 40,
        min_stops: 20,
        max_stops: 45,
        mean_stops: 30.0,
        sd_stops: 6.0,
        seed: 11,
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
    let options = TrainOptions {
        budget,
        stage1_rate: 0.01,
        ..TrainOptions::default()
    };
    let solver = DefaultSolver::default();
    let model = train(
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
                .zone_order(&h.route.instance, &options, None)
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
                seed: 0,
            };
            let plan = router.route(&h.route.instance, &options, None).unwrap();
            h.stop_score(&plan.order)
        })
    };
    let (sop, distance) = (zone("sop"), zone("distance"));
    assert!(
        sop < 0.9 * distance,
        "zone score sop {sop} vs distance {distance}"
    );
    let (sop, distance) = (stop(ZoneMethod::Sop), stop(ZoneMethod::Distance));
    assert!(
        sop < distance,
        "stop score sop {sop} vs distance {distance}"
    );
}
