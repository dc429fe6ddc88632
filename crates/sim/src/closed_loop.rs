//! The closed loop: one encounter flown with the logics in the loop.
//!
//! Each second `t = 0, 1, ..`:
//! 1. every equipped aircraft measures itself and the other aircraft (surveillance noise, the
//!    reported altitude carrying the altimetry bias), updates its tracks, draws its belief
//!    samples and queries each of its logics (QMDP over the samples, with the coordination mask
//!    when the other aircraft leads the dimension); the ownship decides first, so in a
//!    same-second conflict its sense wins;
//! 2. each equipped aircraft's pilot takes in the advisories in force and the aircraft flies the
//!    resulting command for one second; unequipped aircraft fly their nominal commands;
//! 3. the relative motion is examined within the second (sub-stepped so that the straight chord
//!    between sub-steps is within [`SimConfig::chord_tolerance_ft`] of the true path) for the
//!    separation figures and NMAC.
//!
//! The nominal flight (both aircraft on their nominal commands, no CAS, no noise) is flown too:
//! it gives P(NMAC | no CAS) for the same encounter and the reference for the path deviations.

use crate::altimetry;
use crate::disturbance::Disturbance;
use crate::error::SimError;
use crate::logic::{
    ALL_ACTIONS, AdvisoryInfo, AdvisoryLogic, Dimension, LogicSet, Maneuver, Sense,
    coordination_mask,
};
use crate::outcome::{DimensionBehaviour, EncounterRecord};
use crate::relative::{RelativeState, relative_state};
use crate::separation::{RelativeSample, SeparationMonitor, SeparationSummary, wrap_pi};
use crate::stepping::EncounterStepper;
use crate::surveillance::{Nacp, SurveillanceModel};
use crate::tracker::{AircraftTrack, Kinematics, TrackerConfig};
use casx_dynamics::{
    Advisories, AircraftState, FlightCommand, Performance, Pilot, PilotConfig, integrate,
};
use casx_encounters::Encounter;
use rand_chacha::ChaCha8Rng;

/// How altimetry error enters the simulation (FORMULATION section 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum AltimetryMode {
    /// DEGAS's "post" mode: the simulated altitudes are the reported ones (no bias injected) and
    /// P(NMAC) is integrated exactly over the bias distribution at DEGAS's TCA.
    #[default]
    Analytic,
    /// A bias is drawn per aircraft per encounter (layer from the aircraft's first altitude) and
    /// added to the altitude every system reports; the simulated altitudes are the true ones and
    /// P(NMAC) is the NMAC indicator of the flown trajectories.
    Sampled,
    /// No altimetry error at all: P(NMAC) is the NMAC indicator.
    None,
}

/// Everything that configures the closed loop except the logics.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Surveillance noise.
    pub surveillance: SurveillanceModel,
    /// Tracker tuning.
    pub tracker: TrackerConfig,
    /// Belief samples per query (QMDP); 1 means the tracker's posterior mean alone.
    pub belief_samples: usize,
    /// How altimetry error is treated.
    pub altimetry: AltimetryMode,
    /// The pilot model of every equipped aircraft.
    pub pilot: PilotConfig,
    /// Coordinate senses in equipped-equipped encounters.
    pub coordination: bool,
    /// Ownship performance; `None`: the default of its aircraft kind.
    pub own_performance: Option<Performance>,
    /// Intruder performance; `None`: the default of its aircraft kind.
    pub intruder_performance: Option<Performance>,
    /// Largest allowed distance (ft) between the true relative path and the straight chords the
    /// separation monitor examines.
    pub chord_tolerance_ft: f64,
    /// Surveillance reports the tracker needs before a track is established and the logics are
    /// queried (one report a second; 1 queries on the first report). Default 3: a track of one
    /// report has the measurement's full velocity noise and no smoothing, and no surveillance
    /// system hands an unconfirmed track to its threat logic. So no advisory is issued in the
    /// first `track_initiation_reports - 1` seconds.
    pub track_initiation_reports: u32,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            surveillance: SurveillanceModel::default(),
            tracker: TrackerConfig::default(),
            belief_samples: 5,
            altimetry: AltimetryMode::Analytic,
            pilot: PilotConfig::classic(),
            coordination: true,
            own_performance: None,
            intruder_performance: None,
            chord_tolerance_ft: 1.0,
            track_initiation_reports: 3,
        }
    }
}

