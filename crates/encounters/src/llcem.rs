//! LLCEM: encounters from MIT LL's correlated encounter model `cor_v1.txt` (FORMULATION 9.2), and
//! `llcem-close`, the same model with the miss distances drawn from a proposal concentrated on
//! close encounters and importance weights p/q.

use std::collections::BTreeMap;

use casx_dynamics::{AircraftKind, AircraftState, Command, Performance};
use rand::Rng;

use crate::bayes::{BayesNetModel, BinProposal, SampleStats};
use crate::encounter::{Encounter, EncounterTrack, NominalGeometry};
use crate::error::Result;
use crate::generate::{EncounterGenerator, SetDescription};
use crate::rng::{stream_rng, tags};
use crate::track::{fly_until, move_rigidly};
use crate::units::{FPS_PER_FPM, FPS_PER_KT, FT_PER_NM, wrap_pi};

/// One-second samples per LLCEM encounter (trajectory points `t = 0..=50`).
pub const LLCEM_STEPS: usize = 50;
/// Time of closest approach of every LLCEM encounter (s).
pub const LLCEM_TCA_S: usize = 40;
/// Altitude-layer edges (ft) of LLCEM's `L` variable.
pub const LAYER_EDGES_FT: [f64; 6] = [1000.0, 3000.0, 10000.0, 18000.0, 29000.0, 50000.0];
/// SISLES caps |h_dot| at |v| sin 45 deg.
const MAX_FLIGHT_PATH_ANGLE_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// How an LLCEM aircraft flies before the model's own 50 s window (the lead-time extension of
/// a set whose `tca_s` is over 40 s). Either way its airspeed is held at the model's initial
/// airspeed (LLCEM's `v_dot` is a constant of the encounter: run backwards it would leave the
/// model's speed range), and the model's 50 s are flown exactly as the model draws them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Extension {
    /// Straight at the model's initial vertical rate: no turn, no speed change (the initial
    /// state held).
    #[default]
    Straight,
    /// The model's transition network run from its first second for the extension's length (own
    /// random stream), and flown time-reversed: the extension's last second is the chain's
    /// first. Vertical and turn rates change as the model's dynamics change them; the reversal
    /// assumes the chain is time-reversible, which a stationary chain of this kind nearly is.
    Dbn,
}

impl Extension {
    /// The parameter value (`straight`, `dbn`).
    pub fn name(self) -> &'static str {
        match self {
            Extension::Straight => "straight",
            Extension::Dbn => "dbn",
        }
    }

    /// Parses the parameter value.
    ///
    /// # Errors
    /// [`crate::EncounterError::InvalidParameter`] naming `extension`.
    pub fn parse(text: &str) -> Result<Self> {
        match text.trim() {
            "straight" => Ok(Extension::Straight),
            "dbn" => Ok(Extension::Dbn),
            other => Err(crate::EncounterError::InvalidParameter {
                name: "extension".into(),
                value: other.to_string(),
                expected: "`straight` (the initial state held) or `dbn` (the model's transition network, time-reversed)".into(),
            }),
        }
    }
}

/// The lead time of an LLCEM-based set: TCA `tca_s` after the start, of which the last 40 s (and
/// the 10 s after TCA) are the model's own window and the rest an [`Extension`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LlcemLead {
    tca_s: usize,
    extension: Extension,
}

impl LlcemLead {
    /// The model's own window, no extension (TCA at 40 s).
    pub const MODEL_WINDOW: LlcemLead = LlcemLead {
        tca_s: LLCEM_TCA_S,
        extension: Extension::Straight,
    };

    /// A lead time of `tca_s` seconds (at least the model's 40 s, at most
    /// [`crate::lead::MAX_TCA_S`]).
    ///
    /// # Errors
    /// [`crate::EncounterError::InvalidParameter`] naming `tca_s` and the allowed range.
    pub fn new(tca_s: usize, extension: Extension) -> Result<Self> {
        let tca_s = crate::lead::check_tca_s(
            tca_s as f64,
            LLCEM_TCA_S,
            "the model's own window puts TCA 40 s after its start",
        )?;
        Ok(Self { tca_s, extension })
    }

    /// Time from the start to TCA (s).
    pub fn tca_s(&self) -> usize {
        self.tca_s
    }

    /// How the extension is flown.
    pub fn extension(&self) -> Extension {
        self.extension
    }

