//! Online queries: load a solved table as a logic of a known [`Dimension`], turn a belief over
//! the relative state into table coordinates, run QMDP with an action mask, and describe each
//! advisory's physical meaning and coordination sense.
//!
//! # Table coordinates
//! - Speed and horizontal tables: `(r, theta, psi, v_own, v_int, prev, tau)` with tau the time
//!   until the vertical separation falls below 100 ft: 0 when `|h| < 100 ft`, else
//!   `(|h| - 100) / closing vertical rate`, and *no threat* when the aircraft do not close
//!   vertically. With `online.coaltitude_ft` the reported separation is compared with that
//!   instead of 100 ft (a margin for the altimetry error the logic cannot see).
//! - Vertical tables: `(h, own rate, intruder rate, prev, tau)` with tau the time to horizontal
//!   closest approach, `(r - 500 ft) / range closure rate` (0 inside 500 ft), *no threat* when
//!   the range is not decreasing.
//! - A tau beyond the last layer is *no threat* too, and so is a speed or horizontal sample whose
//!   range (after the overflow scaling) lies beyond the last range cut point: clamping would copy
//!   the edge's values out to any distance (a speed logic alerted on traffic 12 NM away).
//! - A speed or horizontal logic with `online.look_ahead_gate` treats a sample whose
//!   straight-line time to horizontal CPA exceeds `tau + (warm_start_iterations + 1) * step` as
//!   *no threat*: the backups never reach such a CPA, so its values are interpolation diffusion.
//! - A logic with `online.hmd_gate_ft` treats a sample whose straight-line horizontal miss
//!   distance exceeds the gate as *no threat* (outside 500 ft).
//!
//! # Intruder speed between cut points
//! With `online.similar_intruder_speeds` (speed and horizontal logics) an intruder speed between
//! two positive cut points blends the Q values of the encounter scaled to each of them (range and
//! ownship speed scaled by the same factor, so times and angles are those of the encounter), as
//! long as both scaled encounters stay inside the grid and beyond three NMAC radii.
//!
//! # Alerting
//! With `online.alert_threshold` a first alert (previous advisory COC) needs the best advisory
//! to beat COC by more than the threshold; otherwise the advisory is COC.
//!
//! # Belief and QMDP
//! `Q(b, a) = sum_i w_i Q(s_i, a) / sum_i w_i` over the samples that are threats (every
//! continuous coordinate interpolated, tau included). When the samples that are no threat carry
//! at least half of the weight, the advisory is COC (index 0); with
//! `online.keep_advisory_while_threat`, once alerting (previous advisory not COC), the QMDP
//! argmax over the threat samples is taken while any sample is a threat.
//!
//! # Grid overflow (speed and horizontal)
//! When a speed exceeds the grid maximum, r and both speeds are divided by
//! `k = max(v_own / v_own_max, v_int / v_int_max)` (the speed-logic prototype's rule): the
//! times of the encounter are unchanged and the geometry is shrunk into the grid. Every other
//! coordinate beyond the grid is clamped to its edge (interpolation semantics).

use std::path::Path;

use casx_mdp::grid::RectilinearGrid;
use casx_mdp::model::MAX_AXES;
use casx_mdp::table::QTable;

use crate::config::{LogicConfig, LogicKind, OnlineConfig, Sense};
use crate::error::{LogicsError, Result};
use crate::horizontal::{HORIZONTAL_AXES, deg_to_rad};
use crate::speed::SpeedMode;
use crate::vertical::VERTICAL_AXES;

/// Vertical separation below which the speed and horizontal logics consider the aircraft
/// co-altitude (tau = 0), ft.
pub const VERTICAL_NMAC_FT: f64 = 100.0;
/// Horizontal NMAC radius used by the vertical logic's tau, ft.
pub const HORIZONTAL_NMAC_FT: f64 = 500.0;

/// The relative state of an encounter as the logics see it (FORMULATION section 1): ownship at
/// the origin heading along +x.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RelativeState {
    /// Horizontal range (ft).
    pub r_ft: f64,
    /// Bearing of the intruder, counter-clockwise from the ownship heading (rad, positive = left).
    pub theta_rad: f64,
    /// Intruder heading relative to the ownship heading, counter-clockwise (rad).
    pub psi_rad: f64,
    /// Ownship horizontal speed (ft/s).
    pub v_own_fps: f64,
    /// Intruder horizontal speed (ft/s).
    pub v_int_fps: f64,
    /// Intruder altitude minus ownship altitude (ft).
    pub h_ft: f64,
    /// Ownship vertical rate (ft/s, up positive).
    pub own_vertical_rate_fps: f64,
    /// Intruder vertical rate (ft/s, up positive).
    pub int_vertical_rate_fps: f64,
}

impl RelativeState {
    /// The state `dt_s` seconds on, both aircraft flying straight at their current horizontal
    /// and vertical velocities (the relative frame stays the ownship's: its heading does not
    /// change).
    pub fn projected(&self, dt_s: f64) -> Self {
        let x = self.r_ft * self.theta_rad.cos()
            + (self.v_int_fps * self.psi_rad.cos() - self.v_own_fps) * dt_s;
        let y = self.r_ft * self.theta_rad.sin() + self.v_int_fps * self.psi_rad.sin() * dt_s;
        Self {
            r_ft: x.hypot(y),
            theta_rad: y.atan2(x),
            h_ft: self.h_ft + (self.int_vertical_rate_fps - self.own_vertical_rate_fps) * dt_s,
            ..*self
        }
    }

