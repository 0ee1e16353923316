//! The local-search engine: an array tour with a position index, neighbour lists and a
//! queue of "active" nodes (don't-look bits). Moves, all priced exactly for asymmetric
//! costs:
//! - or-3opt (segment exchange `a b..c d..e f` -> `a d..e b..c f`), the one 3-opt move that
//!   keeps every segment's orientation, found by a sequential (LK-style) search with the
//!   positive-gain criterion on successor lists;
//! - Or-opt: a segment of 1..=3 nodes moved elsewhere, inserted forward or reversed;
//! - 2-opt: the reversed path is priced in O(1) from prefix sums of forward and backward
//!   arc costs (recomputed lazily after a move);
//! - symmetric costs only: a short Lin-Kernighan chain of 2-opt steps (3 by default:
//!   deeper chains cost more reversals than their extra gains repay per CPU second).

use super::{Budget, CostMatrix, Neighbors};
use std::collections::VecDeque;

/// Which moves local search tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MoveSet {
    pub or3opt: bool,
    pub or_opt: bool,
    /// Longest Or-opt segment.
    pub or_opt_max_len: usize,
    pub two_opt: bool,
    /// Symmetric costs only: deepest Lin-Kernighan chain of 2-opt steps (0 disables).
    pub lk_depth: usize,
}

impl Default for MoveSet {
    fn default() -> Self {
        MoveSet {
            or3opt: true,
            or_opt: true,
            or_opt_max_len: 3,
            two_opt: true,
            lk_depth: 3,
        }
    }
}

pub(crate) struct Engine<'a> {
    c: &'a [f64],
    n: usize,
    nb: &'a Neighbors,
    moves: MoveSet,
    symmetric: bool,
    eps: f64,
    pub(crate) tour: Vec<usize>,
    pos: Vec<usize>,
    pub(crate) cost: f64,
    fwd: Vec<f64>,
    bwd: Vec<f64>,
    prefix_stale: bool,
    queue: VecDeque<usize>,
    queued: Vec<bool>,
    buf: Vec<usize>,
    /// Position ranges reversed by the current LK chain (for undo).
    lk_steps: Vec<(usize, usize)>,
    /// Edges the current LK chain added (they must not be removed again).
    lk_added: Vec<(usize, usize)>,
}

impl<'a> Engine<'a> {
    pub(crate) fn new(
        costs: &'a CostMatrix,
        nb: &'a Neighbors,
        moves: MoveSet,
        tour: &[usize],
    ) -> Self {
        let n = costs.n();
        let c = costs.as_slice();
        let symmetric = (0..n).all(|i| (0..i).all(|j| c[i * n + j] == c[j * n + i]));
        let cost = costs.tour_cost(tour);
        let mean_arc = if n > 0 { cost.abs() / n as f64 } else { 0.0 };
        let mut e = Engine {
            c,
            n,
            nb,
            moves,
            symmetric,
            // Deltas below this are rounding noise, not improvements.
            eps: 1e-9 * mean_arc.max(1e-3),
            tour: tour.to_vec(),
            pos: vec![0; n],
            cost,
            fwd: vec![0.0; n],
            bwd: vec![0.0; n],
            prefix_stale: true,
            queue: VecDeque::with_capacity(n),
            queued: vec![false; n],
            buf: Vec::with_capacity(n),
            lk_steps: Vec::new(),
            lk_added: Vec::new(),
        };
        e.reindex();
        e
    }

    #[inline]
    pub(crate) fn arc(&self, i: usize, j: usize) -> f64 {
        self.c[i * self.n + j]
    }

    #[inline]
    pub(crate) fn succ(&self, v: usize) -> usize {
        let p = self.pos[v] + 1;
        self.tour[if p == self.n { 0 } else { p }]
    }

    #[inline]
    pub(crate) fn pred(&self, v: usize) -> usize {
        let p = self.pos[v];
        self.tour[if p == 0 { self.n - 1 } else { p - 1 }]
    }

    /// Steps from `from` forward to `to` along the tour (0 if equal).
    #[inline]
    fn offset(&self, from: usize, to: usize) -> usize {
        let (a, b) = (self.pos[from], self.pos[to]);
        if b >= a {
            b - a
        } else {
            b + self.n - a
        }
    }