    /// Seconds flown before the model's window.
    pub fn extension_s(&self) -> usize {
        self.tca_s - LLCEM_TCA_S
    }
}

impl Default for LlcemLead {
    fn default() -> Self {
        Self {
            tca_s: crate::lead::LLCEM_DEFAULT_TCA_S,
            extension: Extension::default(),
        }
    }
}

/// Names of the per-encounter variables LLCEM sets carry (the model's 16 initial variables at
/// `t = 0` in the model's units, then the TCA altitude of the lower aircraft).
pub const LLCEM_VARIABLE_NAMES: [&str; 17] = [
    "A",
    "L",
    "chi",
    "beta_deg",
    "C1",
    "C2",
    "v1_kt",
    "v2_kt",
    "v1dot_ktps",
    "v2dot_ktps",
    "h1dot_fpm",
    "h2dot_fpm",
    "psi1dot_degps",
    "psi2dot_degps",
    "hmd_nm",
    "vmd_ft",
    "h2_tca_ft",
];

/// The model file labels of LLCEM's 16 initial variables, in [`LLCEM_VARIABLE_NAMES`] order.
const LLCEM_LABELS: [&str; 16] = [
    "A",
    "L",
    "\\chi",
    "\\beta",
    "C_1",
    "C_2",
    "v_1",
    "v_2",
    "\\dot v_1",
    "\\dot v_2",
    "\\dot h_1",
    "\\dot h_2",
    "\\dot \\psi_1",
    "\\dot \\psi_2",
    "hmd",
    "vmd",
];

/// The commanded rates of one aircraft during one second, in the model's units and sign
/// convention (turn rate clockwise-positive, as headings in the model are).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ModelRates {
    /// Airspeed rate (kt/s).
    pub vdot_ktps: f64,
    /// Vertical rate (ft/min).
    pub hdot_fpm: f64,
    /// Turn rate (deg/s, clockwise positive).
    pub psidot_degps: f64,
}

/// The physical parameters of one LLCEM encounter: what the construction needs.
#[derive(Debug, Clone, PartialEq)]
pub struct LlcemDraw {
    /// 1 = the intruder passes ahead of aircraft 1 at TCA, 2 = behind.
    pub chi: u8,
    /// Intruder heading at TCA relative to aircraft 1 (deg, clockwise, the model's convention).
    pub beta_deg: f64,
    /// Airspeeds at the start of the track (kt): the model's initial airspeeds (the extension
    /// before the model's window holds them).
    pub airspeed_kt: [f64; 2],
    /// Horizontal miss distance at TCA (ft).
    pub hmd_ft: f64,
    /// Vertical miss distance at TCA (ft); aircraft 2 is below aircraft 1.
    pub vmd_ft: f64,
    /// Altitude of aircraft 2 (the lower one) at TCA (ft).
    pub lower_altitude_ft: f64,
    /// Per-second commanded rates of each aircraft from the start of the track: the extension's
    /// seconds (if any), then the model's `LLCEM_STEPS` (its `t = 0..50`).
    pub rates: [Vec<ModelRates>; 2],
}

/// Builds one aircraft's track from the origin (heading 0, altitude 0): airspeed += v_dot each
/// second, |h_dot| capped at |v| sin 45 deg, horizontal speed sqrt(v^2 - h_dot^2) within the
/// performance envelope (a clamp is counted in [`SampleStats::speed_clamps`]; the command's
/// along-path acceleration is the speed's change over the second), turn rate mirrored into the
/// counter-clockwise frame. Also returns the airspeeds (ft/s) at `t = 0..=steps`.
fn raw_track(
    kind: AircraftKind,
    airspeed0_fps: f64,
    rates: &[ModelRates],
    stats: &mut SampleStats,
) -> (EncounterTrack, Vec<f64>) {
    let steps = rates.len();
    let mut airspeed = Vec::with_capacity(steps + 1);
    airspeed.push(airspeed0_fps);
    for r in rates {
        let last = airspeed.last().copied().unwrap_or(airspeed0_fps);
        airspeed.push((last + r.vdot_ktps * FPS_PER_KT).max(0.0));
    }
    let vertical = |k: usize| {
        let r = rates[k.min(steps - 1)];
        let cap = airspeed[k].abs() * MAX_FLIGHT_PATH_ANGLE_RAD.sin();
        (r.hdot_fpm * FPS_PER_FPM).clamp(-cap, cap)
    };
    // The ground speed stays in the performance model's envelope, so that the dynamics
    // integrator (which never accelerates out of it) flies exactly these speeds.
    let performance = Performance::for_kind(kind);
    let mut clamped = false;
    let ground: Vec<f64> = (0..=steps)
        .map(|k| {
            let h = vertical(k);
            let g = (airspeed[k] * airspeed[k] - h * h).max(0.0).sqrt();
            let bounded = g.clamp(performance.min_speed_fps, performance.max_speed_fps);
            clamped |= bounded != g;
            bounded
        })
        .collect();
    if clamped {
        stats.speed_clamps += 1;
    }
    let commands = (0..steps)
        .map(|k| Command {
            accel_fps2: ground[k + 1] - ground[k],
            vertical_rate_fps: vertical(k),
            turn_rate_radps: -rates[k].psidot_degps.to_radians(),
        })
        .collect();
    let initial = AircraftState {
        ground_speed_fps: ground[0],
        vertical_rate_fps: vertical(0),
        ..Default::default()
    };
    (
        EncounterTrack {
            kind,
            initial,
            commands,
        },
        airspeed,
    )
}