    /// Time until the vertical separation falls below 100 ft (s): 0 if it already is, `None`
    /// when the aircraft do not close vertically.
    pub fn vertical_tau_s(&self) -> Option<f64> {
        self.vertical_tau_within_s(VERTICAL_NMAC_FT)
    }

    /// Time until the vertical separation falls below `coaltitude_ft` (s): 0 if it already is,
    /// `None` when the aircraft do not close vertically.
    pub fn vertical_tau_within_s(&self, coaltitude_ft: f64) -> Option<f64> {
        let sep = self.h_ft.abs();
        if sep < coaltitude_ft {
            return Some(0.0);
        }
        let closing =
            -self.h_ft.signum() * (self.int_vertical_rate_fps - self.own_vertical_rate_fps);
        (closing > 0.0).then(|| (sep - coaltitude_ft) / closing)
    }

    /// Time until the range falls to 500 ft at the current range rate (s): 0 inside 500 ft,
    /// `None` when the range is not decreasing.
    pub fn horizontal_tau_s(&self) -> Option<f64> {
        if self.r_ft <= HORIZONTAL_NMAC_FT {
            return Some(0.0);
        }
        let (px, py) = (
            self.r_ft * self.theta_rad.cos(),
            self.r_ft * self.theta_rad.sin(),
        );
        let vx = self.v_int_fps * self.psi_rad.cos() - self.v_own_fps;
        let vy = self.v_int_fps * self.psi_rad.sin();
        let closing = -(px * vx + py * vy) / self.r_ft;
        (closing > 0.0).then(|| (self.r_ft - HORIZONTAL_NMAC_FT) / closing)
    }
}

/// Bounds that hold for every state a belief can hold (for example every draw within six
/// standard deviations of a tracker's posterior), so that a logic can say without any lookup
/// that none of them is a threat ([`OnlineLogic::may_threaten`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeliefBounds {
    /// No state's horizontal range is below this (ft).
    pub r_min_ft: f64,
    /// No state's straight-line time to horizontal closest approach is below this (s; 0 when
    /// some state may be at or past its CPA).
    pub tcpa_min_s: f64,
    /// No state's ownship plus intruder horizontal speed is above this (ft/s).
    pub speed_sum_max_fps: f64,
    /// No state's vertical separation is below this (ft; 0 when some state may be level).
    pub vertical_separation_min_ft: f64,
    /// No state closes vertically faster than this (ft/s; 0 or less when none closes).
    pub vertical_closing_max_fps: f64,
}

impl BeliefBounds {
    /// Bounds that exclude nothing (every logic may find a threat).
    pub const NONE: BeliefBounds = BeliefBounds {
        r_min_ft: 0.0,
        tcpa_min_s: 0.0,
        speed_sum_max_fps: f64::INFINITY,
        vertical_separation_min_ft: 0.0,
        vertical_closing_max_fps: f64::INFINITY,
    };

    /// No state's time until the vertical separation falls below `coaltitude_ft`
    /// ([`RelativeState::vertical_tau_within_s`]) is below this (s): 0 when some state may be
    /// co-altitude, infinite when no state closes vertically.
    pub fn vertical_tau_min_s(&self, coaltitude_ft: f64) -> f64 {
        if self.vertical_separation_min_ft < coaltitude_ft {
            0.0
        } else if self.vertical_closing_max_fps <= 0.0 {
            f64::INFINITY
        } else {
            (self.vertical_separation_min_ft - coaltitude_ft) / self.vertical_closing_max_fps
        }
    }
}

/// The manoeuvre dimension of a logic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dimension {
    /// Speed changes along the flight path.
    Speed,
    /// Turns.
    Horizontal,
    /// Vertical rates.
    Vertical,
}

impl From<LogicKind> for Dimension {
    fn from(kind: LogicKind) -> Self {
        match kind {
            LogicKind::Speed => Dimension::Speed,
            LogicKind::Horizontal => Dimension::Horizontal,
            LogicKind::Vertical => Dimension::Vertical,
        }
    }
}

/// What an advisory asks the pilot to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AdvisoryCommand {
    /// Clear of conflict: fly the nominal path.
    ClearOfConflict,
    /// Accelerate along the flight path at this rate (ft/s^2; negative decelerates), heading
    /// unchanged.
    Acceleration {
        /// Along-path acceleration (ft/s^2).
        accel_fps2: f64,
    },
    /// Hold the current speed.
    MaintainSpeed,
    /// Turn at this rate (rad/s, left positive). A rotorcraft below `min_speed_fps` first
    /// accelerates along its heading at `accel_fps2` to reach it.
    TurnRate {
        /// Turn rate (rad/s, counter-clockwise positive).
        rate_rad_s: f64,
        /// Minimum speed for the turn to take effect (ft/s; 0: none).
        min_speed_fps: f64,
        /// Acceleration used to reach it (ft/s^2).
        accel_fps2: f64,
    },
    /// Bring the vertical rate into [min_fps, max_fps] (one side infinite) and keep it there.
    VerticalRate {
        /// Lowest compliant rate (ft/s; `-inf` for down-sense advisories).
        min_fps: f64,
        /// Highest compliant rate (ft/s; `+inf` for up-sense advisories).
        max_fps: f64,
        /// A strong advisory (SDES/SCL: ACAS X pilots respond at 1/3 g instead of 1/4 g).
        strong: bool,
        /// The nominal acceleration the MDP assumes (magnitude of the first sigma point, ft/s^2).
        accel_fps2: f64,
    },
}

/// One advisory of a logic.
#[derive(Debug, Clone, PartialEq)]
pub struct Advisory {
    /// Its name (`COC`, `SD`, `WL`, `CL1500`, ...).
    pub name: String,
    /// What the pilot is asked to do.
    pub command: AdvisoryCommand,
    /// Its coordination sense.
    pub sense: Sense,
}

