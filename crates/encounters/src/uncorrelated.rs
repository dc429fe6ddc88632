//! `uncor`: encounters that pair two independent tracks from MIT LL uncorrelated models with MIT
//! LL's importance-sampling pairing (FORMULATION 9.3, `em-pairing-uncor-importancesampling`).
//!
//! Per encounter, until a pair is kept: draw an ownship and an intruder track (the altitude
//! uniform in the track's altitude layer); keep the pair by its relative altitude at TCA
//! ([`VmdRejection`]); draw the intruder's relative heading at TCA in proportion to the relative
//! speed ([`sample_flux_heading`]); draw the signed HMD from the proposal ([`HmdProposal`]); move
//! the intruder rigidly to that geometry; reject the pair if it starts too close. The weight is
//! `(integral of |v_rel| over headings) * (target / q)(HMD) * w_vmd` with the exact elliptic
//! integral ([`relative_speed_heading_integral`]). Weights are relative (metrics divide by their
//! sum); choices are in `docs/decisions/encounters.md`.

use std::collections::BTreeMap;

use casx_dynamics::AircraftKind;
use rand::Rng;

use crate::bayes::{BayesNetModel, SampleStats};
use crate::encounter::{Encounter, EncounterTrack};
use crate::error::{EncounterError, Result};
use crate::generate::{EncounterGenerator, SetDescription};
use crate::llcem::nominal_at;
use crate::models::{ModelLocator, ModelSource};
use crate::pairing::{
    HmdProposal, LL_HMD_EDGES_FT, LL_HMD_PROPORTIONS, LL_VMD_EDGES_FT, LL_VMD_MASSES, VmdRejection,
    relative_speed_heading_integral, sample_flux_heading,
};
use crate::rng::{stream_rng, tags};
use crate::sets::{UncorrelatedTrackModel, place_intruder};
use crate::track::fly_until;

/// Draws after which a generator gives up on one encounter (a track above 50 ft, or a kept
/// pair): only a configuration that keeps about one draw in a million gets there.
const MAX_DRAWS: u32 = 1_000_000;
/// Candidate pairs [`UncorrelatedPairs::new`] draws before it decides that a configuration keeps
/// nothing.
const PILOT_DRAWS: u32 = 2_000;
use crate::units::FT_PER_NM;

/// The fixed-wing uncorrelated model `uncor` pairs by default (VFR 1200-code, v2.1).
pub const UNCOR_FIXED_WING_MODEL_FILE: &str = "uncor_1200code_v2p1.txt";

/// LL's altitude layers for fixed-wing uncorrelated tracks (ft; `altLayers` of
/// `UncorVsUncor.ini`): 500-1200, 1200-3000, 3000-5000, 5000-18000. The model file's own top
/// edge is 12500 ft.
pub const FIXED_WING_ALTITUDE_LAYERS_FT: [f64; 5] = [500.0, 1200.0, 3000.0, 5000.0, 18000.0];

/// Lowest altitude of a kept track (ft): the rule of [`UncorrelatedTrackModel::sample`], applied
/// again after the altitude is moved into its configured layer.
const MIN_TRACK_ALTITUDE_FT: f64 = 50.0;

/// Names of the `uncor` sets' per-encounter variables (speeds and rates at TCA in ft/s,
/// altitudes in ft; `dh_tca_ft` = intruder minus ownship; `hmd_signed_ft` > 0 = intruder left of
/// the relative velocity; the three weight factors; the pair and heading draws it took).
pub const UNCOR_VARIABLE_NAMES: [&str; 12] = [
    "own_speed_tca_fps",
    "intruder_speed_tca_fps",
    "own_vertical_rate_tca_fps",
    "intruder_vertical_rate_tca_fps",
    "own_h_tca_ft",
    "dh_tca_ft",
    "hmd_signed_ft",
    "heading_integral_fps",
    "hmd_weight",
    "vmd_weight",
    "pair_draws",
    "heading_draws",
];