/// Builds the encounter's two tracks (fixed-wing) and its nominal geometry from an LLCEM draw
/// (the SISLES construction, in this crate's counter-clockwise frame): fly both aircraft from the
/// origin, take their states at TCA (40 s), move aircraft 1 to the origin heading 0 (east) at
/// TCA, turn aircraft 2 so its TCA heading is `-beta` and place it at `hmd` perpendicular to the
/// relative velocity of the airspeeds (as SISLES and LL do; it matches LL's 50 validation
/// encounters where the horizontal speeds do not), ahead of aircraft 1 when `chi = 1`, and `vmd`
/// below aircraft 1.
pub fn construct(
    draw: &LlcemDraw,
    tca_s: usize,
    stats: &mut SampleStats,
) -> (EncounterTrack, EncounterTrack, NominalGeometry) {
    let (mut own, airspeed1) = raw_track(
        AircraftKind::FixedWing,
        draw.airspeed_kt[0] * FPS_PER_KT,
        &draw.rates[0],
        stats,
    );
    let (mut intruder, airspeed2) = raw_track(
        AircraftKind::FixedWing,
        draw.airspeed_kt[1] * FPS_PER_KT,
        &draw.rates[1],
        stats,
    );
    let tca = tca_s.min(own.commands.len());
    let s1 = *fly_until(&own, tca)
        .last()
        .expect("at least the initial state");
    let s2 = *fly_until(&intruder, tca)
        .last()
        .expect("at least the initial state");
    let beta = wrap_pi(-draw.beta_deg.to_radians());
    // Horizontal relative velocity at TCA in the frame where aircraft 1 heads along +x.
    let (v1, v2) = (airspeed1[tca], airspeed2[tca]);
    let (vr_x, vr_y) = (v2 * beta.cos() - v1, v2 * beta.sin());
    let norm = vr_x.hypot(vr_y);
    let (mut ox, mut oy) = if norm > 0.0 {
        (-vr_y / norm * draw.hmd_ft, vr_x / norm * draw.hmd_ft)
    } else {
        (0.0, draw.hmd_ft)
    };
    let ahead = draw.chi == 1;
    if (ahead && ox < 0.0) || (!ahead && ox >= 0.0) {
        ox = -ox;
        oy = -oy;
    }
    let h1_tca = draw.lower_altitude_ft + draw.vmd_ft;
    let own_motion = (
        (s1.x_ft, s1.y_ft),
        -s1.heading_rad,
        (-s1.x_ft, -s1.y_ft, h1_tca - s1.h_ft),
    );
    let intruder_motion = (
        (s2.x_ft, s2.y_ft),
        beta - s2.heading_rad,
        (ox - s2.x_ft, oy - s2.y_ft, draw.lower_altitude_ft - s2.h_ft),
    );
    own.initial = move_rigidly(&own.initial, own_motion.0, own_motion.1, own_motion.2);
    intruder.initial = move_rigidly(
        &intruder.initial,
        intruder_motion.0,
        intruder_motion.1,
        intruder_motion.2,
    );
    // The moved tracks fly the moved TCA states (rigid-motion invariance, tested in `track`), so
    // the nominal geometry comes from those without flying the tracks again.
    let a = move_rigidly(&s1, own_motion.0, own_motion.1, own_motion.2);
    let b = move_rigidly(&s2, intruder_motion.0, intruder_motion.1, intruder_motion.2);
    let nominal = NominalGeometry {
        hmd_ft: (b.x_ft - a.x_ft).hypot(b.y_ft - a.y_ft),
        vmd_ft: (b.h_ft - a.h_ft).abs(),
        tca_s: tca as f64,
        rel_heading_rad: wrap_pi(b.heading_rad - a.heading_rad),
    };
    (own, intruder, nominal)
}

