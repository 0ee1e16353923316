//! Training on small hand-made histories (a brute-force oracle) and real sample routes.

use super::*;
use crate::learn::features::zone_features;
use crate::learn::options::{Stage1Setting, Stage2Setting, Validation};
use crate::learn::progress::{NoProgress, Phase, Progress, StationProgress};
use crate::learn::solve::{solve_timed_tour, SolveBudget};
use crate::learn::stage1::EXTRA_FEATURES;
use crate::learn::testutil::{history, BruteForce};
use crate::learn::zone_model::{ZoneModel, ZoneModelParams};
use crate::learn::WindowMode;
use std::cell::RefCell;
use std::sync::atomic::AtomicBool;

/// The options' own setting, no validation: what these tests look at is the perceptron's
/// run with it (validation, which would choose another, has its own tests below).
fn options() -> TrainOptions {
    TrainOptions {
        validation: None,
        stage1_epochs: 2,
        stage2_epochs: 2,
        stage1_rate: 0.05,
        stage2_rate: 0.05,
        ..TrainOptions::default()
    }
}

#[test]
fn training_is_deterministic_and_reports_every_call() {
    let routes = history();
    let calls = RefCell::new(Vec::new());
    let record = |p: &StationProgress<'_>| calls.borrow_mut().push((p.phase, p.done, p.total));
    let a = train_model(
        &routes,
        ModelParams::default(),
        &options(),
        &BruteForce,
        &record,
        None,
    )
    .unwrap();
    let b = train_model(
        &routes,
        ModelParams::default(),
        &options(),
        &BruteForce,
        &NoProgress,
        None,
    )
    .unwrap();
    assert_eq!(a, b);
    let calls = calls.into_inner();
    assert_eq!(calls.len(), 4 * 5);
    assert_eq!(calls.last(), Some(&(Phase::Stage2, 20, 20)));
    assert_eq!(a.train_options(), Some(&options()));
    let w = a.stations()["DTS1"].weights;
    assert!(w.stage1.iter().all(|&v| v >= 0.0));
    assert_eq!(w.stage2[0], options().initial.stage2[0]);
    // The fallback mixes the stations' stage-1 directions (unit L1 norm).
    assert_eq!(a.fallback().stage2, w.stage2);
    let norm: f64 = w.stage1_all().iter().sum();
    for (f, v) in a.fallback().stage1_all().iter().zip(w.stage1_all()) {
        assert!((f - v / norm).abs() < 1e-12);
    }
}

#[test]
fn the_perceptron_moves_towards_the_markov_weight_when_distance_misleads() {
    // The drivers' zone order crosses itself: distance alone mispredicts it, the
    // transition counts (leave-one-out: three other identical routes) predict it.
    let routes = history();
    let opts = TrainOptions {
        stage1_epochs: 3,
        ..distance_start()
    };
    let m = train_model(
        &routes,
        ModelParams::default(),
        &opts,
        &BruteForce,
        &NoProgress,
        None,
    )
    .unwrap();
    let w = m.stations()["DTS1"].weights.stage1;
    assert!(w[1] > 0.0, "{w:?}");
    // With the learned weights, stage 1 reproduces the driven zone order.
    let ex_zones = crate::domain::RouteZones::of(routes[1].instance());
    let station = &m.stations()["DTS1"];
    let params = station.zone_params(&m.params().zone_model);
    let f = zone_features(
        &params,
        m.params().references(),
        routes[1].instance(),
        &ex_zones,
        Some(station),
        None,
    );
    let tour = solve_timed_tour(
        &BruteForce,
        &f.costs(w).unwrap(),
        None,
        &SolveBudget::default(),
        None,
        0,
        None,
    )
    .unwrap();
    assert_eq!(tour, ex_zones.sequence(routes[1].driven()));
}

fn with_travel_times(mut route: HistoricalRoute) -> HistoricalRoute {
    let nodes = route.instance().nodes();
    let n = nodes.len();
    let data = (0..n * n)
        .map(|k| {
            crate::domain::haversine_m(nodes[k / n].location(), nodes[k % n].location()) / 10.0
        })
        .collect();
    let travel = crate::domain::TravelMatrix::from_flat(n, data).unwrap();
    route.set_travel(travel).unwrap();
    route
}

