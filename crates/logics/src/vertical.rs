//! The vertical logic (ACAS Xa / VerticalCAS dasc style, FORMULATION section 5): vertical-rate
//! advisories on the state (h, ownship rate, intruder rate, previous advisory); tau is the time
//! to horizontal closest approach.

use casx_mdp::grid::{Axis, RectilinearGrid};
use casx_mdp::model::{ActionSpace, MAX_AXES, Reward, StateSpace, SuccessorSample, Transition};
use serde::{Deserialize, Serialize};

use crate::config::{LogicKind, OnlineConfig, Response, Sense, SolveConfig, Validator};
use crate::cuts::CutPoints;
use crate::error::Result;

/// Grid of the vertical logic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalGrid {
    /// Intruder altitude minus ownship altitude (ft).
    pub h_ft: CutPoints,
    /// Ownship vertical rate (ft/s).
    pub own_rate_fps: CutPoints,
    /// Intruder vertical rate (ft/s).
    pub int_rate_fps: CutPoints,
}

/// One vertical advisory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalAction {
    /// Advisory name (e.g. `CL1500`).
    pub name: String,
    /// "none" (COC), "up" or "down".
    pub sense: Sense,
    /// Strength level for strengthening/weakening (VerticalCAS: the advisory index).
    pub strength: u32,
    /// A strong advisory (for the pilot model: SDES/SCL).
    pub strong: bool,
    /// DNC and DND: "level-off" advisories with their own cost term.
    pub level_off: bool,
    /// The ownship-rate interval (low, high) in which the ownship does NOT comply (ft/s).
    pub noncompliant_fps: [f64; 2],
    /// Ownship acceleration sigma points while this advisory is flown (ft/s^2).
    pub own_accels_fps2: Vec<f64>,
    /// Their probabilities.
    pub probabilities: Vec<f64>,
    /// Advisories that may follow this one without the disallowed-transition cost.
    pub allowed_next: Vec<String>,
}

/// Intruder and response model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalDynamics {
    /// Which advisory is flown during a step (VerticalCAS: the previous one).
    pub response: Response,
    /// Intruder acceleration sigma points (ft/s^2).
    pub int_accels_fps2: Vec<f64>,
    /// Their probabilities.
    pub int_probabilities: Vec<f64>,
    /// The intruder's rate stays within this interval (ft/s); at its edges it does not accelerate.
    pub int_rate_limits_fps: [f64; 2],
}

