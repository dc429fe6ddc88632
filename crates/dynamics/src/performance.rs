//! Performance models: the limits within which an aircraft follows its commands.

use serde::{Deserialize, Serialize};

use crate::error::DynamicsError;
use crate::integrate::FlightCommand;
use crate::state::{AircraftKind, Command};
use crate::units::{
    FPS_PER_FPM, FPS_PER_KT, G_FPS2, ROTORCRAFT_TURN_SPEED_FPS, SPEED_ADVISORY_ACCEL_FPS2,
};

/// The ground speed (ft/s) below which a rotorcraft counts as hovering and does not turn on its
/// nominal commands (about 0.06 kt).
pub const HOVER_SPEED_FPS: f64 = 0.1;

/// The performance limits of one aircraft (ft, s, rad).
///
/// Build one from a preset ([`Performance::fixed_wing`], [`Performance::rotorcraft`],
/// [`Performance::aam_ownship`]) or from parameters, then check it with [`Performance::validated`].
/// The integrator never fails on an invalid model, but its guarantees (speed within the
/// envelope, and so on) only hold for a valid one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Performance {
    /// Performance class (informative; the behaviour is set by the numbers below).
    pub kind: AircraftKind,
    /// Minimum ground speed (ft/s); 0 for an aircraft that can hover.
    pub min_speed_fps: f64,
    /// Maximum ground speed (ft/s).
    pub max_speed_fps: f64,
    /// Maximum vertical rate magnitude (ft/s), climbing or descending.
    pub max_vertical_rate_fps: f64,
    /// Vertical acceleration magnitude (ft/s^2) used to reach a nominal commanded vertical rate;
    /// `f64::INFINITY` means the rate changes instantly at the start of the step.
    pub nominal_vertical_accel_fps2: f64,
    /// Maximum turn rate magnitude (rad/s).
    pub max_turn_rate_radps: f64,
    /// The aircraft turns on its nominal commands only at or above this ground speed (ft/s).
    pub nominal_turn_min_speed_fps: f64,
    /// The aircraft turns on a horizontal advisory only at or above this ground speed (ft/s).
    pub advisory_turn_min_speed_fps: f64,
    /// Along-path acceleration (ft/s^2) used to reach `advisory_turn_min_speed_fps` when a
    /// horizontal advisory is followed below it.
    pub advisory_turn_accel_fps2: f64,
}

impl Performance {
    /// Fixed-wing aircraft of the LLCEM (correlated encounter model) population.
    ///
    /// - speed 50..600 kt (84.39..1012.69 ft/s): the LLCEM speed range (`v1`, `v2` bin edges);
    /// - vertical rate +-6000 ft/min (100 ft/s): covers LLCEM's +-5000 ft/min and is the edge of
    ///   the VerticalCAS rate grid;
    /// - nominal vertical acceleration g/2: MIT LL's scripted-dynamics limit;
    /// - turn rate +-8 deg/s: the LLCEM turn-rate range;
    /// - turns at any speed (a fixed-wing aircraft is always moving).
    pub fn fixed_wing() -> Self {
        Self {
            kind: AircraftKind::FixedWing,
            min_speed_fps: 50.0 * FPS_PER_KT,
            max_speed_fps: 600.0 * FPS_PER_KT,
            max_vertical_rate_fps: 6000.0 * FPS_PER_FPM,
            nominal_vertical_accel_fps2: G_FPS2 / 2.0,
            max_turn_rate_radps: 8.0_f64.to_radians(),
            nominal_turn_min_speed_fps: 0.0,
            advisory_turn_min_speed_fps: 0.0,
            advisory_turn_accel_fps2: SPEED_ADVISORY_ACCEL_FPS2,
        }
    }

