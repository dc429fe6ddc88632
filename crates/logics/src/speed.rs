//! The speed logic (the paper's Tables 2-3, FORMULATION section 3): along-path acceleration
//! advisories on the state (r, theta, psi, v_own, v_int, previous advisory), 10 s steps.
//!
//! Transition: both aircraft fly a constant-acceleration, constant-turn-rate arc for one step.
//! Zero-mean Gaussian noise on the ownship speed (under COC only: an advisory makes the response
//! in the speed dimension deterministic), the ownship heading, the intruder speed and the
//! intruder heading is discretised into a symmetric "cross" sigma-point set (see
//! [`SpeedNoise`]). Reward: the ACAS Xu structure ([`XuRewardConfig`]).

use casx_mdp::grid::RectilinearGrid;
use casx_mdp::model::{ActionSpace, MAX_AXES, Reward, StateSpace, SuccessorSample, Transition};
use serde::{Deserialize, Serialize};

use crate::config::{
    LogicKind, OnlineConfig, Response, Sense, SolveConfig, Validator, XuRewardConfig,
};
use crate::error::Result;
use crate::horizontal::{HorizontalGrid, deg_to_rad, horizontal_grid, wrap_once};
use crate::xu::XuReward;

/// What a speed advisory does to the ownship.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpeedMode {
    /// Clear of conflict: the ownship speed follows the noise model.
    Coc,
    /// Maintain the current speed exactly.
    Maintain,
    /// Accelerate along the flight path by `accel_g` (negative: decelerate).
    Accelerate,
}

/// One speed advisory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedAction {
    /// Advisory name (e.g. `SA`).
    pub name: String,
    /// "none", "accelerate" or "decelerate".
    pub sense: Sense,
    /// Strength level for strengthening/weakening costs.
    pub strength: u32,
    /// Strong advisories pay the extra `reward.strong_alert_cost`.
    pub strong: bool,
    /// Effect on the ownship.
    pub mode: SpeedMode,
    /// Along-path acceleration (g; 0 for COC and maintain).
    pub accel_g: f64,
}

/// Noise standard deviations per step and the sigma-point rule.
///
/// With `n` noisy variables (sd > 0) the sigma points are the centre (probability
/// `center_weight`, omitted when 0) and, for each variable alone, `+-sqrt(n / (1 - center_weight))`
/// standard deviations (probability `(1 - center_weight) / (2 n)` each): the set reproduces the
/// mean and the covariance of the Gaussian exactly with `2 n (+1)` successors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedNoise {
    /// Ownship speed change sd per step (ft/s), applied under COC only.
    pub own_speed_sd_fps: f64,
    /// Intruder speed change sd per step (ft/s).
    pub int_speed_sd_fps: f64,
    /// Ownship heading change sd per step (deg).
    pub own_heading_sd_deg: f64,
    /// Intruder heading change sd per step (deg).
    pub int_heading_sd_deg: f64,
    /// Probability of the centre sigma point, in [0, 1).
    pub center_weight: f64,
}

/// Ownship speed envelope and units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedDynamics {
    /// Which advisory is flown during a step (the paper: the one just selected).
    pub response: Response,
    /// Gravity for `accel_g` (ft/s^2).
    pub g_fps2: f64,
    /// The ownship speed never drops below this (ft/s).
    pub own_speed_min_fps: f64,
    /// The ownship speed never exceeds this (ft/s).
    pub own_speed_max_fps: f64,
    /// Pilot delay before a first advisory (from COC) takes effect (s): in the step that issues
    /// it the acceleration acts only over the last `time_step_s - delay` seconds. 0 (the
    /// default) is an immediate response. The simulator's pilot takes 5 s; a logic that assumes
    /// less plans manoeuvres (decelerating to let a crossing intruder pass ahead) that the real
    /// response is too late to complete.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub initial_delay_s: f64,
    /// The same for a change of advisory (the simulator's pilot: 3 s).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub subsequent_delay_s: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// A speed logic configuration (`kind = "speed"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedConfig {
    /// Always `speed`.
    pub kind: LogicKind,
    /// Configuration name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Time step, tau layers, warm start, discount.
    pub solve: SolveConfig,
    /// State grid.
    pub grid: HorizontalGrid,
    /// Ownship speed envelope.
    pub dynamics: SpeedDynamics,
    /// Transition noise.
    pub noise: SpeedNoise,
    /// Advisories, COC first.
    pub actions: Vec<SpeedAction>,
    /// Reward.
    pub reward: XuRewardConfig,
    /// Online settings (optional `[online]` section).
    #[serde(default, skip_serializing_if = "OnlineConfig::is_default")]
    pub online: OnlineConfig,
}

