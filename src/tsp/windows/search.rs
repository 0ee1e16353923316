//! The search with time windows: iterated local search on the windows' objective, either
//! lexicographic (time warp, then cost) or weighed (`cost + λ · warp`,
//! [`TimeWindows::with_lateness_weight`]).
//!
//! Phase 1 is the plain solver on the cost alone (so a route whose cost-best tour already
//! keeps every window is answered exactly as without windows). When that tour has time
//! warp, phase 2 starts from the better (under the objective) of that tour and the stops in
//! order of their windows' ends, and improves it with
//! - relocation: a segment of 1..=3 nodes moved to any other place (at most
//!   [`WindowSearchConfig::max_relocation`] positions away), forward or backward;
//! - 2-opt: a path of up to [`WindowSearchConfig::max_reversal`] nodes reversed;
//!
//! each move priced in O(1) from prefix and suffix time-warp summaries per position
//! ([`super::segment`]) and pieces grown one node at a time while scanning the positions,
//! plus prefix sums of the arc costs in both directions. A forward relocation scan stops
//! once no later insertion point can win: lexicographically, once the part of the tour
//! before it has more warp than the whole current tour (warp never shrinks as a sequence
//! grows); weighed, once that warp, weighed, plus the cheapest cost the move could have
//! reaches the best objective found. A backward scan likewise for the part after it. Kicks
//! are segment swaps; the loop around them is the plain solver's
//! ([`crate::tsp::ils_driver`]), its record-to-record acceptance on the objective.

use super::segment::Segment;
use super::TimeWindows;
use crate::tsp::ils_driver::{Driver, Kicks, Objective, SearchState};
use crate::tsp::{Budget, CostMatrix, Solution, SolveRequest, SolveStats, TspError, TspSolver};
use rand::Rng as _;
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// Knobs of [`WindowSearch`].
#[derive(Debug, Clone, PartialEq)]
pub struct WindowSearchConfig {
    /// Longest path a 2-opt move reverses.
    pub max_reversal: usize,
    /// Longest segment a kick moves.
    pub kick_max_segment: usize,
    /// Share of a deadline budget phase 1 (cost alone) may use.
    pub cost_phase_share: f64,
    /// Record-to-record margin in mean arc costs (as [`crate::tsp::IlsConfig::accept_margin`]).
    pub accept_margin: f64,
    /// Phase-2 kicks when the budget sets no limit.
    pub default_iterations: u64,
    /// Unless the budget is a deadline alone, phase 2 ends after this many kicks in a row
    /// without a new best (0, the default: never early). Measured on the real routes with
    /// windows, 100 cut the p99 solve time by about a sixth but made the held-out stop
    /// score worse (docs/research/2026-12-18-session-5-time-windows.md).
    pub patience: u64,
    /// The same for a weighed objective ([`TimeWindows::with_lateness_weight`]): 100, where
    /// the held-out stop score moved by 0.0001 and the p99 solve time fell to about a third
    /// of never stopping early (docs/research/2026-12-25-issue-26-zone-windows.md).
    pub weighed_patience: u64,
    /// Farthest a relocation moves a segment, in positions (unlimited by default: a cap of
    /// 15 or 40 made `strict` clearly less like the drivers, same record).
    pub max_relocation: usize,
}

impl Default for WindowSearchConfig {
    fn default() -> Self {
        WindowSearchConfig {
            max_reversal: 40,
            kick_max_segment: 8,
            cost_phase_share: 0.2,
            accept_margin: 0.3,
            default_iterations: crate::tsp::DEFAULT_ITERATIONS,
            patience: 0,
            weighed_patience: 100,
            max_relocation: usize::MAX,
        }
    }
}

/// Solves a request with [`SolveRequest::windows`] by the two phases above; without
/// windows (or with windows that constrain nothing) it is `base` alone.
#[derive(Clone)]
pub struct WindowSearch<'b> {
    pub base: &'b dyn TspSolver,
    pub config: WindowSearchConfig,
}