    /// A rotorcraft that can hover.
    ///
    /// - speed 0..165 kt (0..278.49 ft/s): hover, up to the top populated speed bin edge of MIT
    ///   LL's rotorcraft models below their shared 250/300 kt fixed-wing bins;
    /// - vertical rate +-2500 ft/min (41.67 ft/s): the rotorcraft models reach +-2000 ft/min, and
    ///   2500 ft/min is the strongest VerticalCAS advisory;
    /// - nominal vertical acceleration g/2, turn rate +-8 deg/s (the models' range);
    /// - turns on its nominal commands only when moving (at least [`HOVER_SPEED_FPS`]);
    /// - follows a horizontal advisory only at or above 30 kt, which it first reaches at
    ///   0.0625 g (the paper's hovering results).
    pub fn rotorcraft() -> Self {
        Self {
            kind: AircraftKind::Rotorcraft,
            min_speed_fps: 0.0,
            max_speed_fps: 165.0 * FPS_PER_KT,
            max_vertical_rate_fps: 2500.0 * FPS_PER_FPM,
            nominal_vertical_accel_fps2: G_FPS2 / 2.0,
            max_turn_rate_radps: 8.0_f64.to_radians(),
            nominal_turn_min_speed_fps: HOVER_SPEED_FPS,
            advisory_turn_min_speed_fps: ROTORCRAFT_TURN_SPEED_FPS,
            advisory_turn_accel_fps2: SPEED_ADVISORY_ACCEL_FPS2,
        }
    }

    /// The paper's AAM / rotorcraft-like ownship of the speed logic: the [`Performance::rotorcraft`]
    /// model with the speed-logic ownship envelope 50..237 ft/s (paper Table 2, `v0`).
    pub fn aam_ownship() -> Self {
        Self {
            min_speed_fps: 50.0,
            max_speed_fps: 237.0,
            ..Self::rotorcraft()
        }
    }

    /// The default model of a performance class: [`Performance::fixed_wing`] or
    /// [`Performance::rotorcraft`].
    pub fn for_kind(kind: AircraftKind) -> Self {
        match kind {
            AircraftKind::FixedWing => Self::fixed_wing(),
            AircraftKind::Rotorcraft => Self::rotorcraft(),
        }
    }

    /// Check every parameter; returns the model unchanged when valid.
    ///
    /// # Errors
    /// [`DynamicsError::InvalidPerformance`] naming the first invalid field.
    pub fn validated(self) -> Result<Self, DynamicsError> {
        self.validate()?;
        Ok(self)
    }

    /// Check every parameter (see [`Performance::validated`]).
    ///
    /// # Errors
    /// [`DynamicsError::InvalidPerformance`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let fail = |field: &'static str, value: f64, expected: &'static str| {
            Err(DynamicsError::InvalidPerformance {
                model: format!("{:?}", self.kind),
                field,
                value,
                expected,
            })
        };
        let finite_nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !finite_nonneg(self.min_speed_fps) {
            return fail("min_speed_fps", self.min_speed_fps, "a finite value >= 0");
        }
        if !(self.max_speed_fps.is_finite() && self.max_speed_fps > self.min_speed_fps) {
            return fail(
                "max_speed_fps",
                self.max_speed_fps,
                "a finite value > min_speed_fps",
            );
        }
        if !(self.max_vertical_rate_fps.is_finite() && self.max_vertical_rate_fps > 0.0) {
            return fail(
                "max_vertical_rate_fps",
                self.max_vertical_rate_fps,
                "a finite value > 0",
            );
        }
        if self.nominal_vertical_accel_fps2.is_nan() || self.nominal_vertical_accel_fps2 <= 0.0 {
            return fail(
                "nominal_vertical_accel_fps2",
                self.nominal_vertical_accel_fps2,
                "a value > 0 (infinity allowed)",
            );
        }
        if !finite_nonneg(self.max_turn_rate_radps) {
            return fail(
                "max_turn_rate_radps",
                self.max_turn_rate_radps,
                "a finite value >= 0",
            );
        }
        if !finite_nonneg(self.nominal_turn_min_speed_fps) {
            return fail(
                "nominal_turn_min_speed_fps",
                self.nominal_turn_min_speed_fps,
                "a finite value >= 0",
            );
        }
        if !(finite_nonneg(self.advisory_turn_min_speed_fps)
            && self.advisory_turn_min_speed_fps <= self.max_speed_fps)
        {
            return fail(
                "advisory_turn_min_speed_fps",
                self.advisory_turn_min_speed_fps,
                "a finite value in 0..=max_speed_fps",
            );
        }
        if !(self.advisory_turn_accel_fps2.is_finite() && self.advisory_turn_accel_fps2 > 0.0) {
            return fail(
                "advisory_turn_accel_fps2",
                self.advisory_turn_accel_fps2,
                "a finite value > 0",
            );
        }
        Ok(())
    }

    /// `rate` limited to `+-max_vertical_rate_fps`.
    #[inline]
    pub fn clamp_vertical_rate(&self, rate_fps: f64) -> f64 {
        rate_fps.clamp(-self.max_vertical_rate_fps, self.max_vertical_rate_fps)
    }

    /// `rate` limited to `+-max_turn_rate_radps`.
    #[inline]
    pub fn clamp_turn_rate(&self, rate_radps: f64) -> f64 {
        rate_radps.clamp(-self.max_turn_rate_radps, self.max_turn_rate_radps)
    }

    /// The flight command that follows an encounter-model command within this model's limits:
    /// the along-path acceleration within the speed envelope, the target vertical rate limited to
    /// the maximum rate and reached at the nominal vertical acceleration, the turn rate limited to
    /// the maximum and flown only at or above the nominal turn speed.
    #[inline]
    pub fn nominal_command(&self, command: &Command) -> FlightCommand {
        FlightCommand {
            accel_fps2: command.accel_fps2,
            min_speed_fps: self.min_speed_fps,
            max_speed_fps: self.max_speed_fps,
            turn_rate_radps: self.clamp_turn_rate(command.turn_rate_radps),
            turn_min_speed_fps: self.nominal_turn_min_speed_fps,
            target_vertical_rate_fps: self.clamp_vertical_rate(command.vertical_rate_fps),
            vertical_accel_fps2: self.nominal_vertical_accel_fps2,
        }
    }
}

