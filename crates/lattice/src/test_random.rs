//! The unit tests' reproducible random numbers.

/// A linear congruential generator (Knuth's MMIX constants) from `seed`: each call steps it
/// and returns the state, whose high bits are the random ones.
pub(crate) fn lcg(mut seed: u64) -> impl FnMut() -> u64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        seed
    }
}
