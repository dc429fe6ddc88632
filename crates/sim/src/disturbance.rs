//! The disturbances of a stepped encounter ([`crate::EncounterStepper`]): the random quantities
//! of one second that a failure search may choose, and their log-likelihood under the
//! simulator's models.
//!
//! Each second carries 30 standard-normal values: the 12 surveillance draws of each aircraft's
//! system (its own report x, y, h, vx, vy, vh, then the other aircraft's) and 3 command
//! perturbations of each aircraft (along-path acceleration, target vertical rate, turn rate, in
//! units of [`DisturbanceModel`]'s standard deviations). Values a second does not use (the
//! surveillance of an unequipped aircraft, a perturbation whose standard deviation is 0, every
//! surveillance value without noise) are set to 0 and left out of the likelihood.

use crate::error::SimError;
use casx_dynamics::Command;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// `ln(2 pi) / 2`.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// The log density of the standard normal at `z`.
pub fn log_standard_normal(z: f64) -> f64 {
    -0.5 * z * z - HALF_LN_2PI
}

/// The spread of the command perturbations: white noise, each second and aircraft, added to the
/// command the encounter gives (what the pilot flies without an advisory). A stand-in for the
/// encounter model's own dynamic network, whose per-second likelihood the set files do not carry.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DisturbanceModel {
    /// Standard deviation of the along-path acceleration's perturbation (ft/s^2).
    pub accel_sd_fps2: f64,
    /// Standard deviation of the target vertical rate's perturbation (ft/s).
    pub vertical_rate_sd_fps: f64,
    /// Standard deviation of the turn rate's perturbation (rad/s).
    pub turn_rate_sd_radps: f64,
}

impl Default for DisturbanceModel {
    /// 0.5 ft/s^2, 5 ft/s (300 ft/min) and 0.5 deg/s: a tenth to a sixth of the manoeuvres the
    /// encounter models command (accelerations to 3 ft/s^2, vertical rates to 3000 ft/min, turns
    /// to 3 deg/s), so that a second's perturbation changes a track a little and a search has to
    /// string many together to make a collision.
    fn default() -> Self {
        Self {
            accel_sd_fps2: 0.5,
            vertical_rate_sd_fps: 5.0,
            turn_rate_sd_radps: 0.5_f64.to_radians(),
        }
    }
}

impl DisturbanceModel {
    /// No command perturbation: only surveillance noise is disturbed.
    pub const SURVEILLANCE_ONLY: Self = Self {
        accel_sd_fps2: 0.0,
        vertical_rate_sd_fps: 0.0,
        turn_rate_sd_radps: 0.0,
    };

    fn sds(&self) -> [f64; 3] {
        [
            self.accel_sd_fps2,
            self.vertical_rate_sd_fps,
            self.turn_rate_sd_radps,
        ]
    }

    /// Check the standard deviations.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] for a negative or non-finite one.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.sds().iter().all(|sd| sd.is_finite() && *sd >= 0.0) {
            Ok(())
        } else {
            Err(SimError::InvalidConfig {
                field: "disturbance_model",
                value: format!("{self:?}"),
                expected: "finite standard deviations >= 0",
            })
        }
    }

    /// `command` perturbed by `z` (standard units). A zero `z` or standard deviation leaves its
    /// component exactly as it is, so the nominal disturbance flies the encounter's own bits.
    pub fn perturb(&self, command: &Command, z: &[f64; 3]) -> Command {
        let sds = self.sds();
        let add = |v: f64, i: usize| {
            if z[i] == 0.0 || sds[i] == 0.0 {
                v
            } else {
                v + sds[i] * z[i]
            }
        };
        Command {
            accel_fps2: add(command.accel_fps2, 0),
            vertical_rate_fps: add(command.vertical_rate_fps, 1),
            turn_rate_radps: add(command.turn_rate_radps, 2),
        }
    }

    /// Whether perturbation component `i` (acceleration, vertical rate, turn rate) is active.
    pub(crate) fn active(&self, i: usize) -> bool {
        self.sds()[i] > 0.0
    }
}

/// The values of one second's disturbance (standard-normal units).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct StepDisturbance {
    /// The ownship system's surveillance draws: its own report, then the intruder's.
    pub own_surveillance: [[f64; 6]; 2],
    /// The intruder system's surveillance draws: its own report, then the ownship's.
    pub intruder_surveillance: [[f64; 6]; 2],
    /// The ownship's command perturbation (acceleration, vertical rate, turn rate).
    pub own_command: [f64; 3],
    /// The intruder's command perturbation.
    pub intruder_command: [f64; 3],
}

