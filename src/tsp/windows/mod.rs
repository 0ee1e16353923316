//! Time windows: the schedule of a tour, and the search that keeps the windows.
//!
//! [`TimeWindows`] is the problem's timing (travel times in seconds, service times,
//! windows, a return deadline), separate from the [`super::CostMatrix`] the tour is
//! optimised for (stage 2's learned costs, or a TSPTW's distances). Times are seconds after
//! the departure from the depot (node 0) at time 0.
//!
//! The solver's objective with windows is lexicographic by default: first the tour's time
//! warp (zero exactly when every window is kept, see [`segment`]), then the cost. With a
//! lateness weight λ ([`TimeWindows::with_lateness_weight`]) it is `cost + λ · warp`
//! instead: lateness is traded against the cost. [`schedule`] is the rule book the answer
//! is reported by.

mod detour;
pub mod schedule;
mod search;
pub(crate) mod segment;

pub use detour::detour_late_stops;
pub use schedule::{Schedule, Visit};
pub use search::{WindowSearch, WindowSearchConfig};

use super::{CostMatrix, TspError};

/// The timing of a tour: travel times, service times and windows per node (node 0 is the
/// depot), and the latest return to the depot. Built only through [`TimeWindows::new`].
#[derive(Debug, Clone, PartialEq)]
pub struct TimeWindows {
    pub(crate) times: CostMatrix,
    pub(crate) service: Vec<f64>,
    /// Earliest start of service (0 for a node without a window: the vehicle leaves at 0).
    pub(crate) open: Vec<f64>,
    /// Latest start of service (infinite without a window).
    pub(crate) close: Vec<f64>,
    pub(crate) return_by: f64,
    windowed: usize,
    /// Cost per second of time warp; `None`: lexicographic (warp first).
    lateness_weight: Option<f64>,
}

impl TimeWindows {
    /// `service[v]` seconds at node v (the depot's is ignored: it has no service),
    /// `windows[v]` = `(open, close)` or none, `return_by` the latest return (none: no
    /// limit). The depot's own window is not used for the departure (always at 0).
    pub fn new(
        times: CostMatrix,
        service: Vec<f64>,
        windows: Vec<Option<(f64, f64)>>,
        return_by: Option<f64>,
    ) -> Result<Self, TspError> {
        let n = times.n();
        if service.len() != n || windows.len() != n {
            return Err(TspError::WindowsShape {
                n,
                service: service.len(),
                windows: windows.len(),
            });
        }
        let mut service = service;
        if let Some(node) = service.iter().position(|s| !s.is_finite() || *s < 0.0) {
            return Err(TspError::BadWindow { node });
        }
        if n > 0 {
            service[0] = 0.0;
        }
        let mut open = vec![0.0; n];
        let mut close = vec![f64::INFINITY; n];
        let mut windowed = 0;
        for (v, window) in windows.iter().enumerate().skip(1) {
            if let Some((a, b)) = *window {
                if a.is_nan() || b.is_nan() || a > b || a == f64::INFINITY {
                    return Err(TspError::BadWindow { node: v });
                }
                open[v] = a;
                close[v] = b;
                windowed += 1;
            }
        }
        let return_by = return_by.unwrap_or(f64::INFINITY);
        if return_by.is_nan() {
            return Err(TspError::BadWindow { node: 0 });
        }
        if return_by.is_finite() {
            windowed += 1;
        }
        if times.as_slice().iter().any(|t| t.is_nan() || *t < 0.0) {
            return Err(TspError::NegativeTime);
        }
        Ok(TimeWindows {
            times,
            service,
            open,
            close,
            return_by,
            windowed,
            lateness_weight: None,
        })
    }

    /// The search minimises `cost + weight · warp` instead of warp first: a second late
    /// costs `weight` units of the cost matrix. `weight` must be finite and positive.
    pub fn with_lateness_weight(mut self, weight: f64) -> Result<Self, TspError> {
        if !(weight.is_finite() && weight > 0.0) {
            return Err(TspError::BadLatenessWeight { weight });
        }
        self.lateness_weight = Some(weight);
        Ok(self)
    }

    /// The cost of a second of time warp, when lateness is weighed rather than first.
    pub fn lateness_weight(&self) -> Option<f64> {
        self.lateness_weight
    }

    pub fn n(&self) -> usize {
        self.times.n()
    }

    /// True when some node (or the return) has a window: only then can a tour be late.
    pub fn constrains(&self) -> bool {
        self.windowed > 0
    }

    pub fn times(&self) -> &CostMatrix {
        &self.times
    }

    /// The schedule of `tour` (a permutation of 0..n starting at 0).
    pub fn schedule(&self, tour: &[usize]) -> Schedule {
        Schedule::of(tour, self)
    }
}
