//! One simulation of a search: the encounter reset under the master seed and flown a second at
//! a time with the disturbances a method chooses, stopped at the NMAC (AST's terminal event);
//! its reward; the log of failures and their replays.

use crate::error::StressError;
use crate::{AdvisoryChange, Failure, Method, MethodResult, SearchSettings};
use casx_encounters::{CarriedDisturbance, Encounter};
use casx_sim::{
    AdvisoryLogic, Dimension, Disturbance, DisturbanceModel, EncounterStepper, Equipage, SimConfig,
    StepDisturbance,
};

/// The reward a search maximises (AST's): the log-likelihood of each second's disturbance, less
/// its expectation under the nominal model (so stopping early at an NMAC earns nothing by
/// itself), then at the end `0` for an NMAC and `-(nmac_bonus + miss_penalty * d)` otherwise,
/// where `d >= 1` is the smallest miss distance in NMAC-cylinder units (AdaStress's distance).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Reward {
    /// What an NMAC is worth over a flight that just missed the cylinder (nats).
    pub nmac_bonus: f64,
    /// Nats per cylinder unit of miss distance (500 ft horizontally, 100 ft vertically).
    pub miss_penalty: f64,
}

impl Default for Reward {
    fn default() -> Self {
        Self {
            nmac_bonus: 1e4,
            miss_penalty: 1e4,
        }
    }
}

/// `E[ln phi(Z)]` for a standard normal `Z`: `-1/2 - ln(2 pi)/2`.
const MEAN_LOG_DENSITY: f64 = -0.5 - 0.918_938_533_204_672_8;

/// One encounter under search: what every simulation of it shares.
pub struct Target<'a, L> {
    /// The encounter.
    pub encounter: &'a Encounter,
    /// Its index in its set.
    pub index: u64,
    equipage: Equipage<'a, L>,
    config: &'a SimConfig,
    seed: u64,
    model: DisturbanceModel,
    reward: Reward,
    /// Seconds in the encounter.
    pub seconds: usize,
    /// Values a second uses (the others are zeroed by the simulator).
    pub used: [bool; 30],
    /// The first second searched by MCTS and the cross-entropy method (see
    /// [`crate::SearchSettings::window_lead_s`]).
    pub window_start: usize,
}

/// An encounter's refusal when a likelihood cannot be computed for it: the command
/// perturbations are defined on each second's command, so both tracks need one per second.
pub(crate) fn check_searchable(encounter: &Encounter, index: u64) -> Result<(), StressError> {
    let bad = |reason: String| StressError::Unsearchable {
        index,
        id: encounter.id,
        reason,
    };
    if encounter.own.commands.is_empty() || encounter.intruder.commands.is_empty() {
        return Err(bad(
            "a track has no per-second commands (the likelihood of a second needs one)".into(),
        ));
    }
    Ok(())
}

impl<'a, L: AdvisoryLogic> Target<'a, L> {
    /// The encounter under `settings` (its master seed, model and reward).
    ///
    /// # Errors
    /// [`StressError::Unsearchable`] for a track without per-second commands, a simulator error.
    pub fn new(
        encounter: &'a Encounter,
        index: u64,
        equipage: Equipage<'a, L>,
        config: &'a SimConfig,
        settings: &SearchSettings,
    ) -> Result<Self, StressError> {
        check_searchable(encounter, index)?;
        let mut target = Self {
            encounter,
            index,
            equipage,
            config,
            seed: settings.seed,
            model: settings.model,
            reward: settings.reward,
            seconds: 0,
            used: [false; 30],
            window_start: 0,
        };
        let mut stepper = target.reset()?;
        target.seconds = stepper.seconds_total();
        if target.seconds == 0 {
            return Err(StressError::Unsearchable {
                index,
                id: encounter.id,
                reason: "the encounter lasts 0 s".into(),
            });
        }
        // A value is used when the simulator keeps it (it zeroes the others): all ones kept.
        let ones = StepDisturbance::from_values(&[1.0; 30]);
        let kept = stepper.step(&Disturbance::Explicit(ones))?.disturbance;
        for (u, v) in target.used.iter_mut().zip(kept.values()) {
            *u = v != 0.0;
        }
        if let Some(lead) = settings.window_lead_s {
            // The nominal flight with the logics (casx simulate's): where the logic first acts.
            let mut stepper = target.reset()?;
            while !stepper.is_done() {
                stepper.step(&Disturbance::Nominal)?;
            }
            if let Some(t) = stepper.finish().record.first_alert_s {
                target.window_start = ((t - lead).max(0.0) as usize).min(target.seconds - 1);
            }
        }
        Ok(target)
    }