/// One side of a pair: tracks from an uncorrelated model ([`UncorrelatedTrackModel`]), with the
/// start altitude redrawn uniformly in a configured altitude layer.
#[derive(Debug, Clone)]
pub struct PairedTrackSource {
    tracks: UncorrelatedTrackModel,
    file_name: String,
    kind: AircraftKind,
    /// The model's `L` bin edges (ft), when `L` is continuous.
    model_layers_ft: Option<Vec<f64>>,
    /// The layers the altitude is drawn in (same count as the model's), or `None` for the model's.
    altitude_layers_ft: Option<Vec<f64>>,
}

impl PairedTrackSource {
    /// Tracks of aircraft `kind` from `model` (an `uncor_*.txt` file). With
    /// `altitude_layers_ft = Some(edges)` the start altitude is drawn uniformly in
    /// `edges[b]..edges[b + 1]`, `b` the sampled `L` bin (the model's `L` must be continuous with
    /// `edges.len() - 1` bins); with `None`, in the model's own `L` bin.
    pub fn new(
        model: BayesNetModel,
        kind: AircraftKind,
        altitude_layers_ft: Option<Vec<f64>>,
    ) -> Result<Self> {
        let file_name = model
            .file()
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let layer = model.require_variable("L", "uncorrelated pairing")?;
        let model_layers_ft = model.boundaries(layer).map(<[f64]>::to_vec);
        if let Some(layers) = &altitude_layers_ft {
            let fits = model_layers_ft
                .as_ref()
                .is_some_and(|m| m.len() == layers.len());
            if !fits
                || layers.iter().any(|e| !e.is_finite())
                || layers.windows(2).any(|w| w[0] >= w[1])
            {
                return Err(EncounterError::InvalidParameter {
                    name: format!("altitude layers of {file_name}"),
                    value: format!("{layers:?}"),
                    expected: format!(
                        "strictly increasing edges, one per edge of the model's continuous `L` ({:?})",
                        model_layers_ft
                    ),
                });
            }
        }
        Ok(Self {
            tracks: UncorrelatedTrackModel::new(model, kind)?,
            file_name,
            kind,
            model_layers_ft,
            altitude_layers_ft,
        })
    }

    /// The model file's name.
    pub fn file_name(&self) -> &str {
        &self.file_name
    }

    /// The aircraft kind of the tracks.
    pub fn kind(&self) -> AircraftKind {
        self.kind
    }

    /// A track of `steps` seconds (starting at the origin heading east): the model's track, its
    /// altitude redrawn in the configured layer; a track that then goes below 50 ft is redrawn
    /// (counted in `stats.rejections`, as the model's own low tracks are).
    ///
    /// # Panics
    /// After 1,000,000 (`MAX_DRAWS`) redraws (a layer configuration no track fits).
    pub fn sample<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        steps: usize,
        stats: &mut SampleStats,
    ) -> EncounterTrack {
        let mut budget = MAX_DRAWS;
        self.try_sample(rng, steps, stats, &mut budget)
            .unwrap_or_else(|| {
                panic!(
                    "{}: no track stayed above {MIN_TRACK_ALTITUDE_FT} ft in {MAX_DRAWS} draws with the altitude layers {:?}",
                    self.file_name, self.altitude_layers_ft
                )
            })
    }

    /// [`Self::sample`] drawing from a budget of draws (each draw takes one); `None` when the
    /// budget ran out before a track stayed above 50 ft.
    pub fn try_sample<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        steps: usize,
        stats: &mut SampleStats,
        budget: &mut u32,
    ) -> Option<EncounterTrack> {
        while *budget > 0 {
            *budget -= 1;
            let mut track = self.tracks.sample(rng, steps, stats);
            let (Some(layers), Some(model_layers)) =
                (&self.altitude_layers_ft, &self.model_layers_ft)
            else {
                return Some(track);
            };
            let h0 = track.initial.h_ft;
            let bin = model_layers
                .partition_point(|&e| e <= h0)
                .clamp(1, model_layers.len() - 1)
                - 1;
            let (lo, hi) = (layers[bin], layers[bin + 1]);
            let h = lo + (hi - lo) * rng.random::<f64>();
            // Lowest point of the track the way the model's own check computes it.
            let mut lowest = h;
            let mut z = h;
            for c in &track.commands {
                z += c.vertical_rate_fps;
                lowest = lowest.min(z);
            }
            if lowest < MIN_TRACK_ALTITUDE_FT {
                stats.rejections += 1;
                continue;
            }
            track.initial.h_ft = h;
            return Some(track);
        }
        None
    }

    fn layers_json(&self) -> serde_json::Value {
        serde_json::json!(
            self.altitude_layers_ft
                .as_ref()
                .or(self.model_layers_ft.as_ref())
        )
    }
}

