//! Iterated local search for asymmetric (and symmetric) costs.
//!
//! Construction (or warm start, whichever is cheaper) -> local optimum; then repeatedly:
//! a local "double bridge" kick (two adjacent short segments swapped, an orientation
//! preserving 3-opt move, so only a few arcs change), local search from the kicked nodes
//! only (don't-look bits), and acceptance if the new tour is no worse than the current one
//! (ties accepted: ATSP instances have large plateaus) or within a margin of the best, a
//! margin that grows while the search stagnates. The best tour is kept. That loop is
//! [`super::ils_driver`], shared with the search with time windows; this file holds the
//! plain search's state (the local-search engine), its kick and its objective.

use super::construct::{construct, Construction};
use super::ils_driver::{Driver, Kicks, Objective, SearchState};
use super::local_search::{Engine, MoveSet};
use super::{
    check_request, trivial_solution, Budget, Neighbors, Solution, SolveRequest, SolveStats,
    TspError, TspSolver,
};
use rand::Rng as _;
use std::time::Instant;

/// Tuning knobs of [`IteratedLocalSearch`].
#[derive(Debug, Clone, PartialEq)]
pub struct IlsConfig {
    /// Candidate successors / predecessors per node.
    pub neighbors: usize,
    pub moves: MoveSet,
    pub construction: Construction,
    /// Longest segment a kick moves (each of the two swapped segments is 1..=this long).
    pub kick_max_segment: usize,
    /// Every this many kicks, one swaps segments of up to n/2 nodes (escapes deep basins
    /// that local kicks cannot leave); 0 disables.
    pub long_kick_every: u64,
    /// Record-to-record acceptance: a kicked local optimum replaces the current tour if it
    /// costs at most best + this many mean arc costs (0 = accept ties and improvements).
    pub accept_margin: f64,
    /// After this many kicks without a new best, the acceptance margin doubles (and again
    /// after each further such stretch, up to [`super::MAX_MARGIN_DOUBLINGS`] times), letting a
    /// stagnating search cross higher ridges; a new best resets it. 0 disables.
    pub stall_kicks: u64,
    /// Kicks when the budget sets no limit at all (no deadline, iterations or cancel flag).
    pub default_iterations: u64,
}

impl Default for IlsConfig {
    fn default() -> Self {
        IlsConfig {
            neighbors: 8,
            moves: MoveSet::default(),
            construction: Construction::Greedy,
            kick_max_segment: 50,
            accept_margin: 0.3,
            stall_kicks: 2_000,
            long_kick_every: 20,
            default_iterations: DEFAULT_ITERATIONS,
        }
    }
}

impl IlsConfig {
    fn kicks(&self) -> Kicks {
        Kicks {
            max_segment: self.kick_max_segment,
            long_every: self.long_kick_every,
            accept_margin: self.accept_margin,
            stall_kicks: self.stall_kicks,
            default_iterations: self.default_iterations,
            patience: 0,
        }
    }
}

/// Kicks run when a request gives no budget limit: enough to reach ~1% on 200-400 node
/// TSPLIB instances, a few tens of milliseconds.
pub const DEFAULT_ITERATIONS: u64 = 5_000;

/// Iterated local search (see the module docs). Deterministic for a seed and an iteration
/// budget; anytime under a deadline or cancellation.
#[derive(Debug, Clone, Default)]
pub struct IteratedLocalSearch {
    pub config: IlsConfig,
}

impl IteratedLocalSearch {
    pub fn new(config: IlsConfig) -> Self {
        IteratedLocalSearch { config }
    }
}

impl TspSolver for IteratedLocalSearch {
    fn solve(&self, request: &SolveRequest<'_>) -> Result<Solution, TspError> {
        let started = Instant::now();
        let n = check_request(request)?;
        if n <= 3 {
            return Ok(trivial_solution(request.costs, started));
        }
        let costs = request.costs;
        let nb = Neighbors::build(costs, self.config.neighbors);
        let mut start = construct(self.config.construction, costs, &nb);
        if let Some(warm) = request.warm_start {
            if costs.tour_cost(warm) <= costs.tour_cost(&start) {
                start = warm.to_vec();
            }
        }
        let mut engine = Engine::new(costs, &nb, self.config.moves, &start);
        let mut driver = Driver {
            kicks: self.config.kicks(),
            budget: &request.budget,
            rng: crate::rng::seeded(request.seed),
            iterations: 0,
        };
        let stopped_by_budget = search(&mut driver, &mut engine);
        Ok(finish(
            costs,
            engine.tour,
            driver.iterations,
            stopped_by_budget,
            started,
        ))
    }
}

