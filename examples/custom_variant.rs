//! Reusing casx for another ACAS variant: an ACAS sXu-like vertical logic for a small UAS.
//!
//! The variant is defined here, outside the library, on the library's traits only:
//!
//! - [`SuasVerticalMdp`] implements `casx::mdp::model::{StateSpace, ActionSpace, Transition,
//!   Reward}`: its own state grid (relative altitude, ownship and intruder vertical rates,
//!   previous advisory), its own five advisories sized for a small UAS (500 and 1000 ft/min
//!   climbs and descents), sigma-point dynamics (unscented three-point accelerations of both
//!   aircraft, a g/4 response to an advisory) and a reward with an NMAC penalty (weighted by the
//!   chance of a true NMAC given the reported separation, from `casx::sim::altimetry`) and alert
//!   costs (per second, new alert, reversal, strengthening);
//! - it is solved with `casx::mdp::solver::solve` into a `QTable`;
//! - [`SuasVerticalLogic`] wraps the table as a `casx::sim::AdvisoryLogic` (QMDP through
//!   `casx::mdp::policy::QmdpPolicy`, with tau computed from the horizontal geometry);
//! - [`run`] flies it on `casx::encounters::GeometryGenerator` head-ons with an sUAS ownship
//!   (its own performance envelope and an autopilot response) and compares with the unequipped
//!   flights.
//!
//! Run it with `cargo run --release --example custom_variant`; `tests/custom_variant.rs`
//! includes this file as a module and checks the figures.
#![forbid(unsafe_code)]

use casx::dynamics::units::{FPS_PER_FPM, G_FPS2};
use casx::dynamics::{AircraftKind, DelayModel, Performance, PilotConfig, VerticalAdvisory};
use casx::encounters::{
    Encounter, EncounterGenerator, GeometryGenerator, GeometryKind, SampleStats,
};
use casx::mdp::grid::{Axis, RectilinearGrid};
use casx::mdp::model::{ActionSpace, MAX_AXES, Reward, StateSpace, SuccessorSample, Transition};
use casx::mdp::policy::{ActionMask, QmdpPolicy, best_action};
use casx::mdp::solver::{NoObserver, SolveOptions, solve};
use casx::mdp::table::QTable;
use casx::sim::logic::{ActionMask as SimActionMask, strength_of};
use casx::sim::{
    AdvisoryInfo, AdvisoryLogic, Dimension, Equipage, LogicSet, Maneuver, RelativeState, Sense,
    SimConfig, SimError, simulate_encounter,
};
use std::error::Error;
use std::time::Instant;

/// Horizontal NMAC radius (ft): tau is the time until the horizontal separation falls below it.
pub const HORIZONTAL_NMAC_FT: f64 = 500.0;
/// The table's horizon: layers at tau = 0, 1, ..., 40 s.
pub const HORIZON_S: usize = 40;
/// The sUAS's vertical-rate limit (ft/s): 1000 ft/min.
pub const SUAS_MAX_RATE_FPS: f64 = 1000.0 * FPS_PER_FPM;
/// The sUAS autopilot's vertical acceleration when it follows an advisory (ft/s^2): g/4.
pub const RESPONSE_ACCEL_FPS2: f64 = G_FPS2 / 4.0;

/// The advisories of the variant, in action-index order (index 0 is clear of conflict).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SuasAdvisory {
    /// Clear of conflict.
    Coc,
    /// Climb at 500 ft/min or more.
    Climb500,
    /// Descend at 500 ft/min or more.
    Descend500,
    /// Climb at 1000 ft/min (the sUAS's limit).
    Climb1000,
    /// Descend at 1000 ft/min.
    Descend1000,
}

impl SuasAdvisory {
    /// Every advisory in action-index order.
    pub const ALL: [SuasAdvisory; 5] = [
        SuasAdvisory::Coc,
        SuasAdvisory::Climb500,
        SuasAdvisory::Descend500,
        SuasAdvisory::Climb1000,
        SuasAdvisory::Descend1000,
    ];

