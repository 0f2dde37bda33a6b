//! Seeds of every random stream: a run's seed, an index (an episode, an iteration, an epoch) and a purpose,
//! mixed into one well-spread seed, so that each stream depends on these three alone and not on the order or the
//! thread that draws it.

/// A well-mixed seed for stream `purpose` of episode `k` of a run with seed `seed` (splitmix64).
pub fn derive(seed: u64, k: u64, purpose: u64) -> u64 {
    let mut z = seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ purpose.wrapping_mul(0xD1B5_4A32_D192_ED03);
    for _ in 0..2 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
    }
    z
}

#[cfg(test)]
mod tests {
    use super::derive;

    #[test]
    fn streams_differ_by_index_and_purpose() {
        let a = derive(7, 0, 1);
        assert_ne!(a, derive(7, 1, 1));
        assert_ne!(a, derive(7, 0, 2));
        assert_ne!(a, derive(8, 0, 1));
        assert_eq!(a, derive(7, 0, 1));
    }
}
