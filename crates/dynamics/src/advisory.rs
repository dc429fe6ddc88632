//! The advisories a pilot accepts, and how the responses being followed combine with the nominal
//! command into the command actually flown.
//!
//! These are the dynamics-side advisory types: the simulator maps each logic's advisory (for
//! example VerticalCAS `CL1500` or the speed logic's `SA`) to one of them. `None` in a dimension
//! means clear of conflict (no advisory) there.

use serde::{Deserialize, Serialize};

use crate::integrate::FlightCommand;
use crate::performance::Performance;
use crate::state::{AircraftState, Command};
use crate::units::SPEED_ADVISORY_ACCEL_FPS2;

/// The sense of an advisory, used to tell a reversal from a same-sense change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Sense {
    /// Climb / turn left / accelerate.
    Positive,
    /// Descend / turn right / decelerate.
    Negative,
    /// No direction (for example "maintain speed").
    Neutral,
}

impl Sense {
    /// The sense of a signed number (0 and NaN are neutral).
    pub fn of(value: f64) -> Self {
        if value > 0.0 {
            Self::Positive
        } else if value < 0.0 {
            Self::Negative
        } else {
            Self::Neutral
        }
    }

    /// `true` when going from `self` to `next` reverses the direction (both directional and
    /// opposite).
    pub fn reverses_to(self, next: Sense) -> bool {
        matches!(
            (self, next),
            (Self::Positive, Self::Negative) | (Self::Negative, Self::Positive)
        )
    }
}

/// A speed advisory: an along-path acceleration within the speed envelope.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SpeedAdvisory {
    /// Accelerate at this magnitude (ft/s^2, > 0) up to the envelope maximum.
    Accelerate(f64),
    /// Decelerate at this magnitude (ft/s^2, > 0) down to the envelope minimum.
    Decelerate(f64),
    /// Hold the current speed.
    Maintain,
}

impl SpeedAdvisory {
    /// The paper's accelerate advisory (SA, +0.0625 g).
    pub const ACCELERATE: Self = Self::Accelerate(SPEED_ADVISORY_ACCEL_FPS2);
    /// The paper's decelerate advisory (SD, -0.0625 g).
    pub const DECELERATE: Self = Self::Decelerate(SPEED_ADVISORY_ACCEL_FPS2);

    /// The signed along-path acceleration the advisory asks for (ft/s^2).
    pub fn accel_fps2(&self) -> f64 {
        match *self {
            Self::Accelerate(a) => a.abs(),
            Self::Decelerate(a) => -a.abs(),
            Self::Maintain => 0.0,
        }
    }

    /// Accelerate is positive, decelerate negative, maintain neutral.
    pub fn sense(&self) -> Sense {
        match self {
            Self::Accelerate(_) => Sense::Positive,
            Self::Decelerate(_) => Sense::Negative,
            Self::Maintain => Sense::Neutral,
        }
    }
}

/// A horizontal advisory: turn at a signed rate (rad/s, positive = left), for example +-1.5 or
/// +-3 deg/s. A zero rate means "fly straight".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TurnAdvisory {
    /// Advised turn rate (rad/s, positive = left).
    pub rate_radps: f64,
}

impl TurnAdvisory {
    /// A turn at `deg_per_s` (positive = left).
    pub fn from_deg_per_s(deg_per_s: f64) -> Self {
        Self {
            rate_radps: deg_per_s.to_radians(),
        }
    }

    /// Left is positive, right negative, straight neutral.
    pub fn sense(&self) -> Sense {
        Sense::of(self.rate_radps)
    }
}

/// A vertical advisory: the compliant vertical-rate interval `[min_rate_fps, max_rate_fps]`.
///
/// Use infinities for open ends: climb at least 1500 ft/min is `[25, +inf]`, do not climb is
/// `[-inf, 0]`, do not descend `[0, +inf]`. The pilot accelerates only while outside the
/// interval, and never past its boundary; inside it the pilot keeps flying the nominal rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VerticalAdvisory {
    /// Lowest compliant vertical rate (ft/s; `-inf` for none).
    pub min_rate_fps: f64,
    /// Highest compliant vertical rate (ft/s; `+inf` for none).
    pub max_rate_fps: f64,
}

