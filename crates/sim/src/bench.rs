//! Throughput measurement of the closed loop (encounters and encounter-steps per second on one
//! core), for the bench target and `casx bench`; and one pass over a set through the stepping
//! API, `casx simulate`'s flight or the agent's seat ([`fly_set`], `casx bench step`), so that
//! the three can be timed against each other as whole commands.

use crate::agent::{AgentLogic, AgentStepper};
use crate::closed_loop::{Equipage, SimConfig, duration, simulate_encounter};
use crate::disturbance::{Disturbance, DisturbanceModel};
use crate::error::SimError;
use crate::logic::{AdvisoryLogic, Dimension, LogicSet};
use crate::stepping::EncounterStepper;
use casx_encounters::Encounter;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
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

/// How [`fly_set`] flies each encounter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StepApi {
    /// The stepping API as a failure search drives it: [`EncounterStepper::reset`] under this
    /// command-perturbation model, then one [`EncounterStepper::step`] a second with
    /// [`Disturbance::Seed`] (the seeds from a ChaCha8 per encounter, as `casx stress --method
    /// mc` makes them), each step's outcome read; every second is flown (no stop at an NMAC).
    /// Perturbed commands make other flights than `casx simulate`'s, and turning flights take
    /// more integration substeps; [`DisturbanceModel::SURVEILLANCE_ONLY`] flies the encounter's
    /// commands, so that only the disturbance's surveillance draws differ.
    Stepper(DisturbanceModel),
    /// What `casx simulate` does per encounter: [`simulate_encounter`] (without writing the CSV).
    Simulate,
    /// The Gymnasium environment's engine: [`AgentStepper`] with the agent in the seat of the
    /// ownship's first logic, answering each decision with the logic's own choice (so the
    /// records are `casx simulate`'s, bit for bit).
    Agent,
}

/// What [`fly_set`] flew: the work done, and figures read from every flight so that none of
/// it can be optimised away (and so that modes flying the same flights can be compared).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepBench {
    /// The mode.
    pub api: StepApi,
    /// Encounters flown.
    pub encounters: u64,
    /// Seconds flown (steps).
    pub seconds: u64,
    /// Encounters with an NMAC.
    pub nmacs: u64,
    /// The sum over encounters of the smallest horizontal separation (ft): equal between
    /// [`StepApi::Simulate`] and [`StepApi::Agent`].
    pub min_hsep_sum_ft: f64,
    /// The sum of the steps' log-likelihoods ([`StepApi::Stepper`]; 0 for the others).
    pub log_likelihood_sum: f64,
    /// Wall time of the flights (s), for orientation only: the figures to quote are whole-process
    /// measurements of the command.
    pub seconds_wall: f64,
}

/// `set`'s logics wrapped for [`AgentStepper`]: the one of `agent` answers for the agent.
fn agent_seat<L: AdvisoryLogic>(
    set: &LogicSet<L>,
    agent: Option<Dimension>,
) -> Result<LogicSet<AgentLogic<&L>>, SimError> {
    LogicSet::new(Dimension::ALL.into_iter().filter_map(|d| {
        set.get(d).map(|l| {
            if Some(d) == agent {
                AgentLogic::agent(l)
            } else {
                AgentLogic::logic(l)
            }
        })
    }))
}

/// The per-second disturbance seeds of encounter `index` in [`StepApi::Stepper`].
fn step_seeds(seed: u64, index: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(crate::rng::splitmix64(crate::rng::splitmix64(seed) ^ index))
}

/// Fly `encounters` (their set indices from 0) on the calling thread through `api`, with the
/// ownship's and the intruder's logics of `equipage`, master seed `seed`.
///
/// # Errors
/// The first encounter's read error or simulator error; for [`StepApi::Agent`],
/// [`SimError::InvalidConfig`] when the ownship has no logic.
pub fn fly_set<L, I, E>(
    encounters: I,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
    api: StepApi,
) -> Result<StepBench, E>
where
    L: AdvisoryLogic,
    I: IntoIterator<Item = Result<Encounter, E>>,
    E: From<SimError>,
{
    config.validate()?;
    let start = Instant::now();
    let mut bench = StepBench {
        api,
        encounters: 0,
        seconds: 0,
        nmacs: 0,
        min_hsep_sum_ft: 0.0,
        log_likelihood_sum: 0.0,
        seconds_wall: 0.0,
    };
    // The agent's seat: the ownship's first logic answers through `AgentLogic`, the others are
    // wrapped as themselves (what the Python environment builds).
    let agent_dimension = equipage.own.selection().dimensions().next();
    let agent_sets = if api == StepApi::Agent {
        let Some(dimension) = agent_dimension else {
            return Err(SimError::InvalidConfig {
                field: "own",
                value: "none".into(),
                expected: "a logic for the agent's seat",
            }
            .into());
        };
        Some((
            dimension,
            agent_seat(equipage.own, Some(dimension))?,
            agent_seat(equipage.intruder, None)?,
        ))
    } else {
        None
    };
    for (index, encounter) in encounters.into_iter().enumerate() {
        let encounter = encounter?;
        let index = index as u64;
        let (nmac, min_hsep_ft, seconds) = match (&agent_sets, api) {
            (Some((dimension, own, intruder)), _) => {
                let mut flight = AgentStepper::reset(
                    &encounter,
                    index,
                    Equipage { own, intruder },
                    config,
                    seed,
                    *dimension,
                )?;
                while let Some(decision) = flight.decision() {
                    let answer = decision.logic_choice;
                    flight.act(answer)?;
                }
                let seconds = flight.stepper().seconds_flown();
                let record = flight.finish().record;
                (record.nmac, record.min_hsep_ft, seconds)
            }
            (None, StepApi::Stepper(model)) => {
                let mut seeds = step_seeds(seed, index);
                let mut stepper =
                    EncounterStepper::reset(&encounter, index, equipage, config, seed)?
                        .with_model(model)?;
                let mut last = None;
                while !stepper.is_done() {
                    let outcome = stepper.step(&Disturbance::Seed(seeds.next_u64()))?;
                    bench.log_likelihood_sum += outcome.log_likelihood;
                    last = Some(outcome);
                }
                let seconds = stepper.seconds_flown();
                match last {
                    Some(out) => (out.nmac, out.min_hsep_ft, seconds),
                    None => {
                        let separation = stepper.separation();
                        (separation.nmac, separation.min_hsep_ft, seconds)
                    }
                }
            }
            (None, _) => {
                let run = simulate_encounter(&encounter, index, equipage, config, seed)?;
                (
                    run.record.nmac,
                    run.record.min_hsep_ft,
                    duration(&encounter),
                )
            }
        };
        bench.encounters += 1;
        bench.seconds += seconds as u64;
        bench.nmacs += u64::from(nmac);
        bench.min_hsep_sum_ft += min_hsep_ft;
    }
    bench.seconds_wall = start.elapsed().as_secs_f64();
    Ok(bench)
}