impl TspSolver for WindowSearch<'_> {
    fn solve(&self, request: &SolveRequest<'_>) -> Result<Solution, TspError> {
        let started = Instant::now();
        let n = crate::tsp::check_request(request)?;
        let Some(w) = request.windows.filter(|w| w.constrains()) else {
            return self.base.solve(request);
        };
        if w.n() != n {
            return Err(TspError::WindowsShape {
                n,
                service: w.n(),
                windows: w.n(),
            });
        }
        let (phase1, phase2) = split_budget(&request.budget, self.config.cost_phase_share);
        let config = &self.config;
        let first = self.base.solve(&SolveRequest {
            windows: None,
            budget: phase1,
            ..request.clone()
        })?;
        let mut state = State::new(request.costs, w, &first.tour, config);
        if state.warp <= WARP_EPS || n <= 2 || phase2.expired() {
            return Ok(first);
        }
        let by_close = order_by_close(w);
        let candidate = State::new(request.costs, w, &by_close, config);
        if candidate.better_than(state.warp, state.cost) {
            state = candidate;
        }
        let mut driver = Driver {
            kicks: self.config.kicks(w.lateness_weight().is_some()),
            budget: &phase2,
            rng: crate::rng::seeded(crate::rng::derive_seed(
                request.seed,
                crate::rng::stream::WINDOWS_SEARCH,
            )),
            iterations: 0,
        };
        let stopped_by_budget = search(&mut driver, &mut state);
        let tour = state.tour;
        Ok(Solution {
            cost: request.costs.tour_cost(&tour),
            tour,
            stats: SolveStats {
                iterations: first.stats.iterations + driver.iterations,
                elapsed: started.elapsed(),
                stopped_by_budget: stopped_by_budget || first.stats.stopped_by_budget,
                proven_optimal: false,
            },
        })
    }
}

/// Cheaper relocations of one segment checked for warp, at most (each check walks part of
/// the tour).
const ON_TIME_CHECKS: usize = 16;

/// Lateness below this many seconds is rounding, not lateness.
const WARP_EPS: f64 = 1e-6;

/// The budgets of the two phases: an iteration limit applies to each in full (phase 1 is
/// then exactly the windowless solve), a deadline is shared.
fn split_budget(budget: &Budget, share: f64) -> (Budget, Budget) {
    let mut first = budget.clone();
    if let Some(deadline) = budget.deadline {
        let left = deadline.saturating_duration_since(Instant::now());
        first.deadline = Some(Instant::now() + Duration::from_secs_f64(left.as_secs_f64() * share));
    }
    (first, budget.clone())
}

/// The depot, then the other nodes by the end of their window (then its start, then id).
fn order_by_close(w: &TimeWindows) -> Vec<usize> {
    let mut rest: Vec<usize> = (1..w.n()).collect();
    rest.sort_by(|&a, &b| {
        w.close[a]
            .total_cmp(&w.close[b])
            .then(w.open[a].total_cmp(&w.open[b]))
            .then(a.cmp(&b))
    });
    std::iter::once(0).chain(rest).collect()
}

/// A tour (a path from the depot at position 0; the return is implicit) with everything
/// moves are priced from.
struct State<'a> {
    w: &'a TimeWindows,
    c: &'a CostMatrix,
    n: usize,
    tour: Vec<usize>,
    pos: Vec<usize>,
    /// `fwd[k]`: the departure and `tour[1..=k]`.
    fwd: Vec<Segment>,
    /// `bwd[k]`: `tour[k..]` and the return (`bwd[n]` is the return alone).
    bwd: Vec<Segment>,
    /// `cf[k]`: cost of the path `tour[0..=k]`; `cb[k]`: of the same path driven backwards.
    cf: Vec<f64>,
    cb: Vec<f64>,
    warp: f64,
    cost: f64,
    cost_eps: f64,
    /// The cheapest and the dearest arc of the matrix (for [`Relocation::floor`]).
    min_arc: f64,
    max_arc: f64,
    /// [`WindowSearchConfig::max_reversal`].
    max_reversal: usize,
    /// [`WindowSearchConfig::max_relocation`].
    max_relocation: usize,
    queue: VecDeque<usize>,
    queued: Vec<bool>,
}

/// A segment taken out of the tour, to be priced between other nodes.
struct Relocation {
    s0: usize,
    s1: usize,
    /// The tour's cost without the segment.
    without: f64,
}

impl Relocation {
    /// A lower bound on [`Relocation::cost`] over every insertion point: one arc of the
    /// tour removed at most the dearest, two added at least the cheapest.
    fn floor(&self, state: &State<'_>) -> f64 {
        self.without - state.max_arc + 2.0 * state.min_arc
    }

    /// The tour's cost with the segment between x and its successor y.
    #[inline]
    fn cost(&self, state: &State<'_>, x: usize, y: usize) -> f64 {
        self.without - state.arc(x, y) + state.arc(x, self.s0) + state.arc(self.s1, y)
    }
}

