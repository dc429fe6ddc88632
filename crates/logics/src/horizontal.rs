//! The horizontal logic (ACAS Xu / HorizontalCAS style, FORMULATION section 4): turn advisories
//! on the state (r, theta, psi, v_own, v_int, previous advisory).

use std::f64::consts::PI;

use casx_mdp::grid::{Axis, RectilinearGrid};
use casx_mdp::model::{ActionSpace, MAX_AXES, Reward, StateSpace, SuccessorSample, Transition};
use serde::{Deserialize, Serialize};

use crate::config::{
    LogicKind, OnlineConfig, Response, Sense, SolveConfig, Validator, XuRewardConfig,
};
use crate::cuts::CutPoints;
use crate::error::Result;
use crate::xu::XuReward;

/// Grid of the horizontal and speed logics (internal units: ft, rad, ft/s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HorizontalGrid {
    /// Range cut points (ft).
    pub r_ft: CutPoints,
    /// Bearing of the intruder, counter-clockwise from the ownship heading (rad, -pi..pi).
    pub theta_rad: CutPoints,
    /// Intruder heading relative to the ownship heading (rad, -pi..pi).
    pub psi_rad: CutPoints,
    /// Ownship horizontal speed (ft/s).
    pub v_own_fps: CutPoints,
    /// Intruder horizontal speed (ft/s).
    pub v_int_fps: CutPoints,
}

impl HorizontalGrid {
    pub(crate) fn resolve(&self, v: &Validator) -> Result<[Vec<f64>; 5]> {
        let r = v.cuts("r_ft", &self.r_ft)?;
        let theta = v.cuts("theta_rad", &self.theta_rad)?;
        let psi = v.cuts("psi_rad", &self.psi_rad)?;
        let v_own = v.cuts("v_own_fps", &self.v_own_fps)?;
        let v_int = v.cuts("v_int_fps", &self.v_int_fps)?;
        if r[0] < 0.0 {
            return Err(v.err("grid.r_ft", format!("ranges must be >= 0, got {}", r[0])));
        }
        for (key, cuts) in [("theta_rad", &theta), ("psi_rad", &psi)] {
            if cuts[0] < -PI - 1e-12 || cuts[cuts.len() - 1] > PI + 1e-12 {
                return Err(v.err(
                    &format!("grid.{key}"),
                    "angles must lie within [-pi, pi]".into(),
                ));
            }
        }
        for (key, cuts) in [("v_own_fps", &v_own), ("v_int_fps", &v_int)] {
            if cuts[0] < 0.0 {
                return Err(v.err(
                    &format!("grid.{key}"),
                    format!("speeds must be >= 0, got {}", cuts[0]),
                ));
            }
        }
        Ok([r, theta, psi, v_own, v_int])
    }
}

/// One turn advisory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TurnAction {
    /// Advisory name (e.g. `WL`).
    pub name: String,
    /// Turn sense: "none" (COC), "left" or "right".
    pub sense: Sense,
    /// Strength level for strengthening/weakening costs (COC 0, weak 1, strong 2).
    pub strength: u32,
    /// Strong advisories pay the extra `reward.strong_alert_cost`.
    pub strong: bool,
    /// Nominal turn rate commanded to the pilot (deg/s, left positive).
    pub turn_rate_deg_s: f64,
    /// Sigma points of the ownship turn rate while this advisory is flown (deg/s).
    pub own_turn_rates_deg_s: Vec<f64>,
    /// Their probabilities (sum to 1).
    pub probabilities: Vec<f64>,
}

/// Intruder turn-rate sigma points (always flown).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntruderTurns {
    /// Turn-rate sigma points (deg/s).
    pub turn_rates_deg_s: Vec<f64>,
    /// Their probabilities (sum to 1).
    pub probabilities: Vec<f64>,
}

