//! Seeded randomness. Every random choice in routelore draws from an RNG built here from an
//! explicit seed, so the same input and seed give the same output.

use rand::SeedableRng;

/// The RNG used throughout the core (fast, small state, deterministic for a seed).
pub type Rng = rand::rngs::SmallRng;

/// An RNG from a seed.
pub fn seeded(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// A child seed derived from a parent seed and a stream index (SplitMix64 finaliser), so
/// that parallel work gets independent, reproducible streams.
pub fn derive_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