fn distance_start() -> TrainOptions {
    TrainOptions {
        validation: None,
        initial: Weights {
            stage1: [1.0, 0.0],
            ..Weights::default()
        },
        stage1_epochs: 2,
        stage2_epochs: 0,
        stage1_rate: 0.5,
        shuffle: false,
        ..TrainOptions::default()
    }
}

#[test]
fn extra_stage1_features_are_learned_only_when_enabled_and_stay_non_negative() {
    let routes = history();
    let fit = |features| {
        let opts = TrainOptions {
            stage1_features: features,
            ..distance_start()
        };
        train_model(
            &routes,
            ModelParams::default(),
            &opts,
            &BruteForce,
            &NoProgress,
            None,
        )
        .unwrap()
        .stations()["DTS1"]
            .weights
    };
    assert_eq!(
        fit([false; EXTRA_FEATURES]).stage1_extra,
        [0.0; EXTRA_FEATURES]
    );
    let w = fit([true; EXTRA_FEATURES]);
    assert!(w.stage1_extra.iter().all(|&v| v >= 0.0), "{w:?}");
    // The drivers alternate parents: the parent-level p learns that.
    assert!(w.stage1_extra[0] > 0.0, "{w:?}");
}

#[test]
fn validation_chooses_the_rate_that_predicts_the_later_routes() {
    let routes: Vec<HistoricalRoute> = history().into_iter().map(with_travel_times).collect();
    let opts = |all_counts| TrainOptions {
        validation: Some(Validation {
            fraction: 0.25,
            all_counts,
            rates: vec![0.0, 0.5],
            epochs: vec![2],
            averaged: vec![false],
            alphas: Vec::new(),
            ..Validation::default()
        }),
        ..distance_start()
    };
    for all_counts in [false, true] {
        let m = train_model(
            &routes,
            ModelParams::default(),
            &opts(all_counts),
            &BruteForce,
            &NoProgress,
            None,
        )
        .unwrap();
        let chosen = m.stations()["DTS1"].stage1_setting;
        let expected = Stage1Setting {
            rate: 0.5,
            epochs: 2,
            averaged: false,
            alpha: None,
        };
        assert_eq!(chosen, Some(expected), "all_counts {all_counts}");
        assert!(m.stations()["DTS1"].weights.stage1[1] > 0.0);
    }
    let opts = opts(false);
    // Without travel times stage 1 still validates (the zone score on great-circle
    // estimates) and chooses as it did with them; stage 2, which needs real travel times
    // for a stop score, keeps the grid's first start untrained.
    let train = |opts: &TrainOptions| {
        train_model(
            &history(),
            ModelParams::default(),
            opts,
            &BruteForce,
            &NoProgress,
            None,
        )
        .unwrap()
    };
    let m = train(&opts);
    let station = &m.stations()["DTS1"];
    assert_eq!(station.stage1_setting.map(|s| s.rate), Some(0.5));
    let grid = opts.validation.as_ref().unwrap();
    let kept = Stage2Setting {
        start: grid.stage2_starts[0],
        rate: 0.0,
    };
    assert_eq!(station.stage2_setting, Some(kept));
    assert_eq!(station.weights.stage2, grid.stage2_starts[0]);
    // A grid whose every stage-2 setting trains: the options' own, as before.
    let mut training_only = TrainOptions {
        stage2_epochs: 1,
        ..opts.clone()
    };
    if let Some(v) = training_only.validation.as_mut() {
        v.stage2_rates = vec![1e-3];
    }
    assert_eq!(
        train(&training_only).stations()["DTS1"].stage2_setting,
        None
    );
}

