//! casx-encounters: MIT Lincoln Laboratory Bayesian-network encounter models, the paper's encounter
//! sets, DAIDALUS scenario import and the encounter-set file format.
#![forbid(unsafe_code)]

mod encounter;

pub use encounter::{Encounter, EncounterTrack, NominalGeometry};
