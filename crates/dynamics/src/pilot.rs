//! The pilot: a per-aircraft state machine that turns the advisories in force into the responses
//! actually flown (FORMULATION sections 5 and 7).
//!
//! Each dimension (speed, horizontal, vertical) is handled independently:
//!
//! - a pilot that does not respond in a dimension (drawn once per encounter) flies the nominal
//!   command there whatever is advised;
//! - an advisory issued while nothing is being followed in its dimension is a *first* advisory;
//!   one issued while another is being followed is a *subsequent* advisory: a *reversal* when
//!   the senses are opposite, else a *same-sense change* (strengthening, weakening, ...);
//! - the response starts after a delay: fixed (5 s first, 3 s subsequent by default) or Markov
//!   (each second the pilot starts with probability 1/6 for a first advisory or a reversal, 1/4
//!   for a same-sense change); re-issuing the advisory being followed changes nothing;
//! - while a first advisory is delayed the aircraft flies its nominal command; while a subsequent
//!   advisory is delayed it keeps following the previous one; an advisory that changes while a
//!   first advisory is still delayed replaces it without restarting the delay;
//! - clear of conflict (`None`) returns the dimension to the nominal command at once;
//! - vertical advisories are flown at g/4 when first and g/3 when subsequent (configurable).
//!
//! The pilot owns no random generator: the caller passes its own (seeded from the encounter's
//! stream) to [`Pilot::new`] and [`Pilot::update`].

use std::fmt;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::advisory::{
    Advisories, Response, Sense, SpeedAdvisory, TurnAdvisory, VerticalAdvisory, VerticalResponse,
    flown_command,
};
use crate::error::DynamicsError;
use crate::integrate::FlightCommand;
use crate::performance::Performance;
use crate::state::{AircraftState, Command};
use crate::units::{FIRST_VERTICAL_ACCEL_FPS2, SUBSEQUENT_VERTICAL_ACCEL_FPS2};

/// Tolerance (s) when comparing an elapsed delay with its configured length, so that delays
/// accumulated from non-integer steps start on time.
const DELAY_EPS_S: f64 = 1e-9;

/// One value per advisory dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct PerDimension<T> {
    /// Speed dimension.
    pub speed: T,
    /// Horizontal (turn) dimension.
    pub horizontal: T,
    /// Vertical dimension.
    pub vertical: T,
}

impl<T: Copy> PerDimension<T> {
    /// The same value in every dimension.
    pub fn splat(value: T) -> Self {
        Self {
            speed: value,
            horizontal: value,
            vertical: value,
        }
    }
}

/// When the pilot starts following a new advisory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum DelayModel {
    /// Fixed delays (s) after the advisory is issued.
    Fixed {
        /// Delay of a first advisory (s).
        first_s: f64,
        /// Delay of a subsequent advisory (reversal or same-sense change) (s).
        subsequent_s: f64,
    },
    /// Geometric delays: each second the pilot starts with the given probability, including the
    /// second the advisory is issued (so the mean delay is `1/p - 1` s: 5 s at 1/6, 3 s at 1/4).
    Markov {
        /// Per-second start probability for a first advisory or a reversal.
        first_or_reversal_per_s: f64,
        /// Per-second start probability for a same-sense change.
        same_sense_per_s: f64,
    },
}

/// The longest fixed response delay (s): ten minutes, the longest lead time any encounter set
/// accepts, so a longer delay could never start within an encounter (a pilot who never
/// responds is `non_response_probability`, not a delay).
pub const MAX_DELAY_S: f64 = 600.0;

/// The strongest vertical acceleration a pilot may fly an advisory with (ft/s^2): 1 g, four
/// times the classic first response (g/4) and beyond every performance model's nominal g/2.
pub const MAX_VERTICAL_ACCEL_FPS2: f64 = crate::units::G_FPS2;

impl DelayModel {
    /// The classic ACAS X pilot: 5 s for a first advisory, 3 s for a subsequent one.
    pub const CLASSIC: Self = Self::Fixed {
        first_s: 5.0,
        subsequent_s: 3.0,
    };
    /// The Markov delay of VerticalCAS (master): 1/6 per second for a first advisory or a
    /// reversal, 1/4 for a same-sense change.
    pub const MARKOV: Self = Self::Markov {
        first_or_reversal_per_s: 1.0 / 6.0,
        same_sense_per_s: 0.25,
    };

