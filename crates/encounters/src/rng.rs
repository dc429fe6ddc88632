//! Reproducible random streams: every stream is a pure function of (master seed, item index,
//! stream tag), never of the thread that draws it.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// SplitMix64 finaliser (Steele, Lea, Flood 2014): a bijective 64-bit mix.
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Stream tags used by this crate (distinct streams of one encounter).
pub mod tags {
    /// The encounter model's own sample (network, within-bin values, altitude).
    pub const MODEL: u64 = 0x454E_434F_554E_5445; // "ENCOUNTE"
    /// Ownship track of a paired (uncorrelated) encounter.
    pub const OWN_TRACK: u64 = 0x4F57_4E54_5241_434B; // "OWNTRACK"
    /// Intruder track of a paired encounter.
    pub const INTRUDER_TRACK: u64 = 0x494E_5452_5553_4552; // "INTRUSER"
    /// Pairing and geometry draws.
    pub const GEOMETRY: u64 = 0x4745_4F4D_4554_5259; // "GEOMETRY"
    /// Ownship track of an `uncor` pair (distinct from OpSuit's, so sets of different models
    /// with one seed are independent).
    pub const UNCOR_OWN_TRACK: u64 = 0x554E_434F_524F_574E; // "UNCOROWN"
    /// Intruder track of an `uncor` pair.
    pub const UNCOR_INTRUDER_TRACK: u64 = 0x554E_434F_5249_4E54; // "UNCORINT"
    /// The pairing draws of an `uncor` pair: altitude layers, VMD rejection, heading, HMD.
    pub const UNCOR_PAIRING: u64 = 0x554E_434F_5250_4149; // "UNCORPAI"
    /// The lead-time extension of an LLCEM track before the model's window (`extension = dbn`).
    pub const EXTENSION: u64 = 0x4C45_4144_5449_4D45; // "LEADTIME"
}

/// The ChaCha8 stream of item `index` under `master_seed` and `tag`.
pub fn stream_rng(master_seed: u64, index: u64, tag: u64) -> ChaCha8Rng {
    let key = splitmix64(master_seed ^ splitmix64(index ^ splitmix64(tag)));
    let mut seed = [0u8; 32];
    let mut state = key;
    for chunk in seed.chunks_mut(8) {
        state = splitmix64(state);
        chunk.copy_from_slice(&state.to_le_bytes());
    }
    ChaCha8Rng::from_seed(seed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn splitmix_known_values() {
        // Reference output of SplitMix64 seeded with 0: the first value is mix(0 + golden gamma).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn streams_differ_by_index_and_tag_and_repeat() {
        let a: u64 = stream_rng(1, 2, 3).random();
        assert_eq!(a, stream_rng(1, 2, 3).random::<u64>());
        assert_ne!(a, stream_rng(1, 3, 3).random::<u64>());
        assert_ne!(a, stream_rng(1, 2, 4).random::<u64>());
        assert_ne!(a, stream_rng(2, 2, 3).random::<u64>());
    }
}
