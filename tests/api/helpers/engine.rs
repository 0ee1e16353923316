//! `TestEngine`, a double of the learning core whose training, scoring and routing the
//! tests can hold and release.

use routelore::domain::HistoricalRoute;
use routelore::domain::RouteInstance;
use routelore::learn::{
    ModelParams, Phase, Progress, RouteOptions, StationModel, StationProgress, StationResult,
    TrainOptions, TrainingSummary,
};
use routelore::service::engine::{EngineError, Model, RouteEngine, RouteOutcome, Transitions};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A test double of the learning core (the service's machinery is what these tests
/// exercise): training reports progress until released or cancelled; scoring reports
/// its routes, optionally waiting until released; routing visits the stops in request
/// order, optionally waiting until released.
#[derive(Debug, Default)]
pub struct TestEngine {
    /// While false, `train_station` keeps running (reporting progress) until cancelled.
    pub release_training: AtomicBool,
    /// While true, `route` waits until it turns false (or its cancel flag is set).
    pub hold_routes: AtomicBool,
    /// Calls of `route` so far (tests wait for a solve to be running).
    pub routes_started: AtomicUsize,
    /// While true, `score` waits (having reported none of its routes scored).
    pub hold_scoring: AtomicBool,
    pub score: f64,
}

impl TestEngine {
    pub fn released() -> TestEngine {
        TestEngine {
            release_training: AtomicBool::new(true),
            ..TestEngine::default()
        }
    }
}

impl RouteEngine for TestEngine {
    fn route(
        &self,
        _: &Model,
        instance: &RouteInstance,
        options: &RouteOptions,
        cancel: &Arc<AtomicBool>,
    ) -> Result<RouteOutcome, EngineError> {
        self.routes_started.fetch_add(1, Ordering::SeqCst);
        let deadline = Instant::now() + Duration::from_secs(10);
        while self.hold_routes.load(Ordering::SeqCst) && Instant::now() < deadline {
            if cancel.load(Ordering::SeqCst) {
                return Err(EngineError::Cancelled);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = options;
        let sequence: Vec<usize> = (0..instance.len()).collect();
        let travel = routelore::learn::TravelTimes::new(instance, 8.0);
        let timing = routelore::learn::RouteTiming::new(instance, &travel)
            .map_err(|e| EngineError::BadInput(e.to_string()))?;
        Ok(RouteOutcome {
            schedule: timing.windows.schedule(&sequence),
            sequence,
            zone_sequence: vec![],
            total_travel_time_s: 0.0,
            transitions: Transitions::default(),
            warnings: vec!["test engine: stops in request order".into()],
        })
    }

    fn train_station(
        &self,
        routes: &[&HistoricalRoute],
        params: &ModelParams,
        _: &TrainOptions,
        progress: &dyn Progress,
        cancel: &Arc<AtomicBool>,
    ) -> Result<StationResult, EngineError> {
        let deadline = Instant::now() + Duration::from_secs(20);
        let code = routes[0].instance().station().code().to_owned();
        let mut done = 0;
        while !self.release_training.load(Ordering::SeqCst) || done == 0 {
            if cancel.load(Ordering::SeqCst) {
                return Err(EngineError::Cancelled);
            }
            assert!(Instant::now() < deadline, "test engine was never released");
            done = (done + 1).min(routes.len());
            progress.report(&StationProgress {
                station: &code,
                phase: Phase::Stage1,
                epoch: 0,
                done,
                total: routes.len(),
                mistakes: 0,
            });
            std::thread::sleep(Duration::from_millis(5));
        }
        // Counts only: the service's machinery, not learning, is under test.
        Ok(StationResult {
            code,
            model: StationModel::from_routes(routes, &params.zone_model.labels),
            summary: TrainingSummary::of(routes),
        })
    }

    fn score(
        &self,
        _: &Model,
        routes: &[&HistoricalRoute],
        progress: &dyn Fn(u64, u64),
    ) -> Result<f64, EngineError> {
        let total = routes.len() as u64;
        progress(0, total);
        wait_while(&self.hold_scoring);
        for done in 1..=total {
            progress(done, total);
        }
        Ok(self.score)
    }
}

/// Waits while `flag` is set, 10 s at most.
fn wait_while(flag: &AtomicBool) {
    let deadline = Instant::now() + Duration::from_secs(10);
    while flag.load(Ordering::SeqCst) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
}