impl SimConfig {
    /// Check the settings.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] naming the first invalid setting.
    pub fn validate(&self) -> Result<(), SimError> {
        if !(1..=64).contains(&self.belief_samples) {
            return Err(SimError::InvalidConfig {
                field: "belief_samples",
                value: self.belief_samples.to_string(),
                expected: "1..=64",
            });
        }
        if !(1..=30).contains(&self.track_initiation_reports) {
            return Err(SimError::InvalidConfig {
                field: "track_initiation_reports",
                value: self.track_initiation_reports.to_string(),
                expected: "1..=30 reports",
            });
        }
        if !(self.chord_tolerance_ft.is_finite() && self.chord_tolerance_ft > 0.0) {
            return Err(SimError::InvalidConfig {
                field: "chord_tolerance_ft",
                value: self.chord_tolerance_ft.to_string(),
                expected: "a finite value > 0",
            });
        }
        let total: f64 = self.surveillance.intruder_nacp.iter().map(|(_, p)| p).sum();
        if (total - 1.0).abs() > 1e-9
            || self
                .surveillance
                .intruder_nacp
                .iter()
                .any(|(_, p)| *p < 0.0)
        {
            return Err(SimError::InvalidConfig {
                field: "surveillance.intruder_nacp",
                value: format!("{:?}", self.surveillance.intruder_nacp),
                expected: "probabilities >= 0 summing to 1",
            });
        }
        self.pilot.validate().map_err(|e| SimError::InvalidConfig {
            field: "pilot",
            value: e.to_string(),
            expected: "a valid pilot model",
        })
    }
}

/// The two aircraft's logics. An empty [`LogicSet`] is an unequipped aircraft.
#[derive(Debug)]
pub struct Equipage<'a, L> {
    /// The ownship's logics.
    pub own: &'a LogicSet<L>,
    /// The intruder's logics.
    pub intruder: &'a LogicSet<L>,
}

impl<L> Clone for Equipage<'_, L> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<L> Copy for Equipage<'_, L> {}

/// Per-dimension alerting statistics of one aircraft.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AlertStats {
    /// First alert time per dimension slot (S, H, V) (s).
    pub first_alert_s: [Option<f64>; 3],
    /// Advisory changes after each dimension's first alert, summed over dimensions.
    pub changes: u32,
    /// Sense reversals, summed over dimensions.
    pub reversals: u32,
    /// Strengthenings (same sense, stronger), summed over dimensions.
    pub strengthenings: u32,
    /// The sense of each dimension's first advisory (coordination checks).
    pub first_sense: [Option<Sense>; 3],
    /// Each dimension's advisory behaviour (S, H, V); the sums above add these up.
    pub by_dimension: [DimensionBehaviour; 3],
}

impl AlertStats {
    /// Whether any dimension alerted.
    pub fn alerted(&self) -> bool {
        self.first_alert_s.iter().any(Option::is_some)
    }

    /// The first alert over all dimensions (s).
    pub fn first_alert(&self) -> Option<f64> {
        self.first_alert_s
            .iter()
            .flatten()
            .copied()
            .reduce(f64::min)
    }
}

/// The full result of one encounter: the CSV record and the details tests look at.
#[derive(Debug, Clone, PartialEq)]
pub struct EncounterRun {
    /// The per-encounter record.
    pub record: EncounterRecord,
    /// Separation figures of the flight with CAS.
    pub separation: SeparationSummary,
    /// Separation figures of the nominal flight.
    pub nominal: SeparationSummary,
    /// The ownship's alerting statistics.
    pub own_alerts: AlertStats,
    /// The intruder's alerting statistics.
    pub intruder_alerts: AlertStats,
}