/// The geometry of two tracks at integer time `tca_s` (flown with [`crate::track::fly`]).
pub fn nominal_at(own: &EncounterTrack, intruder: &EncounterTrack, tca_s: f64) -> NominalGeometry {
    let k = tca_s.round().max(0.0) as usize;
    let a = *fly_until(own, k)
        .last()
        .expect("at least the initial state");
    let b = *fly_until(intruder, k)
        .last()
        .expect("at least the initial state");
    NominalGeometry {
        hmd_ft: (b.x_ft - a.x_ft).hypot(b.y_ft - a.y_ft),
        vmd_ft: (b.h_ft - a.h_ft).abs(),
        tca_s,
        rel_heading_rad: wrap_pi(b.heading_rad - a.heading_rad),
    }
}

/// Indices of LLCEM's variables in the model file.
#[derive(Debug, Clone, Copy)]
struct Vars {
    /// In [`LLCEM_LABELS`] order.
    index: [usize; 16],
}

const L: usize = 1;
const CHI: usize = 2;
const BETA: usize = 3;
const V1: usize = 6;
const V1D: usize = 8;
const H1D: usize = 10;
const PSI1D: usize = 12;
const HMD: usize = 14;
const VMD: usize = 15;

/// The correlated model `cor_v1.txt` with LLCEM's variables located.
#[derive(Debug, Clone)]
pub struct LlcemModel {
    model: BayesNetModel,
    vars: Vars,
}

impl LlcemModel {
    /// Wraps a parsed `cor_v1.txt` (checks that LLCEM's 16 variables are there).
    pub fn new(model: BayesNetModel) -> Result<Self> {
        let mut index = [0usize; 16];
        for (slot, label) in index.iter_mut().zip(LLCEM_LABELS) {
            *slot = model.require_variable(label, "LLCEM encounter construction")?;
        }
        Ok(Self {
            model,
            vars: Vars { index },
        })
    }

    /// The underlying Bayesian-network model.
    pub fn model(&self) -> &BayesNetModel {
        &self.model
    }

    /// Model index of the LLCEM variable at position `slot` of [`LLCEM_VARIABLE_NAMES`].
    pub fn variable(&self, slot: usize) -> usize {
        self.vars.index[slot]
    }

    /// Model index of `hmd`.
    pub fn hmd_variable(&self) -> usize {
        self.vars.index[HMD]
    }

    /// Model index of `vmd`.
    pub fn vmd_variable(&self) -> usize {
        self.vars.index[VMD]
    }

    /// Model index of `L`.
    pub fn layer_variable(&self) -> usize {
        self.vars.index[L]
    }