/// An improving move found by a scan.
#[derive(Debug, Clone, Copy)]
enum Move {
    /// The segment at positions `i..i + len` goes after position `j` (`j` outside it).
    Relocate { i: usize, len: usize, j: usize },
    /// Positions `i..=j` reversed.
    Reverse { i: usize, j: usize },
}

impl<'a> State<'a> {
    fn new(
        c: &'a CostMatrix,
        w: &'a TimeWindows,
        tour: &[usize],
        config: &WindowSearchConfig,
    ) -> Self {
        let n = tour.len();
        let mean = if n > 1 {
            c.as_slice().iter().map(|x| x.abs()).sum::<f64>() / (n * n) as f64
        } else {
            1.0
        };
        let mut s = State {
            w,
            c,
            n,
            tour: tour.to_vec(),
            pos: vec![0; n],
            fwd: vec![Segment::departure(); n],
            bwd: vec![Segment::arrival(w); n + 1],
            cf: vec![0.0; n],
            cb: vec![0.0; n],
            warp: 0.0,
            cost: 0.0,
            cost_eps: 1e-9 * mean.max(1e-9),
            min_arc: off_diagonal(c).fold(f64::INFINITY, f64::min),
            max_arc: off_diagonal(c).fold(f64::NEG_INFINITY, f64::max),
            max_reversal: config.max_reversal,
            max_relocation: config.max_relocation,
            queue: VecDeque::with_capacity(n),
            queued: vec![false; n],
        };
        s.rebuild(1, n - 1);
        s
    }

    /// Node at position k, the return (the depot) at k = n.
    #[inline]
    fn at(&self, k: usize) -> usize {
        if k >= self.n {
            0
        } else {
            self.tour[k]
        }
    }

    #[inline]
    fn arc(&self, a: usize, b: usize) -> f64 {
        self.c.cost(a, b)
    }

    /// Recomputes the summaries after positions `lo..=hi` changed.
    fn rebuild(&mut self, lo: usize, hi: usize) {
        let n = self.n;
        for k in lo..n {
            self.pos[self.tour[k]] = k;
        }
        self.pos[self.tour[0]] = 0;
        for k in lo.max(1)..n {
            self.fwd[k] = self.fwd[k - 1].join(&Segment::node(self.w, self.tour[k]), self.w);
            self.cf[k] = self.cf[k - 1] + self.arc(self.tour[k - 1], self.tour[k]);
            self.cb[k] = self.cb[k - 1] + self.arc(self.tour[k], self.tour[k - 1]);
        }
        for k in (1..=hi.min(n - 1)).rev() {
            self.bwd[k] = Segment::node(self.w, self.tour[k]).join(&self.bwd[k + 1], self.w);
        }
        self.warp = self.fwd[n - 1].join(&self.bwd[n], self.w).warp;
        self.cost = self.cf[n - 1] + self.arc(self.tour[n - 1], self.tour[0]);
    }

    #[inline]
    fn better_than(&self, warp: f64, cost: f64) -> bool {
        self.better(self.warp, self.cost, warp, cost)
    }

    /// True if (warp, cost) is better than (best_warp, best_cost) under the windows'
    /// objective: lexicographic, or `cost + λ · warp` with a lateness weight λ.
    #[inline]
    fn better(&self, warp: f64, cost: f64, best_warp: f64, best_cost: f64) -> bool {
        match self.w.lateness_weight() {
            None => lex_better(warp, cost, best_warp, best_cost, self.cost_eps),
            Some(l) => cost + l * warp < best_cost + l * best_warp - self.cost_eps,
        }
    }

    /// A lower bound on the objective of any tour whose warp is at least `warp` and whose
    /// cost is at least `cost`; only a weighted objective has one (lexicographic pruning
    /// compares the warps themselves).
    #[inline]
    fn cannot_beat(&self, warp: f64, cost: f64, best: &(f64, f64, Option<Move>)) -> bool {
        match self.w.lateness_weight() {
            None => warp > self.warp + WARP_EPS,
            Some(l) => cost + l * warp >= best.1 + l * best.0 - self.cost_eps,
        }
    }

    /// True when only a cheaper tour can beat `best`: the tour is on time and lateness is
    /// put first.
    #[inline]
    fn only_cheaper(&self) -> bool {
        self.warp <= WARP_EPS && self.w.lateness_weight().is_none()
    }

    fn activate(&mut self, v: usize) {
        if v != 0 && !self.queued[v] {
            self.queued[v] = true;
            self.queue.push_back(v);
        }
    }