/// One second of a traced encounter ([`simulate_encounter_traced`]): the true states at the
/// start of the second and the advisories each aircraft's system has in force for it, by
/// dimension (speed, horizontal, vertical; `None` when the aircraft has no logic there).
#[derive(Debug, Clone, PartialEq)]
pub struct TraceStep {
    /// Time (s since the encounter's start).
    pub t_s: f64,
    /// The ownship's true state.
    pub own: AircraftState,
    /// The intruder's true state.
    pub intruder: AircraftState,
    /// The ownship's nominal (no CAS) state at the same time.
    pub own_nominal: AircraftState,
    /// The ownship's advisories in force, by dimension.
    pub own_advisories: [Option<String>; 3],
    /// The intruder's advisories in force, by dimension.
    pub intruder_advisories: [Option<String>; 3],
}

#[derive(Debug, Clone, Copy)]
pub(crate) struct DimensionState {
    pub(crate) current: usize,
    pub(crate) issued_at_s: f64,
    /// When the alert in force began (its first advisory after COC).
    pub(crate) alert_began_s: f64,
    /// Since when the logic has chosen COC at every decision while an advisory stayed in force
    /// (the clear-of-conflict hysteresis, [`AdvisoryLogic::clear_hold_s`]).
    pub(crate) clear_since_s: Option<f64>,
}

/// One equipped aircraft's collision avoidance system.
pub(crate) struct System<'a, L> {
    pub(crate) logics: &'a LogicSet<L>,
    pub(crate) self_nacp: Nacp,
    pub(crate) other_nacp: Nacp,
    pub(crate) self_bias_ft: f64,
    pub(crate) other_bias_ft: f64,
    pub(crate) tracks: Option<(AircraftTrack, AircraftTrack)>,
    /// Surveillance reports taken into the tracks so far.
    pub(crate) reports: u32,
    pub(crate) dims: [DimensionState; 3],
    pub(crate) pilot: Pilot,
    pub(crate) surveillance_rng: ChaCha8Rng,
    pub(crate) belief_rng: ChaCha8Rng,
    pub(crate) pilot_rng: ChaCha8Rng,
    pub(crate) stats: AlertStats,
    pub(crate) belief: Vec<(f64, RelativeState)>,
}

/// Which aircraft leads (sent the first sense of) each dimension, and with which sense.
pub(crate) type Leaders = [Option<(usize, Sense)>; 3];