/// The VerticalCAS dasc reward terms (FORMULATION section 5, VerticalCAS `rewards.jl`). Rate
/// thresholds are in ft/min as in the source (divided by 60 in the code).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalRewardConfig {
    /// Collision cost: cost * exp(-sep / sep_scale) * exp(-tau / tau_scale), every layer.
    pub collision_cost: f64,
    /// Separation scale of the collision cost (ft).
    pub collision_sep_scale_ft: f64,
    /// Tau scale of the collision cost (s).
    pub collision_tau_scale_s: f64,
    /// Cost of ending an advisory: cost * exp(-|h at tau| / sep_scale) * exp(-tau / tau_scale).
    pub end_advisory_cost: f64,
    /// Separation scale of the ending cost (ft).
    pub end_advisory_sep_scale_ft: f64,
    /// Tau scale of the ending cost (s).
    pub end_advisory_tau_scale_s: f64,
    /// Cost of COC, DNC or DND from COC near a conflict (same form).
    pub coc_near_cost: f64,
    /// Separation scale (ft).
    pub coc_near_sep_scale_ft: f64,
    /// Tau scale (s).
    pub coc_near_tau_scale_s: f64,
    /// Cost of a transition outside `allowed_next`.
    pub disallowed_cost: f64,
    /// A down-sense advisory with h < -this (or up-sense with h > this) crosses (ft).
    pub crossing_h_ft: f64,
    /// Crossing with a preventive advisory and sep above `crossing_preventive_sep_ft`.
    pub crossing_preventive_cost: f64,
    /// Separation threshold of the preventive crossing cost (ft).
    pub crossing_preventive_sep_ft: f64,
    /// Crossing with sep above `crossing_sep_ft`.
    pub crossing_cost: f64,
    /// Separation threshold of the crossing cost (ft).
    pub crossing_sep_ft: f64,
    /// Crossing against the current rate when |rate| exceeds this (ft/min) ...
    pub crossing_rate_threshold_fpm: f64,
    /// ... costs this per ft/s of rate change.
    pub crossing_rate_cost: f64,
    /// Any corrective advisory.
    pub corrective_cost: f64,
    /// Corrective with sep > `far_sep_ft` and closure < `far_closure_fpm`.
    pub corrective_far_cost: f64,
    /// Separation threshold of the "far" terms (ft).
    pub far_sep_ft: f64,
    /// Closure threshold of the "far" terms (ft/min).
    pub far_closure_fpm: f64,
    /// Corrective with sep > `very_far_sep_ft` and closure < `very_far_closure_fpm`.
    pub corrective_very_far_cost: f64,
    /// Separation threshold (ft).
    pub very_far_sep_ft: f64,
    /// Closure threshold (ft/min).
    pub very_far_closure_fpm: f64,
    /// Preventive with sep > `far_sep_ft` and closure < `far_closure_fpm`.
    pub preventive_far_cost: f64,
    /// Reversal cost.
    pub reversal_cost: f64,
    /// Strengthening cost (fires on every first alert from COC).
    pub strengthening_cost: f64,
    /// Weakening cost.
    pub weakening_cost: f64,
    /// Corrective level-off (DNC/DND) or any preventive advisory.
    pub level_off_cost: f64,
    /// Closure threshold of the high-closure terms (ft/min).
    pub high_closure_fpm: f64,
    /// Extra for the level-off/preventive term at high closure.
    pub level_off_high_closure_cost: f64,
    /// Other advisories at high closure.
    pub high_closure_cost: f64,
    /// Any advisory at low closure.
    pub low_closure_cost: f64,
    /// Reward of COC (a tie breaker).
    pub coc_bonus: f64,
    /// Cost per ft/s of rate change needed to comply.
    pub rate_change_cost: f64,
    /// Any advisory at high closure (a second, separate term of the source).
    pub advisory_high_closure_cost: f64,
}

/// A vertical logic configuration (`kind = "vertical"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalConfig {
    /// Always `vertical`.
    pub kind: LogicKind,
    /// Configuration name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Time step, tau layers, warm start, discount.
    pub solve: SolveConfig,
    /// State grid.
    pub grid: VerticalGrid,
    /// Intruder and response model.
    pub dynamics: VerticalDynamics,
    /// Advisories, COC first.
    pub actions: Vec<VerticalAction>,
    /// Reward.
    pub reward: VerticalRewardConfig,
    /// Online settings (optional `[online]` section).
    #[serde(default, skip_serializing_if = "OnlineConfig::is_default")]
    pub online: OnlineConfig,
}

impl VerticalConfig {
    pub(crate) fn resolve_grid(&self, v: &Validator) -> Result<[Vec<f64>; 3]> {
        Ok([
            v.cuts("h_ft", &self.grid.h_ft)?,
            v.cuts("own_rate_fps", &self.grid.own_rate_fps)?,
            v.cuts("int_rate_fps", &self.grid.int_rate_fps)?,
        ])
    }

    pub(crate) fn validate(&self, v: &Validator) -> Result<()> {
        if self.kind != LogicKind::Vertical {
            return Err(v.err("kind", "expected \"vertical\"".into()));
        }
        self.solve.validate(v)?;
        self.resolve_grid(v)?;
        v.actions(
            self.actions
                .iter()
                .map(|a| (a.name.as_str(), a.sense, a.strength)),
            &[Sense::None, Sense::Up, Sense::Down],
        )?;
        for (i, a) in self.actions.iter().enumerate() {
            let key = format!("actions[{i}]");
            v.probabilities(
                &format!("{key}.probabilities"),
                a.own_accels_fps2.len(),
                &a.probabilities,
            )?;
            if !a.noncompliant_fps.iter().all(|x| x.is_finite())
                || a.noncompliant_fps[0] >= a.noncompliant_fps[1]
            {
                return Err(v.err(
                    &format!("{key}.noncompliant_fps"),
                    "needs low < high".into(),
                ));
            }
            for (j, next) in a.allowed_next.iter().enumerate() {
                if !self.actions.iter().any(|b| &b.name == next) {
                    return Err(v.err(
                        &format!("{key}.allowed_next[{j}]"),
                        format!("unknown action `{next}`"),
                    ));
                }
            }
        }
        v.probabilities(
            "dynamics.int_probabilities",
            self.dynamics.int_accels_fps2.len(),
            &self.dynamics.int_probabilities,
        )?;
        let [lo, hi] = self.dynamics.int_rate_limits_fps;
        if !lo.is_finite() || !hi.is_finite() || lo >= hi {
            return Err(v.err("dynamics.int_rate_limits_fps", "needs low < high".into()));
        }
        Ok(())
    }
}