    #[inline]
    pub(crate) fn at(&self, p: usize) -> usize {
        self.tour[p % self.n]
    }

    pub(crate) fn n(&self) -> usize {
        self.n
    }

    /// Replaces the tour (same node set) and its cost.
    pub(crate) fn restore(&mut self, tour: &[usize], cost: f64) {
        self.tour.copy_from_slice(tour);
        self.cost = cost;
        self.reindex();
    }

    fn reindex(&mut self) {
        for (p, &v) in self.tour.iter().enumerate() {
            self.pos[v] = p;
        }
        self.prefix_stale = true;
    }

    pub(crate) fn activate(&mut self, v: usize) {
        if !self.queued[v] {
            self.queued[v] = true;
            self.queue.push_back(v);
        }
    }

    pub(crate) fn activate_all(&mut self) {
        for p in 0..self.n {
            self.activate(self.tour[p]);
        }
    }

    /// Improves until no active node remains (a local optimum) or the budget expires.
    /// Returns false if interrupted by the budget.
    pub(crate) fn optimize(&mut self, budget: &Budget) -> bool {
        let mut polls = 0u32;
        while let Some(v) = self.queue.pop_front() {
            self.queued[v] = false;
            polls += 1;
            if polls % 8 == 0 && budget.expired() {
                return false;
            }
            if self.improve(v) {
                self.activate(v);
            }
        }
        true
    }

    /// Tries the enabled moves around `a`; applies the first improving one.
    fn improve(&mut self, a: usize) -> bool {
        if self.n < 5 {
            return false;
        }
        (self.moves.or3opt && (self.try_or3opt(a) || self.try_or3opt_in(a)))
            || (self.moves.or_opt && self.try_or_opt(a))
            || (self.moves.two_opt && (self.try_two_opt(a) || self.try_two_opt_in(a)))
            || (self.symmetric
                && self.moves.lk_depth > 1
                && (self.try_lk(a, false) || self.try_lk(a, true)))
    }

    /// Successor of v when walking the tour forward (`rev` false) or backward.
    #[inline]
    fn next_in(&self, v: usize, rev: bool) -> usize {
        if rev {
            self.pred(v)
        } else {
            self.succ(v)
        }
    }

    /// Lin-Kernighan move from t1 (symmetric costs): remove t1-t2, t2 = next(t1), then
    /// repeatedly add t2-t3 (t3 a neighbour of t2) and remove t4-t3 (t4 = prev(t3)), a
    /// 2-opt step that makes t4 the new next(t1). Greedy choice per level (largest
    /// c(t4, t3) - c(t2, t3)), positive partial gain, added edges never removed; the
    /// chain is cut back to its best prefix, or undone if no prefix improves.
    fn try_lk(&mut self, t1: usize, rev: bool) -> bool {
        self.lk_steps.clear();
        self.lk_added.clear();
        let mut rev = rev;
        let mut t2 = self.next_in(t1, rev);
        let mut g = self.arc(t1, t2);
        let (mut best_gain, mut best_len) = (self.eps, 0);
        for _ in 0..self.moves.lk_depth {
            let Some((t3, t4, g1)) = self.lk_choice(t1, t2, g, rev) else {
                break;
            };
            self.lk_added.push((t2, t3));
            rev = self.lk_reverse(t2, t4, rev);
            g = g1 + self.arc(t4, t3);
            let gain = g - self.arc(t4, t1);
            if gain > best_gain {
                (best_gain, best_len) = (gain, self.lk_steps.len());
            }
            t2 = t4;
        }
        while self.lk_steps.len() > best_len {
            if let Some((i, j)) = self.lk_steps.pop() {
                self.reverse(i, j);
            }
        }
        if best_len == 0 {
            return false;
        }
        self.cost -= best_gain;
        self.activate(t1);
        for k in 0..self.lk_added.len().min(best_len) {
            let (x, y) = self.lk_added[k];
            self.activate(x);
            self.activate(y);
        }
        for v in [self.succ(t1), self.pred(t1)] {
            self.activate(v);
        }
        true
    }

