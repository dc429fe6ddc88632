//! The paper's rotorcraft sets (FORMULATION 9.4): Hovering (a hovering rotorcraft ownship heading
//! north against fixed-wing intruders that loiter, transit, land or take off) and OpSuit
//! (rotorcraft ownship tracks from MIT LL's rotorcraft uncorrelated model against intruders from
//! the correlated model, HMD uniform on 0..10000 ft, VMD uniform on 0..2000 ft, weighted).

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, TAU};

use casx_dynamics::{AircraftKind, AircraftState, Command, Performance};
use rand::Rng;

use crate::bayes::{BayesNetModel, SampleStats};
use crate::encounter::{Encounter, EncounterTrack};
use crate::error::Result;
use crate::generate::{EncounterGenerator, SetDescription};
use crate::lead::{HOVERING_DEFAULT_TCA_S, OPSUIT_DEFAULT_TCA_S, check_tca_s};
use crate::llcem::{Extension, LlcemLead, LlcemModel, nominal_at};
use crate::pairing::relative_speed_heading_integral;
use crate::rng::{stream_rng, tags};
use crate::track::{fly_until, move_rigidly};
use crate::units::{FPS_PER_FPM, FPS_PER_KT, wrap_pi};

/// Seconds the rotorcraft sets' tracks go on after TCA.
pub const ROTORCRAFT_SET_POST_TCA_S: usize = 20;

/// Moves `intruder` rigidly so that at `tca` it has heading `own_heading + rel_heading` and sits
/// at `hmd` from the ownship's TCA position, perpendicular to the relative velocity (on the side
/// `side` = +1 left / -1 right of it), `dh` above the ownship. Returns the moved track.
pub(crate) fn place_intruder(
    own: &EncounterTrack,
    mut intruder: EncounterTrack,
    tca: usize,
    rel_heading: f64,
    hmd: f64,
    dh: f64,
    side: f64,
) -> EncounterTrack {
    let o = *fly_until(own, tca).last().expect("initial state");
    let i = *fly_until(&intruder, tca).last().expect("initial state");
    let heading = wrap_pi(o.heading_rad + rel_heading);
    let (vx, vy) = (
        i.ground_speed_fps * heading.cos() - o.ground_speed_fps * o.heading_rad.cos(),
        i.ground_speed_fps * heading.sin() - o.ground_speed_fps * o.heading_rad.sin(),
    );
    let norm = vx.hypot(vy);
    let (nx, ny) = if norm > 1e-9 {
        (-vy / norm, vx / norm)
    } else {
        (-o.heading_rad.sin(), o.heading_rad.cos())
    };
    let target = (
        o.x_ft + side * hmd * nx,
        o.y_ft + side * hmd * ny,
        o.h_ft + dh,
    );
    intruder.initial = move_rigidly(
        &intruder.initial,
        (i.x_ft, i.y_ft),
        heading - i.heading_rad,
        (target.0 - i.x_ft, target.1 - i.y_ft, target.2 - i.h_ft),
    );
    intruder
}

/// What a Hovering-set intruder does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntruderBehaviour {
    /// Circling at a constant turn rate (3 deg/s, left or right) at 70..110 kt for the last
    /// 60 s before CPA and after it, arriving straight.
    Loiter,
    /// Straight and level at 90..180 kt.
    Transit,
    /// Descending at 500..1000 ft/min at 60..90 kt.
    Land,
    /// Climbing at 500..1500 ft/min at 60..90 kt.
    TakeOff,
}

/// Seconds a loitering intruder has been circling at CPA (half a circle at 3 deg/s). Before
/// that it arrives in straight flight: an intruder that circled for the whole lead time would
/// pass the hovering ownship once a circle (every 120 s), so with a long lead the encounter
/// would hold several NMACs and begin with the intruder a circle's width away, inside every
/// logic's alerting region whatever the lead time.
pub const LOITER_S: usize = 60;

const BEHAVIOURS: [IntruderBehaviour; 4] = [
    IntruderBehaviour::Loiter,
    IntruderBehaviour::Transit,
    IntruderBehaviour::Land,
    IntruderBehaviour::TakeOff,
];