/// Parameters of the pairing, with MIT LL's defaults (FORMULATION 9.3; `UncorVsUncor.ini` for
/// the times and start separations).
#[derive(Debug, Clone, PartialEq)]
pub struct PairingConfig {
    /// Time of closest approach (s from the start). Default 150 s (LL's `tCPA`).
    pub tca_s: usize,
    /// Track length (s). Default 180 s (LL's `sample_time`).
    pub steps: usize,
    /// VMD rejection bin edges (ft, intruder minus ownship at TCA). Default
    /// -1500 -500 -100 0 100 500 1500.
    pub vmd_edges_ft: Vec<f64>,
    /// VMD bin masses (acceptance = mass / max). Default 1/2, 1/1.5, 1, 1, 1/1.5, 1/2.
    pub vmd_masses: Vec<f64>,
    /// HMD proposal edges on one side (ft, symmetric). Default 0 500 1500 18240.
    pub hmd_edges_ft: Vec<f64>,
    /// HMD proposal proportions from the centre out. Default 1, 1/1.25, 1/1.5.
    pub hmd_proportions: Vec<f64>,
    /// Half-width of the HMD target (uniform on +-this, ft). Default 18240 ft, the proposal's
    /// outer edge (LL's DAA generator writes 10 NM in the target density while its proposal stops
    /// at 18240 ft; see `docs/decisions/encounters.md`). At most the outer edge.
    pub max_hmd_ft: f64,
    /// A pair starting with `|dh| <` this and range below `min_start_range_ft` is rejected.
    /// Default 800 ft.
    pub min_start_dh_ft: f64,
    /// See `min_start_dh_ft`. Default 1.5 NM.
    pub min_start_range_ft: f64,
}

impl Default for PairingConfig {
    fn default() -> Self {
        Self {
            tca_s: 150,
            steps: 180,
            vmd_edges_ft: LL_VMD_EDGES_FT.to_vec(),
            vmd_masses: LL_VMD_MASSES.to_vec(),
            hmd_edges_ft: LL_HMD_EDGES_FT.to_vec(),
            hmd_proportions: LL_HMD_PROPORTIONS.to_vec(),
            max_hmd_ft: LL_HMD_EDGES_FT[LL_HMD_EDGES_FT.len() - 1],
            min_start_dh_ft: 800.0,
            min_start_range_ft: 1.5 * FT_PER_NM,
        }
    }
}

/// The two uncorrelated-pair presets of `casx encounters generate`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UncorPreset {
    /// `uncor`: fixed-wing vs fixed-wing, both from `uncor_1200code_v2p1.txt`, LL's fixed-wing
    /// altitude layers ([`FIXED_WING_ALTITUDE_LAYERS_FT`]).
    FixedWing,
    /// `uncor-rotorcraft`: rotorcraft vs rotorcraft, both from
    /// `uncor_1200only_rotorcraft_v1p2.txt` (the paper's Table 1 reading of OpSuit), the model's
    /// layers (50-500, 500-1200, 1200-3000, 3000-5000 ft).
    Rotorcraft,
}

impl UncorPreset {
    /// The model name (`uncor`, `uncor-rotorcraft`).
    pub fn name(self) -> &'static str {
        match self {
            UncorPreset::FixedWing => "uncor",
            UncorPreset::Rotorcraft => "uncor-rotorcraft",
        }
    }
}

/// Generator of importance-sampled pairs of uncorrelated tracks (see the module docs).
#[derive(Debug, Clone)]
pub struct UncorrelatedPairs {
    name: String,
    own: PairedTrackSource,
    intruder: PairedTrackSource,
    config: PairingConfig,
    vmd: VmdRejection,
    hmd: HmdProposal,
}