impl SpeedConfig {
    pub(crate) fn validate(&self, v: &Validator) -> Result<()> {
        if self.kind != LogicKind::Speed {
            return Err(v.err("kind", "expected \"speed\"".into()));
        }
        self.solve.validate(v)?;
        self.grid.resolve(v)?;
        v.actions(
            self.actions
                .iter()
                .map(|a| (a.name.as_str(), a.sense, a.strength)),
            &[Sense::None, Sense::Accelerate, Sense::Decelerate],
        )?;
        for (i, a) in self.actions.iter().enumerate() {
            let key = format!("actions[{i}]");
            if (i == 0) != (a.mode == SpeedMode::Coc) {
                return Err(v.err(
                    &format!("{key}.mode"),
                    "exactly the first action has mode \"coc\"".into(),
                ));
            }
            match a.mode {
                SpeedMode::Coc | SpeedMode::Maintain if a.accel_g != 0.0 => {
                    return Err(v.err(
                        &format!("{key}.accel_g"),
                        "must be 0 for modes \"coc\" and \"maintain\"".into(),
                    ));
                }
                SpeedMode::Accelerate => {
                    let expected = if a.accel_g > 0.0 {
                        Sense::Accelerate
                    } else {
                        Sense::Decelerate
                    };
                    if !(a.accel_g.is_finite() && a.accel_g != 0.0) {
                        return Err(v.err(
                            &format!("{key}.accel_g"),
                            "must be a non-zero acceleration".into(),
                        ));
                    }
                    if a.sense != expected {
                        return Err(v.err(
                            &format!("{key}.sense"),
                            format!("an acceleration of {} g has sense {expected:?}", a.accel_g),
                        ));
                    }
                }
                _ => {}
            }
        }
        let n = &self.noise;
        for (key, sd) in [
            ("own_speed_sd_fps", n.own_speed_sd_fps),
            ("int_speed_sd_fps", n.int_speed_sd_fps),
            ("own_heading_sd_deg", n.own_heading_sd_deg),
            ("int_heading_sd_deg", n.int_heading_sd_deg),
        ] {
            if !(sd.is_finite() && sd >= 0.0) {
                return Err(v.err(
                    &format!("noise.{key}"),
                    format!("a standard deviation must be >= 0, got {sd}"),
                ));
            }
        }
        if !(n.center_weight >= 0.0 && n.center_weight < 1.0) {
            return Err(v.err(
                "noise.center_weight",
                format!("must be in [0, 1), got {}", n.center_weight),
            ));
        }
        let d = &self.dynamics;
        if !d.g_fps2.is_finite() || d.g_fps2 <= 0.0 {
            return Err(v.err("dynamics.g_fps2", "must be positive".into()));
        }
        for (key, delay) in [
            ("initial_delay_s", d.initial_delay_s),
            ("subsequent_delay_s", d.subsequent_delay_s),
        ] {
            if !(delay >= 0.0 && delay < self.solve.time_step_s) {
                return Err(v.err(
                    &format!("dynamics.{key}"),
                    format!(
                        "must be in [0, time_step_s = {}) s, got {delay}",
                        self.solve.time_step_s
                    ),
                ));
            }
            if delay > 0.0 && d.response != Response::NewAdvisory {
                return Err(v.err(
                    &format!("dynamics.{key}"),
                    "a response delay needs response = \"new-advisory\" (\"previous-advisory\" already lags a whole step)".into(),
                ));
            }
        }
        if !(d.own_speed_min_fps >= 0.0 && d.own_speed_min_fps <= d.own_speed_max_fps) {
            return Err(v.err(
                "dynamics.own_speed_min_fps",
                "needs 0 <= own_speed_min_fps <= own_speed_max_fps".into(),
            ));
        }
        self.reward.validate(v)
    }
}

/// One noise sample: (probability, own speed change ft/s, own heading change rad, intruder speed
/// change ft/s, intruder heading change rad) over one step.
pub type NoiseSample = (f64, [f64; 4]);