/// Descends from the start tour, then runs the loop; leaves the best tour in the engine.
/// True if stopped by budget.
fn search(driver: &mut Driver<'_>, engine: &mut Engine<'_>) -> bool {
    engine.activate_all();
    if !engine.optimize(driver.budget) {
        return true;
    }
    let objective = Cost {
        eps: 1e-9 * engine.cost.abs().max(1e-9),
    };
    driver.search(engine, &objective)
}

/// The plain search's objective: the cost, with ties (within rounding of the first local
/// optimum's cost) accepted.
struct Cost {
    eps: f64,
}

impl Objective<f64> for Cost {
    #[inline]
    fn improves(&self, cost: &f64, best: &f64) -> bool {
        *cost < *best - self.eps
    }

    #[inline]
    fn no_worse(&self, cost: &f64, current: &f64) -> bool {
        *cost <= *current + self.eps
    }

    #[inline]
    fn within(&self, cost: &f64, best: &f64, margin: f64) -> bool {
        *cost <= *best + margin
    }
}

impl SearchState for Engine<'_> {
    type Score = f64;

    #[inline]
    fn n(&self) -> usize {
        Engine::n(self)
    }

    #[inline]
    fn cost(&self) -> f64 {
        self.cost
    }

    #[inline]
    fn score(&self) -> f64 {
        self.cost
    }

    #[inline]
    fn tour(&self) -> &[usize] {
        &self.tour
    }

    fn activate_all(&mut self) {
        Engine::activate_all(self);
    }

    fn optimize(&mut self, budget: &Budget) -> bool {
        Engine::optimize(self, budget)
    }

    fn restore(&mut self, tour: &[usize], cost: f64) {
        Engine::restore(self, tour, cost);
    }

    /// Swaps two adjacent random segments of 1..=max_segment nodes at a random place.
    fn kick(&mut self, rng: &mut crate::rng::Rng, max_segment: usize) {
        let n = Engine::n(self);
        let max_seg = max_segment.clamp(1, (n - 2) / 2);
        let start = rng.gen_range(0..n);
        let l1 = rng.gen_range(1..=max_seg);
        let l2 = rng.gen_range(1..=max_seg);
        let a = self.at(start);
        let c = self.at(start + l1);
        let e = self.at(start + l1 + l2);
        let (b, d, f) = (self.succ(a), self.succ(c), self.succ(e));
        self.exchange(a, c, e);
        self.cost += engine_delta(self, [a, b, c, d, e, f]);
        for v in [a, b, c, d, e, f] {
            self.activate(v);
        }
    }

    /// The incremental cost drifts by rounding; a new best is priced from the matrix.
    fn resync(&mut self) {
        self.cost = self.exact_cost();
    }
}

/// Cost change of the exchange that turned arcs a->b, c->d, e->f into a->d, e->b, c->f.
fn engine_delta(engine: &Engine<'_>, [a, b, c, d, e, f]: [usize; 6]) -> f64 {
    engine.arc(a, d) + engine.arc(e, b) + engine.arc(c, f)
        - engine.arc(a, b)
        - engine.arc(c, d)
        - engine.arc(e, f)
}