impl UncorrelatedPairs {
    /// A generator named `name` (the set header's model) pairing `own` and `intruder` tracks.
    /// Errors on invalid bins, a TCA not before the end of the tracks, or a non-finite or
    /// negative start separation.
    pub fn new(
        name: impl Into<String>,
        own: PairedTrackSource,
        intruder: PairedTrackSource,
        config: PairingConfig,
    ) -> Result<Self> {
        let vmd = VmdRejection::new(config.vmd_edges_ft.clone(), config.vmd_masses.clone())?;
        let hmd = HmdProposal::new(
            config.hmd_edges_ft.clone(),
            config.hmd_proportions.clone(),
            config.max_hmd_ft,
        )?;
        crate::lead::check_tca_s(
            config.tca_s as f64,
            1,
            "the tracks must meet after the start",
        )?;
        if config.steps < config.tca_s + crate::lead::MIN_POST_TCA_S {
            return Err(EncounterError::InvalidParameter {
                name: "steps".into(),
                value: format!("{} (tca_s {})", config.steps, config.tca_s),
                expected: format!(
                    "at least tca_s + {} (the tracks go on past TCA)",
                    crate::lead::MIN_POST_TCA_S
                ),
            });
        }
        for (name, v) in [
            ("min_start_dh_ft", config.min_start_dh_ft),
            ("min_start_range_ft", config.min_start_range_ft),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EncounterError::InvalidParameter {
                    name: name.into(),
                    value: v.to_string(),
                    expected: "a finite value >= 0".into(),
                });
            }
        }
        let pairs = Self {
            name: name.into(),
            own,
            intruder,
            config,
            vmd,
            hmd,
        };
        // Pilot draws: a configuration that keeps no pair would make generation loop for ever.
        // Tracks get 10 draws per pair on average, so that layers no track fits fail fast.
        let mut draws = PairDraws::new(0, 0, 10 * PILOT_DRAWS);
        let mut rejections = Rejections::default();
        let mut stats = SampleStats::default();
        let mut kept = false;
        while !kept && draws.count < PILOT_DRAWS && draws.track_budget > 0 {
            kept = pairs
                .attempt(&mut draws, 0, &mut stats, &mut rejections)
                .is_some();
        }
        if !kept {
            return Err(EncounterError::InvalidParameter {
                name: format!("pairing configuration of {}", pairs.name),
                value: format!(
                    "kept none of {} candidate pairs ({rejections})",
                    draws.count
                ),
                expected: "VMD bins, altitude layers and start separations that keep some pairs"
                    .into(),
            });
        }
        Ok(pairs)
    }

    /// Locates (or downloads) the preset's model file and builds its generator with
    /// [`PairingConfig::default`].
    pub fn load(
        locator: &ModelLocator,
        preset: UncorPreset,
    ) -> Result<(UncorrelatedPairs, Vec<ModelSource>)> {
        Self::load_with(locator, preset, PairingConfig::default())
    }

    /// [`Self::load`] with other pairing parameters (for example another lead time `tca_s`).
    pub fn load_with(
        locator: &ModelLocator,
        preset: UncorPreset,
        config: PairingConfig,
    ) -> Result<(UncorrelatedPairs, Vec<ModelSource>)> {
        let (file, kind, layers) = match preset {
            UncorPreset::FixedWing => (
                UNCOR_FIXED_WING_MODEL_FILE,
                AircraftKind::FixedWing,
                Some(FIXED_WING_ALTITUDE_LAYERS_FT.to_vec()),
            ),
            UncorPreset::Rotorcraft => {
                (crate::ROTORCRAFT_MODEL_FILE, AircraftKind::Rotorcraft, None)
            }
        };
        let source = locator.locate(file)?;
        let model = BayesNetModel::from_file(source.path())?;
        let own = PairedTrackSource::new(model.clone(), kind, layers.clone())?;
        let intruder = PairedTrackSource::new(model, kind, layers)?;
        let generator = Self::new(preset.name(), own, intruder, config)?;
        Ok((generator, vec![source]))
    }

    /// The pairing parameters.
    pub fn config(&self) -> &PairingConfig {
        &self.config
    }

    /// The VMD rejection step.
    pub fn vmd_rejection(&self) -> &VmdRejection {
        &self.vmd
    }

    /// The HMD proposal.
    pub fn hmd_proposal(&self) -> &HmdProposal {
        &self.hmd
    }

    /// The ownship side.
    pub fn own_source(&self) -> &PairedTrackSource {
        &self.own
    }

    /// The intruder side.
    pub fn intruder_source(&self) -> &PairedTrackSource {
        &self.intruder
    }
}