impl<L: AdvisoryLogic> System<'_, L> {
    /// The names of the advisories in force, by dimension.
    pub(crate) fn advisory_names(&self) -> [Option<String>; 3] {
        let mut names = [None, None, None];
        for d in Dimension::ALL {
            if let Some(logic) = self.logics.get(d) {
                names[d.slot()] =
                    Some(logic.advisories()[self.dims[d.slot()].current].name.clone());
            }
        }
        names
    }

    /// Measure (with the standard-normal surveillance draws `noise`: this aircraft's own report,
    /// then the other aircraft's), track, build the belief, query every logic; returns the
    /// advisories in force.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn decide(
        &mut self,
        me: usize,
        t_s: f64,
        own_truth: &AircraftState,
        other_truth: &AircraftState,
        config: &SimConfig,
        leaders: &mut Leaders,
        noise: &[[f64; 6]; 2],
    ) -> Result<Advisories, SimError> {
        let surv = &config.surveillance;
        let m_self = surv.measure_with(own_truth, self.self_nacp, self.self_bias_ft, &noise[0]);
        let m_other =
            surv.measure_with(other_truth, self.other_nacp, self.other_bias_ft, &noise[1]);
        let (track_self, track_other) = match self.tracks.as_mut() {
            None => {
                self.tracks = Some((
                    AircraftTrack::start(&m_self, self.self_nacp, surv),
                    AircraftTrack::start(&m_other, self.other_nacp, surv),
                ));
                let (a, b) = self.tracks.as_ref().expect("just set");
                (*a, *b)
            }
            Some((a, b)) => {
                a.step(&m_self, 1.0, &config.tracker);
                b.step(&m_other, 1.0, &config.tracker);
                (*a, *b)
            }
        };
        self.reports += 1;
        if self.reports < config.track_initiation_reports {
            // No established track yet: nothing to query, no advisory.
            self.pilot
                .update(&Advisories::NONE, 1.0, &mut self.pilot_rng);
            return Ok(Advisories::NONE);
        }
        let (h_self, h_other) = (own_truth.heading_rad, other_truth.heading_rad);
        // Far from any threat and with nothing in force, no logic of the set can find a threat
        // in any belief the tracks can produce: skip drawing it and querying (most of a long
        // lead-in). The belief stream is positioned per report below, so skipping a second
        // leaves the draws of every later second as they are.
        if self.dims.iter().all(|d| d.current == 0)
            && !self
                .logics
                .may_threaten(&belief_bounds(&track_self, &track_other, h_self))
        {
            self.pilot
                .update(&Advisories::NONE, 1.0, &mut self.pilot_rng);
            return Ok(Advisories::NONE);
        }
        self.belief_rng
            .set_word_pos(u128::from(self.reports) << BELIEF_WORDS_PER_REPORT_LOG2);
        let mean = relative_state(&track_self.mean(), &track_other.mean(), h_self, h_other);
        self.belief.clear();
        let k = config.belief_samples;
        if k == 1 {
            self.belief.push((1.0, mean));
        } else {
            let w = 1.0 / k as f64;
            for _ in 0..k {
                let a: Kinematics = track_self.draw(&mut self.belief_rng);
                let b: Kinematics = track_other.draw(&mut self.belief_rng);
                self.belief
                    .push((w, relative_state(&a, &b, h_self, h_other)));
            }
        }

        let mut advisories = Advisories::NONE;
        for d in Dimension::ALL {
            let Some(logic) = self.logics.get(d) else {
                continue;
            };
            let infos = logic.advisories();
            let state = &mut self.dims[d.slot()];
            let held = state.current != 0 && t_s - state.issued_at_s < logic.hold_s() - 1e-9;
            if !held {
                let mask = match leaders[d.slot()] {
                    Some((leader, sense)) if config.coordination && leader != me => {
                        coordination_mask(infos, sense, mean.psi_rad) | 1
                    }
                    _ => ALL_ACTIONS,
                };
                let alerting_s = t_s - state.alert_began_s;
                let next = logic.advise_alerting(&self.belief, state.current, alerting_s, mask)?;
                let next = if next < infos.len() { next } else { 0 };
                // Clear-of-conflict hysteresis: the advisory in force stays until the logic
                // has chosen COC at every decision for `clear_hold_s` (while the mask still
                // allows the advisory).
                let mut next = next;
                if next == 0 && state.current != 0 {
                    let since = *state.clear_since_s.get_or_insert(t_s);
                    let allowed = mask & (1u64 << state.current) != 0;
                    if allowed && t_s - since < logic.clear_hold_s() - 1e-9 {
                        next = state.current;
                    } else {
                        state.clear_since_s = None;
                    }
                } else {
                    state.clear_since_s = None;
                }
                if next != state.current {
                    if state.current == 0 {
                        state.alert_began_s = t_s;
                    }
                    record_change(&mut self.stats, d, infos, state.current, next, t_s);
                    state.current = next;
                    state.issued_at_s = t_s;
                }
            }
            if state.current != 0 {
                // The advisory is in force for the second flown from `t_s`.
                let b = &mut self.stats.by_dimension[d.slot()];
                b.alert_s += 1.0;
                b.alert_span_s = t_s + 1.0 - b.first_alert_s.unwrap_or(t_s);
            }
            let current = &infos[state.current];
            // Coordination: the first aircraft with an advisory in a dimension leads it.
            let slot = &mut leaders[d.slot()];
            if state.current == 0 {
                if matches!(slot, Some((leader, _)) if *leader == me) {
                    *slot = None;
                }
            } else if slot.is_none() || matches!(slot, Some((leader, _)) if *leader == me) {
                *slot = Some((me, current.sense));
            }
            match current.maneuver {
                Maneuver::None => {}
                Maneuver::Speed(a) => advisories.speed = Some(a),
                Maneuver::Turn(a) => advisories.horizontal = Some(a),
                Maneuver::Vertical(a) => advisories.vertical = Some(a),
            }
        }
        self.pilot.update(&advisories, 1.0, &mut self.pilot_rng);
        Ok(advisories)
    }
}