    /// Parses the command-line form: `FIRST,SUBSEQUENT` (fixed delays in seconds, each within
    /// 0..=[`MAX_DELAY_S`]) or `markov` ([`Self::MARKOV`]). [`Display`](fmt::Display) writes it back.
    pub fn parse(text: &str) -> Result<Self, DynamicsError> {
        let text = text.trim();
        let invalid = |reason: String| DynamicsError::InvalidDelaySpec {
            spec: text.to_owned(),
            reason,
        };
        if text == "markov" {
            return Ok(Self::MARKOV);
        }
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let [first, subsequent] = parts.as_slice() else {
            return Err(invalid(
                "expected `FIRST,SUBSEQUENT` (seconds) or `markov`".into(),
            ));
        };
        let seconds = |name: &str, value: &str| match value.parse::<f64>() {
            Ok(v) if (0.0..=MAX_DELAY_S).contains(&v) => Ok(v),
            _ => Err(invalid(format!(
                "the {name} delay `{value}` is not a number of seconds >= 0 and <= {MAX_DELAY_S} (the longest lead time of any set)"
            ))),
        };
        Ok(Self::Fixed {
            first_s: seconds("first", first)?,
            subsequent_s: seconds("subsequent", subsequent)?,
        })
    }
}

impl fmt::Display for DelayModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Fixed {
                first_s,
                subsequent_s,
            } => write!(f, "{first_s},{subsequent_s}"),
            m if m == Self::MARKOV => f.write_str("markov"),
            Self::Markov {
                first_or_reversal_per_s,
                same_sense_per_s,
            } => write!(
                f,
                "markov(first or reversal {first_or_reversal_per_s}/s, same sense {same_sense_per_s}/s)"
            ),
        }
    }
}

/// The pilot model's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PilotConfig {
    /// Response delays.
    pub delay: DelayModel,
    /// Vertical acceleration for a first vertical advisory (ft/s^2; g/4).
    pub first_vertical_accel_fps2: f64,
    /// Vertical acceleration for a subsequent vertical advisory (ft/s^2; g/3).
    pub subsequent_vertical_accel_fps2: f64,
    /// Probability that the pilot ignores every advisory of a dimension for the whole encounter.
    pub non_response_probability: PerDimension<f64>,
}

impl Default for PilotConfig {
    fn default() -> Self {
        Self::classic()
    }
}

impl PilotConfig {
    /// The classic ACAS X pilot: fixed 5 s / 3 s delays, g/4 / g/3, always responds.
    pub fn classic() -> Self {
        Self {
            delay: DelayModel::CLASSIC,
            first_vertical_accel_fps2: FIRST_VERTICAL_ACCEL_FPS2,
            subsequent_vertical_accel_fps2: SUBSEQUENT_VERTICAL_ACCEL_FPS2,
            non_response_probability: PerDimension::splat(0.0),
        }
    }

    /// The classic accelerations with the Markov delay model.
    pub fn markov() -> Self {
        Self {
            delay: DelayModel::MARKOV,
            ..Self::classic()
        }
    }

    /// The paper's system study: with `dimensions` active dimensions and a probability
    /// `p_none` that the pilot responds to none, each dimension is ignored independently with
    /// probability `p_none^(1/dimensions)` (FORMULATION section 7).
    pub fn with_system_non_response(self, p_none: f64, dimensions: u32) -> Self {
        let p_ignore = if dimensions == 0 {
            0.0
        } else {
            p_none.powf(1.0 / f64::from(dimensions))
        };
        Self {
            non_response_probability: PerDimension::splat(p_ignore),
            ..self
        }
    }