/// Ownship response model of the horizontal logic.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HorizontalDynamics {
    /// Which advisory is flown during a step (HorizontalCAS: the previous one).
    pub response: Response,
    /// Below this speed a turn advisory first accelerates the ownship along its heading instead
    /// of turning (ft/s; 0 disables; FORMULATION section 4: 30 kt for a hovering rotorcraft).
    pub min_turn_speed_fps: f64,
    /// Acceleration used to reach `min_turn_speed_fps` (g).
    pub hover_accel_g: f64,
    /// Gravity (ft/s^2) for `hover_accel_g`.
    pub g_fps2: f64,
    /// The pilot's delay of a first advisory, in the MDP (absent: none beyond the one-step lag).
    /// Each step a first advisory is pending, the pilot starts with this probability (1/6: a
    /// geometric delay with a 5 s mean, VerticalCAS's Markov delay); until then the ownship flies
    /// COC's turns. The previous-advisory axis then also holds a pending state for every
    /// advisory (`2 n - 1` values: COC, the advisories being flown, then the advisories
    /// pending), and the online logic weighs the two by the chance that the pilot has not
    /// started yet. Later changes keep the one-step lag.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_alert_start_probability: Option<f64>,
}

/// A horizontal logic configuration (`kind = "horizontal"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HorizontalConfig {
    /// Always `horizontal`.
    pub kind: LogicKind,
    /// Configuration name.
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Time step, tau layers, warm start, discount.
    pub solve: SolveConfig,
    /// State grid.
    pub grid: HorizontalGrid,
    /// Ownship response.
    pub dynamics: HorizontalDynamics,
    /// Intruder turn noise.
    pub intruder: IntruderTurns,
    /// Advisories, COC first.
    pub actions: Vec<TurnAction>,
    /// Reward.
    pub reward: XuRewardConfig,
    /// Online settings (optional `[online]` section).
    #[serde(default, skip_serializing_if = "OnlineConfig::is_default")]
    pub online: OnlineConfig,
}

impl HorizontalConfig {
    pub(crate) fn validate(&self, v: &Validator) -> Result<()> {
        if self.kind != LogicKind::Horizontal {
            return Err(v.err("kind", "expected \"horizontal\"".into()));
        }
        self.solve.validate(v)?;
        self.grid.resolve(v)?;
        v.actions(
            self.actions
                .iter()
                .map(|a| (a.name.as_str(), a.sense, a.strength)),
            &[Sense::None, Sense::Left, Sense::Right],
        )?;
        for (i, a) in self.actions.iter().enumerate() {
            let key = format!("actions[{i}]");
            v.probabilities(
                &format!("{key}.probabilities"),
                a.own_turn_rates_deg_s.len(),
                &a.probabilities,
            )?;
            if let Some(j) = a.own_turn_rates_deg_s.iter().position(|x| !x.is_finite()) {
                return Err(v.err(
                    &format!("{key}.own_turn_rates_deg_s[{j}]"),
                    "must be finite".into(),
                ));
            }
            if !a.turn_rate_deg_s.is_finite() {
                return Err(v.err(&format!("{key}.turn_rate_deg_s"), "must be finite".into()));
            }
        }
        v.probabilities(
            "intruder.probabilities",
            self.intruder.turn_rates_deg_s.len(),
            &self.intruder.probabilities,
        )?;
        let d = &self.dynamics;
        if !(d.min_turn_speed_fps.is_finite() && d.min_turn_speed_fps >= 0.0) {
            return Err(v.err("dynamics.min_turn_speed_fps", "must be >= 0".into()));
        }
        if let Some(q) = d.first_alert_start_probability {
            if !(q > 0.0 && q <= 1.0) {
                return Err(v.err(
                    "dynamics.first_alert_start_probability",
                    format!("must be a probability in (0, 1], got {q}"),
                ));
            }
            if d.response != Response::PreviousAdvisory {
                return Err(v.err(
                    "dynamics.first_alert_start_probability",
                    "needs response = \"previous-advisory\"".into(),
                ));
            }
        }
        if d.min_turn_speed_fps > 0.0 && !(d.hover_accel_g > 0.0 && d.g_fps2 > 0.0) {
            return Err(v.err(
                "dynamics.hover_accel_g",
                "must be > 0 (with g_fps2 > 0) when min_turn_speed_fps > 0".into(),
            ));
        }
        self.reward.validate(v)
    }
}