    /// Local search until no active node improves; false if the budget ran out.
    fn optimize(&mut self, budget: &Budget) -> bool {
        let mut polls = 0u32;
        while let Some(v) = self.queue.pop_front() {
            self.queued[v] = false;
            polls += 1;
            if polls % 4 == 0 && budget.expired() {
                return false;
            }
            if let Some(m) = self.best_move(self.pos[v]) {
                self.apply(m);
                self.activate(v);
            }
        }
        true
    }

    /// The best improving move that starts or ends at position `i` (none if none improves).
    fn best_move(&self, i: usize) -> Option<Move> {
        let mut best = (self.warp, self.cost, None);
        for len in 1..=3 {
            if i + len > self.n {
                break;
            }
            if self.only_cheaper() {
                // On time: only cheaper tours can be better, and few are cheaper.
                self.scan_on_time(i, len, &mut best);
            } else {
                self.scan_forward(i, len, &mut best);
                self.scan_backward(i, len, &mut best);
            }
        }
        self.scan_reversals_from(i, &mut best);
        self.scan_reversals_to(i, &mut best);
        best.2
    }

    #[inline]
    fn offer(&self, best: &mut (f64, f64, Option<Move>), warp: f64, cost: f64, m: Move) {
        if self.better(warp, cost, best.0, best.1) {
            *best = (warp, cost, Some(m));
        }
    }

    /// True when a move of this cost, whose warp is at least `warp`, cannot beat `best`, so
    /// its exact warp need not be computed.
    #[inline]
    fn skip(&self, cost: f64, warp: f64, best: &(f64, f64, Option<Move>)) -> bool {
        match self.w.lateness_weight() {
            None => self.warp <= WARP_EPS && cost >= best.1 - self.cost_eps,
            Some(_) => self.cannot_beat(warp, cost, best),
        }
    }

    /// The insertion positions `lo..hi` a relocation of the segment `i..i + len` may use:
    /// at most [`WindowSearchConfig::max_relocation`] positions away.
    #[inline]
    fn reach(&self, i: usize, len: usize) -> (usize, usize) {
        let lo = i.saturating_sub(1).saturating_sub(self.max_relocation);
        let hi = (i + len).saturating_add(self.max_relocation).min(self.n);
        (lo, hi)
    }

    /// The cost of the tour without the segment `i..i + len` (its neighbours joined).
    fn relocation(&self, i: usize, len: usize) -> Relocation {
        let (p, s0, s1, q) = (
            self.at(i - 1),
            self.at(i),
            self.at(i + len - 1),
            self.at(i + len),
        );
        Relocation {
            s0,
            s1,
            without: self.cost + self.arc(p, q) - self.arc(p, s0) - self.arc(s1, q),
        }
    }

    /// The segment at positions `i..i + len`.
    fn segment(&self, i: usize, len: usize) -> Segment {
        let mut seg = Segment::node(self.w, self.tour[i]);
        for k in i + 1..i + len {
            seg = seg.join(&Segment::node(self.w, self.tour[k]), self.w);
        }
        seg
    }

    /// The cheapest relocation of the segment `i..i + len` that keeps every window: every
    /// position priced by cost alone (O(1) each), then the cheaper ones checked for warp by
    /// walking the part the segment moves over, cheapest first, at most
    /// [`ON_TIME_CHECKS`] of them.
    fn scan_on_time(&self, i: usize, len: usize, best: &mut (f64, f64, Option<Move>)) {
        let relocation = self.relocation(i, len);
        let mut cheaper: Vec<(f64, usize)> = Vec::new();
        let (lo, hi) = self.reach(i, len);
        for j in (lo..hi).filter(|j| !(i - 1..i + len).contains(j)) {
            let (x, y) = (self.tour[j], self.at(j + 1));
            let cost = relocation.cost(self, x, y);
            if cost < best.1 - self.cost_eps {
                cheaper.push((cost, j));
            }
        }
        cheaper.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(cost, j) in cheaper.iter().take(ON_TIME_CHECKS) {
            if self.relocation_on_time(i, len, j) {
                self.offer(best, 0.0, cost, Move::Relocate { i, len, j });
                return;
            }
        }
    }

