//! The service's one way to take a `std` mutex.

use std::sync::{Mutex, MutexGuard, PoisonError};

/// Locks `mutex`, also after a thread panicked while holding it: what the service keeps
/// behind these mutexes (statuses, progress, maps of running work) is whole after each
/// write, so a panic elsewhere must not take the server's shared state down with it.
pub fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    mutex.lock().unwrap_or_else(PoisonError::into_inner)
}