/// The sense an aircraft may choose when the other aircraft of an equipped-equipped encounter
/// has already alerted with `other`: vertical and speed senses are complementary (one climbs,
/// one descends; one accelerates, one decelerates); horizontal senses are the same (both turn
/// left or both right, each in its own frame: in a head-on this is the manoeuvre that separates).
/// `None` for a sense that constrains nothing.
pub fn compatible_sense(other: Sense) -> Option<Sense> {
    match other {
        Sense::None => None,
        Sense::Up => Some(Sense::Down),
        Sense::Down => Some(Sense::Up),
        Sense::Accelerate => Some(Sense::Decelerate),
        Sense::Decelerate => Some(Sense::Accelerate),
        Sense::Left => Some(Sense::Left),
        Sense::Right => Some(Sense::Right),
    }
}

/// A solved table loaded as a logic of a known dimension.
#[derive(Debug)]
pub struct OnlineLogic {
    config: LogicConfig,
    table: QTable,
    tau_grid: RectilinearGrid,
    advisories: Vec<Advisory>,
    tau_max: f64,
    /// Online settings: the configuration's, unless overridden by [`OnlineLogic::with_online`].
    online: OnlineConfig,
    /// Grid bounds of the speed and horizontal logics (unbounded for vertical logics).
    bounds: HorizontalBounds,
    /// Below this range (three NMAC radii) intruder speeds are interpolated plainly.
    similar_min_range_ft: f64,
    /// How far beyond tau the table looks ahead: `(warm_start_iterations + 1) * time_step_s`.
    look_ahead_s: f64,
    /// The MDP's per-step chance that the pilot starts a pending first advisory (horizontal
    /// `dynamics.first_alert_start_probability`): the table has pending states.
    first_alert_start_probability: Option<f64>,
}

/// The extent of a speed or horizontal table's continuous axes that the online rules use: the
/// speed maxima (overflow scaling), the last range (no threat beyond it) and the lower edges
/// (the similar-speed blend stays inside the grid). Computed once when the table is loaded.
#[derive(Debug, Clone, Copy)]
struct HorizontalBounds {
    r_min: f64,
    r_max: f64,
    v_own_min: f64,
    v_own_max: f64,
    v_int_max: f64,
}

impl HorizontalBounds {
    const UNBOUNDED: Self = Self {
        r_min: f64::NEG_INFINITY,
        r_max: f64::INFINITY,
        v_own_min: f64::NEG_INFINITY,
        v_own_max: f64::INFINITY,
        v_int_max: f64::INFINITY,
    };

    fn of(axes: &[casx_mdp::grid::Axis]) -> Self {
        let edge = |axis: &casx_mdp::grid::Axis, last: bool| {
            axis.cuts()
                .and_then(|c| if last { c.last() } else { c.first() }.copied())
        };
        let u = Self::UNBOUNDED;
        Self {
            r_min: edge(&axes[0], false).unwrap_or(u.r_min),
            r_max: edge(&axes[0], true).unwrap_or(u.r_max),
            v_own_min: edge(&axes[3], false).unwrap_or(u.v_own_min),
            v_own_max: edge(&axes[3], true).unwrap_or(u.v_own_max),
            v_int_max: edge(&axes[4], true).unwrap_or(u.v_int_max),
        }
    }
}

impl OnlineLogic {
    /// Open a table file (memory-mapped) written by `casx solve`.
    pub fn open(path: &Path) -> Result<Self> {
        let table = QTable::open(path, None).map_err(|e| LogicsError::Mdp {
            context: format!("opening table {}", path.display()),
            message: e.to_string(),
        })?;
        Self::from_table(table, &path.display().to_string())
    }

    /// [`OnlineLogic::open`] with the table's payload checksum deferred
    /// ([`QTable::open_deferred`]): opening reads the header alone, so a large table opens in
    /// milliseconds; `self.table().verify_payload()` runs the check.
    pub fn open_deferred(path: &Path) -> Result<Self> {
        let table = QTable::open_deferred(path, None).map_err(|e| LogicsError::Mdp {
            context: format!("opening table {}", path.display()),
            message: e.to_string(),
        })?;
        Self::from_table(table, &path.display().to_string())
    }