    /// The next LK step from t2: (t3, t4, partial gain after adding t2-t3).
    fn lk_choice(&self, t1: usize, t2: usize, g: f64, rev: bool) -> Option<(usize, usize, f64)> {
        let after_t2 = self.next_in(t2, rev);
        let mut best: Option<(usize, usize, f64)> = None;
        let mut best_score = f64::NEG_INFINITY;
        for &t3 in self.nb.succ(t2) {
            let g1 = g - self.arc(t2, t3);
            if g1 <= self.eps {
                break;
            }
            if t3 == t1 || t3 == after_t2 {
                continue;
            }
            let t4 = self.next_in(t3, !rev);
            if self.lk_is_added(t4, t3) {
                continue;
            }
            let score = self.arc(t4, t3) - self.arc(t2, t3);
            if score > best_score {
                (best, best_score) = (Some((t3, t4, g1)), score);
            }
        }
        best
    }

    fn lk_is_added(&self, x: usize, y: usize) -> bool {
        self.lk_added
            .iter()
            .any(|&(a, b)| (a, b) == (x, y) || (a, b) == (y, x))
    }

    /// Reverses the path t2 .. t4 (in the walking direction), or its complement when
    /// shorter (which flips the walking direction); records the positions for undo and
    /// returns the new direction.
    fn lk_reverse(&mut self, t2: usize, t4: usize, rev: bool) -> bool {
        let (x, y) = if rev { (t4, t2) } else { (t2, t4) };
        let len = self.offset(x, y) + 1;
        let (i, j, flipped) = if 2 * len > self.n {
            (self.pos[self.succ(y)], self.pos[self.pred(x)], true)
        } else {
            (self.pos[x], self.pos[y], false)
        };
        self.reverse(i, j);
        self.lk_steps.push((i, j));
        rev ^ flipped
    }

    /// Sequential search for `a b..c d..e f` -> `a d..e b..c f`: new arcs a->d (d a cheap
    /// successor of a), c->f (f a cheap successor of c = pred(d)), then e->b closes.
    fn try_or3opt(&mut self, a: usize) -> bool {
        let b = self.succ(a);
        let found = self
            .first_arcs(a, b)
            .find_map(|(d, g1)| self.close_or3opt(a, b, d, g1));
        self.apply_or3opt(a, b, found)
    }

    fn apply_or3opt(&mut self, a: usize, b: usize, found: Option<([usize; 4], f64)>) -> bool {
        let Some(([c, d, e, f], gain)) = found else {
            return false;
        };
        self.exchange(a, c, e);
        self.cost -= gain;
        for v in [a, b, c, d, e, f] {
            self.activate(v);
        }
        true
    }

    /// Second and third arcs of an or-3opt move whose first new arc is a -> d.
    fn close_or3opt(&self, a: usize, b: usize, d: usize, g1: f64) -> Option<([usize; 4], f64)> {
        let c = self.pred(d);
        let off_d = self.offset(a, d);
        let g1 = g1 + self.arc(c, d);
        for &f in self.nb.succ(c) {
            let g2 = g1 - self.arc(c, f);
            if g2 <= self.eps {
                break;
            }
            // f must lie in (d, a]: after d, up to and including a.
            if f != a && self.offset(a, f) <= off_d {
                continue;
            }
            let e = self.pred(f);
            let gain = g2 + self.arc(e, f) - self.arc(e, b);
            if gain > self.eps {
                return Some(([c, d, e, f], gain));
            }
        }
        None
    }

    /// The mirror search (arcs sharing heads): new arc e->b (e a cheap predecessor of b),
    /// then c->f (c a cheap predecessor of f = succ(e)), then a->d closes, a = pred(b).
    fn try_or3opt_in(&mut self, b: usize) -> bool {
        let a = self.pred(b);
        let g0 = self.arc(a, b);
        let found = self
            .nb
            .pred(b)
            .iter()
            .map(|&e| (e, g0 - self.arc(e, b)))
            .take_while(|&(_, g1)| g1 > self.eps)
            .filter(|&(e, _)| e != a)
            .find_map(|(e, g1)| self.close_or3opt_in(a, e, g1));
        self.apply_or3opt(a, b, found)
    }