impl VerticalAdvisory {
    /// Climb at least `rate_fps` (for example CL1500: 25 ft/s).
    pub fn climb_at_least(rate_fps: f64) -> Self {
        Self {
            min_rate_fps: rate_fps,
            max_rate_fps: f64::INFINITY,
        }
    }

    /// Descend at least `rate_fps` (a positive magnitude; for example DES1500: 25 ft/s).
    pub fn descend_at_least(rate_fps: f64) -> Self {
        Self {
            min_rate_fps: f64::NEG_INFINITY,
            max_rate_fps: -rate_fps.abs(),
        }
    }

    /// Do not climb (vertical rate at most 0).
    pub fn do_not_climb() -> Self {
        Self {
            min_rate_fps: f64::NEG_INFINITY,
            max_rate_fps: 0.0,
        }
    }

    /// Do not descend (vertical rate at least 0).
    pub fn do_not_descend() -> Self {
        Self {
            min_rate_fps: 0.0,
            max_rate_fps: f64::INFINITY,
        }
    }

    /// The sense is the sign of `min_rate_fps + max_rate_fps` (up for `[25, inf]` and
    /// `[0, 100]`, down for `[-inf, 0]`, neutral for a symmetric interval).
    pub fn sense(&self) -> Sense {
        Sense::of(self.min_rate_fps + self.max_rate_fps)
    }

    /// `true` when `rate_fps` is inside the compliant interval.
    pub fn complies(&self, rate_fps: f64) -> bool {
        rate_fps >= self.min_rate_fps && rate_fps <= self.max_rate_fps
    }
}

/// The advisories in force at one instant, one per dimension (`None` = clear of conflict).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Advisories {
    /// Speed dimension.
    pub speed: Option<SpeedAdvisory>,
    /// Horizontal (turn) dimension.
    pub horizontal: Option<TurnAdvisory>,
    /// Vertical dimension.
    pub vertical: Option<VerticalAdvisory>,
}

impl Advisories {
    /// No advisory in any dimension.
    pub const NONE: Self = Self {
        speed: None,
        horizontal: None,
        vertical: None,
    };
}

/// A vertical advisory being followed, with the vertical acceleration the pilot uses for it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VerticalResponse {
    /// The advisory.
    pub advisory: VerticalAdvisory,
    /// Vertical acceleration magnitude used to reach the compliant interval (ft/s^2).
    pub accel_fps2: f64,
}

/// What the pilot is actually following at one instant, per dimension (`None` = flying the
/// nominal command in that dimension).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Response {
    /// Speed advisory being followed.
    pub speed: Option<SpeedAdvisory>,
    /// Horizontal advisory being followed.
    pub horizontal: Option<TurnAdvisory>,
    /// Vertical advisory being followed.
    pub vertical: Option<VerticalResponse>,
}

impl Response {
    /// Following nothing: the nominal command in every dimension.
    pub const NOMINAL: Self = Self {
        speed: None,
        horizontal: None,
        vertical: None,
    };
}