    /// Samples the network (50 one-second samples) and the lower aircraft's TCA altitude
    /// (uniform in the layer, as LL does); returns the draw, the 17 set variables and the
    /// importance weight.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        proposals: &[Option<BinProposal>],
        stats: &mut SampleStats,
    ) -> (LlcemDraw, Vec<f64>, f64) {
        let (draw, variables, weight, _) = self.sample_window(rng, proposals, stats);
        (draw, variables, weight)
    }

    /// [`Self::sample`] with the lead time's extension before the model's window. The model's
    /// draws come from `rng` exactly as in [`Self::sample`]; a [`Extension::Dbn`] extension draws
    /// from `extension_rng` only, so the model's 50 s do not depend on the lead time.
    pub fn sample_with_lead<R: Rng + ?Sized, E: Rng + ?Sized>(
        &self,
        rng: &mut R,
        extension_rng: &mut E,
        proposals: &[Option<BinProposal>],
        lead: &LlcemLead,
        stats: &mut SampleStats,
    ) -> (LlcemDraw, Vec<f64>, f64) {
        let (mut draw, variables, weight, sample) = self.sample_window(rng, proposals, stats);
        let extension_s = lead.extension_s();
        if extension_s == 0 {
            return (draw, variables, weight);
        }
        let extension: [Vec<ModelRates>; 2] = match lead.extension() {
            Extension::Straight => [0, 1].map(|ac| {
                let first = draw.rates[ac][0];
                vec![
                    ModelRates {
                        vdot_ktps: 0.0,
                        hdot_fpm: first.hdot_fpm,
                        psidot_degps: 0.0,
                    };
                    extension_s
                ]
            }),
            Extension::Dbn => {
                let n = sample.variables;
                let chain = self.model.continue_dbn(
                    extension_rng,
                    &sample.initial_bins,
                    &sample.values[..n],
                    extension_s,
                    stats,
                );
                // Track second j of the extension is the model's second j - extension_s, the
                // chain's step extension_s - j (1-based): the chain flown time-reversed.
                [0, 1].map(|ac| {
                    (0..extension_s)
                        .map(|j| {
                            let step = extension_s - j - 1;
                            let v = |slot: usize| chain[step * n + self.vars.index[slot + ac]];
                            ModelRates {
                                vdot_ktps: 0.0,
                                hdot_fpm: v(H1D),
                                psidot_degps: v(PSI1D),
                            }
                        })
                        .collect()
                })
            }
        };
        for (rates, mut before) in draw.rates.iter_mut().zip(extension) {
            before.extend_from_slice(rates);
            *rates = before;
        }
        (draw, variables, weight)
    }

    /// The model's own window: the draw, the set variables, the weight and the network sample.
    fn sample_window<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        proposals: &[Option<BinProposal>],
        stats: &mut SampleStats,
    ) -> (LlcemDraw, Vec<f64>, f64, crate::bayes::DbnSample) {
        let sample = self.model.sample_dbn(rng, LLCEM_STEPS, proposals, stats);
        let v = |slot: usize, t: usize| sample.value(t, self.vars.index[slot]);
        let layer = (v(L, 0).round() as usize).clamp(1, LAYER_EDGES_FT.len() - 1);
        let (lo, hi) = (LAYER_EDGES_FT[layer - 1], LAYER_EDGES_FT[layer]);
        let lower_altitude_ft = lo + (hi - lo) * rng.random::<f64>();
        let rates = |ac: usize| -> Vec<ModelRates> {
            (0..LLCEM_STEPS)
                .map(|t| ModelRates {
                    vdot_ktps: v(V1D + ac, t),
                    hdot_fpm: v(H1D + ac, t),
                    psidot_degps: v(PSI1D + ac, t),
                })
                .collect()
        };
        let draw = LlcemDraw {
            chi: v(CHI, 0).round() as u8,
            beta_deg: v(BETA, 0),
            airspeed_kt: [v(V1, 0), v(V1 + 1, 0)],
            hmd_ft: v(HMD, 0) * FT_PER_NM,
            vmd_ft: v(VMD, 0),
            lower_altitude_ft,
            rates: [rates(0), rates(1)],
        };
        let mut variables: Vec<f64> = (0..16).map(|slot| v(slot, 0)).collect();
        variables.push(lower_altitude_ft);
        let weight = sample.weight;
        (draw, variables, weight, sample)
    }
}

/// The proposal of `llcem-close`: a defensive mixture on the `hmd` and `vmd` bins (see
/// `docs/decisions/encounters.md`).
#[derive(Debug, Clone, PartialEq)]
pub struct CloseProposal {
    /// Proposal for the `hmd` bins (0-500 ft, 500 ft-0.5 NM, 0.5-1 NM, 1-3 NM).
    pub hmd: BinProposal,
    /// Proposal for the `vmd` bins (0-100, ..., 800-900, 900-6000 ft).
    pub vmd: BinProposal,
}

impl Default for CloseProposal {
    /// Half the draws from the model, half from 60% hmd < 500 ft / 40% 500 ft-0.5 NM and
    /// 40/30/20/10% vmd in 0-100/100-200/200-300/300-400 ft: importance weights at most 4, and
    /// about 7.6% of the samples (vs 0.24%) are NMACs at TCA.
    fn default() -> Self {
        Self {
            hmd: BinProposal {
                mix: 0.5,
                bin_probabilities: vec![0.6, 0.4, 0.0, 0.0],
            },
            vmd: BinProposal {
                mix: 0.5,
                bin_probabilities: vec![0.4, 0.3, 0.2, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            },
        }
    }
}

/// Generator of LLCEM sets (`llcem`, direct sampling, weight 1) and `llcem-close` sets
/// (importance-sampled miss distances).
#[derive(Debug, Clone)]
pub struct LlcemGenerator {
    model: LlcemModel,
    proposal: Option<CloseProposal>,
    proposals: Vec<Option<BinProposal>>,
    lead: LlcemLead,
}

impl LlcemGenerator {
    /// Direct LLCEM sampling.
    pub fn new(model: LlcemModel) -> Self {
        Self {
            model,
            proposal: None,
            proposals: Vec::new(),
            lead: LlcemLead::default(),
        }
    }