    fn close_or3opt_in(&self, a: usize, e: usize, g1: f64) -> Option<([usize; 4], f64)> {
        let f = self.succ(e);
        let off_e = self.offset(a, e);
        let g1 = g1 + self.arc(e, f);
        for &c in self.nb.pred(f) {
            let g2 = g1 - self.arc(c, f);
            if g2 <= self.eps {
                break;
            }
            // c must lie in [b, e): d = succ(c) then starts a non-empty segment up to e.
            let off_c = self.offset(a, c);
            if off_c == 0 || off_c >= off_e {
                continue;
            }
            let d = self.succ(c);
            let gain = g2 + self.arc(c, d) - self.arc(a, d);
            if gain > self.eps {
                return Some(([c, d, e, f], gain));
            }
        }
        None
    }

    /// Moves the segment starting at `s1` (1..=max_len nodes) between u and succ(u),
    /// forward or reversed, with u from the predecessor lists of the segment's ends.
    fn try_or_opt(&mut self, s1: usize) -> bool {
        let max_len = self.moves.or_opt_max_len.min(self.n - 3);
        let p = self.pred(s1);
        let mut s_last = s1;
        let mut inner_fwd = 0.0;
        let mut inner_bwd = 0.0;
        for len in 1..=max_len {
            if len > 1 {
                let nx = self.succ(s_last);
                if nx == p {
                    break;
                }
                inner_fwd += self.arc(s_last, nx);
                inner_bwd += self.arc(nx, s_last);
                s_last = nx;
            }
            let nx = self.succ(s_last);
            let removed = self.arc(p, s1) + self.arc(s_last, nx) - self.arc(p, nx);
            if let Some((u, reversed, gain)) =
                self.best_insertion((s1, s_last, len, p), removed, inner_bwd - inner_fwd)
            {
                let v = self.succ(u);
                self.exchange(p, s_last, u);
                if reversed {
                    self.reverse(self.pos[s1], self.pos[s_last]);
                }
                self.cost -= gain;
                for x in [p, nx, s1, s_last, u, v] {
                    self.activate(x);
                }
                return true;
            }
        }
        false
    }

    /// The first improving insertion point u (segment goes between u and succ(u)),
    /// forward first, then reversed.
    fn best_insertion(
        &self,
        (s1, s_last, len, p): (usize, usize, usize, usize),
        removed: f64,
        reversal_extra: f64,
    ) -> Option<(usize, bool, f64)> {
        let outside = |u: usize| u != p && self.offset(s1, u) >= len;
        if let Some((u, gain)) = self.insertion(s1, s_last, removed, outside) {
            return Some((u, false, gain));
        }
        if len == 1 {
            return None;
        }
        self.insertion(s_last, s1, removed - reversal_extra, outside)
            .map(|(u, gain)| (u, true, gain))
    }

    /// First improving `u -> first ... last -> v` with u a cheap predecessor of `first`
    /// or v a cheap successor of `last`.
    fn insertion(
        &self,
        first: usize,
        last: usize,
        removed: f64,
        outside: impl Fn(usize) -> bool,
    ) -> Option<(usize, f64)> {
        // Positive-gain pruning (as in Lin-Kernighan): the list's new arc alone must cost
        // less than the arcs removed, so the sorted lists stop early.
        let via_pred = self
            .nb
            .pred(first)
            .iter()
            .take_while(move |&&u| removed - self.arc(u, first) > self.eps)
            .map(|&u| (u, self.succ(u)));
        let via_succ = self
            .nb
            .succ(last)
            .iter()
            .take_while(move |&&v| removed - self.arc(last, v) > self.eps)
            .map(|&v| (self.pred(v), v));
        via_pred
            .chain(via_succ)
            .filter(|&(u, _)| outside(u))
            .map(|(u, v)| {
                (
                    u,
                    removed - (self.arc(u, first) + self.arc(last, v) - self.arc(u, v)),
                )
            })
            .find(|&(_, gain)| gain > self.eps)
    }