    /// True if moving the segment `i..i + len` after position j leaves no time warp.
    fn relocation_on_time(&self, i: usize, len: usize, j: usize) -> bool {
        let w = self.w;
        let seg = self.segment(i, len);
        let on_time = |s: &Segment| s.warp <= WARP_EPS;
        if j > i {
            let mut partial = self.fwd[i - 1];
            for k in i + len..=j {
                partial = partial.join(&Segment::node(w, self.tour[k]), w);
                if !on_time(&partial) {
                    return false;
                }
            }
            on_time(&partial.join(&seg, w).join(&self.bwd[j + 1], w))
        } else {
            let mut partial = self.fwd[j].join(&seg, w);
            for k in j + 1..i {
                partial = partial.join(&Segment::node(w, self.tour[k]), w);
                if !on_time(&partial) {
                    return false;
                }
            }
            on_time(&partial.join(&self.bwd[i + len], w))
        }
    }

    /// Moves the segment `i..i + len` after a later position j.
    fn scan_forward(&self, i: usize, len: usize, best: &mut (f64, f64, Option<Move>)) {
        let w = self.w;
        let seg = self.segment(i, len);
        let relocation = self.relocation(i, len);
        let floor = relocation.floor(self);
        let mut partial = self.fwd[i - 1];
        for j in i + len..self.reach(i, len).1 {
            let x = self.tour[j];
            partial = partial.join(&Segment::node(w, x), w);
            // The prefix's warp only grows with j: no later position can do better.
            if self.cannot_beat(partial.warp, floor, best) {
                break;
            }
            let y = self.at(j + 1);
            let cost = relocation.cost(self, x, y);
            if self.skip(cost, partial.warp, best) {
                continue;
            }
            let warp = partial.join(&seg, w).join(&self.bwd[j + 1], w).warp;
            self.offer(best, warp, cost, Move::Relocate { i, len, j });
        }
    }

    /// Moves the segment `i..i + len` after an earlier position j (`j + 1 < i`).
    fn scan_backward(&self, i: usize, len: usize, best: &mut (f64, f64, Option<Move>)) {
        let w = self.w;
        let seg = self.segment(i, len);
        let relocation = self.relocation(i, len);
        let floor = relocation.floor(self);
        let mut tail = self.bwd[i + len];
        for j in (self.reach(i, len).0..i.saturating_sub(1)).rev() {
            let y = self.tour[j + 1];
            tail = Segment::node(w, y).join(&tail, w);
            if self.cannot_beat(tail.warp, floor, best) {
                break;
            }
            let x = self.tour[j];
            let cost = relocation.cost(self, x, y);
            if self.skip(cost, tail.warp, best) {
                continue;
            }
            let warp = self.fwd[j].join(&seg, w).join(&tail, w).warp;
            self.offer(best, warp, cost, Move::Relocate { i, len, j });
        }
    }

    /// Reverses `i..=j` for later j.
    fn scan_reversals_from(&self, i: usize, best: &mut (f64, f64, Option<Move>)) {
        let w = self.w;
        let mut rev = Segment::node(w, self.tour[i]);
        let last = (i + self.max_reversal).min(self.n - 1);
        for j in i + 1..=last {
            rev = Segment::node(w, self.tour[j]).join(&rev, w);
            let cost = self.reversal_cost(i, j);
            if self.skip(cost, 0.0, best) {
                continue;
            }
            let warp = self.fwd[i - 1].join(&rev, w).join(&self.bwd[j + 1], w).warp;
            self.offer(best, warp, cost, Move::Reverse { i, j });
        }
    }

    /// Reverses `h..=i` for earlier h.
    fn scan_reversals_to(&self, i: usize, best: &mut (f64, f64, Option<Move>)) {
        let w = self.w;
        let mut rev = Segment::node(w, self.tour[i]);
        let first = i.saturating_sub(self.max_reversal).max(1);
        for h in (first..i).rev() {
            rev = rev.join(&Segment::node(w, self.tour[h]), w);
            let cost = self.reversal_cost(h, i);
            if self.skip(cost, 0.0, best) {
                continue;
            }
            let warp = self.fwd[h - 1].join(&rev, w).join(&self.bwd[i + 1], w).warp;
            self.offer(best, warp, cost, Move::Reverse { i: h, j: i });
        }
    }

    /// The tour's cost with positions `i..=j` reversed.
    #[inline]
    fn reversal_cost(&self, i: usize, j: usize) -> f64 {
        let (a, b, c, d) = (self.at(i - 1), self.at(i), self.at(j), self.at(j + 1));
        self.cost - self.arc(a, b) - self.arc(c, d) + self.arc(a, c) + self.arc(b, d)
            - (self.cf[j] - self.cf[i])
            + (self.cb[j] - self.cb[i])
    }

