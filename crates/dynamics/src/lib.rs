//! Aircraft dynamics for casx: point-mass aircraft states, the encounter model's commands, performance
//! envelopes and the pilot's response to advisories.
//!
//! # Frame and sign conventions (shared by every casx crate)
//! - Units: ft, s, rad (ft/s, ft/s^2, rad/s).
//! - Global frame: `x` east, `y` north, `h` altitude (up). Headings are measured
//!   counter-clockwise from `+x` (so north is `+pi/2`) and wrapped to `[-pi, pi]`; a positive turn
//!   rate is a left (counter-clockwise) turn. This matches the relative frame of the horizontal
//!   and speed logics (FORMULATION section 1).
#![forbid(unsafe_code)]

mod state;

pub use state::{AircraftKind, AircraftState, Command};
