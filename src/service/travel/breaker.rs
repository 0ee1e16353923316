//! A circuit breaker in front of the road-routing engine: after `failures` failed requests
//! in a row it opens, and for `open_for` every request fails at once without touching the
//! network (a dead engine then costs microseconds, not a timeout per block per route); then
//! one probe is let through (half open), whose outcome closes or reopens it.

use std::sync::Mutex;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Closed {
        failures: u32,
    },
    Open {
        until: Instant,
    },
    /// One probe is in flight; everyone else is refused until it reports, or until
    /// `until` (a probe whose route was dropped never reports: another may go then).
    HalfOpen {
        until: Instant,
    },
}

#[derive(Debug)]
pub struct Breaker {
    failures: u32,
    open_for: Duration,
    state: Mutex<State>,
}

impl Breaker {
    /// Opens after `failures` (at least 1) failures in a row, for `open_for`.
    pub fn new(failures: u32, open_for: Duration) -> Self {
        Breaker {
            failures: failures.max(1),
            open_for,
            state: Mutex::new(State::Closed { failures: 0 }),
        }
    }

    fn state(&self) -> std::sync::MutexGuard<'_, State> {
        // A poisoned lock only means a panic elsewhere mid-update of a Copy value: keep it.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Whether a request may go out now (`false`: fail it at once).
    pub fn allow(&self, now: Instant) -> bool {
        let mut state = self.state();
        match *state {
            State::Closed { .. } => true,
            State::Open { until } | State::HalfOpen { until } if now >= until => {
                *state = State::HalfOpen {
                    until: now + self.open_for,
                };
                true
            }
            State::Open { .. } | State::HalfOpen { .. } => false,
        }
    }

    pub fn success(&self) {
        *self.state() = State::Closed { failures: 0 };
    }

    pub fn failure(&self, now: Instant) {
        let mut state = self.state();
        *state = match *state {
            State::Closed { failures } if failures + 1 < self.failures => State::Closed {
                failures: failures + 1,
            },
            _ => State::Open {
                until: now + self.open_for,
            },
        };
    }

    /// Open (or probing): what GET /metrics shows as `routelore_osrm_breaker_open`.
    pub fn is_open(&self) -> bool {
        !matches!(*self.state(), State::Closed { .. })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opens_after_failures_in_a_row_and_probes_once_after_the_pause() {
        let t0 = Instant::now();
        let b = Breaker::new(3, Duration::from_secs(5));
        b.failure(t0);
        b.failure(t0);
        b.success();
        b.failure(t0);
        b.failure(t0);
        assert!(b.allow(t0) && !b.is_open(), "a success resets the count");
        b.failure(t0);
        assert!(b.is_open());
        assert!(!b.allow(t0 + Duration::from_secs(4)));
        let later = t0 + Duration::from_secs(5);
        assert!(b.allow(later), "one probe after the pause");
        assert!(!b.allow(later), "only one");
        let lost = later + Duration::from_secs(5);
        assert!(
            b.allow(lost),
            "a probe that never reported is replaced after the pause"
        );
        b.failure(later);
        assert!(
            !b.allow(later + Duration::from_secs(1)),
            "a failed probe reopens"
        );
        assert!(b.allow(later + Duration::from_secs(5)));
        b.success();
        assert!(b.allow(later + Duration::from_secs(5)) && !b.is_open());
    }
}