/// Generator of the Hovering set: the ownship hovers (speed 0) heading north at `own_altitude_ft`;
/// the intruder's behaviour is uniform over the four kinds, its heading at CPA relative to the
/// ownship uniform on 0..360 deg, hmd uniform on 0..`max_hmd_ft`, its altitude offset uniform on
/// +-`max_vmd_ft`. Weights 1.
///
/// The defaults (500 ft, 100 ft) make every encounter an NMAC without avoidance: the paper's set
/// "tests the ability to resolve NMACs", and its counts (16,414 speed-logic NMACs at risk ratio
/// 0.209, 13,488 horizontal at 0.172) both imply about 78,500 nominal NMACs. Wider ranges add
/// near misses whose induced NMACs, at every heading, hide the head-on/overtake pattern
/// (`docs/decisions/encounters.md`).
#[derive(Debug, Clone, PartialEq)]
pub struct HoveringGenerator {
    /// Ownship altitude (ft).
    pub own_altitude_ft: f64,
    /// Largest horizontal miss distance (ft).
    pub max_hmd_ft: f64,
    /// Largest |vertical offset| (ft).
    pub max_vmd_ft: f64,
    /// Time from the start to CPA (s); the tracks go on [`ROTORCRAFT_SET_POST_TCA_S`] after it.
    pub tca_s: usize,
}

impl Default for HoveringGenerator {
    fn default() -> Self {
        Self {
            own_altitude_ft: 1000.0,
            max_hmd_ft: 500.0,
            max_vmd_ft: 100.0,
            tca_s: HOVERING_DEFAULT_TCA_S,
        }
    }
}

impl HoveringGenerator {
    /// The default set with lead time `tca_s`.
    ///
    /// # Errors
    /// [`crate::EncounterError::InvalidParameter`] when `tca_s` is outside 1..=600 s.
    pub fn with_tca_s(tca_s: usize) -> Result<Self> {
        Ok(Self {
            tca_s: check_tca_s(tca_s as f64, 1, "the intruder must approach")?,
            ..Self::default()
        })
    }

    fn steps(&self) -> usize {
        self.tca_s + ROTORCRAFT_SET_POST_TCA_S
    }
}

/// Names of the Hovering set's per-encounter variables.
pub const HOVERING_VARIABLE_NAMES: [&str; 5] = [
    "behaviour",
    "intruder_speed_kt",
    "intruder_vertical_rate_fpm",
    "intruder_turn_rate_degps",
    "dh_ft",
];

impl EncounterGenerator for HoveringGenerator {
    fn describe(&self) -> SetDescription {
        SetDescription {
            model: "hovering".into(),
            parameters: BTreeMap::from([
                (
                    "own_altitude_ft".to_string(),
                    serde_json::json!(self.own_altitude_ft),
                ),
                ("max_hmd_ft".to_string(), serde_json::json!(self.max_hmd_ft)),
                ("max_vmd_ft".to_string(), serde_json::json!(self.max_vmd_ft)),
                ("tca_s".to_string(), serde_json::json!(self.tca_s)),
                ("steps".to_string(), serde_json::json!(self.steps())),
                (
                    "behaviours".to_string(),
                    serde_json::json!("1 loiter, 2 transit, 3 land, 4 take-off (uniform)"),
                ),
            ]),
            variable_names: HOVERING_VARIABLE_NAMES
                .iter()
                .map(|s| s.to_string())
                .collect(),
        }
    }

    fn generate(&self, master_seed: u64, index: u64, _stats: &mut SampleStats) -> Encounter {
        let mut rng = stream_rng(master_seed, index, tags::GEOMETRY);
        let behaviour_index = rng.random_range(0..BEHAVIOURS.len());
        let behaviour = BEHAVIOURS[behaviour_index];
        let mut uniform = |lo: f64, hi: f64| lo + (hi - lo) * rng.random::<f64>();
        let (speed_kt, vs_fpm, turn_degps): (f64, f64, f64) = match behaviour {
            IntruderBehaviour::Loiter => (uniform(70.0, 110.0), 0.0, 3.0),
            IntruderBehaviour::Transit => (uniform(90.0, 180.0), 0.0, 0.0),
            IntruderBehaviour::Land => (uniform(60.0, 90.0), -uniform(500.0, 1000.0), 0.0),
            IntruderBehaviour::TakeOff => (uniform(60.0, 90.0), uniform(500.0, 1500.0), 0.0),
        };
        let turn: f64 = if behaviour == IntruderBehaviour::Loiter && uniform(0.0, 1.0) < 0.5 {
            -turn_degps
        } else {
            turn_degps
        };
        let rel_heading = uniform(0.0, TAU);
        let hmd = uniform(0.0, self.max_hmd_ft);
        let dh = uniform(-self.max_vmd_ft, self.max_vmd_ft);
        let side = if uniform(0.0, 1.0) < 0.5 { 1.0 } else { -1.0 };
        let own = EncounterTrack {
            kind: AircraftKind::Rotorcraft,
            initial: AircraftState {
                h_ft: self.own_altitude_ft,
                heading_rad: FRAC_PI_2,
                ..Default::default()
            },
            commands: vec![Command::default(); self.steps()],
        };
        let vs = vs_fpm * FPS_PER_FPM;
        let raw = EncounterTrack {
            kind: AircraftKind::FixedWing,
            initial: AircraftState {
                ground_speed_fps: speed_kt * FPS_PER_KT,
                vertical_rate_fps: vs,
                ..Default::default()
            },
            commands: (0..self.steps())
                .map(|k| Command {
                    accel_fps2: 0.0,
                    vertical_rate_fps: vs,
                    // A loiterer circles from LOITER_S before CPA on; the others never turn.
                    turn_rate_radps: if k + LOITER_S >= self.tca_s {
                        turn.to_radians()
                    } else {
                        0.0
                    },
                })
                .collect(),
        };
        let intruder = place_intruder(&own, raw, self.tca_s, rel_heading, hmd, dh, side);
        let nominal = nominal_at(&own, &intruder, self.tca_s as f64);
        Encounter {
            id: index,
            weight: 1.0,
            own,
            intruder,
            nominal,
            variables: vec![(behaviour_index + 1) as f64, speed_kt, vs_fpm, turn, dh],
        }
    }
}