    /// The advisory of action `index` (clear of conflict for an out-of-range index).
    pub fn from_index(index: usize) -> Self {
        Self::ALL.get(index).copied().unwrap_or(SuasAdvisory::Coc)
    }

    /// Its display name.
    pub fn name(self) -> &'static str {
        match self {
            SuasAdvisory::Coc => "COC",
            SuasAdvisory::Climb500 => "CL500",
            SuasAdvisory::Descend500 => "DES500",
            SuasAdvisory::Climb1000 => "CL1000",
            SuasAdvisory::Descend1000 => "DES1000",
        }
    }

    /// Its sense.
    pub fn sense(self) -> Sense {
        match self {
            SuasAdvisory::Coc => Sense::None,
            SuasAdvisory::Climb500 | SuasAdvisory::Climb1000 => Sense::Up,
            SuasAdvisory::Descend500 | SuasAdvisory::Descend1000 => Sense::Down,
        }
    }

    /// The compliant vertical-rate interval (ft/s), `None` for clear of conflict.
    pub fn compliant_rates(self) -> Option<VerticalAdvisory> {
        let rate = match self {
            SuasAdvisory::Coc => return None,
            SuasAdvisory::Climb500 | SuasAdvisory::Descend500 => 500.0 * FPS_PER_FPM,
            SuasAdvisory::Climb1000 | SuasAdvisory::Descend1000 => SUAS_MAX_RATE_FPS,
        };
        Some(match self.sense() {
            Sense::Up => VerticalAdvisory::climb_at_least(rate),
            _ => VerticalAdvisory::descend_at_least(rate),
        })
    }

    /// Whether it is one of the strong (1000 ft/min) advisories.
    pub fn is_strong(self) -> bool {
        matches!(self, SuasAdvisory::Climb1000 | SuasAdvisory::Descend1000)
    }

    /// The simulator's description of it.
    pub fn info(self) -> AdvisoryInfo {
        let maneuver = self
            .compliant_rates()
            .map_or(Maneuver::None, Maneuver::Vertical);
        AdvisoryInfo {
            name: self.name().to_string(),
            sense: self.sense(),
            strength: strength_of(&maneuver, false),
            maneuver,
        }
    }
}

/// The reward weights (costs are subtracted; the NMAC penalty dominates everything else).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuasCosts {
    /// Penalty of an NMAC (|h| < 100 ft in truth) when the horizontal separation reaches 500 ft
    /// (tau = 0), weighted by its probability under the altimetry error model.
    pub nmac: f64,
    /// Cost per second of any advisory in force.
    pub alert_per_s: f64,
    /// Extra cost per second of a 1000 ft/min advisory.
    pub strong_per_s: f64,
    /// Cost of issuing an advisory after clear of conflict.
    pub new_alert: f64,
    /// Cost of a sense reversal.
    pub reversal: f64,
    /// Cost of a strengthening (500 to 1000 ft/min in the same sense).
    pub strengthening: f64,
}

impl Default for SuasCosts {
    fn default() -> Self {
        Self {
            nmac: 1.0,
            alert_per_s: 1e-3,
            strong_per_s: 1e-3,
            new_alert: 5e-3,
            reversal: 1e-2,
            strengthening: 2e-3,
        }
    }
}

/// The sXu-like vertical MDP. State coordinates: `h` (intruder minus ownship altitude, ft), the
/// ownship and intruder vertical rates (ft/s) and the previous advisory (a discrete axis); the
/// tau layers are the time until the horizontal separation falls below 500 ft.
#[derive(Debug, Clone)]
pub struct SuasVerticalMdp {
    grid: RectilinearGrid,
    names: Vec<String>,
    /// Reward weights.
    pub costs: SuasCosts,
    /// Standard deviation of the ownship's unplanned vertical acceleration (ft/s^2).
    pub own_accel_sigma_fps2: f64,
    /// Standard deviation of the intruder's vertical acceleration (ft/s^2).
    pub intruder_accel_sigma_fps2: f64,
    /// Altitude (ft) whose altimetry-error layer the NMAC penalty uses.
    pub altimetry_altitude_ft: f64,
}

