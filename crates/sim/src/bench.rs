//! Throughput measurement of the closed loop (encounters and encounter-steps per second on one
//! core), for the bench target and `casx bench`.

use crate::closed_loop::{Equipage, SimConfig, simulate_encounter};
use crate::error::SimError;
use crate::logic::AdvisoryLogic;
use casx_encounters::Encounter;
use std::time::Instant;

/// What a throughput run measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Throughput {
    /// Encounters flown (all passes).
    pub encounters: u64,
    /// Encounter-seconds flown (one step = one second of one encounter, both aircraft).
    pub steps: u64,
    /// Wall time (s).
    pub seconds: f64,
    /// Encounters per second on this thread.
    pub encounters_per_s: f64,
    /// Encounter-steps per second on this thread.
    pub steps_per_s: f64,
}

/// Fly `encounters` on the calling thread (no parallelism: a per-core figure) repeatedly until
/// at least `min_seconds` have passed, and report the rates.
///
/// # Errors
/// The first encounter error.
pub fn measure_throughput<L: AdvisoryLogic>(
    encounters: &[Encounter],
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
    min_seconds: f64,
) -> Result<Throughput, SimError> {
    let steps_per_pass: u64 = encounters
        .iter()
        .map(|e| e.own.commands.len().min(e.intruder.commands.len()) as u64)
        .sum();
    let start = Instant::now();
    let mut passes = 0u64;
    let mut checksum = 0.0;
    loop {
        for (i, e) in encounters.iter().enumerate() {
            checksum += simulate_encounter(e, i as u64, equipage, config, seed)?
                .record
                .min_hsep_ft;
        }
        passes += 1;
        if start.elapsed().as_secs_f64() >= min_seconds || encounters.is_empty() {
            break;
        }
    }
    std::hint::black_box(checksum);
    let seconds = start.elapsed().as_secs_f64();
    let n = passes * encounters.len() as u64;
    let steps = passes * steps_per_pass;
    Ok(Throughput {
        encounters: n,
        steps,
        seconds,
        encounters_per_s: n as f64 / seconds,
        steps_per_s: steps as f64 / seconds,
    })
}