#[test]
fn validation_chooses_the_pseudo_count_and_routing_uses_it() {
    // The history's zone order is in the counts, distance misleads. With the weights
    // held at (1, 1) (rate 0: the perceptron cannot rescale them), a huge alpha flattens
    // p until distance wins, so validation must keep the small one, whichever order
    // the grid lists them in.
    let routes: Vec<HistoricalRoute> = history().into_iter().map(with_travel_times).collect();
    for alphas in [vec![0.1, 1e4], vec![1e4, 0.1]] {
        let opts = TrainOptions {
            initial: Weights {
                stage1: [1.0, 1.0],
                ..Weights::default()
            },
            validation: Some(Validation {
                fraction: 0.25,
                rates: vec![0.0],
                epochs: vec![2],
                averaged: vec![false],
                alphas,
                ..Validation::default()
            }),
            // The paper's features and formula only: no parent-level estimate to fall
            // back on, so nothing but the pseudo-count decides how flat p is.
            stage1_features: [false; EXTRA_FEATURES],
            ..distance_start()
        };
        let mut params = ModelParams::default();
        params.zone_model.backoff = crate::learn::Backoff::None;
        let m = train_model(&routes, params, &opts, &BruteForce, &NoProgress, None).unwrap();
        let station = &m.stations()["DTS1"];
        assert_eq!(station.stage1_setting.and_then(|s| s.alpha), Some(0.1));
        assert_eq!(station.zone_params(&m.params().zone_model).alpha, 0.1);
    }
    // The chosen alpha replaces the model parameters' when the station routes.
    let mut station = StationModel {
        zone_model: ZoneModel::new(),
        weights: Weights::default(),
        routes: 0,
        stage1_setting: None,
        stage2_setting: None,
        references: Vec::new(),
        lateness_weight: None,
        zone_window_method: None,
    };
    let base = ZoneModelParams::default();
    assert_eq!(station.zone_params(&base), base);
    station.stage1_setting = Some(Stage1Setting {
        rate: 0.1,
        epochs: 1,
        averaged: true,
        alpha: Some(10.0),
    });
    assert_eq!(station.zone_params(&base).alpha, 10.0);
    let bad = TrainOptions {
        validation: Some(Validation {
            alphas: vec![-1.0],
            ..Validation::default()
        }),
        ..TrainOptions::default()
    };
    assert!(bad
        .check()
        .unwrap_err()
        .to_string()
        .contains("validation.alphas"));
}

#[test]
fn validation_chooses_stage_two_and_progress_never_passes_its_total() {
    let routes: Vec<HistoricalRoute> = history().into_iter().map(with_travel_times).collect();
    let reports = RefCell::new(Vec::new());
    let record = |p: &StationProgress<'_>| reports.borrow_mut().push((p.phase, p.done, p.total));
    let opts = TrainOptions {
        validation: Some(Validation {
            fraction: 0.25,
            ..Validation::default()
        }),
        ..options()
    };
    let m = train_model(
        &routes,
        ModelParams::default(),
        &opts,
        &BruteForce,
        &record,
        None,
    )
    .unwrap();
    let station = &m.stations()["DTS1"];
    let chosen = station
        .stage2_setting
        .expect("validation chose a stage-2 setting");
    if chosen.rate == 0.0 {
        assert_eq!(station.weights.stage2, chosen.start);
    }
    let reports = reports.into_inner();
    assert!(reports.iter().any(|r| r.0 == Phase::Validation));
    for (k, &(_, done, total)) in reports.iter().enumerate() {
        assert_eq!(done, k + 1);
        assert!(done <= total, "report {k}: {done} of {total}");
    }
    let &(_, done, total) = reports.last().unwrap();
    assert_eq!(done, total);
}

#[test]
fn cancellation_stops_training() {
    let flag = Arc::new(AtomicBool::new(true));
    let err = train_model(
        &history(),
        ModelParams::default(),
        &options(),
        &BruteForce,
        &NoProgress,
        Some(&flag),
    )
    .unwrap_err();
    assert!(matches!(err, LearnError::Cancelled));
    let huge = TrainOptions {
        stage1_epochs: usize::MAX,
        ..options()
    };
    assert!(matches!(
        huge.check(),
        Err(LearnError::InvalidOption {
            field: "stage1_epochs",
            ..
        })
    ));
    let grid = TrainOptions {
        validation: Some(Validation {
            rates: vec![1e-3; 1000],
            ..Validation::default()
        }),
        ..options()
    };
    assert!(matches!(
        grid.check(),
        Err(LearnError::InvalidOption {
            field: "validation.rates",
            ..
        })
    ));
    assert!(TrainOptions::default().check().is_ok());
    let bad = TrainOptions {
        stage1_rate: f64::NAN,
        ..options()
    };
    assert!(matches!(
        train_model(
            &history(),
            ModelParams::default(),
            &bad,
            &BruteForce,
            &NoProgress,
            None
        ),
        Err(LearnError::InvalidOption {
            field: "stage1_rate",
            ..
        })
    ));
    assert!(matches!(
        train_model(
            &[],
            ModelParams::default(),
            &options(),
            &BruteForce,
            &NoProgress,
            None
        ),
        Err(LearnError::NoRoutes)
    ));
}