/// Intruder vertical-rate limit of the grid (ft/s): 2000 ft/min, a general-aviation intruder.
const INTRUDER_MAX_RATE_FPS: f64 = 2000.0 * FPS_PER_FPM;

/// Three-point sigma points of a zero-mean Gaussian of unit deviation: the unscented transform
/// with kappa = 2 (offsets 0, +-sqrt(3); weights 2/3, 1/6, 1/6) matches its first four moments.
const SIGMA_POINTS: [(f64, f64); 3] = [
    (-1.732_050_807_568_877_2, 1.0 / 6.0),
    (0.0, 2.0 / 3.0),
    (1.732_050_807_568_877_2, 1.0 / 6.0),
];

impl SuasVerticalMdp {
    /// The MDP with the default costs and accelerations.
    ///
    /// # Errors
    /// When the grid cannot be built (it always can: the cut points are fixed).
    pub fn new() -> Result<Self, casx::mdp::MdpError> {
        // Dense near co-altitude, where the NMAC boundary (100 ft) is.
        let h_cuts = [
            -1000.0, -700.0, -500.0, -400.0, -300.0, -225.0, -175.0, -125.0, -100.0, -75.0, -50.0,
            -25.0, 0.0, 25.0, 50.0, 75.0, 100.0, 125.0, 175.0, 225.0, 300.0, 400.0, 500.0, 700.0,
            1000.0,
        ];
        let grid = RectilinearGrid::new(vec![
            Axis::continuous("h_ft", h_cuts)?,
            Axis::linspace("own_rate_fps", -SUAS_MAX_RATE_FPS, SUAS_MAX_RATE_FPS, 9)?,
            Axis::linspace(
                "intruder_rate_fps",
                -INTRUDER_MAX_RATE_FPS,
                INTRUDER_MAX_RATE_FPS,
                9,
            )?,
            Axis::discrete("previous_advisory", SuasAdvisory::ALL.len())?,
        ])?;
        Ok(Self {
            grid,
            names: SuasAdvisory::ALL
                .iter()
                .map(|a| a.name().to_string())
                .collect(),
            costs: SuasCosts::default(),
            own_accel_sigma_fps2: 2.0,
            intruder_accel_sigma_fps2: 3.0,
            altimetry_altitude_ft: 5000.0,
        })
    }

    /// The solver options: one layer per second up to the horizon, no warm start, no discount.
    pub fn solve_options() -> SolveOptions {
        SolveOptions::new((0..=HORIZON_S).map(|t| t as f64).collect())
    }
}

impl StateSpace for SuasVerticalMdp {
    fn state_grid(&self) -> &RectilinearGrid {
        &self.grid
    }
}

impl ActionSpace for SuasVerticalMdp {
    fn action_names(&self) -> &[String] {
        &self.names
    }
}