    fn apply(&mut self, m: Move) {
        let (lo, hi) = match m {
            Move::Relocate { i, len, j } if j > i => {
                self.tour[i..=j].rotate_left(len);
                (i, j)
            }
            Move::Relocate { i, len, j } => {
                self.tour[j + 1..i + len].rotate_right(len);
                (j + 1, i + len - 1)
            }
            Move::Reverse { i, j } => {
                self.tour[i..=j].reverse();
                (i, j)
            }
        };
        self.rebuild(lo, hi);
        for k in [lo.saturating_sub(1), lo, hi, hi + 1] {
            if k < self.n {
                self.activate(self.tour[k]);
            }
        }
    }
}

/// The matrix's entries off the diagonal.
fn off_diagonal(c: &CostMatrix) -> impl Iterator<Item = f64> + '_ {
    let n = c.n();
    c.as_slice()
        .chunks_exact(n.max(1))
        .enumerate()
        .flat_map(move |(i, row)| row[..i].iter().chain(&row[i + 1..]).copied())
}

/// True if (warp, cost) is lexicographically smaller than (best_warp, best_cost).
#[inline]
fn lex_better(warp: f64, cost: f64, best_warp: f64, best_cost: f64, cost_eps: f64) -> bool {
    warp < best_warp - WARP_EPS || (warp <= best_warp + WARP_EPS && cost < best_cost - cost_eps)
}

/// Descends from the start tour, then runs the loop; leaves the best tour in `state`.
/// True if stopped by budget.
fn search(driver: &mut Driver<'_>, state: &mut State<'_>) -> bool {
    state.activate_all();
    if !state.optimize(driver.budget) {
        return true;
    }
    if state.n < 5 {
        return false;
    }
    let cost_eps = state.cost_eps;
    match state.w.lateness_weight() {
        None => driver.search(state, &Lexicographic { cost_eps }),
        Some(weight) => driver.search(state, &Weighed { weight, cost_eps }),
    }
}

/// A tour's time warp and cost, the two parts of its score.
#[derive(Debug, Clone, Copy)]
struct WarpCost {
    warp: f64,
    cost: f64,
}

/// Less warp first, then less cost; acceptance keeps exact ties in cost.
struct Lexicographic {
    cost_eps: f64,
}

impl Objective<WarpCost> for Lexicographic {
    #[inline]
    fn improves(&self, score: &WarpCost, best: &WarpCost) -> bool {
        lex_better(score.warp, score.cost, best.warp, best.cost, self.cost_eps)
    }

    #[inline]
    fn no_worse(&self, score: &WarpCost, current: &WarpCost) -> bool {
        !lex_better(current.warp, current.cost, score.warp, score.cost, 0.0)
    }

    #[inline]
    fn within(&self, score: &WarpCost, best: &WarpCost, margin: f64) -> bool {
        score.warp <= best.warp + WARP_EPS && score.cost <= best.cost + margin
    }
}

/// `cost + weight · warp`, one number.
struct Weighed {
    weight: f64,
    cost_eps: f64,
}

impl Weighed {
    #[inline]
    fn of(&self, s: &WarpCost) -> f64 {
        s.cost + self.weight * s.warp
    }
}

impl Objective<WarpCost> for Weighed {
    #[inline]
    fn improves(&self, score: &WarpCost, best: &WarpCost) -> bool {
        self.of(score) < self.of(best) - self.cost_eps
    }

    #[inline]
    fn no_worse(&self, score: &WarpCost, current: &WarpCost) -> bool {
        self.of(score) <= self.of(current)
    }

    #[inline]
    fn within(&self, score: &WarpCost, best: &WarpCost, margin: f64) -> bool {
        self.of(score) <= self.of(best) + margin
    }
}

