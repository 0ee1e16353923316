//! Keeping windows by detours: only the late stops move.
//!
//! The window search ([`super::WindowSearch`]) re-optimises the whole tour against cost and
//! lateness together, so keeping one window can re-order dozens of stops. Drivers keep an
//! opening-hours window the other way: they drive their usual order and make a detour for
//! the stop that closes early (docs/research/2026-12-25-issue-26-training-under-windows.md,
//! "Why the default hurt on real windows"). [`detour_late_stops`] does that to a tour: it
//! moves one late stop at a time to the position where the objective (`cost + λ·warp`, or
//! warp first without a weight) is lowest, and stops when no such move improves it. Every
//! other stop keeps its relative order.

use super::segment::Segment;
use super::TimeWindows;
use crate::tsp::CostMatrix;

/// Below this, two objective values are the same (float noise of the sums).
const EPS: f64 = 1e-9;

/// `tour` (starting at the depot 0) with its late stops moved, one at a time, to their best
/// positions under `w`'s objective, until no move of a late stop improves it. At most one
/// round per node, so the loop ends even on ties.
pub fn detour_late_stops(tour: &[usize], costs: &CostMatrix, w: &TimeWindows) -> Vec<usize> {
    let mut tour = tour.to_vec();
    if tour.len() <= 2 || !w.constrains() {
        return tour;
    }
    for _ in 0..tour.len() {
        let late: Vec<usize> = w
            .schedule(&tour)
            .visits
            .iter()
            .filter(|v| v.late_s > 0.0)
            .map(|v| v.node)
            .collect();
        let current = value(w, costs.tour_cost(&tour), warp(&tour, w));
        let mut best: Option<((f64, f64), Vec<usize>)> = None;
        for &stop in &late {
            let (moved, v) = best_position(&tour, stop, costs, w);
            if better(v, current) && best.as_ref().is_none_or(|(b, _)| better(v, *b)) {
                best = Some((v, moved));
            }
        }
        match best {
            Some((_, moved)) => tour = moved,
            None => break,
        }
    }
    tour
}

/// The objective as a pair compared lexicographically: (warp, cost) without a weight,
/// (0, cost + λ·warp) with one.
fn value(w: &TimeWindows, cost: f64, warp: f64) -> (f64, f64) {
    match w.lateness_weight() {
        Some(l) => (0.0, cost + l * warp),
        None => (warp, cost),
    }
}

fn better(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 < b.0 - EPS || (a.0 <= b.0 + EPS && a.1 < b.1 - EPS)
}

fn warp(tour: &[usize], w: &TimeWindows) -> f64 {
    let mut s = Segment::departure();
    for &v in &tour[1..] {
        s = s.join(&Segment::node(w, v), w);
    }
    s.join(&Segment::arrival(w), w).warp
}