impl Transition for SuasVerticalMdp {
    /// One second: the intruder's acceleration is noise; the ownship's is noise under clear of
    /// conflict or once compliant (kept inside the compliant interval), and a g/4 manoeuvre
    /// towards the interval (never past its boundary) while not compliant.
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        let (h, own_rate, int_rate) = (state[0], state[1], state[2]);
        let advisory = SuasAdvisory::from_index(action).compliant_rates();
        for &(z_own, w_own) in &SIGMA_POINTS {
            let own_next = match advisory {
                Some(a) if own_rate < a.min_rate_fps => {
                    (own_rate + RESPONSE_ACCEL_FPS2).min(a.min_rate_fps)
                }
                Some(a) if own_rate > a.max_rate_fps => {
                    (own_rate - RESPONSE_ACCEL_FPS2).max(a.max_rate_fps)
                }
                Some(a) => (own_rate + z_own * self.own_accel_sigma_fps2)
                    .clamp(a.min_rate_fps, a.max_rate_fps),
                None => own_rate + z_own * self.own_accel_sigma_fps2,
            }
            .clamp(-SUAS_MAX_RATE_FPS, SUAS_MAX_RATE_FPS);
            for &(z_int, w_int) in &SIGMA_POINTS {
                let int_next = int_rate + z_int * self.intruder_accel_sigma_fps2;
                // Trapezoidal altitude change over the second.
                let h_next = h + 0.5 * ((int_rate + int_next) - (own_rate + own_next));
                let mut point = [0.0; MAX_AXES];
                point[..4].copy_from_slice(&[h_next, own_next, int_next, action as f64]);
                out.push(SuccessorSample {
                    weight: w_own * w_int,
                    point,
                });
            }
        }
    }
}

impl Reward for SuasVerticalMdp {
    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64 {
        let c = &self.costs;
        let mut reward = 0.0;
        if tau_index == 0 {
            // The expected NMAC given the reported separation: the altimetry errors of both
            // aircraft (the simulator's Laplace model) turn a reported 180 ft into a 0.2 chance
            // of a true separation under 100 ft, so the logic must aim well beyond 100 ft.
            let p = casx::sim::altimetry::p_nmac(
                0.0,
                state[0],
                self.altimetry_altitude_ft,
                true,
                false,
            );
            reward -= c.nmac * p;
        }
        let advisory = SuasAdvisory::from_index(action);
        let previous = SuasAdvisory::from_index(state[3].round() as usize);
        if advisory != SuasAdvisory::Coc {
            reward -= c.alert_per_s;
            if advisory.is_strong() {
                reward -= c.strong_per_s;
            }
            if previous == SuasAdvisory::Coc {
                reward -= c.new_alert;
            } else if previous.sense() != advisory.sense() {
                reward -= c.reversal;
            } else if advisory.is_strong() && !previous.is_strong() {
                reward -= c.strengthening;
            }
        }
        reward
    }

    fn reward_constant_from_layer(&self) -> Option<usize> {
        Some(1)
    }
}

/// Time (s) until the horizontal separation falls below [`HORIZONTAL_NMAC_FT`] if both aircraft
/// keep their horizontal velocities: 0 inside it, `None` when it never does.
pub fn horizontal_tau_s(rel: &RelativeState) -> Option<f64> {
    let (px, py) = (
        rel.r_ft * rel.theta_rad.cos(),
        rel.r_ft * rel.theta_rad.sin(),
    );
    let (vx, vy) = (
        rel.v_int_fps * rel.psi_rad.cos() - rel.v_own_fps,
        rel.v_int_fps * rel.psi_rad.sin(),
    );
    let r2 = HORIZONTAL_NMAC_FT * HORIZONTAL_NMAC_FT;
    let c = px * px + py * py - r2;
    if c <= 0.0 {
        return Some(0.0);
    }
    // Smallest t >= 0 with |p + v t|^2 = r^2: a t^2 + 2 b t + c = 0.
    let (a, b) = (vx * vx + vy * vy, px * vx + py * vy);
    let disc = b * b - a * c;
    if b >= 0.0 || a == 0.0 || disc < 0.0 {
        return None;
    }
    Some((-b - disc.sqrt()) / a)
}

/// The solved table flown by the simulator: QMDP over the belief, tau from the horizontal
/// geometry of each sample (beyond the horizon, or never, clamps to the last layer).
#[derive(Debug)]
pub struct SuasVerticalLogic {
    policy: QmdpPolicy<Box<QTable>>,
    infos: Vec<AdvisoryInfo>,
}