    /// Check every parameter.
    ///
    /// # Errors
    /// [`DynamicsError::InvalidPilot`] naming the first invalid field.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let fail = |field: &'static str, value: f64, expected: &'static str| {
            Err(DynamicsError::InvalidPilot {
                field,
                value,
                expected,
            })
        };
        let probability = |p: f64| (0.0..=1.0).contains(&p);
        match self.delay {
            DelayModel::Fixed {
                first_s,
                subsequent_s,
            } => {
                if !(0.0..=MAX_DELAY_S).contains(&first_s) {
                    return fail("delay.first_s", first_s, "a value within 0..=600 s");
                }
                if !(0.0..=MAX_DELAY_S).contains(&subsequent_s) {
                    return fail(
                        "delay.subsequent_s",
                        subsequent_s,
                        "a value within 0..=600 s",
                    );
                }
            }
            DelayModel::Markov {
                first_or_reversal_per_s,
                same_sense_per_s,
            } => {
                if !(probability(first_or_reversal_per_s) && first_or_reversal_per_s > 0.0) {
                    return fail(
                        "delay.first_or_reversal_per_s",
                        first_or_reversal_per_s,
                        "a probability in (0, 1]",
                    );
                }
                if !(probability(same_sense_per_s) && same_sense_per_s > 0.0) {
                    return fail(
                        "delay.same_sense_per_s",
                        same_sense_per_s,
                        "a probability in (0, 1]",
                    );
                }
            }
        }
        for (field, a) in [
            ("first_vertical_accel_fps2", self.first_vertical_accel_fps2),
            (
                "subsequent_vertical_accel_fps2",
                self.subsequent_vertical_accel_fps2,
            ),
        ] {
            if !(a > 0.0 && a <= MAX_VERTICAL_ACCEL_FPS2) {
                return fail(field, a, "a value in (0, 32.174] ft/s^2 (at most 1 g)");
            }
        }
        let p = self.non_response_probability;
        for (field, value) in [
            ("non_response_probability.speed", p.speed),
            ("non_response_probability.horizontal", p.horizontal),
            ("non_response_probability.vertical", p.vertical),
        ] {
            if !probability(value) {
                return fail(field, value, "a probability in [0, 1]");
            }
        }
        Ok(())
    }

    /// The configuration unchanged when valid (see [`PilotConfig::validate`]).
    ///
    /// # Errors
    /// [`DynamicsError::InvalidPilot`] naming the first invalid field.
    pub fn validated(self) -> Result<Self, DynamicsError> {
        self.validate()?;
        Ok(self)
    }
}

/// What the pilot is doing in one dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DimensionStatus {
    /// No advisory in force: flying the nominal command.
    Clear,
    /// An advisory is in force but its response has not started (flying the nominal command or
    /// still following the previous advisory).
    Delaying,
    /// Following the advisory in force.
    Following,
    /// An advisory is in force and this pilot never responds in this dimension.
    Ignoring,
}

/// How a new advisory relates to the one being followed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Change {
    First,
    Reversal,
    SameSense,
}

trait DimensionAdvisory: Copy + PartialEq {
    fn sense(&self) -> Sense;
}

impl DimensionAdvisory for SpeedAdvisory {
    fn sense(&self) -> Sense {
        SpeedAdvisory::sense(self)
    }
}

impl DimensionAdvisory for TurnAdvisory {
    fn sense(&self) -> Sense {
        TurnAdvisory::sense(self)
    }
}

impl DimensionAdvisory for VerticalAdvisory {
    fn sense(&self) -> Sense {
        VerticalAdvisory::sense(self)
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending<A> {
    advisory: A,
    change: Change,
    elapsed_s: f64,
}

/// One dimension's state machine.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Channel<A> {
    responds: bool,
    issued: Option<A>,
    followed: Option<(A, Change)>,
    pending: Option<Pending<A>>,
}

impl<A: DimensionAdvisory> Channel<A> {
    fn new(responds: bool) -> Self {
        Self {
            responds,
            issued: None,
            followed: None,
            pending: None,
        }
    }

    /// Process the advisory in force for the step of `dt_s` s about to be flown. `draw` is the
    /// uniform in `[0, 1)` drawn for this dimension this step (used by the Markov model only).
    fn update(&mut self, issued: Option<A>, dt_s: f64, delay: &DelayModel, draw: f64) {
        self.issued = issued;
        let Some(advisory) = issued else {
            self.followed = None;
            self.pending = None;
            return;
        };
        if !self.responds {
            return;
        }
        if matches!(self.followed, Some((followed, _)) if followed == advisory) {
            self.pending = None;
            return;
        }
        match (&mut self.pending, self.followed) {
            (Some(pending), _) if pending.advisory == advisory => {}
            (Some(pending), None) => pending.advisory = advisory,
            (_, followed) => {
                let change = match followed {
                    None => Change::First,
                    Some((previous, _)) if previous.sense().reverses_to(advisory.sense()) => {
                        Change::Reversal
                    }
                    Some(_) => Change::SameSense,
                };
                self.pending = Some(Pending {
                    advisory,
                    change,
                    elapsed_s: 0.0,
                });
            }
        }
        let Some(pending) = self.pending.as_mut() else {
            return;
        };
        let starts = match *delay {
            DelayModel::Fixed {
                first_s,
                subsequent_s,
            } => {
                let length = if pending.change == Change::First {
                    first_s
                } else {
                    subsequent_s
                };
                pending.elapsed_s >= length - DELAY_EPS_S
            }
            DelayModel::Markov {
                first_or_reversal_per_s,
                same_sense_per_s,
            } => {
                let per_s = if pending.change == Change::SameSense {
                    same_sense_per_s
                } else {
                    first_or_reversal_per_s
                };
                // The probability of starting within a step of dt_s s at a constant hazard.
                let p = if dt_s == 1.0 {
                    per_s
                } else {
                    1.0 - (1.0 - per_s).powf(dt_s)
                };
                draw < p
            }
        };
        if starts {
            self.followed = Some((pending.advisory, pending.change));
            self.pending = None;
        } else {
            pending.elapsed_s += dt_s;
        }
    }

