//! Random streams derived from (master seed, item index, stream tag).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Stream tag of the risk-ratio bootstrap ("BOOTSTRP" in ASCII).
pub const BOOTSTRAP_STREAM: u64 = 0x424F_4F54_5354_5250;

/// One SplitMix64 step: a bijective 64-bit mix with good avalanche.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of the stream for item `index` of stream `tag` under `master`.
///
/// Chained SplitMix64 so that neighbouring indices, tags and seeds give unrelated streams.
pub fn stream_seed(master: u64, index: u64, tag: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(master) ^ index) ^ tag)
}

/// A ChaCha8 generator for item `index` of stream `tag` under `master`.
pub fn stream_rng(master: u64, index: u64, tag: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(stream_seed(master, index, tag))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // Reference: the first outputs of Vigna's splitmix64.c with state 0 are
        // 0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4 (state advances by the golden gamma each call,
        // which is what `splitmix64(k * gamma)` computes for k = 0, 1).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn streams_differ_by_index_tag_and_seed() {
        let base = stream_seed(1, 2, 3);
        assert_ne!(base, stream_seed(1, 3, 3));
        assert_ne!(base, stream_seed(1, 2, 4));
        assert_ne!(base, stream_seed(2, 2, 3));
        assert_eq!(base, stream_seed(1, 2, 3));
    }
}