impl SuasVerticalLogic {
    /// Wrap a table solved from [`SuasVerticalMdp`].
    ///
    /// # Errors
    /// When the table does not have the variant's five actions or its tau grid is invalid.
    pub fn new(table: QTable) -> Result<Self, Box<dyn Error>> {
        if table.n_actions() != SuasAdvisory::ALL.len() {
            return Err(format!(
                "expected a table with {} actions, got {}",
                SuasAdvisory::ALL.len(),
                table.n_actions()
            )
            .into());
        }
        Ok(Self {
            policy: QmdpPolicy::new(Box::new(table))?,
            infos: SuasAdvisory::ALL.iter().map(|a| a.info()).collect(),
        })
    }

    /// The table coordinates of one belief sample: h, own rate, intruder rate, previous, tau.
    pub fn coordinates(rel: &RelativeState, previous: usize) -> [f64; 5] {
        let tau = horizontal_tau_s(rel).map_or(HORIZON_S as f64, |t| t.min(HORIZON_S as f64));
        [
            rel.h_ft,
            rel.own_vertical_rate_fps,
            rel.int_vertical_rate_fps,
            previous as f64,
            tau,
        ]
    }

    /// The QMDP Q values over `belief` (weights as given).
    ///
    /// # Errors
    /// When the table rejects a query.
    pub fn q_values(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
    ) -> Result<[f64; 5], casx::mdp::MdpError> {
        let mut total = [0.0; 5];
        let mut one = [0.0; 5];
        for (weight, rel) in belief {
            self.policy
                .q_values_at(&Self::coordinates(rel, previous), &mut one)?;
            for (t, q) in total.iter_mut().zip(one) {
                *t += weight * q;
            }
        }
        Ok(total)
    }
}

impl AdvisoryLogic for SuasVerticalLogic {
    fn dimension(&self) -> Dimension {
        Dimension::Vertical
    }

    fn advisories(&self) -> &[AdvisoryInfo] {
        &self.infos
    }

    fn advise(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        mask: SimActionMask,
    ) -> Result<usize, SimError> {
        let query_error = |message: String| SimError::Query {
            dimension: Dimension::Vertical.name(),
            message,
        };
        let q = self
            .q_values(belief, previous)
            .map_err(|e| query_error(e.to_string()))?;
        let allowed = (0..q.len())
            .filter(|&a| mask & (1 << a) != 0)
            .fold(ActionMask::none(), ActionMask::allow);
        best_action(&q, allowed)
            .ok_or_else(|| query_error(format!("no allowed advisory (mask {mask:#b})")))
    }
}

/// One flight's figures.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightFigures {
    /// P(NMAC) under the simulator's analytic altimetry model, at its DEGAS-style TCA (the
    /// record's figure).
    pub p_nmac: f64,
    /// The same altimetry model evaluated at the closest horizontal approach instead. (When the
    /// vertical separation grows through the 500 ft circle, the simulator's TCA is the instant of
    /// entry, where the horizontal separation is exactly 500 ft and its P(NMAC) is 0; this figure
    /// does not depend on that boundary.)
    pub p_nmac_at_cpa: f64,
    /// Minimum horizontal separation (ft).
    pub min_hsep_ft: f64,
    /// Vertical separation at the closest approach (ft).
    pub vsep_at_cpa_ft: f64,
    /// Whether the ownship alerted.
    pub alerted: bool,
    /// The first alert (s) and the sense of the first advisory.
    pub first_alert: Option<(f64, Sense)>,
}

/// The same encounter flown unequipped and with the sUAS logic on the ownship.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// What the encounter is.
    pub label: String,
    /// Neither aircraft equipped.
    pub unequipped: FlightFigures,
    /// The ownship runs the sUAS logic.
    pub equipped: FlightFigures,
}