    /// Use an in-memory (or already opened) table; `table_name` names it in errors. Checks that
    /// the table's metadata holds a logic configuration whose hash, axes and actions match it.
    pub fn from_table(table: QTable, table_name: &str) -> Result<Self> {
        let config = LogicConfig::from_table_metadata(table.metadata(), table_name)?;
        let bad = |reason: String| LogicsError::NotALogicTable {
            table: table_name.to_string(),
            reason,
        };
        if config.config_hash() != table.logic_hash() {
            return Err(bad(format!(
                "its logic hash {:#018x} does not match the hash {:#018x} of the configuration in its metadata (a table solved by another casx model revision than {} of the {} logic: solve it again)",
                table.logic_hash(),
                config.config_hash(),
                crate::config::model_revision(config.kind()),
                config.kind().as_str()
            )));
        }
        let expected = crate::state_grid(&config)?;
        if &expected != table.state_grid() {
            return Err(bad(format!(
                "its state grid does not match the grid of logic `{}`",
                config.name()
            )));
        }
        if table.action_names() != config.action_names().as_slice() {
            return Err(bad(format!(
                "its actions {:?} are not those of logic `{}`",
                table.action_names(),
                config.name()
            )));
        }
        if table.tau_values() != config.solve().tau_values().as_slice() {
            return Err(bad(format!(
                "its tau values are not those of logic `{}`",
                config.name()
            )));
        }
        let tau_grid = table.tau_grid().map_err(|e| LogicsError::Mdp {
            context: format!("table {table_name}"),
            message: e.to_string(),
        })?;
        let advisories = advisories_of(&config);
        let tau_max = *table.tau_values().last().unwrap_or(&0.0);
        let bounds = match config.kind() {
            LogicKind::Vertical => HorizontalBounds::UNBOUNDED,
            _ => HorizontalBounds::of(table.state_grid().axes()),
        };
        let similar_min_range_ft = match &config {
            LogicConfig::Speed(c) => 3.0 * c.reward.nmac_range_ft,
            LogicConfig::Horizontal(c) => 3.0 * c.reward.nmac_range_ft,
            LogicConfig::Vertical(_) => f64::INFINITY,
        };
        let solve = config.solve();
        let look_ahead_s = (solve.warm_start_iterations + 1) as f64 * solve.time_step_s;
        let first_alert_start_probability = match &config {
            LogicConfig::Horizontal(c) => c.dynamics.first_alert_start_probability,
            _ => None,
        };
        Ok(Self {
            first_alert_start_probability,
            online: config.online().clone(),
            config,
            table,
            tau_grid,
            advisories,
            tau_max,
            bounds,
            similar_min_range_ft,
            look_ahead_s,
        })
    }

    /// The logic's dimension.
    pub fn dimension(&self) -> Dimension {
        self.config.kind().into()
    }

    /// The logic configuration recorded in the table.
    pub fn config(&self) -> &LogicConfig {
        &self.config
    }

    /// The grid of the table's values: the state axes, then tau.
    pub(crate) fn tau_grid(&self) -> &RectilinearGrid {
        &self.tau_grid
    }

    /// The underlying table.
    pub fn table(&self) -> &QTable {
        &self.table
    }

    /// Every advisory, in action-index order (index 0 is COC).
    pub fn advisories(&self) -> &[Advisory] {
        &self.advisories
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.advisories.len()
    }

    /// The index of the advisory called `name`.
    pub fn advisory_index(&self, name: &str) -> Option<usize> {
        self.advisories.iter().position(|a| a.name == name)
    }

    /// The last tau layer (s); larger taus are no threat.
    pub fn tau_max_s(&self) -> f64 {
        self.tau_max
    }

    /// Replace the online settings of the table's configuration (they do not change the solve),
    /// for example to try another alert threshold without solving again.
    pub fn with_online(mut self, online: OnlineConfig) -> Result<Self> {
        let v = crate::config::Validator {
            source_name: format!("online settings of logic `{}`", self.config.name()),
        };
        online.validate(&v, self.dimension() == Dimension::Vertical)?;
        self.online = online;
        Ok(self)
    }

    /// The online settings in use.
    pub fn online(&self) -> &OnlineConfig {
        &self.online
    }

    /// The vertical separation below which a speed or horizontal logic takes the aircraft as
    /// co-altitude (tau 0) and toward which its tau counts (ft): `online.coaltitude_ft`, or the
    /// NMAC's 100 ft.
    pub fn coaltitude_ft(&self) -> f64 {
        self.online.coaltitude_ft.unwrap_or(VERTICAL_NMAC_FT)
    }

    /// The logic's tau for this state (see the module docs); `None` is no threat (diverging, or
    /// beyond the last layer).
    pub fn tau_s(&self, s: &RelativeState) -> Option<f64> {
        let tau = match self.dimension() {
            Dimension::Vertical => {
                if let Some(gate) = self.online.hmd_gate_ft
                    && s.r_ft > HORIZONTAL_NMAC_FT
                {
                    let (_, dcpa) = crate::straight_line_cpa(
                        s.r_ft,
                        s.theta_rad,
                        s.psi_rad,
                        s.v_own_fps,
                        s.v_int_fps,
                    );
                    if dcpa > gate {
                        return None;
                    }
                }
                s.horizontal_tau_s()
            }
            Dimension::Speed | Dimension::Horizontal => {
                let tau = s.vertical_tau_within_s(self.coaltitude_ft())?;
                // The cheap test first: most samples far out in time fail it.
                if tau > self.tau_max {
                    return None;
                }
                if self.online.look_ahead_gate || self.online.hmd_gate_ft.is_some() {
                    let (tcpa, dcpa) = crate::straight_line_cpa(
                        s.r_ft,
                        s.theta_rad,
                        s.psi_rad,
                        s.v_own_fps,
                        s.v_int_fps,
                    );
                    if self.online.look_ahead_gate && tcpa > tau + self.look_ahead_s {
                        return None;
                    }
                    if let Some(gate) = self.online.hmd_gate_ft
                        && s.r_ft > HORIZONTAL_NMAC_FT
                        && dcpa > gate
                    {
                        return None;
                    }
                }
                Some(tau)
            }
        }?;
        (tau <= self.tau_max).then_some(tau)
    }

