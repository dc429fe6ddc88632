//! The encounter type every encounter source produces and the simulator flies.

use casx_dynamics::{AircraftKind, AircraftState, Command};
use serde::{Deserialize, Serialize};

/// One aircraft's nominal (unequipped, no advisory) flight: an initial state and one command per
/// second. `commands[k]` is flown from `t = k` s to `t = k + 1` s; the track lasts
/// `commands.len()` seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EncounterTrack {
    /// Performance class (fixed-wing or rotorcraft).
    pub kind: AircraftKind,
    /// State at `t = 0`.
    pub initial: AircraftState,
    /// Commands, one per second.
    pub commands: Vec<Command>,
}

/// Nominal geometry at the time of closest approach (no CAS): what the encounter was built to be.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct NominalGeometry {
    /// Horizontal miss distance (ft).
    pub hmd_ft: f64,
    /// Vertical miss distance (ft, absolute).
    pub vmd_ft: f64,
    /// Time of closest approach (s from the start).
    pub tca_s: f64,
    /// Intruder heading relative to ownship heading at TCA (rad, counter-clockwise, wrapped).
    pub rel_heading_rad: f64,
}

/// One encounter between an ownship (aircraft 1) and an intruder (aircraft 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Encounter {
    /// Global index of the encounter in its set (its random stream derives from it).
    pub id: u64,
    /// Importance weight (1 for direct samples of a joint model).
    pub weight: f64,
    /// The ownship (the aircraft that is equipped in equipped-unequipped runs).
    pub own: EncounterTrack,
    /// The intruder.
    pub intruder: EncounterTrack,
    /// Nominal geometry at TCA.
    pub nominal: NominalGeometry,
    /// The model's own sampled variables, named by the set's header (may be empty).
    pub variables: Vec<f64>,
}