/// A small set of head-ons flown both ways.
#[derive(Debug, Clone, PartialEq)]
pub struct SetFigures {
    /// Encounters in the set.
    pub encounters: usize,
    /// Mean P(NMAC) unequipped.
    pub p_nmac_unequipped: f64,
    /// Mean P(NMAC) equipped.
    pub p_nmac_equipped: f64,
    /// Mean P(NMAC) at the closest approach, unequipped.
    pub p_nmac_at_cpa_unequipped: f64,
    /// Mean P(NMAC) at the closest approach, equipped.
    pub p_nmac_at_cpa_equipped: f64,
    /// Fraction of encounters in which the equipped ownship alerted.
    pub alert_rate: f64,
}

/// Spot checks of the solved policy, single belief sample.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyChecks {
    /// Co-altitude head-on 3000 ft apart, closing at 270 ft/s, level, previous COC.
    pub close_head_on: SuasAdvisory,
    /// Intruder 150 ft above in the same close head-on.
    pub intruder_above: SuasAdvisory,
    /// Intruder 150 ft below in the same close head-on.
    pub intruder_below: SuasAdvisory,
    /// Co-altitude head-on 20000 ft apart (tau beyond the horizon).
    pub far_head_on: SuasAdvisory,
    /// Co-altitude, 3000 ft behind and flying away.
    pub diverging: SuasAdvisory,
    /// Close head-on with the intruder 800 ft above.
    pub well_separated: SuasAdvisory,
}

/// Everything the example reports.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// States per layer.
    pub states: usize,
    /// Actions.
    pub actions: usize,
    /// Tau layers.
    pub layers: usize,
    /// Wall time of the solve (s).
    pub solve_s: f64,
    /// Policy spot checks.
    pub policy: PolicyChecks,
    /// Co-altitude head-on (hmd = vmd = 0).
    pub head_on: Comparison,
    /// A head-on with the intruder 1500 ft above: no threat.
    pub non_threat: Comparison,
    /// Head-ons with random offsets.
    pub set: SetFigures,
}

/// The sUAS ownship's performance: a multirotor (can hover), up to 100 kt, 1000 ft/min.
pub fn suas_performance() -> Performance {
    Performance {
        kind: AircraftKind::Rotorcraft,
        max_speed_fps: 100.0 * casx::dynamics::units::FPS_PER_KT,
        max_vertical_rate_fps: SUAS_MAX_RATE_FPS,
        ..Performance::rotorcraft()
    }
}

/// The simulator configuration: the sUAS ownship and an autopilot that follows an advisory
/// after 1 s at g/4 (the dynamics the MDP assumes).
pub fn sim_config() -> SimConfig {
    SimConfig {
        own_performance: Some(suas_performance()),
        pilot: PilotConfig {
            delay: DelayModel::Fixed {
                first_s: 1.0,
                subsequent_s: 1.0,
            },
            first_vertical_accel_fps2: RESPONSE_ACCEL_FPS2,
            subsequent_vertical_accel_fps2: RESPONSE_ACCEL_FPS2,
            ..PilotConfig::classic()
        },
        ..SimConfig::default()
    }
}

/// Head-on encounters: the sUAS at 60 kt against a 100 kt intruder, CPA at 40 s, with the given
/// geometry parameter overrides (see `casx::encounters::GEOMETRY_PARAMETERS`).
pub fn head_on(
    overrides: &[(&str, &str)],
) -> Result<GeometryGenerator, casx::encounters::EncounterError> {
    let mut all: Vec<(String, String)> = vec![
        ("own_speed_kt".into(), "60".into()),
        ("intruder_speed_kt".into(), "100".into()),
        ("tca_s".into(), "40".into()),
        ("duration_s".into(), "60".into()),
    ];
    all.extend(
        overrides
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string())),
    );
    GeometryGenerator::new(GeometryKind::HeadOn, &all)
}

const SEED: u64 = 2026;