/// Each report's belief draws start at word `report << 32` of the belief stream: far more than
/// any belief uses (64 samples of 6 normals), so the draws of a report do not depend on whether
/// earlier reports drew.
const BELIEF_WORDS_PER_REPORT_LOG2: u32 = 32;

/// Standard deviations of the tracks' posteriors that [`belief_bounds`] covers: a draw beyond
/// six in one coordinate has probability about 2e-9.
const BOUND_SIGMAS: f64 = 6.0;

/// Bounds on every relative state a belief drawn from these tracks can hold (to within
/// [`BOUND_SIGMAS`] per aircraft), in the logics' convention: the ownship's tracked speed along
/// its true heading `own_heading`.
fn belief_bounds(
    own: &AircraftTrack,
    other: &AircraftTrack,
    own_heading: f64,
) -> casx_logics::BeliefBounds {
    let (o, i) = (own.mean(), other.mean());
    let horizontal_sd = |a: f64, b: f64| BOUND_SIGMAS * (a.max(0.0) + b.max(0.0)).sqrt();
    let position = horizontal_sd(own.x.p00, own.y.p00) + horizontal_sd(other.x.p00, other.y.p00);
    let (own_velocity, other_velocity) = (
        horizontal_sd(own.x.p11, own.y.p11),
        horizontal_sd(other.x.p11, other.y.p11),
    );
    let velocity = own_velocity + other_velocity;
    let (v_own, v_int) = (o.vx_fps.hypot(o.vy_fps), i.vx_fps.hypot(i.vy_fps));
    let (s, c) = own_heading.sin_cos();
    let (vx, vy) = (i.vx_fps - v_own * c, i.vy_fps - v_own * s);
    let (px, py) = (i.x_ft - o.x_ft, i.y_ft - o.y_ft);
    let (r, v) = (px.hypot(py), vx.hypot(vy));
    // tcpa = -(p . v) / |v|^2; with |dp| <= position and |dv| <= velocity the numerator is at
    // least this and the denominator at most (v + velocity)^2.
    let approach = -(px * vx + py * vy) - r * velocity - position * v - position * velocity;
    let tcpa_min_s = if approach > 0.0 {
        approach / (v + velocity).powi(2)
    } else {
        0.0
    };
    let vertical_sd = |a: f64| BOUND_SIGMAS * a.max(0.0).sqrt();
    let dh = vertical_sd(own.h.p00) + vertical_sd(other.h.p00);
    let dvh = vertical_sd(own.h.p11) + vertical_sd(other.h.p11);
    let h = i.h_ft - o.h_ft;
    let closing_max = -h.signum() * (i.vh_fps - o.vh_fps) + dvh;
    casx_logics::BeliefBounds {
        r_min_ft: (r - position).max(0.0),
        tcpa_min_s,
        speed_sum_max_fps: v_own + v_int + velocity,
        vertical_separation_min_ft: (h.abs() - dh).max(0.0),
        vertical_closing_max_fps: closing_max,
    }
}

fn opposite(a: Sense, b: Sense) -> bool {
    use Sense::*;
    matches!(
        (a, b),
        (Up, Down)
            | (Down, Up)
            | (Left, Right)
            | (Right, Left)
            | (Accelerate, Decelerate)
            | (Decelerate, Accelerate)
    )
}

fn record_change(
    stats: &mut AlertStats,
    d: Dimension,
    infos: &[AdvisoryInfo],
    prev: usize,
    next: usize,
    t_s: f64,
) {
    let slot = d.slot();
    let b = &mut stats.by_dimension[slot];
    if stats.first_alert_s[slot].is_none() {
        // The first alert of the dimension is not a "change".
        stats.first_alert_s[slot] = Some(t_s);
        stats.first_sense[slot] = Some(infos[next].sense);
        b.first_alert_s = Some(t_s);
        return;
    }
    stats.changes += 1;
    b.changes += 1;
    b.first_change_s.get_or_insert(t_s);
    if prev == 0 {
        b.realerts += 1;
    }
    if prev == 0 || next == 0 {
        return;
    }
    let (p, n) = (&infos[prev], &infos[next]);
    if opposite(p.sense, n.sense) {
        stats.reversals += 1;
        b.reversals += 1;
    } else if p.sense == n.sense && n.strength > p.strength {
        stats.strengthenings += 1;
        b.strengthenings += 1;
    }
}