#[test]
fn trains_and_routes_real_sample_routes_with_the_default_solver() {
    use crate::data::dataset::{load_dataset, LoadOptions};
    use crate::learn::{RouteOptions, Router};
    let dir = crate::testdata::shared("data/lmrrc/sample");
    let data = load_dataset(&dir, &LoadOptions::all()).unwrap();
    let (test, train_set) = data.routes.split_first().unwrap();
    let solver = crate::tsp::DefaultSolver::default();
    let opts = TrainOptions {
        budget: SolveBudget {
            iterations: Some(50),
            millis: None,
        },
        stage1_rate: 0.01,
        stage2_rate: 0.01,
        ..TrainOptions::default()
    };
    let train_once = || {
        train_model(
            train_set,
            ModelParams::default(),
            &opts,
            &solver,
            &NoProgress,
            None,
        )
        .unwrap()
    };
    let model = train_once();
    assert_eq!(model, train_once());
    let options = RouteOptions {
        budget: opts.budget,
        ..RouteOptions::default()
    };
    let plan = Router::new(&model, &solver)
        .route(test.instance(), &options, None)
        .unwrap();
    crate::domain::check_order(test.instance(), &plan.order).unwrap();
    assert!(plan.travel_time_s > 0.0);
    assert_eq!(plan.zone_order.len(), plan.zone_sequence.len());
}

/// Two small synthetic stations (the generator draws from the pinned RNG too).
fn two_stations() -> Vec<HistoricalRoute> {
    use crate::data::synth::{Synth, SynthConfig};
    let config = SynthConfig {
        stations: 2,
        routes_per_station: 8,
        min_stops: 10,
        max_stops: 16,
        mean_stops: 12.0,
        sd_stops: 2.0,
        seed: 9,
        ..SynthConfig::default()
    };
    Synth::new(config).unwrap().historical_routes().unwrap()
}

fn small_options() -> TrainOptions {
    TrainOptions {
        stage1_epochs: 2,
        stage2_epochs: 1,
        stage1_rate: 0.05,
        stage2_rate: 0.05,
        budget: SolveBudget {
            iterations: Some(20),
            millis: None,
        },
        seed: 3,
        validation: Some(Validation {
            rates: vec![0.01, 0.1],
            epochs: vec![2],
            alphas: vec![0.1, 1.0],
            stage2_rates: vec![0.0, 0.01],
            ..Validation::default()
        }),
        ..TrainOptions::default()
    }
}

#[test]
fn golden_weights_pin_the_generator_the_seeds_and_the_loops() {
    // A change of the RNG, of how a station's seed is derived, of the shuffle or of the
    // solver's random choices changes these numbers: that is a change of every model.
    let routes = two_stations();
    let solver = crate::tsp::DefaultSolver::default();
    let model = train_model(
        &routes,
        ModelParams::default(),
        &small_options(),
        &solver,
        &NoProgress,
        None,
    )
    .unwrap();
    let got: Vec<(String, Weights)> = model
        .stations()
        .iter()
        .map(|(code, s)| (code.clone(), s.weights))
        .collect();
    let golden = golden();
    assert_eq!(got, golden, "{got:#?}");
}

#[test]
fn a_station_trained_alone_in_any_order_equals_the_same_station_among_others() {
    let routes = two_stations();
    let solver = crate::tsp::DefaultSolver::default();
    let options = small_options();
    let params = ModelParams::default();
    let both = train_model(&routes, params, &options, &solver, &NoProgress, None).unwrap();
    let by_station = routes_by_station(&routes);
    let mut results = Vec::new();
    // Trained in reverse order, each on its own: the assembled model is the same.
    for station_routes in by_station.values().rev() {
        let result = train_station(
            station_routes,
            &params,
            &options,
            &solver,
            &NoProgress,
            None,
        )
        .unwrap();
        let alone: Vec<HistoricalRoute> = station_routes.iter().map(|&r| r.clone()).collect();
        let only = train_model(&alone, params, &options, &solver, &NoProgress, None).unwrap();
        let bytes = |s: &StationModel| serde_json::to_string(s).unwrap();
        assert_eq!(bytes(&only.stations()[&result.code]), bytes(&result.model));
        assert_eq!(bytes(&both.stations()[&result.code]), bytes(&result.model));
        results.push(result);
    }
    assert_eq!(assemble_model(results, params, &options), both);
    // A route of another station is refused, not trained into this one.
    let mixed: Vec<&HistoricalRoute> = routes.iter().collect();
    assert!(matches!(
        train_station(&mixed, &params, &options, &solver, &NoProgress, None),
        Err(LearnError::OtherStation { .. })
    ));
}