impl StepDisturbance {
    /// Every value 0: no surveillance error, the encounter's commands.
    pub const ZERO: Self = Self {
        own_surveillance: [[0.0; 6]; 2],
        intruder_surveillance: [[0.0; 6]; 2],
        own_command: [0.0; 3],
        intruder_command: [0.0; 3],
    };

    /// The 30 values drawn from a generator seeded by `seed` (RLESCAS's seed per step), in the
    /// order of the fields.
    pub fn from_seed(seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        let mut d = Self::ZERO;
        for report in d.own_surveillance.iter_mut() {
            report.iter_mut().for_each(|v| *v = n());
        }
        for report in d.intruder_surveillance.iter_mut() {
            report.iter_mut().for_each(|v| *v = n());
        }
        d.own_command.iter_mut().for_each(|v| *v = n());
        d.intruder_command.iter_mut().for_each(|v| *v = n());
        d
    }

    /// Every value, in field order.
    pub fn values(&self) -> impl Iterator<Item = f64> + '_ {
        self.own_surveillance
            .iter()
            .chain(&self.intruder_surveillance)
            .flatten()
            .chain(&self.own_command)
            .chain(&self.intruder_command)
            .copied()
    }

    /// Fails unless every value is finite.
    pub(crate) fn check_finite(&self) -> Result<(), SimError> {
        if self.values().all(f64::is_finite) {
            Ok(())
        } else {
            Err(SimError::InvalidConfig {
                field: "disturbance",
                value: format!("{self:?}"),
                expected: "finite standard-normal values",
            })
        }
    }
}

/// What drives one second of a stepped encounter.
// Passed by reference once a second; a box would allocate every explicit step of a search.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Disturbance {
    /// The draws `casx simulate` makes: surveillance noise from the encounter's own streams
    /// (derived from the master seed and the encounter), the encounter's commands unperturbed.
    /// Stepping an encounter with nothing else is `simulate_encounter`, bit for bit.
    Nominal,
    /// Every value drawn from a generator seeded by this seed ([`StepDisturbance::from_seed`]).
    Seed(u64),
    /// Explicit values (gray-box: a search that sets the noise itself).
    Explicit(StepDisturbance),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_density_known_answers() {
        // phi(0) = 1 / sqrt(2 pi) = 0.398942280401...; phi(1) = phi(0) e^-0.5.
        assert!((log_standard_normal(0.0).exp() - 0.398_942_280_401_432_7).abs() < 1e-15);
        assert!((log_standard_normal(1.0) - (0.398_942_280_401_432_7f64.ln() - 0.5)).abs() < 1e-15);
        assert_eq!(log_standard_normal(2.0), log_standard_normal(-2.0));
    }

    #[test]
    fn seeds_repeat_and_differ() {
        let a = StepDisturbance::from_seed(7);
        assert_eq!(a, StepDisturbance::from_seed(7));
        assert_ne!(a, StepDisturbance::from_seed(8));
        assert_eq!(a.values().count(), 30);
        // Standard normals: the mean square of many draws is near 1.
        let draws: Vec<f64> = (0..400)
            .flat_map(|s| StepDisturbance::from_seed(s).values().collect::<Vec<_>>())
            .collect();
        let ms = draws.iter().map(|z| z * z).sum::<f64>() / draws.len() as f64;
        assert!((ms - 1.0).abs() < 0.05, "{ms}");
    }

    #[test]
    fn zero_perturbation_keeps_the_command_bits() {
        let model = DisturbanceModel::default();
        let c = Command {
            accel_fps2: -0.0,
            vertical_rate_fps: 12.5,
            turn_rate_radps: 0.01,
        };
        let same = model.perturb(&c, &[0.0; 3]);
        assert_eq!(same.accel_fps2.to_bits(), c.accel_fps2.to_bits());
        assert_eq!(same, c);
        let moved = model.perturb(&c, &[0.0, 2.0, -1.0]);
        assert_eq!(moved.vertical_rate_fps, 22.5);
        assert!((moved.turn_rate_radps - (0.01 - 0.5f64.to_radians())).abs() < 1e-15);
        assert!(DisturbanceModel::SURVEILLANCE_ONLY.validate().is_ok());
        let bad = DisturbanceModel {
            accel_sd_fps2: -1.0,
            ..model
        };
        assert!(bad.validate().is_err());
    }
}