    fn reset(&self) -> Result<EncounterStepper<'a, L>, StressError> {
        Ok(EncounterStepper::reset(
            self.encounter,
            self.index,
            self.equipage,
            self.config,
            self.seed,
        )?
        .with_model(self.model)?)
    }

    fn used_count(&self) -> usize {
        self.used.iter().filter(|u| **u).count()
    }

    /// Fly one simulation: `next(k)` gives second `k`'s disturbance; stops at the NMAC.
    pub(crate) fn fly(
        &self,
        mut next: impl FnMut(usize) -> Disturbance,
    ) -> Result<Flight, StressError> {
        let mut stepper = self.reset()?;
        let mut values = Vec::with_capacity(self.seconds);
        let mut log_likelihood = 0.0;
        let mut miss_distance = f64::INFINITY;
        let mut nmac_s = None;
        let mut k = 0;
        while !stepper.is_done() {
            let out = stepper.step(&next(k))?;
            k += 1;
            log_likelihood += out.log_likelihood;
            values.push(out.disturbance);
            miss_distance = out.miss_distance;
            if out.nmac {
                nmac_s = Some(out.t_s);
                break;
            }
        }
        let expected = MEAN_LOG_DENSITY * (self.used_count() * k) as f64;
        let terminal = if nmac_s.is_some() {
            0.0
        } else {
            -(self.reward.nmac_bonus + self.reward.miss_penalty * miss_distance)
        };
        Ok(Flight {
            log_likelihood,
            reward: log_likelihood - expected + terminal,
            nmac_s,
            values,
            miss_distance,
        })
    }

    /// Replay a failure's values with the trace on, through the function `casx simulate`
    /// flies a carried sequence with (the seconds after them fly every value 0).
    fn replay(&self, values: &[StepDisturbance]) -> Result<Replayed, StressError> {
        let carried = CarriedDisturbance {
            seed: self.seed,
            command_sds: self.model.to_sds(),
            seconds: values.iter().map(StepDisturbance::to_values).collect(),
        };
        let (run, trace) = casx_sim::simulate_carried_traced(
            self.encounter,
            self.index,
            self.equipage,
            self.config,
            &carried,
        )?;
        let mut advisories = Vec::new();
        let mut last: [Option<String>; 3] = [None, None, None];
        for step in &trace {
            for d in Dimension::ALL {
                let now = &step.own_advisories[d.slot()];
                if now != &last[d.slot()] {
                    if let Some(name) = now {
                        advisories.push(AdvisoryChange {
                            t_s: step.t_s,
                            dimension: d.name().to_string(),
                            advisory: name.clone(),
                        });
                    }
                    last[d.slot()] = now.clone();
                }
            }
        }
        Ok(Replayed {
            nmac: run.record.nmac,
            hmd_ft: run.record.hmd_ft,
            vmd_ft: run.record.vmd_ft,
            advisories,
        })
    }
}

/// What one simulation did.
pub(crate) struct Flight {
    /// The log-likelihood of its disturbances (to the NMAC when there was one).
    pub log_likelihood: f64,
    /// Its reward ([`Reward`]).
    pub reward: f64,
    /// When the NMAC occurred.
    pub nmac_s: Option<f64>,
    /// The values of each second flown.
    pub values: Vec<StepDisturbance>,
    /// The smallest miss distance (0 for an NMAC).
    pub miss_distance: f64,
}

struct Replayed {
    nmac: bool,
    hmd_ft: f64,
    vmd_ft: f64,
    advisories: Vec<AdvisoryChange>,
}

/// The failures of one method's search, as they are found.
#[derive(Default)]
pub(crate) struct FailureLog {
    found: Vec<(u64, Flight)>,
    min_miss_distance: Option<f64>,
}

impl FailureLog {
    /// Note simulation `iteration` (1-based) if it failed.
    pub fn note(&mut self, iteration: u64, flight: Flight) {
        let d = self.min_miss_distance.get_or_insert(flight.miss_distance);
        *d = d.min(flight.miss_distance);
        if flight.nmac_s.is_some() {
            self.found.push((iteration, flight));
        }
    }

    /// The method's result: every failure replayed (its miss distances and advisories), the
    /// most likely first, the sequences of the `keep` most likely kept.
    pub fn finish<L: AdvisoryLogic>(
        self,
        target: &Target<'_, L>,
        method: Method,
        simulations: u64,
        keep: usize,
    ) -> Result<MethodResult, StressError> {
        let min_miss_distance = self.min_miss_distance;
        let mut found = self.found;
        let first_failure_index = found.iter().map(|(i, _)| *i).min();
        // Most likely first; ties by iteration, so the order is a function of the search only.
        found.sort_by(|a, b| {
            b.1.log_likelihood
                .total_cmp(&a.1.log_likelihood)
                .then(a.0.cmp(&b.0))
        });
        let failures = found.len() as u64;
        let best_log_likelihood = found.first().map(|(_, f)| f.log_likelihood);
        let mut out = Vec::with_capacity(found.len());
        for (rank, (iteration, flight)) in found.into_iter().enumerate() {
            let replayed = target.replay(&flight.values)?;
            if !replayed.nmac {
                return Err(StressError::ReplayMismatch {
                    index: target.index,
                    iteration,
                });
            }
            out.push(Failure {
                iteration,
                log_likelihood: flight.log_likelihood,
                nmac_s: flight.nmac_s.unwrap_or_default(),
                hmd_ft: replayed.hmd_ft,
                vmd_ft: replayed.vmd_ft,
                advisories: replayed.advisories,
                disturbances: (rank < keep).then_some(flight.values),
            });
        }
        Ok(MethodResult {
            method,
            simulations,
            failures,
            failure_rate: failures as f64 / simulations.max(1) as f64,
            first_failure_index,
            best_log_likelihood,
            min_miss_distance: min_miss_distance.unwrap_or(f64::INFINITY),
            found: out,
        })
    }
}
