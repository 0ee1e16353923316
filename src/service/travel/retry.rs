//! How long to wait before retry `k` of an engine request: exponential backoff with full
//! jitter (a uniform draw below the doubled delay), so routes that failed together do not
//! retry together.

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::time::Duration;

/// The pause before retry `attempt` (1 for the first retry): uniform in
/// `[0, base * 2^(attempt-1)]`, capped at `cap`.
pub fn backoff(attempt: u32, base: Duration, cap: Duration, rng: &mut impl Rng) -> Duration {
    let ceiling = base
        .saturating_mul(1u32 << attempt.saturating_sub(1).min(16))
        .min(cap);
    ceiling.mul_f64(rng.gen::<f64>())
}

/// A generator for one fetch's jitter, seeded from the clock: jitter only has to differ
/// between concurrent fetches, not be reproducible.
pub fn jitter_rng() -> Xoshiro256PlusPlus {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    Xoshiro256PlusPlus::seed_from_u64(nanos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_its_ceiling_up_to_the_cap() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let ms = Duration::from_millis;
        for _ in 0..100 {
            assert!(backoff(1, ms(50), ms(1000), &mut rng) <= ms(50));
            assert!(backoff(3, ms(50), ms(1000), &mut rng) <= ms(200));
            assert!(backoff(30, ms(50), ms(1000), &mut rng) <= ms(1000));
        }
        let draws: Vec<_> = (0..10)
            .map(|_| backoff(2, ms(50), ms(1000), &mut rng))
            .collect();
        assert!(draws.windows(2).any(|w| w[0] != w[1]), "jittered");
    }
}
