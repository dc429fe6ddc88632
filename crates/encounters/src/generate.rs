//! Generating encounter sets: the generator trait, and parallel generation in index order.

use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::bayes::SampleStats;
use crate::encounter::Encounter;
use crate::error::{EncounterError, Result};

/// What a generator writes into a set's header.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetDescription {
    /// The model name (`llcem`, `llcem-close`, `headon`, ...).
    pub model: String,
    /// The generator's parameters (for provenance; free-form JSON values).
    pub parameters: BTreeMap<String, serde_json::Value>,
    /// Names of the per-encounter variables (`Encounter::variables`).
    pub variable_names: Vec<String>,
}

/// A source of encounters: encounter `index` is a pure function of `(master_seed, index)`.
pub trait EncounterGenerator: Sync {
    /// Model name, parameters and variable names for the set header.
    fn describe(&self) -> SetDescription;

    /// Encounter `index` of the set seeded by `master_seed`; unusual events are counted in `stats`.
    fn generate(&self, master_seed: u64, index: u64, stats: &mut SampleStats) -> Encounter;

    /// The number of encounters the source holds when it is a fixed list (an imported scenario),
    /// else `None` (any count).
    fn fixed_count(&self) -> Option<u64> {
        None
    }
}

/// Observer of a long generation (the CLI's progress bar is one).
pub trait GenerationObserver: Sync {
    /// `done` of `total` encounters are generated.
    fn progress(&self, done: u64, total: u64) {
        let _ = (done, total);
    }
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl GenerationObserver for NoObserver {}

/// Encounters generated per parallel batch (bounded memory, ordered output).
const BATCH: u64 = 4096;

/// Generates encounters `first..first + count` in parallel (on the current rayon pool) and hands
/// them to `sink` in index order; returns the summed sampling counters. The output does not depend
/// on the number of threads.
pub fn generate_range<G, F>(
    generator: &G,
    master_seed: u64,
    first: u64,
    count: u64,
    observer: &dyn GenerationObserver,
    mut sink: F,
) -> Result<SampleStats>
where
    G: EncounterGenerator + ?Sized,
    F: FnMut(Encounter) -> Result<()>,
{
    let mut stats = SampleStats::default();
    let mut start = first;
    let end = first
        .checked_add(count)
        .ok_or_else(|| EncounterError::InvalidParameter {
            name: "first".into(),
            value: first.to_string(),
            expected: format!(
                "a first index with first + count ({count}) at most {} (encounter indices are u64)",
                u64::MAX
            ),
        })?;
    while start < end {
        let stop = (start + BATCH).min(end);
        let batch: Vec<(Encounter, SampleStats)> = (start..stop)
            .into_par_iter()
            .map(|index| {
                let mut s = SampleStats::default();
                let e = generator.generate(master_seed, index, &mut s);
                (e, s)
            })
            .collect();
        for (encounter, s) in batch {
            stats.add(&s);
            sink(encounter)?;
        }
        observer.progress(stop - first, count);
        start = stop;
    }
    Ok(stats)
}