impl HorizontalConfig {
    /// Values of the previous-advisory axis: the actions, plus a pending state per advisory
    /// with `dynamics.first_alert_start_probability`.
    pub fn previous_advisory_values(&self) -> usize {
        let n = self.actions.len();
        if self.dynamics.first_alert_start_probability.is_some() {
            2 * n - 1
        } else {
            n
        }
    }
}

/// The previous-advisory axis index of advisory `advisory` (not COC) still pending, in a table
/// of `n` actions with pending states.
pub fn pending_index(n: usize, advisory: usize) -> usize {
    n + advisory - 1
}

/// The advisory of previous-advisory index `prev` in a table of `n` actions, and whether it is
/// pending (see [`pending_index`]).
pub fn advisory_of_index(n: usize, prev: usize) -> (usize, bool) {
    if prev < n {
        (prev, false)
    } else {
        (prev + 1 - n, true)
    }
}

/// Degrees to radians as the Julia reference writes it: `x * pi / 180` (left to right).
pub(crate) fn deg_to_rad(x: f64) -> f64 {
    x * PI / 180.0
}

/// Wrap an angle into [-pi, pi] with a single +-2pi correction (as HorizontalCAS does).
pub(crate) fn wrap_once(a: f64) -> f64 {
    let a = if a > PI { a - 2.0 * PI } else { a };
    if a < -PI { a + 2.0 * PI } else { a }
}

/// The horizontal logic as a layered MDP.
#[derive(Debug, Clone)]
pub struct HorizontalMdp {
    config: HorizontalConfig,
    grid: RectilinearGrid,
    names: Vec<String>,
    /// Per flown advisory: (probability, turn rate rad/s).
    own_turns: Vec<Vec<(f64, f64)>>,
    int_turns: Vec<(f64, f64)>,
    reward: XuReward,
}

/// Axis names of the horizontal and speed grids, in grid order.
pub const HORIZONTAL_AXES: [&str; 6] = [
    "r_ft",
    "theta_rad",
    "psi_rad",
    "v_own_fps",
    "v_int_fps",
    "prev_advisory",
];

pub(crate) fn horizontal_grid(
    cuts: [Vec<f64>; 5],
    previous_advisories: usize,
) -> Result<RectilinearGrid> {
    let map = |e: casx_mdp::MdpError| crate::error::LogicsError::Mdp {
        context: "building the state grid".into(),
        message: e.to_string(),
    };
    let [r, theta, psi, v_own, v_int] = cuts;
    RectilinearGrid::new(vec![
        Axis::continuous(HORIZONTAL_AXES[0], r).map_err(map)?,
        Axis::continuous(HORIZONTAL_AXES[1], theta).map_err(map)?,
        Axis::continuous(HORIZONTAL_AXES[2], psi).map_err(map)?,
        Axis::continuous(HORIZONTAL_AXES[3], v_own).map_err(map)?,
        Axis::continuous(HORIZONTAL_AXES[4], v_int).map_err(map)?,
        Axis::discrete(HORIZONTAL_AXES[5], previous_advisories).map_err(map)?,
    ])
    .map_err(map)
}