    /// The coordinates of `s` in the table (state axes then tau), with the overflow rule
    /// applied; returns the number of coordinates written.
    pub fn table_coordinates(
        &self,
        s: &RelativeState,
        prev: usize,
        tau_s: f64,
        out: &mut [f64; MAX_AXES],
    ) -> usize {
        match self.dimension() {
            Dimension::Vertical => {
                out[..5].copy_from_slice(&[
                    s.h_ft,
                    s.own_vertical_rate_fps,
                    s.int_vertical_rate_fps,
                    prev as f64,
                    tau_s,
                ]);
                5
            }
            Dimension::Speed | Dimension::Horizontal => {
                // Speeds within positive maxima give ratios <= 1, so k = 1 exactly (and x / 1 is
                // x): the divisions are skipped, with the same bits.
                let b = &self.bounds;
                let within = 0.0 < b.v_own_max
                    && s.v_own_fps <= b.v_own_max
                    && 0.0 < b.v_int_max
                    && s.v_int_fps <= b.v_int_max;
                let k = if within {
                    1.0
                } else {
                    (s.v_own_fps / b.v_own_max)
                        .max(s.v_int_fps / b.v_int_max)
                        .max(1.0)
                };
                let (r, v_own, v_int) = if k == 1.0 {
                    (s.r_ft, s.v_own_fps, s.v_int_fps)
                } else {
                    (s.r_ft / k, s.v_own_fps / k, s.v_int_fps / k)
                };
                out[..7].copy_from_slice(&[
                    r,
                    s.theta_rad,
                    s.psi_rad,
                    v_own,
                    v_int,
                    prev as f64,
                    tau_s,
                ]);
                7
            }
        }
    }

    /// Q values at explicit table coordinates (state axes then tau), interpolated; `out` has one
    /// entry per action.
    pub fn q_at(&self, coords: &[f64], out: &mut [f64]) {
        // The corner sum per action, in corner order (bitwise the sum over `interpolants`).
        self.tau_grid
            .interpolate_columns(self.table.values(), self.n_actions(), coords, out);
    }

    /// QMDP Q values of a belief (weighted samples) with previous advisory `prev`; `out` has
    /// one entry per action. Returns the weight fraction of the samples that are a threat (0:
    /// no threat at all, and `out` is all zeros).
    pub fn q_values(
        &self,
        belief: &[(f64, RelativeState)],
        prev: usize,
        out: &mut [f64],
    ) -> Result<f64> {
        self.q_values_alerting(belief, prev, f64::INFINITY, out)
    }

    /// [`Self::q_values`] for an alert that has been in force for `alerting_s` seconds (since
    /// the previous advisory left COC; ignored when `prev` is COC), which sets how far ahead the
    /// belief is projected ([`Self::response_lead_s`]).
    pub fn q_values_alerting(
        &self,
        belief: &[(f64, RelativeState)],
        prev: usize,
        alerting_s: f64,
        out: &mut [f64],
    ) -> Result<f64> {
        self.check_query(belief, prev, out.len())?;
        out.iter_mut().for_each(|q| *q = 0.0);
        let mut sample_q = [0.0f64; 64];
        let sample_q = &mut sample_q[..self.n_actions()];
        let (mut total, mut threat) = (0.0, 0.0);
        let lead = self.response_lead_s(prev, alerting_s);
        for (w, s) in belief {
            total += w;
            let projected;
            let s = if lead > 0.0 {
                projected = s.projected(lead);
                &projected
            } else {
                s
            };
            let Some(tau) = self.tau_s(s) else { continue };
            if !self.state_q_responding(s, prev, alerting_s, tau, sample_q) {
                continue;
            }
            threat += w;
            for (q, sq) in out.iter_mut().zip(sample_q.iter()) {
                *q += w * sq;
            }
        }
        if threat > 0.0 {
            out.iter_mut().for_each(|q| *q /= threat);
        }
        Ok(if total > 0.0 { threat / total } else { 0.0 })
    }

    /// [`Self::state_q`] for previous advisory `prev` in force for `alerting_s` seconds. In a
    /// table with pending states (horizontal `dynamics.first_alert_start_probability` q) the
    /// pilot may not have started it yet: the Q values are those of the pending and the flown
    /// advisory, weighted `(1 - q)^alerting_s` and the rest, the MDP's own chance (an alert long
    /// established, `alerting_s` infinite, is flown).
    fn state_q_responding(
        &self,
        s: &RelativeState,
        prev: usize,
        alerting_s: f64,
        tau_s: f64,
        out: &mut [f64],
    ) -> bool {
        let Some(q) = self.first_alert_start_probability.filter(|_| prev != 0) else {
            return self.state_q(s, prev, tau_s, out);
        };
        if !self.state_q(s, prev, tau_s, out) {
            return false;
        }
        let pending_weight = (1.0 - q).powf(alerting_s.max(0.0));
        if pending_weight > 0.0 {
            let n = self.n_actions();
            let mut pending_q = [0.0f64; 64];
            let pending_q = &mut pending_q[..n];
            let index = crate::horizontal::pending_index(n, prev);
            self.state_q(s, index, tau_s, pending_q);
            for (o, p) in out.iter_mut().zip(pending_q.iter()) {
                *o = pending_weight * p + (1.0 - pending_weight) * *o;
            }
        }
        true
    }

    /// How far ahead (s) a decision with previous advisory `prev` looks at the belief:
    /// `online.first_alert_lead_s` for a first alert (`prev` COC); for an alert in force for
    /// `alerting_s` seconds, what is left of that lead (the pilot has not started yet, so the
    /// table's lag still ends that far ahead); 0 once it has run out.
    pub fn response_lead_s(&self, prev: usize, alerting_s: f64) -> f64 {
        let lead = self.online.first_alert_lead_s;
        if prev == 0 {
            lead
        } else {
            (lead - alerting_s).max(0.0)
        }
    }

