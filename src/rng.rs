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

/// The named stream indices of [`derive_seed`], one per random choice that derives its own
/// seed from a parent's. Each number is part of every route's and model's output: a new
/// stream takes a new number, and none of these changes.
pub mod stream {
    /// Routing, stage 1: the zone tour (of the route's seed).
    pub const ROUTE_ZONES: u64 = 1;
    /// Routing, stage 2: the stop tour, both directions alike; also `travel_time`'s tour.
    pub const ROUTE_STOPS: u64 = 2;
    /// Training a station (of its station seed): stage 1's perceptron.
    pub const TRAIN_STAGE1: u64 = 1;
    /// Training a station: the zone orders predicted for stage 2's examples.
    pub const TRAIN_ZONE_ORDERS: u64 = 2;
    /// Training a station: stage 2's perceptron.
    pub const TRAIN_STAGE2: u64 = 3;
    /// Training a station: validation's choice of settings.
    pub const TRAIN_VALIDATION: u64 = 4;
    /// Validation (of its own seed): the choice of stage 2's setting.
    pub const VALIDATION_STAGE2: u64 = 5;
    /// Validation (of its own seed): the choice of the lateness weight.
    pub const VALIDATION_LATENESS: u64 = 8;
    /// The time-window search's perturbations (of the TSP call's seed), after its seeded
    /// construction.
    pub const WINDOWS_SEARCH: u64 = 7;
    /// A perceptron's epoch `e` is shuffled with stream `EPOCH_SHUFFLE - e`: counting down
    /// from the top, clear of the per-route streams `0, 1, ...` of the same seed.
    pub const EPOCH_SHUFFLE: u64 = u64::MAX;
    /// Synthetic data: station `s`'s routes draw from stream `SYNTH_STATION_ROUTES + s` of
    /// the data set's seed, clear of the territories' streams `0..stations`.
    pub const SYNTH_STATION_ROUTES: u64 = 1_000_003;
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
        // The named streams keep the numbers they had when they were written inline.
        use stream::*;
        assert_eq!([ROUTE_ZONES, ROUTE_STOPS], [1, 2]);
        assert_eq!(
            [
                TRAIN_STAGE1,
                TRAIN_ZONE_ORDERS,
                TRAIN_STAGE2,
                TRAIN_VALIDATION
            ],
            [1, 2, 3, 4]
        );
        assert_eq!(
            [VALIDATION_STAGE2, WINDOWS_SEARCH, VALIDATION_LATENESS],
            [5, 7, 8]
        );
        assert_eq!([EPOCH_SHUFFLE, SYNTH_STATION_ROUTES], [u64::MAX, 1_000_003]);
    }

    const GOLDEN_SEED_0: [u64; 3] = [
        5_987_356_902_031_041_503,
        7_051_070_477_665_621_255,
        6_633_766_593_972_829_180,
    ];
}