/// Tracks from an MIT LL uncorrelated model (`uncor_*.txt`: variables `L` (altitude, continuous
/// in the v1p2 rotorcraft models), `v`, `\dot v`, `\dot h`, `\dot \psi`), flown at 1 Hz.
#[derive(Debug, Clone)]
pub struct UncorrelatedTrackModel {
    model: BayesNetModel,
    kind: AircraftKind,
    vars: [usize; 5],
}

impl UncorrelatedTrackModel {
    /// Wraps a parsed uncorrelated model for aircraft of `kind`.
    pub fn new(model: BayesNetModel, kind: AircraftKind) -> Result<Self> {
        let purpose = "uncorrelated track construction";
        let vars = [
            model.require_variable("L", purpose)?,
            model.require_variable("v", purpose)?,
            model.require_variable("\\dot v", purpose)?,
            model.require_variable("\\dot h", purpose)?,
            model.require_variable("\\dot \\psi", purpose)?,
        ];
        Ok(Self { model, kind, vars })
    }

    /// A track of `steps` seconds starting at the origin heading east: altitude = the sampled
    /// `L` when it is continuous (else uniform in 500..5000 ft), speed = the sampled `v` then
    /// `+= v_dot` each second within the performance envelope, vertical and turn rates per second.
    /// A track that goes below 50 ft is rejected and redrawn (counted in `stats.rejections`).
    pub fn sample<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        steps: usize,
        stats: &mut SampleStats,
    ) -> EncounterTrack {
        let performance = Performance::for_kind(self.kind);
        loop {
            let s = self.model.sample_dbn(rng, steps, &[], stats);
            let [l, v, vdot, hdot, psidot] = self.vars;
            let altitude = if self.model.boundaries(l).is_some() {
                s.value(0, l)
            } else {
                500.0 + 4500.0 * rng.random::<f64>()
            };
            let mut speed = (s.value(0, v) * FPS_PER_KT)
                .clamp(performance.min_speed_fps, performance.max_speed_fps);
            let initial_speed = speed;
            let mut h = altitude;
            let mut commands = Vec::with_capacity(steps);
            let mut ok = true;
            for t in 0..steps {
                let next = (speed + s.value(t, vdot) * FPS_PER_KT)
                    .clamp(performance.min_speed_fps, performance.max_speed_fps);
                let vs = performance.clamp_vertical_rate(s.value(t, hdot) * FPS_PER_FPM);
                h += vs;
                ok &= h >= 50.0;
                commands.push(Command {
                    accel_fps2: next - speed,
                    vertical_rate_fps: vs,
                    turn_rate_radps: -s.value(t, psidot).to_radians(),
                });
                speed = next;
            }
            if !ok {
                stats.rejections += 1;
                continue;
            }
            let first_vs = commands.first().map_or(0.0, |c| c.vertical_rate_fps);
            return EncounterTrack {
                kind: self.kind,
                initial: AircraftState {
                    h_ft: altitude,
                    ground_speed_fps: initial_speed,
                    vertical_rate_fps: first_vs,
                    ..Default::default()
                },
                commands,
            };
        }
    }
}