/// The acceleration bound (ft/s^2) of an aircraft over the next step: centripetal plus
/// along-path plus vertical; a chord over `tau` s is within `A tau^2 / 8` of the path.
fn acceleration_bound(state: &AircraftState, command: &FlightCommand) -> f64 {
    let v = state.ground_speed_fps + command.accel_fps2.abs();
    let vertical = if command.target_vertical_rate_fps != state.vertical_rate_fps
        && command.vertical_accel_fps2.is_finite()
    {
        command.vertical_accel_fps2.abs()
    } else {
        0.0
    };
    v * command.turn_rate_radps.abs() + command.accel_fps2.abs() + vertical
}

pub(crate) fn sample_of(t_s: f64, own: &AircraftState, intruder: &AircraftState) -> RelativeSample {
    RelativeSample {
        t_s,
        dx_ft: intruder.x_ft - own.x_ft,
        dy_ft: intruder.y_ft - own.y_ft,
        dh_ft: intruder.h_ft - own.h_ft,
        rel_heading_rad: wrap_pi(intruder.heading_rad - own.heading_rad),
        mean_altitude_ft: 0.5 * (own.h_ft + intruder.h_ft),
    }
}

/// Fly both aircraft for one second from `t_s`, sub-stepped for the separation monitor.
pub(crate) fn fly_second(
    t_s: f64,
    own: &mut AircraftState,
    intruder: &mut AircraftState,
    own_cmd: &FlightCommand,
    int_cmd: &FlightCommand,
    tolerance_ft: f64,
    monitor: &mut SeparationMonitor,
) -> u32 {
    let bound = (acceleration_bound(own, own_cmd) + acceleration_bound(intruder, int_cmd)) / 8.0;
    let n = ((bound / tolerance_ft).sqrt().ceil() as u32).clamp(1, 64);
    let dt = 1.0 / f64::from(n);
    for k in 1..=n {
        *own = integrate(own, own_cmd, dt);
        *intruder = integrate(intruder, int_cmd, dt);
        monitor.push(sample_of(t_s + f64::from(k) * dt, own, intruder));
    }
    n
}

/// Number of seconds flown: the shorter of the two tracks.
pub(crate) fn duration(encounter: &Encounter) -> usize {
    encounter
        .own
        .commands
        .len()
        .min(encounter.intruder.commands.len())
}

pub(crate) fn check_encounter(encounter: &Encounter) -> Result<(), SimError> {
    let bad = |reason: String| SimError::BadEncounter {
        id: encounter.id,
        reason,
    };
    for (name, track) in [("own", &encounter.own), ("intruder", &encounter.intruder)] {
        let s = &track.initial;
        let finite = [
            s.x_ft,
            s.y_ft,
            s.h_ft,
            s.ground_speed_fps,
            s.heading_rad,
            s.vertical_rate_fps,
        ];
        if finite.iter().any(|v| !v.is_finite()) {
            return Err(bad(format!("{name} initial state is not finite: {s:?}")));
        }
        if let Some(k) = track.commands.iter().position(|c| {
            !(c.accel_fps2.is_finite()
                && c.vertical_rate_fps.is_finite()
                && c.turn_rate_radps.is_finite())
        }) {
            return Err(bad(format!("{name} command {k} is not finite")));
        }
    }
    if !(encounter.weight.is_finite() && encounter.weight >= 0.0) {
        return Err(bad(format!(
            "weight {} is not a finite value >= 0",
            encounter.weight
        )));
    }
    Ok(())
}