    /// 2-opt `a b..c d` -> `a c..b d` with new arc a->c from a's successor list.
    fn try_two_opt(&mut self, a: usize) -> bool {
        let b = self.succ(a);
        if !self.symmetric && self.prefix_stale {
            self.rebuild_prefix();
        }
        let found = self.first_arcs(a, b).find_map(|(c, g1)| {
            let dn = self.succ(c);
            let mut gain = g1 + self.arc(c, dn) - self.arc(b, dn);
            if !self.symmetric {
                gain -= self.path_bwd(b, c) - self.path_fwd(b, c);
            }
            (gain > self.eps).then_some((c, dn, gain))
        });
        if let Some((c, dn, gain)) = found {
            self.reverse_path(b, c);
            self.cost -= gain;
            for v in [a, b, c, dn] {
                self.activate(v);
            }
            return true;
        }
        false
    }

    /// 2-opt `pc c..pa a` -> `pc pa..c a` with new arc c->a from a's predecessor list (the
    /// mirror of [`Self::try_two_opt`], finding moves its candidate lists miss).
    fn try_two_opt_in(&mut self, a: usize) -> bool {
        let pa = self.pred(a);
        if !self.symmetric && self.prefix_stale {
            self.rebuild_prefix();
        }
        let g0 = self.arc(pa, a);
        let found = self
            .nb
            .pred(a)
            .iter()
            .map(|&c| (c, g0 - self.arc(c, a)))
            .take_while(|&(_, g1)| g1 > self.eps)
            .filter(|&(c, _)| c != pa)
            .find_map(|(c, g1)| {
                let pc = self.pred(c);
                let mut gain = g1 + self.arc(pc, c) - self.arc(pc, pa);
                if !self.symmetric {
                    gain -= self.path_bwd(c, pa) - self.path_fwd(c, pa);
                }
                (gain > self.eps).then_some((c, pc, gain))
            });
        let Some((c, pc, gain)) = found else {
            return false;
        };
        self.reverse_path(c, pa);
        self.cost -= gain;
        for v in [a, pa, c, pc] {
            self.activate(v);
        }
        true
    }

    /// New arcs a -> x from a's successor list with positive partial gain
    /// g1 = cost(a, b) - cost(a, x), b = succ(a) (the list is sorted, so it stops early).
    fn first_arcs(&self, a: usize, b: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let g0 = self.arc(a, b);
        self.nb
            .succ(a)
            .iter()
            .map(move |&x| (x, g0 - self.arc(a, x)))
            .take_while(|&(_, g1)| g1 > self.eps)
            .filter(move |&(x, _)| x != b)
    }

    fn rebuild_prefix(&mut self) {
        let (mut f, mut b) = (0.0, 0.0);
        for p in 0..self.n {
            self.fwd[p] = f;
            self.bwd[p] = b;
            if p + 1 < self.n {
                f += self.arc(self.tour[p], self.tour[p + 1]);
                b += self.arc(self.tour[p + 1], self.tour[p]);
            }
        }
        self.prefix_stale = false;
    }

    /// Cost of the path from x forward to y.
    fn path_fwd(&self, x: usize, y: usize) -> f64 {
        let closing = self.arc(self.tour[self.n - 1], self.tour[0]);
        self.path_from_prefix(&self.fwd, closing, x, y)
    }

    /// Cost of the same path traversed backwards (y to x).
    fn path_bwd(&self, x: usize, y: usize) -> f64 {
        let closing = self.arc(self.tour[0], self.tour[self.n - 1]);
        self.path_from_prefix(&self.bwd, closing, x, y)
    }

    /// Path cost from a prefix-sum array, going through the closing arc if it wraps.
    fn path_from_prefix(&self, prefix: &[f64], closing: f64, x: usize, y: usize) -> f64 {
        let (i, j) = (self.pos[x], self.pos[y]);
        if i <= j {
            prefix[j] - prefix[i]
        } else {
            prefix[self.n - 1] - prefix[i] + closing + prefix[j]
        }
    }

    /// Reverses the path from x forward to y. On symmetric costs the complement may be
    /// reversed instead (same cycle traversed the other way, same cost) when shorter.
    fn reverse_path(&mut self, x: usize, y: usize) {
        let len = self.offset(x, y) + 1;
        if self.symmetric && 2 * len > self.n {
            let (i, j) = (self.pos[self.succ(y)], self.pos[self.pred(x)]);
            self.reverse(i, j);
        } else {
            self.reverse(self.pos[x], self.pos[y]);
        }
    }