    fn status(&self) -> DimensionStatus {
        match self.issued {
            None => DimensionStatus::Clear,
            Some(_) if !self.responds => DimensionStatus::Ignoring,
            Some(_) if self.pending.is_some() => DimensionStatus::Delaying,
            Some(_) => DimensionStatus::Following,
        }
    }
}

/// One aircraft's pilot (see the module documentation for the behaviour).
///
/// Call [`Pilot::update`] once per step, before flying it, with the advisories in force at the
/// start of the step; then fly [`Pilot::command`].
#[derive(Debug, Clone, PartialEq)]
pub struct Pilot {
    config: PilotConfig,
    speed: Channel<SpeedAdvisory>,
    horizontal: Channel<TurnAdvisory>,
    vertical: Channel<VerticalAdvisory>,
}

impl Pilot {
    /// A pilot for one encounter. Draws exactly three `f64` from `rng` (speed, horizontal,
    /// vertical, in that order) to decide, per dimension, whether this pilot responds at all:
    /// it ignores a dimension when its draw is below that dimension's non-response probability.
    pub fn new<R: Rng + ?Sized>(config: PilotConfig, rng: &mut R) -> Self {
        let p = config.non_response_probability;
        let speed = rng.random::<f64>() >= p.speed;
        let horizontal = rng.random::<f64>() >= p.horizontal;
        let vertical = rng.random::<f64>() >= p.vertical;
        Self::with_responding(
            config,
            PerDimension {
                speed,
                horizontal,
                vertical,
            },
        )
    }