/// Generator of the OpSuit set (the reading casx implements: FORMULATION 9.4's text, not the
/// paper's Table 1): rotorcraft ownship tracks from `uncor_1200only_rotorcraft_v1p2.txt` against
/// fixed-wing intruder tracks (aircraft 2 of an LLCEM sample, with its own altitude ignored);
/// at TCA (40 s) the intruder's relative heading is drawn uniformly and accepted with probability
/// |v_rel| / (v1 + v2) (flux-proportional, MIT LL's pairing step 2), HMD is uniform on 0..10000 ft
/// (either side), the intruder's altitude offset uniform on 0..2000 ft above or below. The weight
/// is the exact mean relative speed over headings (elliptic integral) / (v1 + v2), which makes
/// the weighted set proportional to the encounter rate of the speed pair.
#[derive(Debug, Clone)]
pub struct OpSuitGenerator {
    own_model: UncorrelatedTrackModel,
    intruder_model: LlcemModel,
    /// Largest HMD (ft).
    pub max_hmd_ft: f64,
    /// Largest VMD (ft).
    pub max_vmd_ft: f64,
    /// Time from the start to TCA, and how the LLCEM intruder flies before its model window.
    pub lead: LlcemLead,
}

/// Names of the OpSuit set's per-encounter variables.
pub const OPSUIT_VARIABLE_NAMES: [&str; 5] = [
    "own_speed_tca_fps",
    "intruder_speed_tca_fps",
    "hmd_ft",
    "dh_ft",
    "heading_tries",
];

impl OpSuitGenerator {
    /// OpSuit from the rotorcraft uncorrelated model and LLCEM.
    pub fn new(own_model: UncorrelatedTrackModel, intruder_model: LlcemModel) -> Self {
        Self {
            own_model,
            intruder_model,
            max_hmd_ft: 10_000.0,
            max_vmd_ft: 2_000.0,
            lead: LlcemLead::new(OPSUIT_DEFAULT_TCA_S, Extension::default())
                .expect("the default lead time is valid"),
        }
    }

    /// The same generator with another lead time.
    pub fn with_lead(self, lead: LlcemLead) -> Self {
        Self { lead, ..self }
    }

    fn tca_s(&self) -> usize {
        self.lead.tca_s()
    }

    fn steps(&self) -> usize {
        self.tca_s() + ROTORCRAFT_SET_POST_TCA_S
    }
}

impl EncounterGenerator for OpSuitGenerator {
    fn describe(&self) -> SetDescription {
        SetDescription {
            model: "opsuit".into(),
            parameters: BTreeMap::from([
                (
                    "own_model".to_string(),
                    serde_json::json!(
                        self.own_model
                            .model
                            .file()
                            .file_name()
                            .map(|f| f.to_string_lossy().into_owned())
                    ),
                ),
                (
                    "intruder_model".to_string(),
                    serde_json::json!("cor_v1.txt aircraft 2"),
                ),
                ("max_hmd_ft".to_string(), serde_json::json!(self.max_hmd_ft)),
                ("max_vmd_ft".to_string(), serde_json::json!(self.max_vmd_ft)),
                ("tca_s".to_string(), serde_json::json!(self.tca_s())),
                ("steps".to_string(), serde_json::json!(self.steps())),
                (
                    "extension".to_string(),
                    serde_json::json!(self.lead.extension().name()),
                ),
                (
                    "weight".to_string(),
                    serde_json::json!("mean |v_rel| over headings / (v1 + v2)"),
                ),
            ]),
            variable_names: OPSUIT_VARIABLE_NAMES
                .iter()
                .map(|s| s.to_string())
                .collect(),
        }
    }