/// Combine the nominal command with the responses being followed into the command flown from
/// `state` for the next step. Each dimension is independent:
///
/// - speed: the advised acceleration replaces the nominal one (within the envelope);
/// - horizontal: the advised rate (limited to the maximum turn rate) replaces the nominal one and
///   is flown only at or above `advisory_turn_min_speed_fps`. Below that speed, and without a
///   speed advisory, the aircraft accelerates at `advisory_turn_accel_fps2` up to exactly that
///   speed (it starts turning when it gets there); while turning, a nominal deceleration stops at
///   that speed. A followed speed advisory keeps precedence over the turn's speed need;
/// - vertical: the target rate is the nominal one clamped into the compliant interval; it is
///   reached at the advisory's acceleration when the aircraft is outside the interval or the
///   clamp changed the target, else at the nominal vertical acceleration (so "do not climb"
///   only limits the rate).
pub fn flown_command(
    nominal: &Command,
    response: &Response,
    state: &AircraftState,
    performance: &Performance,
) -> FlightCommand {
    let mut flown = performance.nominal_command(nominal);
    if let Some(speed) = response.speed {
        flown.accel_fps2 = speed.accel_fps2();
    }
    if let Some(turn) = response.horizontal {
        let gate = performance.advisory_turn_min_speed_fps;
        flown.turn_rate_radps = performance.clamp_turn_rate(turn.rate_radps);
        flown.turn_min_speed_fps = gate;
        if response.speed.is_none() && gate > 0.0 {
            if state.ground_speed_fps < gate {
                flown.accel_fps2 = performance.advisory_turn_accel_fps2;
                flown.max_speed_fps = gate.min(performance.max_speed_fps);
            } else {
                flown.min_speed_fps = flown.min_speed_fps.max(gate);
            }
        }
    }
    if let Some(vertical) = response.vertical {
        let lo = performance.clamp_vertical_rate(vertical.advisory.min_rate_fps);
        let hi = performance
            .clamp_vertical_rate(vertical.advisory.max_rate_fps)
            .max(lo);
        let nominal_target = flown.target_vertical_rate_fps;
        let target = nominal_target.clamp(lo, hi);
        let rate = state.vertical_rate_fps;
        flown.target_vertical_rate_fps = target;
        if target != nominal_target || rate < lo || rate > hi {
            flown.vertical_accel_fps2 = vertical.accel_fps2;
        }
    }
    flown
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::FIRST_VERTICAL_ACCEL_FPS2;

    #[test]
    fn senses() {
        assert_eq!(
            VerticalAdvisory::climb_at_least(25.0).sense(),
            Sense::Positive
        );
        assert_eq!(VerticalAdvisory::do_not_climb().sense(), Sense::Negative);
        assert_eq!(VerticalAdvisory::do_not_descend().sense(), Sense::Positive);
        assert_eq!(
            VerticalAdvisory {
                min_rate_fps: -5.0,
                max_rate_fps: 5.0
            }
            .sense(),
            Sense::Neutral
        );
        assert_eq!(TurnAdvisory::from_deg_per_s(-1.5).sense(), Sense::Negative);
        assert!(Sense::Positive.reverses_to(Sense::Negative));
        assert!(!Sense::Positive.reverses_to(Sense::Neutral));
        assert_eq!(SpeedAdvisory::DECELERATE.accel_fps2(), -2.010_875);
    }

    #[test]
    fn do_not_climb_only_limits() {
        let perf = Performance::fixed_wing();
        let dnc = Response {
            vertical: Some(VerticalResponse {
                advisory: VerticalAdvisory::do_not_climb(),
                accel_fps2: FIRST_VERTICAL_ACCEL_FPS2,
            }),
            ..Response::NOMINAL
        };
        let level = AircraftState {
            ground_speed_fps: 200.0,
            ..AircraftState::default()
        };
        // Nominal descent at -10 ft/s is compliant: flown as is, at the nominal acceleration.
        let descend = Command {
            vertical_rate_fps: -10.0,
            ..Command::default()
        };
        let c = flown_command(&descend, &dnc, &level, &perf);
        assert_eq!(c.target_vertical_rate_fps, -10.0);
        assert_eq!(c.vertical_accel_fps2, perf.nominal_vertical_accel_fps2);
        // Nominal climb is limited to 0 and reached at the advisory's acceleration.
        let climbing = AircraftState {
            vertical_rate_fps: 20.0,
            ..level
        };
        let climb = Command {
            vertical_rate_fps: 20.0,
            ..Command::default()
        };
        let c = flown_command(&climb, &dnc, &climbing, &perf);
        assert_eq!(c.target_vertical_rate_fps, 0.0);
        assert_eq!(c.vertical_accel_fps2, FIRST_VERTICAL_ACCEL_FPS2);
    }

    #[test]
    fn hovering_turn_first_accelerates_to_the_gate() {
        let perf = Performance::rotorcraft();
        let hover = AircraftState::default();
        let turn = Response {
            horizontal: Some(TurnAdvisory::from_deg_per_s(3.0)),
            ..Response::NOMINAL
        };
        let c = flown_command(&Command::default(), &turn, &hover, &perf);
        assert_eq!(c.accel_fps2, perf.advisory_turn_accel_fps2);
        assert_eq!(c.max_speed_fps, perf.advisory_turn_min_speed_fps);
        assert_eq!(c.turn_min_speed_fps, perf.advisory_turn_min_speed_fps);
        // A speed advisory keeps precedence.
        let both = Response {
            speed: Some(SpeedAdvisory::Maintain),
            ..turn
        };
        let c = flown_command(&Command::default(), &both, &hover, &perf);
        assert_eq!(c.accel_fps2, 0.0);
    }
}
