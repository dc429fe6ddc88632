//! Replaying a disturbance sequence carried by an encounter-set file
//! ([`casx_encounters::CarriedDisturbance`], written by `casx stress`): the encounter is reset
//! under the carried master seed and model and stepped with the carried values, so the flight is
//! the one the search flew, whatever the replaying run's own seed.

use crate::closed_loop::{EncounterRun, Equipage, SimConfig, TraceStep, simulate_encounter};
use crate::disturbance::{Disturbance, DisturbanceModel, StepDisturbance};
use crate::error::SimError;
use crate::logic::AdvisoryLogic;
use crate::stepping::EncounterStepper;
use casx_encounters::{CARRIED_VALUES_PER_SECOND, CarriedDisturbance, Encounter};
use rayon::prelude::*;

impl StepDisturbance {
    /// The 30 values in field order (what a set file carries per second).
    pub fn to_values(&self) -> [f64; CARRIED_VALUES_PER_SECOND] {
        let mut out = [0.0; CARRIED_VALUES_PER_SECOND];
        for (o, v) in out.iter_mut().zip(self.values()) {
            *o = v;
        }
        out
    }

    /// The disturbance of 30 values in field order (the inverse of [`Self::to_values`]).
    pub fn from_values(values: &[f64; CARRIED_VALUES_PER_SECOND]) -> Self {
        let mut d = Self::ZERO;
        let mut it = values.iter().copied();
        let slots = d
            .own_surveillance
            .iter_mut()
            .chain(d.intruder_surveillance.iter_mut())
            .flat_map(|r| r.iter_mut())
            .chain(d.own_command.iter_mut())
            .chain(d.intruder_command.iter_mut());
        for (slot, v) in slots.zip(&mut it) {
            *slot = v;
        }
        d
    }
}

impl DisturbanceModel {
    /// The model of standard deviations `[acceleration, vertical rate, turn rate]`.
    pub fn from_sds(sds: [f64; 3]) -> Self {
        Self {
            accel_sd_fps2: sds[0],
            vertical_rate_sd_fps: sds[1],
            turn_rate_sd_radps: sds[2],
        }
    }

    /// The standard deviations `[acceleration, vertical rate, turn rate]`.
    pub fn to_sds(&self) -> [f64; 3] {
        [
            self.accel_sd_fps2,
            self.vertical_rate_sd_fps,
            self.turn_rate_sd_radps,
        ]
    }
}

/// Fly `encounter` with the carried disturbance: reset under its seed and model, each second
/// [`Disturbance::Explicit`] with its values, the seconds after the last with every value 0.
///
/// # Errors
/// As [`EncounterStepper::reset`], [`EncounterStepper::with_model`] and
/// [`EncounterStepper::step`].
pub fn simulate_carried<L: AdvisoryLogic>(
    encounter: &Encounter,
    index: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    carried: &CarriedDisturbance,
) -> Result<EncounterRun, SimError> {
    fly_carried(encounter, index, equipage, config, carried, false).map(|(run, _)| run)
}

/// [`simulate_carried`] with the second-by-second trace.
///
/// # Errors
/// As [`simulate_carried`].
pub fn simulate_carried_traced<L: AdvisoryLogic>(
    encounter: &Encounter,
    index: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    carried: &CarriedDisturbance,
) -> Result<(EncounterRun, Vec<TraceStep>), SimError> {
    fly_carried(encounter, index, equipage, config, carried, true)
}

fn fly_carried<L: AdvisoryLogic>(
    encounter: &Encounter,
    index: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    carried: &CarriedDisturbance,
    traced: bool,
) -> Result<(EncounterRun, Vec<TraceStep>), SimError> {
    let mut stepper = EncounterStepper::reset(encounter, index, equipage, config, carried.seed)?
        .with_model(DisturbanceModel::from_sds(carried.command_sds))?;
    if traced {
        stepper.record_trace();
    }
    let mut k = 0;
    while !stepper.is_done() {
        let d = carried
            .seconds
            .get(k)
            .map_or(StepDisturbance::ZERO, StepDisturbance::from_values);
        stepper.step(&Disturbance::Explicit(d))?;
        k += 1;
    }
    Ok(stepper.finish_traced())
}

/// Fly a batch of encounters, each with its carried disturbance when it has one (else as
/// [`simulate_encounter`] under `seed`), in parallel; results in input order.
///
/// # Errors
/// The first (lowest-index) encounter error.
pub fn simulate_batch_carried<L: AdvisoryLogic>(
    encounters: &[(Encounter, Option<CarriedDisturbance>)],
    first_index: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
) -> Result<Vec<EncounterRun>, SimError> {
    config.validate()?;
    encounters
        .par_iter()
        .enumerate()
        .map(|(i, (e, carried))| {
            let index = first_index + i as u64;
            match carried {
                Some(c) => simulate_carried(e, index, equipage, config, c),
                None => simulate_encounter(e, index, equipage, config, seed),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn any_values_round_trip(values in proptest::array::uniform30(-1e6f64..1e6)) {
            let d = StepDisturbance::from_values(&values);
            prop_assert_eq!(d.to_values(), values);
            prop_assert_eq!(d.values().collect::<Vec<_>>(), values.to_vec());
        }
    }

    #[test]
    fn values_round_trip_in_field_order() {
        let d = StepDisturbance::from_seed(3);
        let v = d.to_values();
        assert_eq!(v.to_vec(), d.values().collect::<Vec<_>>());
        assert_eq!(StepDisturbance::from_values(&v), d);
        assert_eq!(v[12], d.intruder_surveillance[0][0]);
        assert_eq!(v[27], d.intruder_command[0]);
        let m = DisturbanceModel::default();
        assert_eq!(DisturbanceModel::from_sds(m.to_sds()), m);
    }
}