/// Moves `intruder` rigidly so that at second `tca_s` its heading relative to the ownship's is
/// `rel_heading_rad`, it lies `|hmd_ft|` from the ownship perpendicular to the relative
/// horizontal velocity (left of it when `hmd_ft >= 0`) and its altitude is unchanged. Returns the
/// moved track.
pub fn place_pair(
    own: &EncounterTrack,
    intruder: EncounterTrack,
    tca_s: usize,
    rel_heading_rad: f64,
    hmd_ft: f64,
) -> EncounterTrack {
    let o = *fly_until(own, tca_s).last().expect("initial state");
    let i = *fly_until(&intruder, tca_s).last().expect("initial state");
    let side = if hmd_ft < 0.0 { -1.0 } else { 1.0 };
    place_intruder(
        own,
        intruder,
        tca_s,
        rel_heading_rad,
        hmd_ft.abs(),
        i.h_ft - o.h_ft,
        side,
    )
}

impl EncounterGenerator for UncorrelatedPairs {
    fn describe(&self) -> SetDescription {
        let c = &self.config;
        SetDescription {
            model: self.name.clone(),
            parameters: BTreeMap::from([
                (
                    "own_model".to_string(),
                    serde_json::json!(self.own.file_name),
                ),
                (
                    "intruder_model".to_string(),
                    serde_json::json!(self.intruder.file_name),
                ),
                ("own_altitude_layers_ft".to_string(), self.own.layers_json()),
                (
                    "intruder_altitude_layers_ft".to_string(),
                    self.intruder.layers_json(),
                ),
                ("tca_s".to_string(), serde_json::json!(c.tca_s)),
                ("steps".to_string(), serde_json::json!(c.steps)),
                (
                    "vmd_edges_ft".to_string(),
                    serde_json::json!(c.vmd_edges_ft),
                ),
                ("vmd_masses".to_string(), serde_json::json!(c.vmd_masses)),
                (
                    "hmd_edges_ft".to_string(),
                    serde_json::json!(c.hmd_edges_ft),
                ),
                (
                    "hmd_proportions".to_string(),
                    serde_json::json!(c.hmd_proportions),
                ),
                ("max_hmd_ft".to_string(), serde_json::json!(c.max_hmd_ft)),
                (
                    "min_start_dh_ft".to_string(),
                    serde_json::json!(c.min_start_dh_ft),
                ),
                (
                    "min_start_range_ft".to_string(),
                    serde_json::json!(c.min_start_range_ft),
                ),
                (
                    "weight".to_string(),
                    serde_json::json!(
                        "integral of |v_rel| over headings (exact elliptic E) * (target/q)(hmd) * w_vmd (relative)"
                    ),
                ),
            ]),
            variable_names: UNCOR_VARIABLE_NAMES.iter().map(|s| s.to_string()).collect(),
        }
    }

    /// # Panics
    /// After 1,000,000 (`MAX_DRAWS`) rejected pairs, or 1,000,000 track draws (both tracks, every
    /// pair) of one encounter. [`UncorrelatedPairs::new`] refuses a configuration that keeps none
    /// of 2,000 (`PILOT_DRAWS`) pairs, so this takes a configuration that keeps about one pair
    /// in a million.
    fn generate(&self, master_seed: u64, index: u64, stats: &mut SampleStats) -> Encounter {
        let mut draws = PairDraws::new(master_seed, index, MAX_DRAWS);
        let mut rejections = Rejections::default();
        while draws.count < MAX_DRAWS && draws.track_budget > 0 {
            if let Some(e) = self.attempt(&mut draws, index, stats, &mut rejections) {
                return e;
            }
        }
        panic!(
            "{}: encounter {index} kept none of {} candidate pairs ({rejections})",
            self.name, draws.count
        )
    }
}

