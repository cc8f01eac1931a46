//! Seeded random streams: one independent stream per (seed, particle, step), so that a rerun
//! reproduces every estimate exactly whatever the number of threads.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random generator used throughout the filter.
pub type FilterRng = ChaCha8Rng;

/// Stream id reserved for the resampling draw of a step.
pub const RESAMPLING_STREAM: u64 = u64::MAX;

/// SplitMix64 finalizer: a bijective mix of 64 bits.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator for `stream` (a particle index, or [`RESAMPLING_STREAM`]) at `step` under `seed`.
pub fn stream_rng(seed: u64, stream: u64, step: u64) -> FilterRng {
    let key = splitmix64(seed ^ splitmix64(stream ^ splitmix64(step)));
    let mut rng = ChaCha8Rng::seed_from_u64(key);
    rng.set_stream(stream);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream_rng(1, 2, 3).next_u64();
        assert_eq!(a, stream_rng(1, 2, 3).next_u64());
        assert_ne!(a, stream_rng(1, 3, 2).next_u64());
        assert_ne!(a, stream_rng(2, 2, 3).next_u64());
        assert_ne!(a, stream_rng(1, 2, 4).next_u64());
    }
}
