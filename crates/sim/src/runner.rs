//! The runner: an encounter set flown in parallel (rayon over encounter indices), results in
//! index order, bitwise identical at any thread count and between sharded and unsharded runs.

use crate::closed_loop::{Equipage, SimConfig, simulate_encounter};
use crate::error::SimError;
use crate::logic::AdvisoryLogic;
use crate::outcome::EncounterRecord;
use casx_encounters::Encounter;
use rayon::prelude::*;
use std::fmt;
use std::str::FromStr;

/// One shard of a set: shard `index` of `count` covers the contiguous index range
/// `[floor(index * n / count), floor((index + 1) * n / count))` of a set of `n` encounters, so
/// concatenating the shards' outputs in shard order gives the unsharded output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// 0-based shard number.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// The whole set as one shard.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// The index range of this shard in a set of `n` encounters.
    pub fn range(&self, n: u64) -> std::ops::Range<u64> {
        // u128 so that index * n cannot overflow.
        let at = |i: u64| (u128::from(i) * u128::from(n) / u128::from(self.count)) as u64;
        at(self.index)..at(self.index + 1)
    }
}

impl FromStr for Shard {
    type Err = SimError;

    /// Parse `I/N` with `0 <= I < N` (for example `0/4` .. `3/4`).
    fn from_str(text: &str) -> Result<Self, SimError> {
        let bad = |reason: &str| SimError::InvalidShard {
            text: text.to_string(),
            reason: reason.to_string(),
        };
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| bad("expected I/N, for example 0/4"))?;
        let index: u64 = i
            .trim()
            .parse()
            .map_err(|_| bad("I is not a non-negative integer"))?;
        let count: u64 = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a positive integer"))?;
        if count == 0 {
            return Err(bad("N must be at least 1"));
        }
        if index >= count {
            return Err(bad("I must be in 0..N (shards are numbered from 0)"));
        }
        Ok(Shard { index, count })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// Receives progress reports of a run (every method has a default that does nothing).
pub trait RunObserver: Sync {
    /// `done` of `total` encounters have been flown.
    fn progress(&self, done: u64, total: u64) {
        let _ = (done, total);
    }
}

/// An observer that ignores every report.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl RunObserver for NoObserver {}

/// Fly a batch of encounters in parallel; `first_index` is the set position of `encounters[0]`.
/// Records come back in input order whatever the thread count (the caller's rayon pool).
///
/// # Errors
/// The first (lowest-index) encounter error.
pub fn simulate_batch<L: AdvisoryLogic>(
    encounters: &[Encounter],
    first_index: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
) -> Result<Vec<EncounterRecord>, SimError> {
    encounters
        .par_iter()
        .enumerate()
        .map(|(i, e)| {
            simulate_encounter(e, first_index + i as u64, equipage, config, seed)
                .map(|run| run.record)
        })
        .collect()
}

/// Fly a stream of encounters in chunks of `chunk` (each chunk in parallel) and hand every
/// record, in index order, to `sink`. `first_index` is the set position of the first encounter
/// and `total` the number expected (for progress reports only).
///
/// # Errors
/// The first error of the stream, of an encounter, or of the sink, converted into `E`.
pub fn simulate_stream<L, I, E, F>(
    encounters: I,
    first_index: u64,
    total: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
    chunk: usize,
    observer: &dyn RunObserver,
    mut sink: F,
) -> Result<u64, E>
where
    L: AdvisoryLogic,
    I: IntoIterator<Item = Result<Encounter, E>>,
    E: From<SimError>,
    F: FnMut(&EncounterRecord) -> Result<(), E>,
{
    config.validate()?;
    let chunk = chunk.max(1);
    let mut iter = encounters.into_iter();
    let mut done = 0u64;
    let mut buffer = Vec::with_capacity(chunk);
    loop {
        buffer.clear();
        for item in iter.by_ref().take(chunk) {
            buffer.push(item?);
        }
        if buffer.is_empty() {
            break;
        }
        let records = simulate_batch(&buffer, first_index + done, equipage, config, seed)?;
        for r in &records {
            sink(r)?;
        }
        done += records.len() as u64;
        observer.progress(done, total);
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parse_shards() {
        assert_eq!(
            "1/4".parse::<Shard>().unwrap(),
            Shard { index: 1, count: 4 }
        );
        assert!("4/4".parse::<Shard>().is_err());
        assert!("1/0".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
        assert_eq!(Shard { index: 2, count: 3 }.to_string(), "2/3");
        // 10 encounters in 4 shards: floor(10 i / 4) = 0, 2, 5, 7, 10.
        let ranges: Vec<_> = (0..4)
            .map(|i| Shard { index: i, count: 4 }.range(10))
            .collect();
        assert_eq!(ranges, vec![0..2, 2..5, 5..7, 7..10]);
    }

    proptest! {
        #[test]
        fn shards_tile_the_set(n in 0u64..10_000, count in 1u64..300) {
            let mut next = 0;
            for index in 0..count {
                let r = Shard { index, count }.range(n);
                prop_assert_eq!(r.start, next);
                prop_assert!(r.end >= r.start);
                next = r.end;
            }
            prop_assert_eq!(next, n);
        }
    }
}
