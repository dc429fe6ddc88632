//! casx-encounters: MIT Lincoln Laboratory Bayesian-network encounter models, the paper's encounter
//! sets, DAIDALUS scenario import and the encounter-set file format.
//!
//! - [`BayesNetModel`]: the MIT LL model-file parser and sampler (FORMULATION 9.1).
//! - [`LlcemGenerator`]: LLCEM encounters from `cor_v1.txt` (9.2), and `llcem-close`, its
//!   importance-sampled close-encounter variant.
//! - [`SetWriter`] / [`SetReader`]: the `.casxe` encounter-set file; [`EncounterCsvWriter`] and
//!   [`TrackCsvWriter`] export it.
//! - [`generate_range`]: parallel generation in index order; encounter `i` depends only on
//!   (master seed, `i`) ([`stream_rng`]).
//!
//! - [`OpSuitGenerator`], [`HoveringGenerator`], [`GeometryGenerator`] (head-on, overtake,
//!   crossing) and [`DaidalusGenerator`] (NASA DAIDALUS `.daa`/`.xyz` import): the paper's other
//!   sets; [`pairing`] has the exact elliptic-integral mean relative speed.
//! - [`UncorrelatedPairs`] (`uncor`, `uncor-rotorcraft`): MIT LL's importance-sampling pairing of
//!   two uncorrelated tracks (9.3), built from the [`pairing`] steps.
//! - [`ModelLocator`]: finds the model files, or downloads them (SHA-256 pinned) into the cache.
//!
//! Every track is constructed by flying its commands with the dynamics crate's integrator
//! ([`track::fly`]), so the nominal geometry is what the simulator reproduces without a CAS.
#![forbid(unsafe_code)]

mod bayes;
mod catalog;
mod daa;
mod encounter;
mod error;
mod export;
mod file;
mod generate;
mod geometry;
pub mod lead;
mod llcem;
mod models;
pub mod pairing;
mod rng;
mod set_files;
mod sets;
pub mod track;
mod uncorrelated;
pub mod units;

pub use bayes::{BayesNetModel, BinProposal, DbnSample, SampleStats};
pub use catalog::{MODEL_NAMES, UNCOR_POST_TCA_S, generator_for, model_parameters};
pub use daa::{DaaState, DaidalusGenerator, DaidalusScenario, limits as daa_limits};
pub use encounter::{Encounter, EncounterTrack, NominalGeometry};
pub use error::{EncounterError, Result};
pub use export::{
    ENCOUNTER_CSV_COLUMNS, EncounterCsvWriter, Histogram, SetSummary, TRACK_CSV_COLUMNS,
    TrackCsvWriter,
};
pub use file::{
    CARRIED_VALUES_PER_SECOND, CarriedDisturbance, MAX_SET_ENCOUNTERS, SET_FORMAT_VERSION,
    SET_FORMAT_VERSION_CARRYING, SET_MAGIC, SetFileEstimate, SetHeader, SetReader, SetWriter,
    available_disk_bytes, check_disk_space, estimate_set_file,
};
pub use generate::{
    EncounterGenerator, GenerationObserver, NoObserver, SetDescription, generate_range,
};
pub use geometry::{
    GEOMETRY_PARAMETERS, GEOMETRY_RANGES, GEOMETRY_VARIABLE_NAMES, GeometryGenerator, GeometryKind,
    MAX_DURATION_S, ParamValue, straight_encounter,
};
pub use llcem::{
    CloseProposal, Extension, LAYER_EDGES_FT, LLCEM_STEPS, LLCEM_TCA_S, LLCEM_VARIABLE_NAMES,
    LlcemDraw, LlcemGenerator, LlcemLead, LlcemModel, ModelRates, construct, nominal_at,
};
pub use models::{
    DEFAULT_MODEL_BASE_URL, MODEL_FILES, ModelFileSpec, ModelLocator, ModelSource, file_sha256,
};
pub use rng::{splitmix64, stream_rng, tags};
pub use set_files::{export_set, set_header, set_info_text, summarize_set, write_set};
pub use sets::{
    HOVERING_VARIABLE_NAMES, HoveringGenerator, IntruderBehaviour, OPSUIT_VARIABLE_NAMES,
    OpSuitGenerator, ROTORCRAFT_SET_POST_TCA_S, UncorrelatedTrackModel,
};
pub use uncorrelated::{
    FIXED_WING_ALTITUDE_LAYERS_FT, PairedTrackSource, PairingConfig, UNCOR_FIXED_WING_MODEL_FILE,
    UNCOR_VARIABLE_NAMES, UncorPreset, UncorrelatedPairs, place_pair,
};

/// The rotorcraft uncorrelated model OpSuit's ownship tracks come from.
pub const ROTORCRAFT_MODEL_FILE: &str = "uncor_1200only_rotorcraft_v1p2.txt";

/// Locates (or downloads) the rotorcraft model and `cor_v1.txt` and builds the OpSuit generator.
pub fn load_opsuit(locator: &ModelLocator) -> Result<(OpSuitGenerator, Vec<ModelSource>)> {
    let (llcem, cor_source) = load_llcem(locator)?;
    let source = locator.locate(ROTORCRAFT_MODEL_FILE)?;
    let own = UncorrelatedTrackModel::new(
        BayesNetModel::from_file(source.path())?,
        casx_dynamics::AircraftKind::Rotorcraft,
    )?;
    Ok((OpSuitGenerator::new(own, llcem), vec![cor_source, source]))
}

/// Locates (or downloads) `cor_v1.txt` and loads it as the LLCEM model.
pub fn load_llcem(locator: &ModelLocator) -> Result<(LlcemModel, ModelSource)> {
    let source = locator.locate("cor_v1.txt")?;
    let model = LlcemModel::new(BayesNetModel::from_file(source.path())?)?;
    Ok((model, source))
}