/// Rotates the tour to start at 0 and reports the cost recomputed from the matrix.
fn finish(
    costs: &super::CostMatrix,
    mut tour: Vec<usize>,
    iterations: u64,
    stopped_by_budget: bool,
    started: Instant,
) -> Solution {
    if let Some(zero) = tour.iter().position(|&v| v == 0) {
        tour.rotate_left(zero);
    }
    Solution {
        cost: costs.tour_cost(&tour),
        tour,
        stats: SolveStats {
            iterations,
            elapsed: started.elapsed(),
            stopped_by_budget,
            proven_optimal: false,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tsp::{is_valid_tour, CostMatrix};
    use proptest::prelude::*;
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;

    fn random_matrix(n: usize, seed: u64, symmetric: bool) -> CostMatrix {
        let mut rng = crate::rng::seeded(seed);
        let pts: Vec<(f64, f64)> = (0..n)
            .map(|_| (rng.gen_range(0.0..1000.0), rng.gen_range(0.0..1000.0)))
            .collect();
        CostMatrix::from_fn(n, |i, j| {
            let (a, b) = (pts[i], pts[j]);
            let euclid = ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
            // Asymmetric: one-way streets make some arcs dearer than their reverse.
            if symmetric {
                euclid
            } else {
                euclid + ((i * 7 + j * 13) % 17) as f64 * 10.0
            }
        })
        .unwrap()
    }

    fn ils() -> IteratedLocalSearch {
        IteratedLocalSearch::default()
    }

    fn construction_cost(costs: &CostMatrix) -> f64 {
        let nb = Neighbors::build(costs, IlsConfig::default().neighbors);
        costs.tour_cost(&construct(Construction::Greedy, costs, &nb))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn tours_are_valid_priced_and_no_worse_than_start(
            n in 1usize..60, seed in 0u64..1000, symmetric: bool, warm_seed in 0u64..1000,
        ) {
            let costs = random_matrix(n, seed, symmetric);
            let mut warm: Vec<usize> = (0..n).collect();
            let mut rng = crate::rng::seeded(warm_seed);
            for i in (2..n).rev() {
                warm.swap(i, rng.gen_range(1..=i));
            }
            let request = SolveRequest::new(&costs, Budget::iterations(30), seed).warm(&warm);
            let sol = ils().solve(&request).unwrap();
            prop_assert!(is_valid_tour(&sol.tour, n));
            prop_assert!((sol.cost - costs.tour_cost(&sol.tour)).abs() <= 1e-9 * sol.cost.abs().max(1.0));
            prop_assert!(sol.cost <= costs.tour_cost(&warm) + 1e-9);
            if n > 3 {
                prop_assert!(sol.cost <= construction_cost(&costs) + 1e-9);
            }
        }

        #[test]
        fn same_seed_and_iterations_give_the_same_tour(n in 4usize..80, seed in 0u64..1000) {
            let costs = random_matrix(n, seed, seed % 2 == 0);
            let solve = || ils().solve(&SolveRequest::new(&costs, Budget::iterations(50), seed)).unwrap();
            prop_assert_eq!(solve().tour, solve().tour);
        }
    }

    #[test]
    fn search_improves_on_the_construction() {
        let costs = random_matrix(150, 3, false);
        let sol = ils()
            .solve(&SolveRequest::new(&costs, Budget::iterations(300), 1))
            .unwrap();
        assert!(
            sol.cost < 0.97 * construction_cost(&costs),
            "{} vs {}",
            sol.cost,
            construction_cost(&costs)
        );
        assert_eq!(sol.stats.iterations, 300);
        assert!(sol.stats.stopped_by_budget);
    }

    #[test]
    fn cancellation_returns_promptly_with_a_valid_tour() {
        let costs = random_matrix(300, 5, false);
        let flag = Arc::new(AtomicBool::new(false));
        let canceller = {
            let flag = flag.clone();
            std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_millis(30));
                flag.store(true, std::sync::atomic::Ordering::Relaxed);
                Instant::now()
            })
        };
        let budget = Budget::default().with_cancel(flag);
        let sol = ils().solve(&SolveRequest::new(&costs, budget, 0)).unwrap();
        let returned = Instant::now();
        let cancelled_at = canceller.join().unwrap();
        assert!(is_valid_tour(&sol.tour, 300));
        assert!(sol.stats.stopped_by_budget);
        // Generous bound: the test machine is shared; the design target is < 1 ms.
        assert!(returned.duration_since(cancelled_at) < std::time::Duration::from_millis(50));
    }

    #[test]
    fn bad_warm_start_is_rejected() {
        let costs = random_matrix(10, 1, true);
        let bad = [0, 1, 2];
        let err = ils().solve(&SolveRequest::new(&costs, Budget::iterations(5), 0).warm(&bad));
        assert_eq!(err, Err(TspError::BadWarmStart { n: 10 }));
    }
}