/// Axis names of the vertical grid, in grid order.
pub const VERTICAL_AXES: [&str; 4] = ["h_ft", "own_rate_fps", "int_rate_fps", "prev_advisory"];

/// Rate change (ft/s over one step) after the compliance rule of VerticalCAS `dynamics`: no
/// change when the rate is outside the open interval (low, high) (or on an edge); otherwise
/// clipped so the new rate stays inside [low, high].
pub fn clipped_rate_change(rate: f64, dv: f64, [low, high]: [f64; 2]) -> f64 {
    if low >= rate || high <= rate {
        0.0
    } else if low > rate + dv {
        low - rate
    } else if high < rate + dv {
        high - rate
    } else {
        dv
    }
}

/// The vertical logic as a layered MDP.
#[derive(Debug, Clone)]
pub struct VerticalMdp {
    config: VerticalConfig,
    grid: RectilinearGrid,
    names: Vec<String>,
    allowed: Vec<Vec<bool>>,
    tau_values: Vec<f64>,
    /// Per tau layer: exp(-tau / scale) for the collision, ending and COC-near scales.
    tau_terms: Vec<[f64; 3]>,
    /// h cut points and exp(-|h| / collision scale) at each (the solver asks for grid points).
    h_cuts: Vec<f64>,
    h_terms: Vec<f64>,
}

/// The state grid of a vertical configuration: (h, own rate, intruder rate, previous advisory).
pub(crate) fn vertical_grid(config: &VerticalConfig, v: &Validator) -> Result<RectilinearGrid> {
    let map = |e: casx_mdp::MdpError| crate::error::LogicsError::Mdp {
        context: "building the state grid".into(),
        message: e.to_string(),
    };
    let [h, own, int] = config.resolve_grid(v)?;
    RectilinearGrid::new(vec![
        Axis::continuous(VERTICAL_AXES[0], h).map_err(map)?,
        Axis::continuous(VERTICAL_AXES[1], own).map_err(map)?,
        Axis::continuous(VERTICAL_AXES[2], int).map_err(map)?,
        Axis::discrete(VERTICAL_AXES[3], config.actions.len()).map_err(map)?,
    ])
    .map_err(map)
}