impl Default for Performance {
    fn default() -> Self {
        Self::fixed_wing()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid() {
        for p in [
            Performance::fixed_wing(),
            Performance::rotorcraft(),
            Performance::aam_ownship(),
        ] {
            p.validate().unwrap();
        }
        assert_eq!(
            Performance::for_kind(AircraftKind::Rotorcraft).min_speed_fps,
            0.0
        );
    }

    #[test]
    fn preset_numbers_by_hand() {
        let fw = Performance::fixed_wing();
        // 50 kt * 1.6878099 = 84.390495 ft/s; 600 kt = 1012.68594 ft/s; 6000 ft/min = 100 ft/s.
        assert!((fw.min_speed_fps - 84.390_495).abs() < 1e-9);
        assert!((fw.max_speed_fps - 1_012.685_94).abs() < 1e-8);
        assert!((fw.max_vertical_rate_fps - 100.0).abs() < 1e-12);
        let rc = Performance::rotorcraft();
        // 2500 ft/min = 41.666.. ft/s.
        assert!((rc.max_vertical_rate_fps - 41.666_666_666_666_664).abs() < 1e-12);
        let aam = Performance::aam_ownship();
        assert_eq!((aam.min_speed_fps, aam.max_speed_fps), (50.0, 237.0));
    }

    #[test]
    fn invalid_fields_are_named() {
        let p = Performance {
            max_speed_fps: 10.0,
            min_speed_fps: 20.0,
            ..Performance::fixed_wing()
        };
        match p.validate() {
            Err(DynamicsError::InvalidPerformance { field, value, .. }) => {
                assert_eq!(field, "max_speed_fps");
                assert_eq!(value, 10.0);
            }
            other => panic!("expected an InvalidPerformance error, got {other:?}"),
        }
        let p = Performance {
            nominal_vertical_accel_fps2: f64::NAN,
            ..Performance::rotorcraft()
        };
        let err = p.validate().unwrap_err();
        assert!(
            err.to_string().contains("nominal_vertical_accel_fps2"),
            "{err}"
        );
        let p = Performance {
            nominal_vertical_accel_fps2: f64::INFINITY,
            ..Performance::rotorcraft()
        };
        p.validate().unwrap();
    }
}