fn fly(
    encounter: &Encounter,
    logics: &LogicSet<&SuasVerticalLogic>,
    unequipped: &LogicSet<&SuasVerticalLogic>,
    config: &SimConfig,
) -> Result<FlightFigures, SimError> {
    let run = simulate_encounter(
        encounter,
        encounter.id,
        Equipage {
            own: logics,
            intruder: unequipped,
        },
        config,
        SEED,
    )?;
    let r = &run.record;
    let cpa = &run.separation.at_cpa;
    let own_equipped = logics.selection().any();
    Ok(FlightFigures {
        p_nmac: r.p_nmac,
        p_nmac_at_cpa: casx::sim::altimetry::p_nmac(
            cpa.dx_ft.hypot(cpa.dy_ft),
            cpa.dh_ft,
            cpa.mean_altitude_ft,
            own_equipped,
            false,
        ),
        min_hsep_ft: r.min_hsep_ft,
        vsep_at_cpa_ft: run.separation.at_cpa.dh_ft.abs(),
        alerted: r.alerted,
        first_alert: r
            .first_alert_s
            .zip(run.own_alerts.first_sense[Dimension::Vertical.slot()]),
    })
}

fn compare(
    label: &str,
    encounter: &Encounter,
    logic: &SuasVerticalLogic,
    config: &SimConfig,
) -> Result<Comparison, SimError> {
    let none = LogicSet::<&SuasVerticalLogic>::default();
    let equipped = LogicSet::new([logic])?;
    Ok(Comparison {
        label: label.to_string(),
        unequipped: fly(encounter, &none, &none, config)?,
        equipped: fly(encounter, &equipped, &none, config)?,
    })
}

/// A level relative state on a straight line through the ownship: intruder at `x_ft` ahead
/// (negative: behind), `h_ft` above, heading opposite (`head_on`) or the same way.
fn line_state(x_ft: f64, h_ft: f64, head_on: bool) -> RelativeState {
    RelativeState {
        r_ft: x_ft.abs(),
        theta_rad: if x_ft >= 0.0 {
            0.0
        } else {
            std::f64::consts::PI
        },
        psi_rad: if head_on { std::f64::consts::PI } else { 0.0 },
        v_own_fps: 60.0 * casx::dynamics::units::FPS_PER_KT,
        v_int_fps: 100.0 * casx::dynamics::units::FPS_PER_KT,
        h_ft,
        own_vertical_rate_fps: 0.0,
        int_vertical_rate_fps: 0.0,
    }
}

/// The policy's advisory for one relative state, previous advisory COC, nothing masked.
///
/// # Errors
/// When the query fails.
pub fn advisory_at(
    logic: &SuasVerticalLogic,
    rel: RelativeState,
) -> Result<SuasAdvisory, SimError> {
    logic
        .advise(&[(1.0, rel)], 0, casx::sim::logic::ALL_ACTIONS)
        .map(SuasAdvisory::from_index)
}