    /// Reverses tour positions i..=j (cyclically forward from i).
    fn reverse(&mut self, i: usize, j: usize) {
        let n = self.n;
        let len = (j + n - i) % n + 1;
        let (mut l, mut r) = (i, j);
        for _ in 0..len / 2 {
            self.tour.swap(l, r);
            self.pos[self.tour[l]] = l;
            self.pos[self.tour[r]] = r;
            l = if l + 1 == n { 0 } else { l + 1 };
            r = if r == 0 { n - 1 } else { r - 1 };
        }
        self.prefix_stale = true;
    }

    /// Segment exchange: `a [b..c] [d..e] f` -> `a [d..e] [b..c] f`, where b = succ(a),
    /// d = succ(c), f = succ(e), and a, c, e are in tour order. On a cycle the three
    /// segments (b..c, d..e, f..a) can be rotated by swapping any two adjacent ones, so the
    /// longest stays in place: O(n - longest) work.
    pub(crate) fn exchange(&mut self, a: usize, c: usize, e: usize) {
        let n = self.n;
        let start = self.pos[a] + 1;
        let lb = self.offset(a, c);
        let lc = self.offset(c, e);
        let la = n - lb - lc;
        let (s, l1, l2) = if la >= lb && la >= lc {
            (start, lb, lc)
        } else if lb >= lc {
            (start + lb, lc, la)
        } else {
            (start + lb + lc, la, lb)
        };
        self.buf.clear();
        for q in l1..l1 + l2 {
            self.buf.push(self.tour[(s + q) % n]);
        }
        for q in 0..l1 {
            self.buf.push(self.tour[(s + q) % n]);
        }
        for q in 0..l1 + l2 {
            let v = self.buf[q];
            let p = (s + q) % n;
            self.tour[p] = v;
            self.pos[v] = p;
        }
        self.prefix_stale = true;
    }

    /// Recomputes the tour cost from the matrix (removes accumulated rounding).
    pub(crate) fn exact_cost(&self) -> f64 {
        let n = self.n;
        (0..n)
            .map(|p| self.arc(self.tour[p], self.tour[(p + 1) % n]))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    fn euclidean(n: usize, seed: u64) -> CostMatrix {
        let mut rng = crate::rng::seeded(seed);
        let pts: Vec<(f64, f64)> = (0..n)
            .map(|_| (rng.gen_range(0.0..100.0), rng.gen_range(0.0..100.0)))
            .collect();
        CostMatrix::from_fn(n, |i, j| {
            ((pts[i].0 - pts[j].0).powi(2) + (pts[i].1 - pts[j].1).powi(2)).sqrt()
        })
        .unwrap()
    }

    fn local_optimum(costs: &CostMatrix, moves: MoveSet) -> (f64, f64) {
        let nb = Neighbors::build(costs, 8);
        let start: Vec<usize> = (0..costs.n()).collect();
        let mut engine = Engine::new(costs, &nb, moves, &start);
        engine.activate_all();
        assert!(engine.optimize(&Budget::default()));
        (engine.cost, engine.exact_cost())
    }

    #[test]
    fn lin_kernighan_keeps_the_incremental_cost_exact_and_helps() {
        let (mut with_lk, mut without) = (0.0, 0.0);
        for seed in 0..6 {
            let costs = euclidean(120, seed);
            let (cost, exact) = local_optimum(&costs, MoveSet::default());
            assert!((cost - exact).abs() < 1e-6 * exact, "{cost} vs {exact}");
            with_lk += exact;
            let only_lk = MoveSet {
                or3opt: false,
                or_opt: false,
                ..MoveSet::default()
            };
            let (cost, exact) = local_optimum(&costs, only_lk);
            assert!((cost - exact).abs() < 1e-6 * exact, "{cost} vs {exact}");
            without += local_optimum(
                &costs,
                MoveSet {
                    lk_depth: 0,
                    ..MoveSet::default()
                },
            )
            .1;
        }
        assert!(with_lk < without, "{with_lk} vs {without}");
    }
}