/// Fly the nominal encounter (no CAS): its separation summary and the ownship's states at
/// `t = 0, 1, ..`.
pub(crate) fn fly_nominal_pair(
    encounter: &Encounter,
    perf: (&Performance, &Performance),
    tolerance_ft: f64,
) -> (SeparationSummary, Vec<AircraftState>) {
    let n = duration(encounter);
    let (mut own, mut intruder) = (encounter.own.initial, encounter.intruder.initial);
    let mut monitor = SeparationMonitor::new();
    monitor.push(sample_of(0.0, &own, &intruder));
    let mut own_states = Vec::with_capacity(n + 1);
    own_states.push(own);
    for k in 0..n {
        let oc = perf.0.nominal_command(&encounter.own.commands[k]);
        let ic = perf.1.nominal_command(&encounter.intruder.commands[k]);
        fly_second(
            k as f64,
            &mut own,
            &mut intruder,
            &oc,
            &ic,
            tolerance_ft,
            &mut monitor,
        );
        own_states.push(own);
    }
    (monitor.summary(), own_states)
}

/// P(NMAC) of a flight: the closed form (analytic altimetry) or the NMAC indicator.
pub(crate) fn p_nmac_of(
    s: &SeparationSummary,
    mode: AltimetryMode,
    own_equipped: bool,
    int_equipped: bool,
) -> f64 {
    match mode {
        // A TCA inside the 500 ft disc may sit exactly on its edge (entry or exit): it counts as
        // inside, or every vertical escape through the disc edge would score P(NMAC) = 0.
        AltimetryMode::Analytic if s.tca_inside_disc => altimetry::p_vertical_nmac(
            s.at_tca.dh_ft,
            s.at_tca.mean_altitude_ft,
            own_equipped,
            int_equipped,
        ),
        AltimetryMode::Analytic => {
            let tca = &s.at_tca;
            altimetry::p_nmac(
                tca.dx_ft.hypot(tca.dy_ft),
                tca.dh_ft,
                tca.mean_altitude_ft,
                own_equipped,
                int_equipped,
            )
        }
        AltimetryMode::Sampled | AltimetryMode::None => f64::from(u8::from(s.nmac)),
    }
}

/// The path deviation of `flown` from `nominal` at one instant: (cross-track, vertical,
/// along-track), in the nominal's heading frame (cross-track positive to the left).
pub(crate) fn deviation(flown: &AircraftState, nominal: &AircraftState) -> (f64, f64, f64) {
    let (dx, dy) = (flown.x_ft - nominal.x_ft, flown.y_ft - nominal.y_ft);
    let (s, c) = nominal.heading_rad.sin_cos();
    (-s * dx + c * dy, flown.h_ft - nominal.h_ft, c * dx + s * dy)
}

/// Fly one encounter with the given equipage under master seed `seed`; `index` is the
/// encounter's position in its set (written to the record). Every random stream derives from
/// `(seed, encounter.id, tag)`.
///
/// # Errors
/// [`SimError::BadEncounter`] when the encounter has non-finite values or a negative weight.
pub fn simulate_encounter<L: AdvisoryLogic>(
    encounter: &Encounter,
    index: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
) -> Result<EncounterRun, SimError> {
    simulate_encounter_traced(encounter, index, equipage, config, seed, None)
}

/// [`simulate_encounter`], also appending one [`TraceStep`] per second of the flight with CAS to
/// `trace` when it is given (nothing for an encounter where neither aircraft is equipped). The
/// run is the same bit for bit with or without a trace.
///
/// # Errors
/// As [`simulate_encounter`].
pub fn simulate_encounter_traced<L: AdvisoryLogic>(
    encounter: &Encounter,
    index: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
    trace: Option<&mut Vec<TraceStep>>,
) -> Result<EncounterRun, SimError> {
    // The run is the stepping simulator driven by the nominal disturbance: every random draw
    // from the encounter's own streams, the commands as the encounter gives them.
    let mut stepper = EncounterStepper::reset(encounter, index, equipage, config, seed)?;
    if !stepper.any_equipped() {
        // Neither aircraft is equipped: the flight is the nominal one, already flown.
        return Ok(stepper.nominal_run());
    }
    if trace.is_some() {
        stepper.record_trace();
    }
    while !stepper.is_done() {
        stepper.step(&Disturbance::Nominal)?;
    }
    let (run, steps) = stepper.finish_traced();
    if let Some(trace) = trace {
        trace.extend(steps);
    }
    Ok(run)
}
