//! Deterministic random streams: every stream derives from (master seed, the encounter's global
//! index, a stream tag), never from thread identity or shared state, so results are bitwise
//! identical at any thread count and between sharded and unsharded runs.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What a random stream is used for; each tag gives an independent stream per encounter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u64)]
pub enum StreamTag {
    /// The intruder's NACp category (drawn once per encounter).
    IntruderNacp = 1,
    /// Surveillance noise of the measurements made by the ownship's system.
    OwnSurveillance = 2,
    /// Surveillance noise of the measurements made by the intruder's system.
    IntruderSurveillance = 3,
    /// Belief samples drawn from the ownship system's tracker.
    OwnBelief = 4,
    /// Belief samples drawn from the intruder system's tracker.
    IntruderBelief = 5,
    /// The ownship pilot's response (delays, non-response).
    OwnPilot = 6,
    /// The intruder pilot's response.
    IntruderPilot = 7,
    /// Sampled altimetry biases (only in [`crate::AltimetryMode::Sampled`]).
    Altimetry = 8,
}

/// SplitMix64 finaliser: a bijective mix of 64 bits with good avalanche.
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 64-bit seed of the stream `tag` of encounter `index` under `master_seed`.
pub fn stream_seed(master_seed: u64, index: u64, tag: StreamTag) -> u64 {
    // Chained mixing (not xor of the inputs) so that (seed, index, tag) triples never collide
    // by symmetry.
    splitmix64(splitmix64(splitmix64(master_seed) ^ index) ^ (tag as u64))
}

/// The random generator of the stream `tag` of encounter `index` under `master_seed`.
pub fn stream_rng(master_seed: u64, index: u64, tag: StreamTag) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(stream_seed(master_seed, index, tag))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn splitmix_known_answer() {
        // Reference value of the SplitMix64 sequence seeded with 0 (first output), as published
        // with the algorithm (Vigna): 0xE220A8397B1DCDAF.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn streams_differ_by_index_and_tag_and_repeat() {
        let a: u64 = stream_rng(7, 3, StreamTag::OwnSurveillance).random();
        let b: u64 = stream_rng(7, 3, StreamTag::OwnSurveillance).random();
        let c: u64 = stream_rng(7, 4, StreamTag::OwnSurveillance).random();
        let d: u64 = stream_rng(7, 3, StreamTag::IntruderSurveillance).random();
        let e: u64 = stream_rng(8, 3, StreamTag::OwnSurveillance).random();
        assert_eq!(a, b);
        assert!(a != c && a != d && a != e && c != d);
    }
}