/// The weights [`golden_weights_pin_the_generator_the_seeds_and_the_loops`] trains
/// (printed by the test when they differ; Rust prints the shortest exact representation).
fn golden() -> Vec<(String, Weights)> {
    let paper = crate::learn::stage2::PAPER_PENALTIES;
    vec![
        (
            "DSY1".to_owned(),
            Weights {
                stage1: [0.0012228580602018507, 0.0],
                stage2: paper,
                stage1_extra: [0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            },
        ),
        (
            "DSY2".to_owned(),
            Weights {
                stage1: [0.0018769728059572018, 0.0],
                stage2: paper,
                stage1_extra: [0.0; EXTRA_FEATURES],
            },
        ),
    ]
}

#[test]
fn pooled_weights_are_deterministic_for_a_seed_and_independent_of_station_order() {
    let routes = two_stations();
    let solver = crate::tsp::DefaultSolver::default();
    let options = small_options();
    let params = ModelParams::default();
    let by_station = routes_by_station(&routes);
    let train = |order: &mut dyn Iterator<Item = &Vec<&HistoricalRoute>>| {
        let results: Vec<StationResult> = order
            .map(|r| train_station(r, &params, &options, &solver, &NoProgress, None).unwrap())
            .collect();
        assemble_model(results, params, &options)
    };
    let forward = train(&mut by_station.values());
    let backward = train(&mut by_station.values().rev());
    let again = train(&mut by_station.values());
    let json = |m: &Model| serde_json::to_string(&m.fallback()).unwrap();
    assert_eq!(json(&forward), json(&backward));
    assert_eq!(json(&forward), json(&again));
    // A new station borrows them: its own counts and references, the pooled weights.
    let newcomer: Vec<&HistoricalRoute> = by_station.values().next().unwrap().clone();
    let pooled = forward.pooled_station(&newcomer);
    assert_eq!(pooled.weights, *forward.fallback());
    assert_eq!(pooled.references.len(), newcomer.len());
    assert_eq!(pooled, backward.pooled_station(&newcomer));
}

/// The model of `routes` with default parameters, no progress reports.
fn quietly_trained(
    routes: &[HistoricalRoute],
    opts: &TrainOptions,
    solver: &dyn TspSolver,
) -> Model {
    train_model(
        routes,
        ModelParams::default(),
        opts,
        solver,
        &NoProgress,
        None,
    )
    .unwrap()
}

/// A solver that records, per call, the size of the instance and whether it carried
/// windows, and solves with the default solver.
struct Recording {
    calls: std::sync::Mutex<Vec<(usize, bool)>>,
    inner: crate::tsp::DefaultSolver,
}

impl crate::tsp::TspSolver for Recording {
    fn solve(
        &self,
        request: &crate::tsp::SolveRequest<'_>,
    ) -> Result<crate::tsp::Solution, crate::tsp::TspError> {
        let windowed = request.windows.is_some_and(|w| w.constrains());
        if let Ok(mut calls) = self.calls.lock() {
            calls.push((request.costs.n(), windowed));
        }
        self.inner.solve(request)
    }
}

#[test]
fn predicted_tours_keep_the_windows_of_the_routes_that_have_them() {
    use crate::data::dataset::{load_dataset, LoadOptions};
    let dir = crate::testdata::shared("data/lmrrc/sample");
    let routes = load_dataset(&dir, &LoadOptions::all()).unwrap().routes;
    let windowed_routes = routes
        .iter()
        .filter(|r| {
            r.instance().departure_unix().is_some()
                && r.instance()
                    .stops()
                    .iter()
                    .any(|s| s.time_window().is_some())
        })
        .count();
    assert!(windowed_routes > 0, "the sample has windows");
    let train = |mode: WindowMode| {
        let solver = Recording {
            calls: std::sync::Mutex::new(Vec::new()),
            inner: crate::tsp::DefaultSolver::default(),
        };
        let opts = TrainOptions {
            budget: SolveBudget {
                iterations: Some(30),
                millis: None,
            },
            time_windows: mode,
            ..options()
        };
        let model = quietly_trained(&routes, &opts, &solver);
        (model, solver.calls.into_inner().unwrap())
    };
    let (_, calls) = train(WindowMode::Ignore);
    assert!(calls.iter().all(|&(_, windowed)| !windowed));
    for mode in [WindowMode::Soft, WindowMode::Strict] {
        let (model, calls) = train(mode);
        // Both stages' calls (zone tours and stop tours) carry windows.
        let stops = routes[0].instance().len();
        assert!(calls.iter().any(|&(n, w)| w && n == stops), "{mode:?}");
        assert!(calls.iter().any(|&(n, w)| w && n < stops), "{mode:?}");
        assert_eq!(model, train(mode).0, "deterministic under {mode:?}");
        assert_eq!(model.train_options().map(|o| o.time_windows), Some(mode));
    }
}

#[test]
fn a_history_without_windows_trains_the_same_under_every_window_mode() {
    let routes = history();
    assert!(routes.iter().all(|r| r
        .instance()
        .stops()
        .iter()
        .all(|s| s.time_window().is_none())));
    let solver = crate::tsp::DefaultSolver::default();
    let weights = |mode: WindowMode| {
        let opts = TrainOptions {
            time_windows: mode,
            ..options()
        };
        let model = quietly_trained(&routes, &opts, &solver);
        model
            .stations()
            .iter()
            .map(|(code, s)| (code.clone(), s.weights))
            .collect::<Vec<_>>()
    };
    let ignore = weights(WindowMode::Ignore);
    assert_eq!(weights(WindowMode::Soft), ignore);
    assert_eq!(weights(WindowMode::Strict), ignore);
}

#[test]
fn validation_chooses_a_lateness_weight_from_windowed_history_only() {
    use crate::data::dataset::{load_dataset, LoadOptions};
    let dir = crate::testdata::shared("data/lmrrc/sample");
    let routes = load_dataset(&dir, &LoadOptions::all()).unwrap().routes;
    let solver = crate::tsp::DefaultSolver::default();
    let grid = vec![1.0, 0.1, 0.01];
    let opts = |mode: WindowMode| TrainOptions {
        budget: SolveBudget {
            iterations: Some(30),
            millis: None,
        },
        time_windows: mode,
        validation: Some(Validation {
            epochs: vec![1],
            alphas: vec![],
            stage2_rates: vec![0.0],
            lateness_weights: grid.clone(),
            ..Validation::default()
        }),
        ..options()
    };
    let calls = RefCell::new(Vec::new());
    let record = |p: &StationProgress<'_>| calls.borrow_mut().push((p.done, p.total));
    let train = |mode: WindowMode, progress: &dyn Progress| {
        train_model(
            &routes,
            ModelParams::default(),
            &opts(mode),
            &solver,
            progress,
            None,
        )
        .unwrap()
    };
    let model = train(WindowMode::Soft, &record);
    let weight = model.stations()["DBO1"].lateness_weight;
    assert!(weight.is_some_and(|w| grid.contains(&w)), "{weight:?}");
    // The zone window method is chosen with the weight, and only with it.
    for s in model.stations().values() {
        assert_eq!(s.lateness_weight.is_some(), s.zone_window_method.is_some());
    }
    // Deterministic, and every call was planned (the total covers the weight's calls).
    assert_eq!(train(WindowMode::Soft, &NoProgress), model);
    assert!(calls.borrow().iter().all(|&(done, total)| done <= total));
    assert_eq!(calls.borrow().last().map(|&(d, t)| d == t), Some(true));
    // The weight is chosen on `soft` plans whatever windows training keeps.
    for mode in [WindowMode::Strict, WindowMode::Ignore] {
        let other = train(mode, &NoProgress).stations()["DBO1"].lateness_weight;
        assert!(
            other.is_some_and(|w| grid.contains(&w)),
            "{mode:?}: {other:?}"
        );
    }
    // A history without windows chooses none, and routes at the default.
    let plain = train_model(
        &history(),
        ModelParams::default(),
        &opts(WindowMode::Soft),
        &BruteForce,
        &NoProgress,
        None,
    )
    .unwrap();
    assert!(plain
        .stations()
        .values()
        .all(|s| s.lateness_weight.is_none() && s.zone_window_method.is_none()));
}
