//! Deterministic seed derivation.
//!
//! A run is a pure function of (scene, seed, config): every random stream is
//! seeded from the run's seed and a stream name, so adding a new stream never
//! shifts the numbers of the existing ones.

/// Derives an independent 64-bit seed for the named stream (FNV-1a over the
/// name, mixed with the base seed by SplitMix64's finaliser).
pub fn derive_seed(base: u64, stream: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in stream.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    splitmix64(base ^ h)
}

/// SplitMix64's output function: a bijective 64-bit mixer.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_and_are_stable() {
        assert_ne!(derive_seed(1, "gps"), derive_seed(1, "wind"));
        assert_ne!(derive_seed(1, "gps"), derive_seed(2, "gps"));
        assert_eq!(derive_seed(7, "gps"), derive_seed(7, "gps"));
    }
}