/// `stop` taken out of `tour` and put back where the objective is lowest (ties: the
/// earliest position), with that objective. O(n): prefix and suffix summaries of the tour
/// without the stop, joined around it at each position.
fn best_position(
    tour: &[usize],
    stop: usize,
    costs: &CostMatrix,
    w: &TimeWindows,
) -> (Vec<usize>, (f64, f64)) {
    let rest: Vec<usize> = tour.iter().copied().filter(|&v| v != stop).collect();
    let m = rest.len();
    let base = costs.tour_cost(&rest);
    // prefix[k]: the depot's departure then rest[1..k]; suffix[k]: rest[k..] then the return.
    let mut prefix = Vec::with_capacity(m);
    let mut s = Segment::departure();
    prefix.push(s);
    for &v in &rest[1..] {
        s = s.join(&Segment::node(w, v), w);
        prefix.push(s);
    }
    let mut suffix = vec![Segment::arrival(w); m + 1];
    for k in (1..m).rev() {
        suffix[k] = Segment::node(w, rest[k]).join(&suffix[k + 1], w);
    }
    let node = Segment::node(w, stop);
    let mut best = (usize::MAX, (f64::INFINITY, f64::INFINITY));
    // Insert between rest[p-1] and rest[p] (rest[m] is the return to the depot).
    for p in 1..=m {
        let (a, b) = (rest[p - 1], if p < m { rest[p] } else { 0 });
        let cost = base - costs.cost(a, b) + costs.cost(a, stop) + costs.cost(stop, b);
        let warp = prefix[p - 1].join(&node, w).join(&suffix[p], w).warp;
        let v = value(w, cost, warp);
        if better(v, best.1) {
            best = (p, v);
        }
    }
    let mut moved = rest;
    moved.insert(best.0, stop);
    (moved, best.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn random_windows(n: usize, seed: u64) -> (CostMatrix, TimeWindows) {
        use rand::Rng as _;
        let mut rng = crate::rng::seeded(seed);
        let costs = CostMatrix::from_fn(n, |_, _| rng.gen_range(1.0..50.0)).unwrap();
        let times = CostMatrix::from_fn(n, |_, _| rng.gen_range(1.0..50.0)).unwrap();
        let windows = (0..n)
            .map(|v| {
                (v > 0 && rng.gen_bool(0.3)).then(|| {
                    let open: f64 = rng.gen_range(0.0..200.0);
                    (open, open + rng.gen_range(0.0..60.0))
                })
            })
            .collect();
        let service = (0..n).map(|_| rng.gen_range(0.0..10.0)).collect();
        (
            costs,
            TimeWindows::new(times, service, windows, None).unwrap(),
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The detoured tour is a tour from the depot, never worse on the objective than
        /// the one it started from, and a tour with no late stop is returned as it was.
        #[test]
        fn detours_never_worsen_the_objective(n in 3usize..14, seed in 0u64..1000, weighed in any::<bool>()) {
            let (costs, w) = random_windows(n, seed);
            let w = if weighed { w.with_lateness_weight(0.5).unwrap() } else { w };
            let tour: Vec<usize> = (0..n).collect();
            let out = detour_late_stops(&tour, &costs, &w);
            prop_assert!(crate::tsp::is_valid_tour(&out, n));
            prop_assert_eq!(out[0], 0);
            let before = value(&w, costs.tour_cost(&tour), warp(&tour, &w));
            let after = value(&w, costs.tour_cost(&out), warp(&out, &w));
            prop_assert!(!better(before, after), "{before:?} -> {after:?}");
            if w.schedule(&tour).total_late_s == 0.0 {
                prop_assert_eq!(out, tour);
            }
        }
    }

    /// Costs: stops on a line 0..n, 10 apart (the depot at 0); travel: 10 s between any
    /// two nodes, so any stop can be reached first; `windows` per node.
    fn line(n: usize, windows: Vec<Option<(f64, f64)>>) -> (CostMatrix, TimeWindows) {
        let costs = CostMatrix::from_fn(n, |i, j| 10.0 * (i as f64 - j as f64).abs()).unwrap();
        let times = CostMatrix::from_fn(n, |i, j| if i == j { 0.0 } else { 10.0 }).unwrap();
        let w = TimeWindows::new(times, vec![0.0; n], windows, None).unwrap();
        (costs, w)
    }

    #[test]
    fn a_late_stop_moves_and_the_others_keep_their_order() {
        let n = 8;
        let mut windows = vec![None; n];
        // Stop 7, last on the line, closes at 15 s: only first place keeps it.
        windows[7] = Some((0.0, 15.0));
        let (costs, w) = line(n, windows);
        let tour: Vec<usize> = (0..n).collect();
        let out = detour_late_stops(&tour, &costs, &w);
        assert_eq!(out, vec![0, 7, 1, 2, 3, 4, 5, 6]);
        assert_eq!(w.schedule(&out).total_late_s, 0.0);
    }

    #[test]
    fn the_weight_sets_how_far_a_late_stop_moves() {
        let n = 8;
        let mut windows = vec![None; n];
        windows[7] = Some((0.0, 15.0));
        let (costs, w) = line(n, windows);
        let tour: Vec<usize> = (0..n).collect();
        // Late by 55 s at the end. Swapping it with stop 6 costs nothing on the line and
        // saves 10 s; the front saves 55 s for 100 more cost, which only a heavy weight pays.
        let light = w.clone().with_lateness_weight(1.0).unwrap();
        let out = detour_late_stops(&tour, &costs, &light);
        assert_eq!(out, vec![0, 1, 2, 3, 4, 5, 7, 6]);
        assert!(light.schedule(&out).total_late_s > 0.0);
        let heavy = w.with_lateness_weight(100.0).unwrap();
        let out = detour_late_stops(&tour, &costs, &heavy);
        assert_eq!(out, vec![0, 7, 1, 2, 3, 4, 5, 6]);
    }

    #[test]
    fn a_tour_without_late_stops_is_unchanged() {
        let n = 6;
        let (costs, w) = line(n, vec![None, Some((0.0, 1e6)), None, None, None, None]);
        let tour = vec![0, 3, 1, 2, 5, 4];
        assert_eq!(detour_late_stops(&tour, &costs, &w), tour);
    }
}