/// Solve the variant, check its policy, fly it; returns the figures.
///
/// # Errors
/// When the solve, the encounter generation or a simulation fails.
pub fn run() -> Result<Figures, Box<dyn Error>> {
    let mdp = SuasVerticalMdp::new()?;
    let started = Instant::now();
    let solution = solve(&mdp, &SuasVerticalMdp::solve_options(), &mut NoObserver)?;
    let solve_s = started.elapsed().as_secs_f64();
    let (states, actions, layers) = (
        solution.table.n_states(),
        solution.table.n_actions(),
        solution.table.n_tau(),
    );
    let logic = SuasVerticalLogic::new(solution.table)?;

    let policy = PolicyChecks {
        close_head_on: advisory_at(&logic, line_state(3000.0, 0.0, true))?,
        intruder_above: advisory_at(&logic, line_state(3000.0, 150.0, true))?,
        intruder_below: advisory_at(&logic, line_state(3000.0, -150.0, true))?,
        far_head_on: advisory_at(&logic, line_state(20000.0, 0.0, true))?,
        diverging: advisory_at(&logic, line_state(-3000.0, 0.0, true))?,
        well_separated: advisory_at(&logic, line_state(3000.0, 800.0, true))?,
    };

    let config = sim_config();
    let mut stats = SampleStats::default();
    let co_altitude = head_on(&[])?.generate(SEED, 0, &mut stats);
    let above = head_on(&[("vmd_ft", "1500")])?.generate(SEED, 0, &mut stats);
    let head_on_cmp = compare("co-altitude head-on", &co_altitude, &logic, &config)?;
    let non_threat = compare("head-on, intruder 1500 ft above", &above, &logic, &config)?;

    let set_generator = head_on(&[("hmd_ft", "-400..400"), ("vmd_ft", "-150..150")])?;
    let n = 40;
    let (mut p_un, mut p_eq, mut alerts) = (0.0, 0.0, 0usize);
    let (mut cpa_un, mut cpa_eq) = (0.0, 0.0);
    for index in 0..n {
        let e = set_generator.generate(SEED, index, &mut stats);
        let c = compare("set", &e, &logic, &config)?;
        p_un += c.unequipped.p_nmac;
        p_eq += c.equipped.p_nmac;
        cpa_un += c.unequipped.p_nmac_at_cpa;
        cpa_eq += c.equipped.p_nmac_at_cpa;
        alerts += usize::from(c.equipped.alerted);
    }
    let n = n as usize;
    Ok(Figures {
        states,
        actions,
        layers,
        solve_s,
        policy,
        head_on: head_on_cmp,
        non_threat,
        set: SetFigures {
            encounters: n,
            p_nmac_unequipped: p_un / n as f64,
            p_nmac_equipped: p_eq / n as f64,
            p_nmac_at_cpa_unequipped: cpa_un / n as f64,
            p_nmac_at_cpa_equipped: cpa_eq / n as f64,
            alert_rate: alerts as f64 / n as f64,
        },
    })
}

fn describe(f: &FlightFigures) -> String {
    let alert = match f.first_alert {
        Some((t, sense)) => format!("first alert at {t:.0} s ({sense:?})"),
        None if f.alerted => "alerted".to_string(),
        None => "no alert".to_string(),
    };
    format!(
        "P(NMAC) {:.4} (at CPA {:.4}), min horizontal sep {:.0} ft, vertical sep at CPA {:.0} ft, {alert}",
        f.p_nmac, f.p_nmac_at_cpa, f.min_hsep_ft, f.vsep_at_cpa_ft
    )
}

fn main() -> Result<(), Box<dyn Error>> {
    let f = run()?;
    println!(
        "ACAS sXu-like vertical logic for a small UAS (defined in examples/custom_variant.rs)"
    );
    println!(
        "solved: {} states x {} actions x {} tau layers in {:.2} s",
        f.states, f.actions, f.layers, f.solve_s
    );
    let p = &f.policy;
    println!(
        "policy: close head-on {}, intruder 150 ft above {}, 150 ft below {}, far {}, diverging {}, 800 ft above {}",
        p.close_head_on.name(),
        p.intruder_above.name(),
        p.intruder_below.name(),
        p.far_head_on.name(),
        p.diverging.name(),
        p.well_separated.name()
    );
    for c in [&f.head_on, &f.non_threat] {
        println!("{} (sUAS 60 kt vs intruder 100 kt, CPA at 40 s):", c.label);
        println!("  unequipped: {}", describe(&c.unequipped));
        println!("  equipped:   {}", describe(&c.equipped));
    }
    let s = &f.set;
    println!(
        "{} head-ons (hmd -400..400 ft, vmd -150..150 ft): mean P(NMAC) unequipped {:.4}, equipped {:.4}; at CPA unequipped {:.4}, equipped {:.4}; alert rate {:.2}",
        s.encounters,
        s.p_nmac_unequipped,
        s.p_nmac_equipped,
        s.p_nmac_at_cpa_unequipped,
        s.p_nmac_at_cpa_equipped,
        s.alert_rate
    );
    Ok(())
}