/// The cross sigma-point set of independent zero-mean Gaussians with standard deviations `sd`
/// (see [`SpeedNoise`]).
pub fn cross_sigma_points(sd: [f64; 4], center_weight: f64) -> Vec<NoiseSample> {
    let noisy: Vec<usize> = (0..4).filter(|&i| sd[i] > 0.0).collect();
    if noisy.is_empty() {
        return vec![(1.0, [0.0; 4])];
    }
    let n = noisy.len() as f64;
    let spread = (n / (1.0 - center_weight)).sqrt();
    let w = (1.0 - center_weight) / (2.0 * n);
    let mut points = Vec::with_capacity(2 * noisy.len() + 1);
    if center_weight > 0.0 {
        points.push((center_weight, [0.0; 4]));
    }
    for &i in &noisy {
        for sign in [1.0, -1.0] {
            let mut x = [0.0; 4];
            x[i] = sign * spread * sd[i];
            points.push((w, x));
        }
    }
    points
}

fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-8 { 1.0 } else { x.sin() / x }
}

/// `(cos x, sin x)`.
trait SinCos {
    fn sin_cos_swapped(self) -> (f64, f64);
}

impl SinCos for f64 {
    fn sin_cos_swapped(self) -> (f64, f64) {
        (self.cos(), self.sin())
    }
}

/// A noise sample with its trigonometry.
#[derive(Debug, Clone, Copy)]
struct PreparedSample {
    weight: f64,
    noise: [f64; 4],
    turns: NoiseTurns,
}

/// The trigonometry of a state in one step: `r cos(theta)`, `r sin(theta)`.
#[derive(Debug, Clone, Copy)]
struct StateAngles {
    r_cos_t: f64,
    r_sin_t: f64,
}

impl StateAngles {
    fn new(r: f64, t: f64) -> Self {
        let (cos_t, sin_t) = t.sin_cos_swapped();
        Self {
            r_cos_t: r * cos_t,
            r_sin_t: r * sin_t,
        }
    }
}

/// The trigonometry of one noise sample's heading changes, the same for every state.
#[derive(Debug, Clone, Copy)]
struct NoiseTurns {
    sinc_own: f64,
    sinc_int: f64,
    cos_half_own: f64,
    sin_half_own: f64,
    half_dh_int: f64,
}

impl NoiseTurns {
    fn new([_, dh_own, _, dh_int]: [f64; 4]) -> Self {
        let (cos_half_own, sin_half_own) = (0.5 * dh_own).sin_cos_swapped();
        Self {
            sinc_own: sinc(0.5 * dh_own),
            sinc_int: sinc(0.5 * dh_int),
            cos_half_own,
            sin_half_own,
            half_dh_int: 0.5 * dh_int,
        }
    }
}

/// The speed logic as a layered MDP.
#[derive(Debug, Clone)]
pub struct SpeedMdp {
    config: SpeedConfig,
    grid: RectilinearGrid,
    names: Vec<String>,
    /// Per flown advisory: its sigma points, including its deterministic speed change.
    samples: Vec<Vec<PreparedSample>>,
    /// The same in the step that issues a first advisory (after the initial delay) ...
    first_samples: Vec<Vec<PreparedSample>>,
    /// ... and a changed one (after the subsequent delay).
    change_samples: Vec<Vec<PreparedSample>>,
    reward: XuReward,
}