    fn generate(&self, master_seed: u64, index: u64, stats: &mut SampleStats) -> Encounter {
        let mut own_rng = stream_rng(master_seed, index, tags::OWN_TRACK);
        let own = self.own_model.sample(&mut own_rng, self.steps(), stats);
        let mut intruder_rng = stream_rng(master_seed, index, tags::INTRUDER_TRACK);
        let mut extension_rng = stream_rng(master_seed, index, tags::EXTENSION);
        let (draw, _, _) = self.intruder_model.sample_with_lead(
            &mut intruder_rng,
            &mut extension_rng,
            &[],
            &self.lead,
            stats,
        );
        let (_, mut intruder, _) = crate::llcem::construct(&draw, self.tca_s(), stats);
        // Extend the LLCEM track (10 s past its TCA) to the set's length with its last command.
        let last = *intruder
            .commands
            .last()
            .expect("LLCEM tracks have commands");
        intruder.commands.resize(self.steps(), last);
        let mut rng = stream_rng(master_seed, index, tags::GEOMETRY);
        let o = *fly_until(&own, self.tca_s()).last().expect("initial state");
        let i = *fly_until(&intruder, self.tca_s())
            .last()
            .expect("initial state");
        let (v1, v2) = (o.ground_speed_fps, i.ground_speed_fps);
        let mut tries = 0u32;
        let rel_heading = loop {
            tries += 1;
            let psi = rng.random::<f64>() * TAU;
            let v_rel = (v1 * v1 + v2 * v2 - 2.0 * v1 * v2 * psi.cos())
                .max(0.0)
                .sqrt();
            if v1 + v2 <= 0.0 || rng.random::<f64>() * (v1 + v2) <= v_rel {
                break psi;
            }
            stats.rejections += 1;
        };
        let hmd = rng.random::<f64>() * self.max_hmd_ft;
        let side = if rng.random::<f64>() < 0.5 { 1.0 } else { -1.0 };
        let dh = rng.random::<f64>()
            * self.max_vmd_ft
            * if rng.random::<f64>() < 0.5 { 1.0 } else { -1.0 };
        let intruder = place_intruder(&own, intruder, self.tca_s(), rel_heading, hmd, dh, side);
        let nominal = nominal_at(&own, &intruder, self.tca_s() as f64);
        let weight = if v1 + v2 > 0.0 {
            relative_speed_heading_integral(v1, v2, 0.0) / (TAU * (v1 + v2))
        } else {
            0.0
        };
        Encounter {
            id: index,
            weight,
            own,
            intruder,
            nominal,
            variables: vec![v1, v2, hmd, dh, tries as f64],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn hovering_geometry_at_cpa() {
        let g = HoveringGenerator::default();
        let mut seen = [false; 4];
        for i in 0..200 {
            let e = g.generate(9, i, &mut SampleStats::default());
            seen[e.variables[0] as usize - 1] = true;
            let own = e.own.states();
            // The ownship hovers heading north the whole time.
            assert!(own.iter().all(|s| s.ground_speed_fps == 0.0 && (s.heading_rad - FRAC_PI_2).abs() < 1e-12));
            assert!(
                e.nominal.hmd_ft <= g.max_hmd_ft + 1e-6 && e.nominal.vmd_ft <= g.max_vmd_ft + 1e-6
            );
            assert!((e.nominal.vmd_ft - e.variables[4].abs()).abs() < 1e-6);
            // A loiterer arrives straight and circles for the last LOITER_S before CPA.
            if e.variables[0] == 1.0 {
                let turning = |c: &Command| c.turn_rate_radps != 0.0;
                let first = e.intruder.commands.iter().position(turning).unwrap();
                assert_eq!(first, g.tca_s - LOITER_S, "{i}");
                assert!(e.intruder.commands[first..].iter().all(turning));
            }
            // A straight intruder's closest approach to the hovering ownship is at TCA.
            if e.variables[3] == 0.0 {
                let s = e.intruder.states();
                let d = |k: usize| (s[k].x_ft - own[k].x_ft).hypot(s[k].y_ft - own[k].y_ft);
                let k = g.tca_s;
                assert!(d(k - 1) >= d(k) - 1e-6 && d(k + 1) >= d(k) - 1e-6, "{i}");
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn rel_heading_of_hovering_is_uniform() {
        // 8 bins of 45 deg, 4000 samples: expected 500 per bin, sd 21; allow 5 sd.
        let g = HoveringGenerator::default();
        let mut bins = [0u32; 8];
        for i in 0..4000 {
            let e = g.generate(1, i, &mut SampleStats::default());
            let deg = e.nominal.rel_heading_rad.to_degrees().rem_euclid(360.0);
            bins[(deg / 45.0) as usize % 8] += 1;
        }
        assert!(
            bins.iter().all(|&b| (b as f64 - 500.0).abs() < 110.0),
            "{bins:?}"
        );
    }

    #[test]
    fn flux_weight_known_values() {
        // Equal speeds: integral 8 v, so weight = 8 v / (2 pi 2 v) = 2 / pi; one speed zero:
        // |v_rel| = v always, weight 1.
        let w = |v1: f64, v2: f64| relative_speed_heading_integral(v1, v2, 0.0) / (TAU * (v1 + v2));
        assert!((w(100.0, 100.0) - 2.0 / PI).abs() < 1e-12);
        assert!((w(0.0, 150.0) - 1.0).abs() < 1e-12);
    }
}