    /// Whether some state within `bounds` may be a threat to this logic. `false` means every such
    /// state is *no threat* by the rules of [`Self::tau_s`], so the advisory is COC whatever the
    /// belief: beyond the last tau layer, or (with `online.look_ahead_gate`) closest approach
    /// beyond the look-ahead, or (vertical) a range the closure cannot cover within the last
    /// layer. It is conservative: `true` says nothing.
    pub fn may_threaten(&self, bounds: &BeliefBounds) -> bool {
        // A first alert looks `lead` seconds ahead: every time to go is that much shorter.
        let lead = self.online.first_alert_lead_s;
        match self.dimension() {
            Dimension::Speed | Dimension::Horizontal => {
                if bounds.vertical_tau_min_s(self.coaltitude_ft()) - lead > self.tau_max {
                    return false;
                }
                !(self.online.look_ahead_gate
                    && bounds.tcpa_min_s - lead > self.tau_max + self.look_ahead_s)
            }
            // tau = (r - 500 ft) / closure, and the closure is at most the speed sum.
            Dimension::Vertical => {
                bounds.r_min_ft - HORIZONTAL_NMAC_FT
                    <= (self.tau_max + lead) * bounds.speed_sum_max_fps
            }
        }
    }

    /// Q values of one state at an explicit `tau_s`, looked up as [`Self::q_values`] looks up
    /// each belief sample: overflow scaling, and the similar-speed blend when it is on. Returns
    /// `false` (and leaves `out` unspecified) when the state is no threat: a tau beyond the last
    /// layer, or a speed or horizontal range beyond the grid's last range cut.
    pub fn state_q(&self, s: &RelativeState, prev: usize, tau_s: f64, out: &mut [f64]) -> bool {
        if tau_s > self.tau_max {
            return false;
        }
        let mut coords = [0.0; MAX_AXES];
        let n = self.table_coordinates(s, prev, tau_s, &mut coords);
        if self.dimension() != Dimension::Vertical && coords[0] > self.bounds.r_max {
            return false;
        }
        // One lookup, or two of the encounter scaled to the neighbouring intruder-speed cut
        // points (see the module docs).
        let Some(nodes) = self.similar_nodes(&coords[..n]) else {
            self.q_at(&coords[..n], out);
            return true;
        };
        let mut node_q = [0.0f64; 64];
        let node_q = &mut node_q[..self.n_actions()];
        out.iter_mut().for_each(|q| *q = 0.0);
        for (node, node_weight) in nodes {
            let mut at = coords;
            let k = coords[4] / node;
            at[0] /= k;
            at[3] /= k;
            at[4] = node;
            self.q_at(&at[..n], node_q);
            for (q, nq) in out.iter_mut().zip(node_q.iter()) {
                *q += node_weight * nq;
            }
        }
        true
    }

    /// The advisory the Q values `q` give with previous advisory `prev`: the argmax among the
    /// actions `mask` allows (all when `None`), ties to the lowest index, except that a first
    /// alert (from COC) must beat COC by more than `online.alert_threshold`.
    /// A change from an advisory in force to another advisory (not COC) must beat the current
    /// one by more than `online.change_threshold`, when the mask still allows the current one.
    pub fn choose(&self, q: &[f64], prev: usize, mask: Option<&[bool]>) -> usize {
        let best = best_action(q, mask);
        if prev == 0 && best != 0 && q[best] - q[0] <= self.online.alert_threshold {
            return 0;
        }
        if self.online.change_threshold > 0.0
            && prev != 0
            && best != 0
            && best != prev
            && mask.is_none_or(|m| m[prev])
            && q[best] - q[prev] <= self.online.change_threshold
        {
            return prev;
        }
        best
    }

    /// With `online.similar_intruder_speeds`, the two positive intruder-speed cut points that
    /// bracket the coordinates' intruder speed (axis 4), with their interpolation weights; `None`
    /// when the option is off, for vertical logics, on a cut point, below the first positive cut
    /// point or beyond the last (plain interpolation there).
    fn similar_nodes(&self, coords: &[f64]) -> Option<[(f64, f64); 2]> {
        if !self.online.similar_intruder_speeds || self.dimension() == Dimension::Vertical {
            return None;
        }
        let cuts = self.table.state_grid().axes()[4].cuts()?;
        let v = coords[4];
        let hi = cuts.partition_point(|&c| c <= v);
        if hi == 0 || hi >= cuts.len() || cuts[hi - 1] <= 0.0 || cuts[hi - 1] == v {
            return None;
        }
        let (lo_v, hi_v) = (cuts[hi - 1], cuts[hi]);
        // The scaled encounters must stay inside the grid (clamping would break the similarity)
        // and away from the NMAC radius, which does not scale: within three radii the scaled
        // geometries are not similar (700 ft scaled to 369 ft would be read as an NMAC).
        let b = &self.bounds;
        for node in [lo_v, hi_v] {
            let k = v / node;
            let (r, v_own) = (coords[0] / k, coords[3] / k);
            if r > b.r_max
                || r < b.r_min
                || r.min(coords[0]) < self.similar_min_range_ft
                || v_own > b.v_own_max
                || (v_own < b.v_own_min && coords[3] >= b.v_own_min)
            {
                return None;
            }
        }
        let w_hi = (v - lo_v) / (hi_v - lo_v);
        Some([(lo_v, 1.0 - w_hi), (hi_v, w_hi)])
    }

    /// The advisory for a belief: COC when the samples that are no threat carry at least half of
    /// the weight (once alerting, with `online.keep_advisory_while_threat`: when no sample is a
    /// threat), else the QMDP argmax among the actions `mask` allows (all when `None`), ties
    /// to the lowest index. If the mask allows nothing, COC.
    pub fn advise(
        &self,
        belief: &[(f64, RelativeState)],
        prev: usize,
        mask: Option<&[bool]>,
    ) -> Result<usize> {
        self.advise_alerting(belief, prev, f64::INFINITY, mask)
    }