impl VerticalMdp {
    /// Build the MDP of a validated configuration.
    pub fn new(config: VerticalConfig) -> Result<Self> {
        let v = Validator {
            source_name: config.name.clone(),
        };
        config.validate(&v)?;
        let grid = vertical_grid(&config, &v)?;
        let names: Vec<String> = config.actions.iter().map(|a| a.name.clone()).collect();
        let allowed = config
            .actions
            .iter()
            .map(|a| names.iter().map(|n| a.allowed_next.contains(n)).collect())
            .collect();
        let tau_values = config.solve.tau_values();
        let c = &config.reward;
        let tau_terms = tau_values
            .iter()
            .map(|&tau| {
                [
                    (-tau / c.collision_tau_scale_s).exp(),
                    (-tau / c.end_advisory_tau_scale_s).exp(),
                    (-tau / c.coc_near_tau_scale_s).exp(),
                ]
            })
            .collect();
        let h_cuts = grid.axis(0).cuts().map(<[f64]>::to_vec).unwrap_or_default();
        let h_terms = h_cuts
            .iter()
            .map(|h| (-h.abs() / c.collision_sep_scale_ft).exp())
            .collect();
        Ok(Self {
            config,
            grid,
            names,
            allowed,
            tau_values,
            tau_terms,
            h_cuts,
            h_terms,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &VerticalConfig {
        &self.config
    }

    /// One step (VerticalCAS `dynamics`): returns (h, own rate, intruder rate) after the ownship
    /// flies `flown` with acceleration sample `own_accel` and the intruder `int_accel`.
    pub fn step(
        &self,
        [h, vown, vint]: [f64; 3],
        own_accel: f64,
        int_accel: f64,
        flown: usize,
    ) -> [f64; 3] {
        let dt = self.config.solve.time_step_s;
        let dv0 = clipped_rate_change(
            vown,
            own_accel * dt,
            self.config.actions[flown].noncompliant_fps,
        );
        let dv1 = clipped_rate_change(
            vint,
            int_accel * dt,
            self.config.dynamics.int_rate_limits_fps,
        );
        // Same evaluation order as the source: h - vown - a0/2 + vint + a1/2 (dt = 1).
        let next_h = h - vown * dt - 0.5 * dv0 * dt + vint * dt + 0.5 * dv1 * dt;
        [next_h, vown + dv0, vint + dv1]
    }

    fn is_down(&self, a: usize) -> bool {
        self.config.actions[a].sense == Sense::Down
    }

    fn is_up(&self, a: usize) -> bool {
        self.config.actions[a].sense == Sense::Up
    }

    /// The dasc reward of `ra` in state (h, vown, vint, pra) at tau (s); the terms in the order of
    /// the source.
    pub fn reward_at(&self, x: [f64; 3], pra: usize, ra: usize, tau: f64) -> f64 {
        let c = &self.config.reward;
        let tau_terms = [
            (-tau / c.collision_tau_scale_s).exp(),
            (-tau / c.end_advisory_tau_scale_s).exp(),
            (-tau / c.coc_near_tau_scale_s).exp(),
        ];
        let sep_term = (-x[0].abs() / c.collision_sep_scale_ft).exp();
        self.reward_terms(x, pra, ra, tau, tau_terms, sep_term)
    }

    /// The reward with the exponentials of tau and of the separation given (bitwise the same
    /// values [`VerticalMdp::reward_at`] computes).
    fn reward_terms(
        &self,
        [h, vown, vint]: [f64; 3],
        pra: usize,
        ra: usize,
        tau: f64,
        tau_terms: [f64; 3],
        sep_term: f64,
    ) -> f64 {
        let c = &self.config.reward;
        let acts = &self.config.actions;
        let mut r = 0.0;
        let sep = h.abs();
        let sep_at_tau0 = (h + vint * tau - vown * tau).abs();
        let rel = vint - vown;
        let closure = if (rel > 0.0 && h > 0.0) || (rel < 0.0 && h < 0.0) {
            0.0
        } else {
            rel.abs()
        };
        let crossing =
            (h < -c.crossing_h_ft && self.is_down(ra)) || (h > c.crossing_h_ft && self.is_up(ra));
        let mut delta_vown = 0.0;
        let mut corrective = false;
        let mut preventive = false;
        let mut weakening = false;
        let mut strengthening = false;
        let mut reversal = false;
        if ra != 0 {
            if pra != 0 {
                reversal = acts[pra].sense != acts[ra].sense;
            }
            if !reversal {
                weakening = acts[pra].strength > acts[ra].strength;
                strengthening = acts[pra].strength < acts[ra].strength;
            }
            let [v_low, v_high] = acts[ra].noncompliant_fps;
            corrective = vown > v_low && vown < v_high;
            preventive = !corrective;
            if corrective {
                delta_vown = if self.is_down(ra) {
                    (v_low - vown).abs()
                } else {
                    (v_high - vown).abs()
                };
            }
        }
        let level_off = acts[ra].level_off && corrective;
        let maintain = ra != 0 && preventive;

        r -= c.collision_cost * sep_term * tau_terms[0];
        if ra == 0 && pra != 0 {
            r -= c.end_advisory_cost
                * (-sep_at_tau0 / c.end_advisory_sep_scale_ft).exp()
                * tau_terms[1];
        } else if pra == 0 && (ra == 0 || acts[ra].level_off) {
            r -= c.coc_near_cost * (-sep_at_tau0 / c.coc_near_sep_scale_ft).exp() * tau_terms[2];
        }
        if !self.allowed[pra][ra] {
            r -= c.disallowed_cost;
        }
        if crossing {
            if preventive && sep > c.crossing_preventive_sep_ft {
                r -= c.crossing_preventive_cost;
            }
            if sep > c.crossing_sep_ft {
                r -= c.crossing_cost;
            }
            if vown.abs() > c.crossing_rate_threshold_fpm / 60.0
                && ((vown > 0.0 && self.is_down(ra)) || (vown < 0.0 && self.is_up(ra)))
            {
                r -= c.crossing_rate_cost * delta_vown;
            }
        }
        let far_closure = c.far_closure_fpm / 60.0;
        if corrective {
            r -= c.corrective_cost;
            if sep > c.far_sep_ft && closure < far_closure {
                r -= c.corrective_far_cost;
            }
            if sep > c.very_far_sep_ft && closure < c.very_far_closure_fpm / 60.0 {
                r -= c.corrective_very_far_cost;
            }
        } else if preventive && sep > c.far_sep_ft && closure < far_closure {
            r -= c.preventive_far_cost;
        }
        if reversal {
            r -= c.reversal_cost;
        }
        if strengthening {
            r -= c.strengthening_cost;
        }
        if weakening {
            r -= c.weakening_cost;
        }
        let high_closure = c.high_closure_fpm / 60.0;
        if level_off || maintain {
            r -= c.level_off_cost;
            if closure > high_closure {
                r -= c.level_off_high_closure_cost;
            }
        } else if ra != 0 && closure > high_closure {
            r -= c.high_closure_cost;
        }
        if closure < high_closure && ra != 0 {
            r -= c.low_closure_cost;
        }
        if ra == 0 {
            r += c.coc_bonus;
        } else {
            r -= c.rate_change_cost * delta_vown;
            if closure > high_closure {
                r -= c.advisory_high_closure_cost;
            }
        }
        r
    }

    fn flown(&self, prev: usize, action: usize) -> usize {
        self.config.dynamics.response.flown(prev, action)
    }
}

impl StateSpace for VerticalMdp {
    fn state_grid(&self) -> &RectilinearGrid {
        &self.grid
    }
}

impl ActionSpace for VerticalMdp {
    fn action_names(&self) -> &[String] {
        &self.names
    }
}

impl Transition for VerticalMdp {
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        let s = [state[0], state[1], state[2]];
        let prev = state[3].round() as usize;
        let flown = self.flown(prev, action);
        let own = &self.config.actions[flown];
        let d = &self.config.dynamics;
        for (&p_own, &a_own) in own.probabilities.iter().zip(&own.own_accels_fps2) {
            for (&p_int, &a_int) in d.int_probabilities.iter().zip(&d.int_accels_fps2) {
                let next = self.step(s, a_own, a_int, flown);
                let mut point = [0.0; MAX_AXES];
                point[..3].copy_from_slice(&next);
                point[3] = action as f64;
                out.push(SuccessorSample {
                    weight: p_own * p_int,
                    point,
                });
            }
        }
    }

    fn action_changes_only_discrete_axes(&self) -> bool {
        self.config.dynamics.response == Response::PreviousAdvisory
    }
}

impl Reward for VerticalMdp {
    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64 {
        let prev = state[3].round() as usize;
        let h = state[0];
        let i = self.h_cuts.partition_point(|&c| c < h);
        let sep_term = match self.h_cuts.get(i) {
            Some(&cut) if cut == h => self.h_terms[i],
            _ => (-h.abs() / self.config.reward.collision_sep_scale_ft).exp(),
        };
        let x = [state[0], state[1], state[2]];
        self.reward_terms(
            x,
            prev,
            action,
            self.tau_values[tau_index],
            self.tau_terms[tau_index],
            sep_term,
        )
    }
}