    /// The same generator with another lead time (the default is [`LlcemLead::default`]).
    pub fn with_lead(self, lead: LlcemLead) -> Self {
        Self { lead, ..self }
    }

    /// The lead time.
    pub fn lead(&self) -> LlcemLead {
        self.lead
    }

    /// `llcem-close`: LLCEM with the given proposal on `hmd` and `vmd`.
    pub fn close(model: LlcemModel, proposal: CloseProposal) -> Result<Self> {
        let n = model.model.variable_count();
        for (name, p, var) in [
            ("hmd", &proposal.hmd, model.hmd_variable()),
            ("vmd", &proposal.vmd, model.vmd_variable()),
        ] {
            let sum: f64 = p.bin_probabilities.iter().sum();
            if p.bin_probabilities.len() != model.model.bin_count(var)
                || (sum - 1.0).abs() > 1e-9
                || p.bin_probabilities.iter().any(|&x| x < 0.0)
                || !(0.0..1.0).contains(&p.mix)
            {
                return Err(crate::EncounterError::InvalidParameter {
                    name: format!("{name} proposal"),
                    value: format!("{p:?}"),
                    expected: format!(
                        "mix in [0, 1) and {} bin probabilities summing to 1",
                        model.model.bin_count(var)
                    ),
                });
            }
        }
        let mut proposals = vec![None; n];
        proposals[model.hmd_variable()] = Some(proposal.hmd.clone());
        proposals[model.vmd_variable()] = Some(proposal.vmd.clone());
        Ok(Self {
            model,
            proposal: Some(proposal),
            proposals,
            lead: LlcemLead::default(),
        })
    }

    /// The wrapped model.
    pub fn model(&self) -> &LlcemModel {
        &self.model
    }
}

impl EncounterGenerator for LlcemGenerator {
    fn describe(&self) -> SetDescription {
        let mut parameters = BTreeMap::new();
        parameters.insert(
            "model_file".to_string(),
            serde_json::json!(
                self.model
                    .model
                    .file()
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
            ),
        );
        parameters.insert("tca_s".into(), serde_json::json!(self.lead.tca_s()));
        parameters.insert(
            "steps".into(),
            serde_json::json!(self.lead.extension_s() + LLCEM_STEPS),
        );
        parameters.insert(
            "model_window_start_s".into(),
            serde_json::json!(self.lead.extension_s()),
        );
        parameters.insert(
            "extension".into(),
            serde_json::json!(self.lead.extension().name()),
        );
        parameters.insert(
            "all_zero_columns".into(),
            serde_json::json!("uniform over the bins"),
        );
        if let Some(p) = &self.proposal {
            parameters.insert("hmd_proposal_mix".into(), serde_json::json!(p.hmd.mix));
            parameters.insert(
                "hmd_proposal_bins".into(),
                serde_json::json!(p.hmd.bin_probabilities),
            );
            parameters.insert("vmd_proposal_mix".into(), serde_json::json!(p.vmd.mix));
            parameters.insert(
                "vmd_proposal_bins".into(),
                serde_json::json!(p.vmd.bin_probabilities),
            );
        }
        SetDescription {
            model: if self.proposal.is_some() {
                "llcem-close"
            } else {
                "llcem"
            }
            .to_string(),
            parameters,
            variable_names: LLCEM_VARIABLE_NAMES.iter().map(|s| s.to_string()).collect(),
        }
    }

    fn generate(&self, master_seed: u64, index: u64, stats: &mut SampleStats) -> Encounter {
        let mut rng = stream_rng(master_seed, index, tags::MODEL);
        let mut extension_rng = stream_rng(master_seed, index, tags::EXTENSION);
        let (draw, variables, weight) = self.model.sample_with_lead(
            &mut rng,
            &mut extension_rng,
            &self.proposals,
            &self.lead,
            stats,
        );
        let (own, intruder, nominal) = construct(&draw, self.lead.tca_s(), stats);
        Encounter {
            id: index,
            weight,
            own,
            intruder,
            nominal,
            variables,
        }
    }
}