    /// [`Self::advise`] for an alert in force for `alerting_s` seconds (see
    /// [`Self::q_values_alerting`]); [`Self::advise`] is this with the alert long established.
    pub fn advise_alerting(
        &self,
        belief: &[(f64, RelativeState)],
        prev: usize,
        alerting_s: f64,
        mask: Option<&[bool]>,
    ) -> Result<usize> {
        let mut q = [0.0f64; 64];
        let q = &mut q[..self.n_actions()];
        let threat = self.q_values_alerting(belief, prev, alerting_s, q)?;
        if let Some(mask) = mask
            && mask.len() != q.len()
        {
            return Err(LogicsError::Query {
                reason: format!("mask has {} entries for {} actions", mask.len(), q.len()),
            });
        }
        let keeps = prev != 0 && self.online.keep_advisory_while_threat && threat > 0.0;
        if threat < 0.5 && !keeps {
            return Ok(0);
        }
        Ok(self.choose(q, prev, mask))
    }

    /// The mask an aircraft uses once the other aircraft has alerted with an advisory of sense
    /// `other`: COC, sense-less advisories, and advisories of the [`compatible_sense`].
    pub fn coordination_mask(&self, other: Sense) -> Vec<bool> {
        let allowed = compatible_sense(other);
        self.advisories
            .iter()
            .map(|a| a.sense == Sense::None || allowed.is_none_or(|s| s == a.sense))
            .collect()
    }

    fn check_query(
        &self,
        belief: &[(f64, RelativeState)],
        prev: usize,
        out_len: usize,
    ) -> Result<()> {
        if belief.is_empty() {
            return Err(LogicsError::Query {
                reason: "empty belief".into(),
            });
        }
        if prev >= self.n_actions() {
            return Err(LogicsError::Query {
                reason: format!(
                    "previous advisory {prev} out of range (0..{})",
                    self.n_actions()
                ),
            });
        }
        if out_len != self.n_actions() {
            return Err(LogicsError::Query {
                reason: format!(
                    "output has {out_len} entries for {} actions",
                    self.n_actions()
                ),
            });
        }
        if let Some((w, _)) = belief.iter().find(|(w, _)| !(w.is_finite() && *w >= 0.0)) {
            return Err(LogicsError::Query {
                reason: format!("belief weight {w} is not a finite number >= 0"),
            });
        }
        Ok(())
    }
}

/// The argmax of `q` among the allowed actions (all when `mask` is `None`), ties to the lowest
/// index; 0 (COC) when nothing is allowed.
pub fn best_action(q: &[f64], mask: Option<&[bool]>) -> usize {
    let mut best: Option<usize> = None;
    for (a, &value) in q.iter().enumerate() {
        if mask.is_some_and(|m| !m[a]) {
            continue;
        }
        if best.is_none_or(|b| value > q[b]) {
            best = Some(a);
        }
    }
    best.unwrap_or(0)
}

/// Axis names of a logic kind's table state grid.
pub fn axis_names(kind: LogicKind) -> &'static [&'static str] {
    match kind {
        LogicKind::Vertical => &VERTICAL_AXES,
        LogicKind::Speed | LogicKind::Horizontal => &HORIZONTAL_AXES,
    }
}