impl SearchState for State<'_> {
    type Score = WarpCost;

    #[inline]
    fn n(&self) -> usize {
        self.n
    }

    #[inline]
    fn cost(&self) -> f64 {
        self.cost
    }

    #[inline]
    fn score(&self) -> WarpCost {
        WarpCost {
            warp: self.warp,
            cost: self.cost,
        }
    }

    #[inline]
    fn tour(&self) -> &[usize] {
        &self.tour
    }

    /// Every node but the depot, which stays at position 0.
    fn activate_all(&mut self) {
        for k in 1..self.n {
            self.activate(self.tour[k]);
        }
    }

    fn optimize(&mut self, budget: &Budget) -> bool {
        State::optimize(self, budget)
    }

    /// The summaries are rebuilt from the tour, which gives its score.
    fn restore(&mut self, tour: &[usize], _score: WarpCost) {
        self.tour.copy_from_slice(tour);
        self.rebuild(1, self.n - 1);
    }

    /// Swaps two adjacent segments of the path (positions 1..n).
    fn kick(&mut self, rng: &mut crate::rng::Rng, max_segment: usize) {
        let n = self.n;
        let max_seg = max_segment.clamp(1, (n - 1) / 2);
        let l1 = rng.gen_range(1..=max_seg);
        let l2 = rng.gen_range(1..=max_seg);
        let start = rng.gen_range(1..=n - l1 - l2);
        self.tour[start..start + l1 + l2].rotate_left(l1);
        let hi = start + l1 + l2 - 1;
        self.rebuild(start, hi);
        for k in [start - 1, start, start + l2 - 1, start + l2, hi, hi + 1] {
            if k < n {
                self.activate(self.tour[k]);
            }
        }
    }

    /// Every move rebuilds the summaries it changes, so nothing drifts.
    fn resync(&mut self) {}
}

