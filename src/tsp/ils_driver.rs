//! The iterated-local-search loop both searches run: kick the current tour, descend again,
//! keep the best tour seen, and accept the new local optimum by the record-to-record rule
//! (no worse than the current tour, or within a margin of the best; the margin may grow
//! while the search stagnates). The plain search ([`super::ils`]) and the search with time
//! windows ([`super::windows`]) differ only in their [`SearchState`] (moves, kick, what a
//! tour is) and their [`Objective`] (how two scores compare), so both are generic
//! parameters: each search compiles to its own loop, as fast as a hand-written one.

use super::Budget;

/// A tour under local search, as the loop drives it.
pub(crate) trait SearchState {
    /// What the [`Objective`] compares.
    type Score: Copy;

    fn n(&self) -> usize;
    /// The tour's cost; the acceptance margin is a share of its mean arc.
    fn cost(&self) -> f64;
    fn score(&self) -> Self::Score;
    fn tour(&self) -> &[usize];
    /// Marks every node for the next [`SearchState::optimize`].
    fn activate_all(&mut self);
    /// Improves from the marked nodes until none improves; false if the budget ran out.
    fn optimize(&mut self, budget: &Budget) -> bool;
    /// Replaces the tour by an earlier snapshot of [`SearchState::tour`] and its score.
    fn restore(&mut self, tour: &[usize], score: Self::Score);
    /// Perturbs the tour with segments of at most `max_segment` nodes (the state clamps it
    /// to what its tour allows), marking the nodes around the change.
    fn kick(&mut self, rng: &mut crate::rng::Rng, max_segment: usize);
    /// Recomputes an incrementally kept score from scratch, before it is recorded as best.
    fn resync(&mut self);
}

/// How the loop compares scores.
pub(crate) trait Objective<Score> {
    /// True if `score` is a new best: better than `best` by more than rounding.
    fn improves(&self, score: &Score, best: &Score) -> bool;
    /// True if `score` is no worse than `current` (acceptance keeps ties).
    fn no_worse(&self, score: &Score, current: &Score) -> bool;
    /// True if `score` is within `margin` (in cost) of `best`.
    fn within(&self, score: &Score, best: &Score, margin: f64) -> bool;
}

/// The loop's knobs, taken from each search's configuration.
#[derive(Debug, Clone)]
pub(crate) struct Kicks {
    /// Longest segment an ordinary kick moves.
    pub max_segment: usize,
    /// Every this many kicks, one moves segments of up to n nodes; 0 never.
    pub long_every: u64,
    /// The record-to-record margin in mean arc costs of the first local optimum.
    pub accept_margin: f64,
    /// Kicks without a new best after which the margin doubles; 0 never.
    pub stall_kicks: u64,
    /// Kicks when the budget sets no limit.
    pub default_iterations: u64,
    /// Kicks in a row without a new best that end the search, unless the budget is a
    /// deadline alone; 0 never.
    pub patience: u64,
}

/// How often a stagnating search doubles its acceptance margin (see [`Kicks::stall_kicks`]).
pub const MAX_MARGIN_DOUBLINGS: u64 = 4;

/// One run of the loop: its budget, its random stream and the kicks made.
pub(crate) struct Driver<'c> {
    pub kicks: Kicks,
    pub budget: &'c Budget,
    pub rng: crate::rng::Rng,
    pub iterations: u64,
}

impl Driver<'_> {
    /// Kicks and descends from a local optimum in `state` until the budget, the iteration
    /// limit or the patience ends it, leaving the best tour in `state`. True if stopped by
    /// the budget.
    pub fn search<S: SearchState, O: Objective<S::Score>>(
        &mut self,
        state: &mut S,
        objective: &O,
    ) -> bool {
        let limit = self.iteration_limit();
        let base_margin = self.kicks.accept_margin * state.cost().abs() / state.n() as f64;
        let mut best = state.tour().to_vec();
        let mut best_score = state.score();
        let mut saved = best.clone();
        let mut saved_score = best_score;
        let mut by_budget = self.budget.max_iterations.is_some();
        // A deadline alone asks for the best tour in that time; an iteration budget (with or
        // without a time cap) for a reproducible answer, which patience does not change.
        let counted = self.budget.max_iterations.is_some() || self.budget.deadline.is_none();
        let patience = match self.kicks.patience {
            p if p > 0 && counted => p,
            _ => u64::MAX,
        };
        let mut last_best = 0;
        while self.iterations < limit {
            if self.iterations - last_best >= patience {
                by_budget = false;
                break;
            }
            if self.budget.expired() {
                by_budget = true;
                break;
            }
            self.iterations += 1;
            let max_segment = if self.long_kick() {
                state.n()
            } else {
                self.kicks.max_segment
            };
            state.kick(&mut self.rng, max_segment);
            let finished = state.optimize(self.budget);
            if objective.improves(&state.score(), &best_score) {
                state.resync();
                best.copy_from_slice(state.tour());
                best_score = state.score();
                last_best = self.iterations;
            }
            if !finished {
                by_budget = true;
                break;
            }
            let margin = base_margin * self.margin_factor(self.iterations - last_best);
            let score = state.score();
            if objective.no_worse(&score, &saved_score)
                || objective.within(&score, &best_score, margin)
            {
                saved.copy_from_slice(state.tour());
                saved_score = score;
            } else {
                state.restore(&saved, saved_score);
            }
        }
        state.restore(&best, best_score);
        by_budget
    }

    fn long_kick(&self) -> bool {
        self.kicks.long_every > 0 && self.iterations % self.kicks.long_every == 0
    }

    /// 2^(stretches of `stall_kicks` kicks without a new best), capped.
    fn margin_factor(&self, since_best: u64) -> f64 {
        match self.kicks.stall_kicks {
            0 => 1.0,
            stall => (1u64 << (since_best / stall).min(MAX_MARGIN_DOUBLINGS)) as f64,
        }
    }

    fn iteration_limit(&self) -> u64 {
        let b = self.budget;
        match b.max_iterations {
            Some(limit) => limit,
            None if b.deadline.is_none() && b.cancel.is_none() => self.kicks.default_iterations,
            None => u64::MAX,
        }
    }
}