/// The physical meaning of every action of a configuration.
pub fn advisories_of(config: &LogicConfig) -> Vec<Advisory> {
    match config {
        LogicConfig::Speed(c) => c
            .actions
            .iter()
            .map(|a| Advisory {
                name: a.name.clone(),
                sense: a.sense,
                command: match a.mode {
                    SpeedMode::Coc => AdvisoryCommand::ClearOfConflict,
                    SpeedMode::Maintain => AdvisoryCommand::MaintainSpeed,
                    SpeedMode::Accelerate => AdvisoryCommand::Acceleration {
                        accel_fps2: a.accel_g * c.dynamics.g_fps2,
                    },
                },
            })
            .collect(),
        LogicConfig::Horizontal(c) => c
            .actions
            .iter()
            .enumerate()
            .map(|(i, a)| Advisory {
                name: a.name.clone(),
                sense: a.sense,
                command: if i == 0 {
                    AdvisoryCommand::ClearOfConflict
                } else {
                    AdvisoryCommand::TurnRate {
                        rate_rad_s: deg_to_rad(a.turn_rate_deg_s),
                        min_speed_fps: c.dynamics.min_turn_speed_fps,
                        accel_fps2: c.dynamics.hover_accel_g * c.dynamics.g_fps2,
                    }
                },
            })
            .collect(),
        LogicConfig::Vertical(c) => c
            .actions
            .iter()
            .enumerate()
            .map(|(i, a)| Advisory {
                name: a.name.clone(),
                sense: a.sense,
                command: if i == 0 {
                    AdvisoryCommand::ClearOfConflict
                } else {
                    let [low, high] = a.noncompliant_fps;
                    let (min_fps, max_fps) = if a.sense == Sense::Down {
                        (f64::NEG_INFINITY, low)
                    } else {
                        (high, f64::INFINITY)
                    };
                    AdvisoryCommand::VerticalRate {
                        min_fps,
                        max_fps,
                        strong: a.strong,
                        accel_fps2: a.own_accels_fps2.first().map_or(0.0, |x| x.abs()),
                    }
                },
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_by_hand() {
        // Head-on at 10,000 ft, 200 + 300 ft/s closing, intruder 400 ft above descending
        // 10 ft/s while the ownship climbs 5 ft/s: 4 s on, 8,000 ft and 340 ft.
        let s = RelativeState {
            r_ft: 10_000.0,
            theta_rad: 0.0,
            psi_rad: std::f64::consts::PI,
            v_own_fps: 200.0,
            v_int_fps: 300.0,
            h_ft: 400.0,
            own_vertical_rate_fps: 5.0,
            int_vertical_rate_fps: -10.0,
        };
        let p = s.projected(4.0);
        assert!((p.r_ft - 8_000.0).abs() < 1e-9, "{}", p.r_ft);
        assert!(p.theta_rad.abs() < 1e-9);
        assert!((p.h_ft - 340.0).abs() < 1e-12);
        assert_eq!(
            (p.psi_rad, p.v_own_fps, p.v_int_fps),
            (s.psi_rad, 200.0, 300.0)
        );
        // Both times to go shrink by the lead.
        let tau = |x: &RelativeState| x.vertical_tau_s().unwrap();
        assert!((tau(&s) - tau(&p) - 4.0).abs() < 1e-9);
        let h = |x: &RelativeState| x.horizontal_tau_s().unwrap();
        assert!((h(&s) - h(&p) - 4.0).abs() < 1e-9);
        // A crossing target, abeam on the left, moving right across the nose:
        // bearing and range follow the straight line.
        let c = RelativeState {
            r_ft: 5_000.0,
            theta_rad: std::f64::consts::FRAC_PI_2,
            psi_rad: -std::f64::consts::FRAC_PI_2,
            v_own_fps: 100.0,
            v_int_fps: 100.0,
            ..Default::default()
        };
        let p = c.projected(10.0);
        // (0, 5000) + 10 s x (-100, -100) = (-1000, 4000).
        assert!((p.r_ft - 1000f64.hypot(4000.0)).abs() < 1e-9);
        assert!((p.theta_rad - 4000f64.atan2(-1000.0)).abs() < 1e-12);
        assert_eq!(c.projected(0.0), c);
    }

    #[test]
    fn vertical_tau_by_hand() {
        // h = 600 ft above, intruder descending 10 ft/s, ownship climbing 15 ft/s:
        // closing 25 ft/s, (600 - 100) / 25 = 20 s.
        let s = RelativeState {
            h_ft: 600.0,
            int_vertical_rate_fps: -10.0,
            own_vertical_rate_fps: 15.0,
            ..Default::default()
        };
        assert_eq!(s.vertical_tau_s(), Some(20.0));
        // Diverging: none. Co-altitude: zero.
        let s = RelativeState {
            h_ft: -600.0,
            int_vertical_rate_fps: -10.0,
            ..Default::default()
        };
        assert_eq!(s.vertical_tau_s(), None);
        let s = RelativeState {
            h_ft: -60.0,
            ..Default::default()
        };
        assert_eq!(s.vertical_tau_s(), Some(0.0));
        // Within a wider band: 60 ft is inside 250 ft, and 600 ft closing at 25 ft/s reaches
        // 250 ft in 14 s.
        assert_eq!(s.vertical_tau_within_s(250.0), Some(0.0));
        let s = RelativeState {
            h_ft: 600.0,
            int_vertical_rate_fps: -10.0,
            own_vertical_rate_fps: 15.0,
            ..Default::default()
        };
        assert_eq!(s.vertical_tau_within_s(250.0), Some(14.0));
    }

    #[test]
    fn bounds_tau_by_hand() {
        let b = BeliefBounds {
            vertical_separation_min_ft: 600.0,
            vertical_closing_max_fps: 25.0,
            ..BeliefBounds::NONE
        };
        assert_eq!(b.vertical_tau_min_s(100.0), 20.0);
        assert_eq!(b.vertical_tau_min_s(250.0), 14.0);
        assert_eq!(b.vertical_tau_min_s(700.0), 0.0);
        let diverging = BeliefBounds {
            vertical_closing_max_fps: -3.0,
            ..b
        };
        assert_eq!(diverging.vertical_tau_min_s(100.0), f64::INFINITY);
        assert_eq!(BeliefBounds::NONE.vertical_tau_min_s(100.0), 0.0);
    }

    #[test]
    fn horizontal_tau_by_hand() {
        // Head-on, 10500 ft, 200 ft/s each: closing 400 ft/s, (10500 - 500) / 400 = 25 s.
        let s = RelativeState {
            r_ft: 10500.0,
            theta_rad: 0.0,
            psi_rad: std::f64::consts::PI,
            v_own_fps: 200.0,
            v_int_fps: 200.0,
            ..Default::default()
        };
        assert!((s.horizontal_tau_s().unwrap() - 25.0).abs() < 1e-9);
        // Tail chase with a slower intruder ahead... is closing; a faster one is not.
        let s = RelativeState {
            r_ft: 2500.0,
            v_own_fps: 200.0,
            v_int_fps: 300.0,
            ..Default::default()
        };
        assert_eq!(s.horizontal_tau_s(), None);
    }

    #[test]
    fn best_action_mask_and_ties() {
        assert_eq!(best_action(&[-1.0, -0.5, -0.5, -2.0], None), 1);
        assert_eq!(
            best_action(&[-1.0, -0.5, -0.5, -2.0], Some(&[true, false, true, true])),
            2
        );
        assert_eq!(best_action(&[-1.0, -0.5], Some(&[false, false])), 0);
    }

    #[test]
    fn compatible_senses() {
        assert_eq!(compatible_sense(Sense::Up), Some(Sense::Down));
        assert_eq!(compatible_sense(Sense::Decelerate), Some(Sense::Accelerate));
        assert_eq!(compatible_sense(Sense::Left), Some(Sense::Left));
        assert_eq!(compatible_sense(Sense::None), None);
    }
}