impl HorizontalMdp {
    /// Build the MDP of a validated configuration.
    pub fn new(config: HorizontalConfig) -> Result<Self> {
        let v = Validator {
            source_name: config.name.clone(),
        };
        config.validate(&v)?;
        let cuts = config.grid.resolve(&v)?;
        let grid = horizontal_grid(cuts.clone(), config.previous_advisory_values())?;
        let own_turns = config
            .actions
            .iter()
            .map(|a| {
                a.probabilities
                    .iter()
                    .zip(&a.own_turn_rates_deg_s)
                    .map(|(&p, &x)| (p, deg_to_rad(x)))
                    .collect()
            })
            .collect();
        let int_turns = config
            .intruder
            .probabilities
            .iter()
            .zip(&config.intruder.turn_rates_deg_s)
            .map(|(&p, &x)| (p, deg_to_rad(x)))
            .collect();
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
            own_turns,
            int_turns,
            reward,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &HorizontalConfig {
        &self.config
    }

    /// One step of the relative dynamics (HorizontalCAS `dynamics`): both aircraft translate
    /// along their headings for `dt`, then turn; `flown` is the advisory the ownship flies
    /// (it matters only for the hover rule). Returns (r, theta, psi, v_own, v_int).
    pub fn step(&self, s: [f64; 5], own_turn: f64, int_turn: f64, flown: usize) -> [f64; 5] {
        let [r, t, p, vown, vint] = s;
        let dt = self.config.solve.time_step_s;
        let d = &self.config.dynamics;
        let (own_dist, own_turn, vown_next) = if flown != 0 && vown < d.min_turn_speed_fps {
            // Hover rule: a turn advisory first accelerates along the heading, without turning.
            let dv = (d.hover_accel_g * d.g_fps2 * dt).min(d.min_turn_speed_fps - vown);
            ((vown + 0.5 * dv) * dt, 0.0, vown + dv)
        } else {
            (vown * dt, own_turn, vown)
        };
        let x_int = r * t.cos() + vint * p.cos() * dt;
        let y_int = r * t.sin() + vint * p.sin() * dt;
        let dx = x_int - own_dist;
        let dy = y_int;
        let heading_own = own_turn * dt;
        let heading_int = p + int_turn * dt;
        let r_new = (dx * dx + dy * dy).sqrt();
        let t_new = wrap_once(dy.atan2(dx) - heading_own);
        let p_new = wrap_once(heading_int - heading_own);
        [r_new, t_new, p_new, vown_next, vint]
    }

    fn flown(&self, prev: usize, action: usize) -> usize {
        self.config.dynamics.response.flown(prev, action)
    }
}

impl StateSpace for HorizontalMdp {
    fn state_grid(&self) -> &RectilinearGrid {
        &self.grid
    }
}

impl ActionSpace for HorizontalMdp {
    fn action_names(&self) -> &[String] {
        &self.names
    }
}

impl Transition for HorizontalMdp {
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        let s = [state[0], state[1], state[2], state[3], state[4]];
        let n = self.names.len();
        let (prev, pending) = advisory_of_index(n, state[5].round() as usize);
        // A pending first advisory is not flown yet: the ownship flies COC's turns.
        let flown = if pending { 0 } else { self.flown(prev, action) };
        // The next previous advisory: a first advisory (from COC, or replacing a pending one)
        // starts with the pilot's probability and is pending otherwise.
        let start = self.config.dynamics.first_alert_start_probability;
        let nexts: [(f64, usize); 2] = match start {
            Some(q) if action != 0 && (prev == 0 || pending) => {
                [(q, action), (1.0 - q, pending_index(n, action))]
            }
            _ => [(1.0, action), (0.0, action)],
        };
        for &(p_own, own_turn) in &self.own_turns[flown] {
            for &(p_int, int_turn) in &self.int_turns {
                let next = self.step(s, own_turn, int_turn, flown);
                for &(p_next, next_prev) in &nexts {
                    if p_next == 0.0 {
                        continue;
                    }
                    let mut point = [0.0; MAX_AXES];
                    point[..5].copy_from_slice(&next);
                    point[5] = next_prev as f64;
                    out.push(SuccessorSample {
                        weight: p_own * p_int * p_next,
                        point,
                    });
                }
            }
        }
    }

    fn action_changes_only_discrete_axes(&self) -> bool {
        // A pending state's successors split between two discrete values: no shared rows.
        self.config.dynamics.response == Response::PreviousAdvisory
            && self.config.dynamics.first_alert_start_probability.is_none()
    }
}

impl Reward for HorizontalMdp {
    /// The NMAC term only counts at tau = 0: rewards are the same in every layer from 1 on.
    fn reward_constant_from_layer(&self) -> Option<usize> {
        Some(1)
    }

    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64 {
        // A pending advisory costs as the advisory in force.
        let (prev, _) = advisory_of_index(self.names.len(), state[5].round() as usize);
        self.reward.reward(
            [state[0], state[1], state[2], state[3], state[4]],
            prev,
            action,
            tau_index == 0,
        )
    }
}
