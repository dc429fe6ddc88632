//! The byte-level fuzzing helpers the parsers' fuzz targets share (issue 23): the proptest
//! configuration (`PROPTEST_CASES`, default 2,000; `scripts/fuzz.sh` runs more) and mutations
//! of a valid input (bits flipped, bytes set, truncated, deleted, inserted, spliced).

use proptest::prelude::*;
use proptest::sample::Index;

/// The cases of a fuzz target: `PROPTEST_CASES` (default 2,000), no failure files.
pub fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_000);
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// One byte-level change of an input.
#[derive(Debug, Clone)]
pub enum Mutation {
    /// Flip one bit of a byte.
    Flip(Index, u8),
    /// Set a byte.
    Set(Index, u8),
    /// Cut the input at a point.
    Truncate(Index),
    /// Delete up to this many bytes from a point.
    Delete(Index, usize),
    /// Insert bytes at a point.
    Insert(Index, Vec<u8>),
    /// A run of the input copied over another place (the input spliced with itself).
    Splice(Index, Index, usize),
}

/// One mutation, bit flips the most likely.
pub fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        3 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        2 => (any::<Index>(), any::<u8>()).prop_map(|(i, v)| Mutation::Set(i, v)),
        1 => any::<Index>().prop_map(Mutation::Truncate),
        1 => (any::<Index>(), 1usize..64).prop_map(|(i, n)| Mutation::Delete(i, n)),
        1 => (any::<Index>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(i, b)| Mutation::Insert(i, b)),
        1 => (any::<Index>(), any::<Index>(), 1usize..256)
            .prop_map(|(a, b, n)| Mutation::Splice(a, b, n)),
    ]
}

/// Applies one mutation to `bytes` (a no-op where it cannot apply, e.g. to an empty input).
pub fn apply(bytes: &mut Vec<u8>, m: &Mutation) {
    let len = bytes.len();
    match m {
        Mutation::Flip(i, bit) if len > 0 => bytes[i.index(len)] ^= 1 << bit,
        Mutation::Set(i, v) if len > 0 => bytes[i.index(len)] = *v,
        Mutation::Truncate(i) => bytes.truncate(i.index(len + 1)),
        Mutation::Delete(i, n) if len > 0 => {
            let k = i.index(len);
            bytes.drain(k..(k + n).min(len));
        }
        Mutation::Insert(i, b) => {
            let k = i.index(len + 1);
            bytes.splice(k..k, b.iter().copied());
        }
        Mutation::Splice(a, b, n) if len > 0 => {
            let from = a.index(len);
            let run = bytes[from..(from + n).min(len)].to_vec();
            let to = b.index(len);
            let end = (to + run.len()).min(len);
            bytes.splice(to..end, run);
        }
        _ => {}
    }
}

/// One to five mutations, applied in order.
pub fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    prop::collection::vec(mutation(), 1..6)
}