impl SpeedMdp {
    /// Build the MDP of a validated configuration.
    pub fn new(config: SpeedConfig) -> Result<Self> {
        let v = Validator {
            source_name: config.name.clone(),
        };
        config.validate(&v)?;
        let cuts = config.grid.resolve(&v)?;
        let grid = horizontal_grid(cuts.clone(), config.actions.len())?;
        let dt = config.solve.time_step_s;
        let n = &config.noise;
        // Every standard deviation is per step (the heading changes linearly over the step). An
        // advisory's speed change acts over the part of the step after the pilot's delay.
        let samples_after = |delay: f64| -> Vec<Vec<PreparedSample>> {
            config
                .actions
                .iter()
                .map(|a| {
                    let own_speed_sd = if a.mode == SpeedMode::Coc {
                        n.own_speed_sd_fps
                    } else {
                        0.0
                    };
                    let sd = [
                        own_speed_sd,
                        deg_to_rad(n.own_heading_sd_deg),
                        n.int_speed_sd_fps,
                        deg_to_rad(n.int_heading_sd_deg),
                    ];
                    let dv = a.accel_g * config.dynamics.g_fps2 * (dt - delay);
                    cross_sigma_points(sd, n.center_weight)
                        .into_iter()
                        .map(|(weight, mut noise)| {
                            noise[0] += dv;
                            PreparedSample {
                                weight,
                                noise,
                                turns: NoiseTurns::new(noise),
                            }
                        })
                        .collect()
                })
                .collect()
        };
        let samples = samples_after(0.0);
        let first_samples = samples_after(config.dynamics.initial_delay_s);
        let change_samples = samples_after(config.dynamics.subsequent_delay_s);
        let reward = XuReward::new(
            config.reward.clone(),
            config.actions.iter().map(|a| a.sense).collect(),
            config.actions.iter().map(|a| a.strength).collect(),
            config.actions.iter().map(|a| a.strong).collect(),
            config.solve.time_step_s,
        )
        .with_cache(&cuts);
        let names = config.actions.iter().map(|a| a.name.clone()).collect();
        Ok(Self {
            config,
            grid,
            names,
            samples,
            first_samples,
            change_samples,
            reward,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SpeedConfig {
        &self.config
    }

    /// One step: speeds change linearly by `dv_own`, `dv_int` (ownship clamped to its envelope,
    /// intruder to >= 0) while headings change linearly by `dh_own`, `dh_int`; each aircraft flies
    /// the resulting arc (chord of length `s sinc(dh / 2)` in direction `heading + dh / 2`, `s` the
    /// distance flown). Returns (r, theta, psi, v_own, v_int) in the new ownship frame.
    pub fn step(&self, state: [f64; 5], noise: [f64; 4]) -> [f64; 5] {
        self.step_after(state, noise, 0.0)
    }

    /// [`SpeedMdp::step`] with the ownship's speed change starting `delay_s` into the step
    /// (constant speed before it).
    pub fn step_after(&self, state: [f64; 5], noise: [f64; 4], delay_s: f64) -> [f64; 5] {
        self.step_delayed(state, noise, delay_s, 0.0)
    }

    /// [`SpeedMdp::step_after`] with the speed changing by `delay_dv` (linearly) during the delay:
    /// the previous advisory's acceleration, which the pilot keeps flying until it responds to a
    /// changed one. `noise[0]` is the speed change over the rest of the step.
    pub fn step_delayed(
        &self,
        [r, t, p, v0, v1]: [f64; 5],
        noise: [f64; 4],
        delay_s: f64,
        delay_dv: f64,
    ) -> [f64; 5] {
        let angles = StateAngles::new(r, t);
        let turns = NoiseTurns::new(noise);
        let (cos_p, sin_p) = (p + turns.half_dh_int).sin_cos_swapped();
        self.step_with(
            [r, t, p, v0, v1],
            noise,
            delay_s,
            delay_dv,
            &angles,
            &turns,
            (cos_p, sin_p),
        )
    }

    /// [`SpeedMdp::step_delayed`] with its trigonometry given: the state's (`angles`), the noise
    /// sample's (`turns`) and `cos`, `sin` of `p + dh_int / 2`. The successors of one state share
    /// the first, every state shares the second (a noise set is fixed), and the third takes one of
    /// a few values per state; the arithmetic is the same expression for expression, so the
    /// result is bitwise [`SpeedMdp::step_delayed`]'s.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn step_with(
        &self,
        [_, _, p, v0, v1]: [f64; 5],
        [dv_own, dh_own, dv_int, dh_int]: [f64; 4],
        delay_s: f64,
        delay_dv: f64,
        angles: &StateAngles,
        turns: &NoiseTurns,
        (cos_p, sin_p): (f64, f64),
    ) -> [f64; 5] {
        let dt = self.config.solve.time_step_s;
        let d = &self.config.dynamics;
        let clamp = |v: f64| v.clamp(d.own_speed_min_fps, d.own_speed_max_fps);
        let v0_mid = if delay_dv == 0.0 {
            v0
        } else {
            clamp(v0 + delay_dv)
        };
        let v0_next = clamp(v0_mid + dv_own);
        let v1_next = (v1 + dv_int).max(0.0);
        // Distance flown: trapezoids over the delay and over the rest of the step. A speed that
        // reaches an envelope bound within a part is taken as linear to its clamped end, the same
        // approximation as the undelayed step's.
        let s0 = if delay_s == 0.0 {
            0.5 * (v0 + v0_next) * dt
        } else {
            0.5 * (v0 + v0_mid) * delay_s + 0.5 * (v0_mid + v0_next) * (dt - delay_s)
        };
        let s1 = 0.5 * (v1 + v1_next) * dt;
        let c0 = s0 * turns.sinc_own;
        let c1 = s1 * turns.sinc_int;
        let x = angles.r_cos_t + c1 * cos_p - c0 * turns.cos_half_own;
        let y = angles.r_sin_t + c1 * sin_p - c0 * turns.sin_half_own;
        let r_new = (x * x + y * y).sqrt();
        let t_new = wrap_once(y.atan2(x) - dh_own);
        let p_new = wrap_once(p + dh_int - dh_own);
        [r_new, t_new, p_new, v0_next, v1_next]
    }

    fn flown(&self, prev: usize, action: usize) -> usize {
        self.config.dynamics.response.flown(prev, action)
    }
}

impl StateSpace for SpeedMdp {
    fn state_grid(&self) -> &RectilinearGrid {
        &self.grid
    }
}

impl ActionSpace for SpeedMdp {
    fn action_names(&self) -> &[String] {
        &self.names
    }
}

impl Transition for SpeedMdp {
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        let s = [state[0], state[1], state[2], state[3], state[4]];
        let prev = state[5].round() as usize;
        let flown = self.flown(prev, action);
        let d = &self.config.dynamics;
        let actions = &self.config.actions;
        // A first advisory (from COC) that changes the speed acts after the initial delay (the
        // aircraft keeps its speed until then); a changed advisory (not COC, which ends the
        // response at once) after the subsequent delay, during which the pilot keeps flying the
        // previous advisory's acceleration. Both need the new-advisory response (validated).
        let (samples, delay, delay_dv) = if action == prev || actions[flown].mode == SpeedMode::Coc
        {
            (&self.samples[flown], 0.0, 0.0)
        } else if prev == 0 {
            if actions[flown].mode == SpeedMode::Accelerate {
                (&self.first_samples[flown], d.initial_delay_s, 0.0)
            } else {
                (&self.samples[flown], 0.0, 0.0)
            }
        } else {
            let previous_accel = match actions[prev].mode {
                SpeedMode::Accelerate => actions[prev].accel_g * d.g_fps2,
                _ => 0.0,
            };
            (
                &self.change_samples[flown],
                d.subsequent_delay_s,
                previous_accel * d.subsequent_delay_s,
            )
        };
        let angles = StateAngles::new(s[0], s[1]);
        // cos, sin of p + dh_int / 2 for the few distinct intruder turns of the set (bitwise
        // the same numbers as computing them per sample).
        let mut turn_cache: [(u64, (f64, f64)); 4] = [(u64::MAX, (0.0, 0.0)); 4];
        for &PreparedSample {
            weight,
            noise,
            ref turns,
        } in samples
        {
            let key = turns.half_dh_int.to_bits();
            let trig = match turn_cache.iter().find(|(k, _)| *k == key) {
                Some(&(_, trig)) => trig,
                None => {
                    let trig = (s[2] + turns.half_dh_int).sin_cos_swapped();
                    if let Some(slot) = turn_cache.iter_mut().find(|(k, _)| *k == u64::MAX) {
                        *slot = (key, trig);
                    }
                    trig
                }
            };
            let next = self.step_with(s, noise, delay, delay_dv, &angles, turns, trig);
            let mut point = [0.0; MAX_AXES];
            point[..5].copy_from_slice(&next);
            point[5] = action as f64;
            out.push(SuccessorSample { weight, point });
        }
    }

    fn action_changes_only_discrete_axes(&self) -> bool {
        self.config.dynamics.response == Response::PreviousAdvisory
    }
}

impl Reward for SpeedMdp {
    /// The NMAC term only counts at tau = 0: rewards are the same in every layer from 1 on.
    fn reward_constant_from_layer(&self) -> Option<usize> {
        Some(1)
    }

    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64 {
        let prev = state[5].round() as usize;
        self.reward.reward(
            [state[0], state[1], state[2], state[3], state[4]],
            prev,
            action,
            tau_index == 0,
        )
    }
}