/// The random streams of one encounter's pair draws, the pairs drawn so far and the track draws
/// left.
struct PairDraws {
    own: rand_chacha::ChaCha8Rng,
    intruder: rand_chacha::ChaCha8Rng,
    pairing: rand_chacha::ChaCha8Rng,
    count: u32,
    track_budget: u32,
}

impl PairDraws {
    fn new(master_seed: u64, index: u64, track_budget: u32) -> Self {
        Self {
            own: stream_rng(master_seed, index, tags::UNCOR_OWN_TRACK),
            intruder: stream_rng(master_seed, index, tags::UNCOR_INTRUDER_TRACK),
            pairing: stream_rng(master_seed, index, tags::UNCOR_PAIRING),
            count: 0,
            track_budget,
        }
    }
}

/// Why candidate pairs were rejected (for the error of a configuration that keeps nothing).
#[derive(Debug, Default)]
struct Rejections {
    low_tracks: u32,
    vmd: u32,
    start_too_close: u32,
}

impl std::fmt::Display for Rejections {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} without a track above {MIN_TRACK_ALTITUDE_FT} ft, {} rejected by the VMD bins, {} starting too close",
            self.low_tracks, self.vmd, self.start_too_close
        )
    }
}

impl UncorrelatedPairs {
    /// One candidate pair: `Some` when it is kept. Its tracks are drawn from `draws.track_budget`
    /// (when that runs out the pair is rejected as without a track and the budget stays 0).
    fn attempt(
        &self,
        draws: &mut PairDraws,
        index: u64,
        stats: &mut SampleStats,
        rejections: &mut Rejections,
    ) -> Option<Encounter> {
        let c = &self.config;
        draws.count += 1;
        let pair_draws = draws.count;
        let rng = &mut draws.pairing;
        // Every rejection below restarts from two new tracks: redrawing only part of the pair
        // would bias the tracks toward those that pass easily.
        let budget = &mut draws.track_budget;
        let own = self.own.try_sample(&mut draws.own, c.steps, stats, budget);
        let intruder = self
            .intruder
            .try_sample(&mut draws.intruder, c.steps, stats, budget);
        let (Some(own), Some(intruder)) = (own, intruder) else {
            rejections.low_tracks += 1;
            return None;
        };
        let o = *fly_until(&own, c.tca_s).last().expect("initial state");
        let i = *fly_until(&intruder, c.tca_s).last().expect("initial state");
        let dh = i.h_ft - o.h_ft;
        let Some(vmd_weight) = self.vmd.accept(dh, rng) else {
            stats.rejections += 1;
            rejections.vmd += 1;
            return None;
        };
        let (v1, v2) = (o.ground_speed_fps, i.ground_speed_fps);
        let dh_rate = i.vertical_rate_fps - o.vertical_rate_fps;
        let (rel_heading, heading_draws) = sample_flux_heading(rng, v1, v2, dh_rate);
        stats.rejections += u64::from(heading_draws - 1);
        let hmd = self.hmd.sample(rng);
        let side = if hmd < 0.0 { -1.0 } else { 1.0 };
        let intruder = place_intruder(&own, intruder, c.tca_s, rel_heading, hmd.abs(), dh, side);
        let (a, b) = (&own.initial, &intruder.initial);
        let start_range = (b.x_ft - a.x_ft).hypot(b.y_ft - a.y_ft);
        if (b.h_ft - a.h_ft).abs() < c.min_start_dh_ft && start_range < c.min_start_range_ft {
            stats.rejections += 1;
            rejections.start_too_close += 1;
            return None;
        }
        let nominal = nominal_at(&own, &intruder, c.tca_s as f64);
        let heading_integral = relative_speed_heading_integral(v1, v2, dh_rate);
        let hmd_weight = self.hmd.weight(hmd);
        Some(Encounter {
            id: index,
            weight: heading_integral * hmd_weight * vmd_weight,
            own,
            intruder,
            nominal,
            variables: vec![
                v1,
                v2,
                o.vertical_rate_fps,
                i.vertical_rate_fps,
                o.h_ft,
                dh,
                hmd,
                heading_integral,
                hmd_weight,
                vmd_weight,
                f64::from(pair_draws),
                f64::from(heading_draws),
            ],
        })
    }
}