    /// A pilot whose per-dimension response is given (for example to evaluate one responded
    /// subset of the paper's system model); `config.non_response_probability` is not used.
    pub fn with_responding(config: PilotConfig, responds: PerDimension<bool>) -> Self {
        Self {
            config,
            speed: Channel::new(responds.speed),
            horizontal: Channel::new(responds.horizontal),
            vertical: Channel::new(responds.vertical),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &PilotConfig {
        &self.config
    }

    /// Whether this pilot responds at all, per dimension.
    pub fn responds(&self) -> PerDimension<bool> {
        PerDimension {
            speed: self.speed.responds,
            horizontal: self.horizontal.responds,
            vertical: self.vertical.responds,
        }
    }

    /// Take in the advisories in force at the start of the next step of `dt_s` s (1 s in the
    /// study). With the Markov delay model this draws exactly three `f64` from `rng` per call
    /// (speed, horizontal, vertical), whatever the advisories, so random streams stay aligned
    /// across logics; with fixed delays it draws nothing.
    pub fn update<R: Rng + ?Sized>(&mut self, advisories: &Advisories, dt_s: f64, rng: &mut R) {
        let draws = match self.config.delay {
            DelayModel::Markov { .. } => [
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            ],
            DelayModel::Fixed { .. } => [f64::NAN; 3],
        };
        let delay = self.config.delay;
        self.speed.update(advisories.speed, dt_s, &delay, draws[0]);
        self.horizontal
            .update(advisories.horizontal, dt_s, &delay, draws[1]);
        self.vertical
            .update(advisories.vertical, dt_s, &delay, draws[2]);
    }

    /// What the pilot is following now, per dimension.
    pub fn response(&self) -> Response {
        Response {
            speed: self.speed.followed.map(|(a, _)| a),
            horizontal: self.horizontal.followed.map(|(a, _)| a),
            vertical: self
                .vertical
                .followed
                .map(|(advisory, change)| VerticalResponse {
                    advisory,
                    accel_fps2: if change == Change::First {
                        self.config.first_vertical_accel_fps2
                    } else {
                        self.config.subsequent_vertical_accel_fps2
                    },
                }),
        }
    }

    /// What the pilot is doing, per dimension.
    pub fn status(&self) -> PerDimension<DimensionStatus> {
        PerDimension {
            speed: self.speed.status(),
            horizontal: self.horizontal.status(),
            vertical: self.vertical.status(),
        }
    }

    /// The command flown from `state` for the next step: the nominal command combined with the
    /// responses being followed ([`flown_command`]).
    pub fn command(
        &self,
        nominal: &Command,
        state: &AircraftState,
        performance: &Performance,
    ) -> FlightCommand {
        flown_command(nominal, &self.response(), state, performance)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn climb() -> Advisories {
        Advisories {
            vertical: Some(VerticalAdvisory::climb_at_least(25.0)),
            ..Advisories::NONE
        }
    }

    #[test]
    fn delay_models_parse_and_print_back() {
        for (text, model) in [
            ("5,3", DelayModel::CLASSIC),
            (
                " 0, 0 ",
                DelayModel::Fixed {
                    first_s: 0.0,
                    subsequent_s: 0.0,
                },
            ),
            (
                "1.5,3",
                DelayModel::Fixed {
                    first_s: 1.5,
                    subsequent_s: 3.0,
                },
            ),
            ("markov", DelayModel::MARKOV),
        ] {
            let parsed = DelayModel::parse(text).unwrap();
            assert_eq!(parsed, model, "{text}");
            assert_eq!(DelayModel::parse(&parsed.to_string()).unwrap(), model);
        }
        assert_eq!(DelayModel::CLASSIC.to_string(), "5,3");
        assert_eq!(
            DelayModel::parse("0,600").unwrap(),
            DelayModel::Fixed {
                first_s: 0.0,
                subsequent_s: 600.0
            }
        );
        for (bad, expected) in [
            ("5", "expected `FIRST,SUBSEQUENT`"),
            ("1,2,3", "expected `FIRST,SUBSEQUENT`"),
            ("-1,3", "the first delay `-1`"),
            ("5,soon", "the subsequent delay `soon`"),
            ("inf,3", "the first delay `inf`"),
            (
                "1e300,3",
                "the first delay `1e300` is not a number of seconds >= 0 and <= 600",
            ),
            ("5,600.5", "the subsequent delay `600.5`"),
            ("NaN,3", "the first delay `NaN`"),
            ("5,-0.0001", "the subsequent delay `-0.0001`"),
            (",", "the first delay ``"),
            ("markov,3", "the first delay `markov`"),
        ] {
            let err = DelayModel::parse(bad).unwrap_err().to_string();
            assert!(
                err.contains(&format!("`{bad}`")) && err.contains(expected),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn classic_first_delay_is_five_steps() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut pilot = Pilot::new(PilotConfig::classic(), &mut rng);
        // Issued at t = 0: steps starting at t = 0..4 are delayed, t = 5 is followed.
        for t in 0..5 {
            pilot.update(&climb(), 1.0, &mut rng);
            assert_eq!(
                pilot.status().vertical,
                DimensionStatus::Delaying,
                "t = {t}"
            );
            assert_eq!(pilot.response().vertical, None);
        }
        pilot.update(&climb(), 1.0, &mut rng);
        assert_eq!(pilot.status().vertical, DimensionStatus::Following);
        assert_eq!(
            pilot.response().vertical.unwrap().accel_fps2,
            FIRST_VERTICAL_ACCEL_FPS2
        );
    }

    #[test]
    fn reversal_keeps_the_old_response_for_three_steps() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut pilot = Pilot::with_responding(PilotConfig::classic(), PerDimension::splat(true));
        for _ in 0..6 {
            pilot.update(&climb(), 1.0, &mut rng);
        }
        let descend = Advisories {
            vertical: Some(VerticalAdvisory::descend_at_least(25.0)),
            ..Advisories::NONE
        };
        for _ in 0..3 {
            pilot.update(&descend, 1.0, &mut rng);
            assert_eq!(
                pilot.response().vertical.unwrap().advisory,
                VerticalAdvisory::climb_at_least(25.0)
            );
        }
        pilot.update(&descend, 1.0, &mut rng);
        let v = pilot.response().vertical.unwrap();
        assert_eq!(v.advisory, VerticalAdvisory::descend_at_least(25.0));
        assert_eq!(v.accel_fps2, SUBSEQUENT_VERTICAL_ACCEL_FPS2);
        // Clear of conflict: nominal at once.
        pilot.update(&Advisories::NONE, 1.0, &mut rng);
        assert_eq!(pilot.response(), Response::NOMINAL);
        assert_eq!(pilot.status().vertical, DimensionStatus::Clear);
    }

    #[test]
    fn change_during_first_delay_keeps_the_clock() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut pilot = Pilot::with_responding(PilotConfig::classic(), PerDimension::splat(true));
        let left = Advisories {
            horizontal: Some(TurnAdvisory::from_deg_per_s(1.5)),
            ..Advisories::NONE
        };
        let strong = Advisories {
            horizontal: Some(TurnAdvisory::from_deg_per_s(3.0)),
            ..Advisories::NONE
        };
        for _ in 0..3 {
            pilot.update(&left, 1.0, &mut rng);
        }
        pilot.update(&strong, 1.0, &mut rng);
        pilot.update(&strong, 1.0, &mut rng);
        assert_eq!(pilot.response().horizontal, None);
        // Fifth step after the first issue (t = 5): follows the current advisory.
        pilot.update(&strong, 1.0, &mut rng);
        assert_eq!(
            pilot.response().horizontal,
            Some(TurnAdvisory::from_deg_per_s(3.0))
        );
    }

    #[test]
    fn non_responding_dimension_ignores() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let responds = PerDimension {
            speed: true,
            horizontal: true,
            vertical: false,
        };
        let mut pilot = Pilot::with_responding(PilotConfig::classic(), responds);
        for _ in 0..20 {
            pilot.update(&climb(), 1.0, &mut rng);
        }
        assert_eq!(pilot.status().vertical, DimensionStatus::Ignoring);
        assert_eq!(pilot.response(), Response::NOMINAL);
    }

    #[test]
    fn markov_mean_delay_is_five_seconds() {
        // Geometric delay starting at 0 with p = 1/6: mean (1 - p) / p = 5 s, sd sqrt(1-p)/p = 5.48 s;
        // 20000 samples: standard error 0.039 s, so 5 +- 0.16 is a 4-sigma band.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 20_000;
        let mut total = 0u64;
        for _ in 0..n {
            let mut pilot =
                Pilot::with_responding(PilotConfig::markov(), PerDimension::splat(true));
            let mut delay = 0u64;
            loop {
                pilot.update(&climb(), 1.0, &mut rng);
                if pilot.response().vertical.is_some() {
                    break;
                }
                delay += 1;
            }
            total += delay;
        }
        let mean = total as f64 / n as f64;
        assert!((mean - 5.0).abs() < 0.16, "mean Markov delay {mean}");
    }

    #[test]
    fn system_non_response_probability() {
        // p_none = 0.1 over 3 dimensions: each ignored with 0.1^(1/3) = 0.46416.
        let c = PilotConfig::classic().with_system_non_response(0.1, 3);
        assert!((c.non_response_probability.speed - 0.464_158_883).abs() < 1e-9);
        c.validate().unwrap();
        let bad = PilotConfig {
            non_response_probability: PerDimension::splat(1.5),
            ..c
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("non_response_probability.speed")
        );
    }

    #[test]
    fn absurd_pilot_parameters_are_refused_by_field() {
        let refused = |c: PilotConfig, field: &str, range: &str| {
            let err = c.validate().unwrap_err().to_string();
            assert!(
                err.contains(&format!("`{field}`")) && err.contains(range),
                "{err}"
            );
        };
        let fixed = |first_s, subsequent_s| PilotConfig {
            delay: DelayModel::Fixed {
                first_s,
                subsequent_s,
            },
            ..PilotConfig::classic()
        };
        refused(fixed(1e300, 3.0), "delay.first_s", "within 0..=600 s");
        refused(
            fixed(5.0, f64::NAN),
            "delay.subsequent_s",
            "within 0..=600 s",
        );
        fixed(600.0, 0.0).validate().unwrap();
        for a in [1e300, 0.0, -1.0, f64::INFINITY, f64::NAN, 33.0] {
            refused(
                PilotConfig {
                    first_vertical_accel_fps2: a,
                    ..PilotConfig::classic()
                },
                "first_vertical_accel_fps2",
                "at most 1 g",
            );
        }
        PilotConfig {
            subsequent_vertical_accel_fps2: MAX_VERTICAL_ACCEL_FPS2,
            ..PilotConfig::classic()
        }
        .validate()
        .unwrap();
    }
}
