//! Time-warp summaries of node sequences (Vidal, Crainic, Gendreau and Prins, "A hybrid
//! genetic algorithm with adaptive diversity management for a large class of vehicle
//! routing problems with time-windows", Computers & Operations Research 40(1), 2013).
//!
//! A sequence's summary holds what its schedule needs from the outside: its duration
//! (travel, service and waiting), its time warp (how far the vehicle would have to go back
//! in time to start every service by its window's end), and the earliest and latest start
//! of its first service that achieve that duration and warp. Two summaries join in O(1)
//! (associatively), so a move that cuts a tour into pieces is priced from the pieces'
//! summaries: prefix summaries (forward, from the depot) and suffix summaries (backward,
//! to the return) per position, and pieces grown one node at a time while scanning.
//!
//! Time warp is zero exactly when no service starts after its window's end, i.e. when the
//! tour keeps every window under the schedule rules of [`super::schedule`].

use super::TimeWindows;

/// The summary of a sequence of nodes (first..=last).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Segment {
    pub(crate) first: usize,
    pub(crate) last: usize,
    /// Travel + service + waiting, from the first service's start to the last's end.
    pub(crate) duration: f64,
    pub(crate) warp: f64,
    /// Earliest and latest start of the first service with that duration and warp.
    pub(crate) earliest: f64,
    pub(crate) latest: f64,
}

impl Segment {
    /// One node on its own: its service time, no warp, its window.
    #[inline]
    pub(crate) fn node(w: &TimeWindows, v: usize) -> Segment {
        Segment {
            first: v,
            last: v,
            duration: w.service[v],
            warp: 0.0,
            earliest: w.open[v],
            latest: w.close[v],
        }
    }

    /// The vehicle leaving the depot (node 0) at time 0: no service, no freedom.
    #[inline]
    pub(crate) fn departure() -> Segment {
        Segment {
            first: 0,
            last: 0,
            duration: 0.0,
            warp: 0.0,
            earliest: 0.0,
            latest: 0.0,
        }
    }

    /// The return to the depot: it must arrive by `return_by`; arriving early is fine.
    #[inline]
    pub(crate) fn arrival(w: &TimeWindows) -> Segment {
        Segment {
            first: 0,
            last: 0,
            duration: 0.0,
            warp: 0.0,
            earliest: f64::NEG_INFINITY,
            latest: w.return_by,
        }
    }

    /// `self` then `next`, with the travel between them.
    #[inline]
    pub(crate) fn join(&self, next: &Segment, w: &TimeWindows) -> Segment {
        let travel = w.times.cost(self.last, next.first);
        let delta = self.duration - self.warp + travel;
        let wait = (next.earliest - delta - self.latest).max(0.0);
        let warp = (self.earliest + delta - next.latest).max(0.0);
        Segment {
            first: self.first,
            last: next.last,
            duration: self.duration + next.duration + travel + wait,
            warp: self.warp + next.warp + warp,
            earliest: (next.earliest - delta).max(self.earliest) - wait,
            latest: (next.latest - delta).min(self.latest) + warp,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tsp::windows::schedule::Schedule;
    use crate::tsp::CostMatrix;
    use proptest::prelude::*;

    fn windows(n: usize, seed: u64) -> TimeWindows {
        use rand::Rng as _;
        let mut rng = crate::rng::seeded(seed);
        let times = CostMatrix::from_fn(n, |_, _| rng.gen_range(1.0..50.0)).unwrap();
        let mut spec = Vec::new();
        for _ in 0..n {
            let open: f64 = rng.gen_range(0.0..300.0);
            spec.push(rng.gen_bool(0.7).then(|| (open, open + rng.gen_range(0.0..120.0))));
        }
        spec[0] = None;
        let service: Vec<f64> = (0..n)
            .map(|v| if v == 0 { 0.0 } else { rng.gen_range(0.0..20.0) })
            .collect();
        let return_by = rng.gen_bool(0.5).then(|| rng.gen_range(100.0..800.0));
        TimeWindows::new(times, service, spec, return_by).unwrap()
    }

    fn summary(w: &TimeWindows, tour: &[usize]) -> Segment {
        let mut s = Segment::departure();
        for &v in &tour[1..] {
            s = s.join(&Segment::node(w, v), w);
        }
        s.join(&Segment::arrival(w), w)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Joining is associative, and the whole tour's warp is zero exactly when the
        /// schedule rules find no late stop (and positive when they do).
        #[test]
        fn joins_are_associative_and_warp_matches_lateness(n in 2usize..12, seed in 0u64..500, cut in 1usize..11) {
            let w = windows(n, seed);
            let tour: Vec<usize> = (0..n).collect();
            let left = summary(&w, &tour);
            let cut = cut.min(n - 1).max(1);
            let mut a = Segment::departure();
            for &v in &tour[1..cut] { a = a.join(&Segment::node(&w, v), &w); }
            let mut b = Segment::node(&w, tour[cut]);
            for &v in &tour[cut + 1..] { b = b.join(&Segment::node(&w, v), &w); }
            let right = a.join(&b.join(&Segment::arrival(&w), &w), &w);
            prop_assert!((left.warp - right.warp).abs() < 1e-6);
            prop_assert!((left.duration - right.duration).abs() < 1e-6);
            let schedule = Schedule::of(&tour, &w);
            prop_assert_eq!(left.warp > 1e-9, schedule.total_late_s > 1e-9);
            if left.warp <= 1e-9 {
                // No warp: the duration is the schedule's return time.
                prop_assert!((left.duration - schedule.duration_s).abs() < 1e-6);
            }
        }
    }
}