impl WindowSearchConfig {
    /// The loop's knobs; a weighed objective has its own patience.
    fn kicks(&self, weighed: bool) -> Kicks {
        Kicks {
            max_segment: self.kick_max_segment,
            long_every: 0,
            accept_margin: self.accept_margin,
            stall_kicks: 0,
            default_iterations: self.default_iterations,
            patience: match weighed {
                true => self.weighed_patience,
                false => self.patience,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tsp::{is_valid_tour, DefaultSolver, Schedule};
    use proptest::prelude::*;

    /// Random points; windows built around a random hidden order's schedule, each `slack`
    /// seconds wide on either side of the hidden arrival, so that order keeps them all.
    fn around_hidden_order(
        n: usize,
        seed: u64,
        slack: f64,
    ) -> (CostMatrix, TimeWindows, Vec<usize>) {
        let mut rng = crate::rng::seeded(seed);
        let pts: Vec<(f64, f64)> = (0..n)
            .map(|_| (rng.gen_range(0.0..1000.0), rng.gen_range(0.0..1000.0)))
            .collect();
        let times = CostMatrix::from_fn(n, |i, j| {
            let (a, b) = (pts[i], pts[j]);
            ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() + ((i * 7 + j * 3) % 5) as f64
        })
        .unwrap();
        let mut hidden: Vec<usize> = (1..n).collect();
        for k in (1..hidden.len()).rev() {
            hidden.swap(k, rng.gen_range(0..=k));
        }
        hidden.insert(0, 0);
        let service: Vec<f64> = (0..n).map(|_| rng.gen_range(0.0..30.0)).collect();
        let open = TimeWindows::new(times.clone(), service.clone(), vec![None; n], None).unwrap();
        let schedule = Schedule::of(&hidden, &open);
        let mut windows = vec![None; n];
        for visit in &schedule.visits[1..] {
            let t = visit.arrival_s;
            windows[visit.node] = Some(((t - slack).max(0.0), t + slack));
        }
        let w = TimeWindows::new(times.clone(), service, windows, None).unwrap();
        (times, w, hidden)
    }

    fn solve(costs: &CostMatrix, w: &TimeWindows, iterations: u64, seed: u64) -> Solution {
        let request =
            SolveRequest::new(costs, Budget::iterations(iterations), seed).with_windows(w);
        DefaultSolver::default().solve(&request).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Where some order keeps every window, the search finds one that does.
        #[test]
        fn finds_a_tour_without_late_stops_when_one_exists(n in 4usize..60, seed in 0u64..1000, slack in 30.0f64..400.0) {
            let (costs, w, hidden) = around_hidden_order(n, seed, slack);
            prop_assert_eq!(w.schedule(&hidden).total_late_s, 0.0);
            let sol = solve(&costs, &w, 200, seed);
            prop_assert!(is_valid_tour(&sol.tour, n));
            prop_assert!((sol.cost - costs.tour_cost(&sol.tour)).abs() < 1e-6);
            let schedule = w.schedule(&sol.tour);
            prop_assert_eq!(schedule.late_stops, 0, "late {:?}", schedule.total_late_s);
        }

        #[test]
        fn same_seed_and_iterations_give_the_same_tour(n in 5usize..50, seed in 0u64..1000) {
            let (costs, w, _) = around_hidden_order(n, seed, 60.0);
            prop_assert_eq!(solve(&costs, &w, 50, seed).tour, solve(&costs, &w, 50, seed).tour);
        }
    }

    /// `cost + weight * warp` of a tour.
    fn weighted_objective(costs: &CostMatrix, w: &TimeWindows, tour: &[usize], weight: f64) -> f64 {
        let state = State::new(costs, w, tour, &WindowSearchConfig::default());
        state.cost + weight * state.warp
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        /// Weighed lateness never ends worse, on its own objective, than the tour that
        /// ignores the windows (phase 1's, where the search starts).
        #[test]
        fn weighed_lateness_is_no_worse_than_ignoring_it(n in 5usize..50, seed in 0u64..1000, slack in 10.0f64..200.0, weight in 0.001f64..10.0) {
            let (costs, w, _) = around_hidden_order(n, seed, slack);
            let weighted = w.clone().with_lateness_weight(weight).unwrap();
            let sol = solve(&costs, &weighted, 100, seed);
            prop_assert!(is_valid_tour(&sol.tour, n));
            let plain = DefaultSolver::default()
                .solve(&SolveRequest::new(&costs, Budget::iterations(100), seed))
                .unwrap();
            let ours = weighted_objective(&costs, &w, &sol.tour, weight);
            let theirs = weighted_objective(&costs, &w, &plain.tour, weight);
            prop_assert!(ours <= theirs + 1e-6, "{} > {}", ours, theirs);
        }
    }

    #[test]
    fn the_lateness_weight_trades_lateness_for_cost() {
        let (costs, w, hidden) = around_hidden_order(60, 5, 60.0);
        assert_eq!(w.schedule(&hidden).late_stops, 0);
        let strict = solve(&costs, &w, 200, 0);
        let heavy = solve(
            &costs,
            &w.clone().with_lateness_weight(1e6).unwrap(),
            200,
            0,
        );
        let light = solve(
            &costs,
            &w.clone().with_lateness_weight(1e-4).unwrap(),
            200,
            0,
        );
        // A heavy weight keeps every window as the lexicographic search does; a light one
        // buys a much cheaper tour with lateness.
        assert_eq!(w.schedule(&heavy.tour).late_stops, 0);
        assert_eq!(w.schedule(&strict.tour).late_stops, 0);
        assert!(w.schedule(&light.tour).late_stops > 0);
        assert!(
            light.cost < strict.cost,
            "{} vs {}",
            light.cost,
            strict.cost
        );
        assert!(TimeWindows::clone(&w).with_lateness_weight(0.0).is_err());
        assert!(TimeWindows::clone(&w)
            .with_lateness_weight(f64::NAN)
            .is_err());
    }

    #[test]
    fn windows_that_constrain_nothing_leave_the_plain_answer() {
        let (costs, w, _) = around_hidden_order(40, 3, 1e9);
        let plain = DefaultSolver::default()
            .solve(&SolveRequest::new(&costs, Budget::iterations(100), 1))
            .unwrap();
        assert_eq!(solve(&costs, &w, 100, 1).tour, plain.tour);
    }

    #[test]
    fn the_cost_is_optimised_among_the_tours_that_keep_the_windows() {
        // Wide windows around a hidden random order: keeping them is easy, so the tour found
        // should cost far less than the hidden order while staying on time.
        let (costs, w, hidden) = around_hidden_order(80, 11, 2000.0);
        let sol = solve(&costs, &w, 300, 0);
        assert_eq!(w.schedule(&sol.tour).late_stops, 0);
        assert!(
            sol.cost < 0.8 * costs.tour_cost(&hidden),
            "{} vs {}",
            sol.cost,
            costs.tour_cost(&hidden)
        );
    }

    #[test]
    fn impossible_windows_give_a_valid_tour_with_the_lateness_reported() {
        let times = CostMatrix::from_fn(5, |_, _| 100.0).unwrap();
        let w = TimeWindows::new(
            times.clone(),
            vec![0.0; 5],
            vec![None, Some((0.0, 10.0)), Some((0.0, 10.0)), None, None],
            None,
        )
        .unwrap();
        let sol = solve(&times, &w, 20, 0);
        assert!(is_valid_tour(&sol.tour, 5));
        let schedule = w.schedule(&sol.tour);
        // One of the two 10-second windows can be reached at 100, the other at 200 at best.
        assert_eq!(schedule.late_stops, 2);
        assert_eq!(schedule.total_late_s, 90.0 + 190.0);
    }
}
