//! Seeded randomness. Every random choice in routelore draws from an RNG built here from an
//! explicit seed, so the same input and seed give the same output.
//!
//! The generator is named, not "whatever rand calls small": `Xoshiro256PlusPlus` from
//! `rand_xoshiro`, seeded from a `u64` through SplitMix64 as that crate documents. Its
//! output for a seed is part of that crate's contract, so a model trained today trains the
//! same after a dependency update and on another platform (rand documents `SmallRng` as
//! not reproducible across either). The golden-value test in `learn::training` pins it.

use rand::SeedableRng;

/// The RNG used throughout the core.
pub type Rng = rand_xoshiro::Xoshiro256PlusPlus;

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

/// The stream index of a name: 64-bit FNV-1a over its UTF-8 bytes (offset basis
/// 0xcbf29ce484222325, prime 0x100000001b3). Stable by definition, unlike std's hashers,
/// which are randomised per process or free to change between releases.
pub fn name_stream(name: &str) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for byte in name.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// The seed of a station's work: `derive_seed(seed, name_stream(code))`. It depends on the
/// station's code alone, never on which other stations are trained or in what order.
pub fn station_seed(seed: u64, code: &str) -> u64 {
    derive_seed(seed, name_stream(code))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    #[test]
    fn the_generator_and_the_seeds_are_pinned() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(name_stream(""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(name_stream("a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(name_stream("foobar"), 0x8594_4171_f739_67e8);
        // Golden values: a change here changes every route and model.
        let mut rng = seeded(0);
        let first: Vec<u64> = (0..3).map(|_| rng.next_u64()).collect();
        assert_eq!(first, GOLDEN_SEED_0);
        assert_eq!(station_seed(0, "DLA3"), station_seed(0, "DLA3"));
        assert_ne!(station_seed(0, "DLA3"), station_seed(0, "DSE2"));
    }

    const GOLDEN_SEED_0: [u64; 3] = [
        5_987_356_902_031_041_503,
        7_051_070_477_665_621_255,
        6_633_766_593_972_829_180,
    ];
}
