//! Aircraft dynamics for casx: point-mass aircraft states, the encounter model's commands, performance
//! envelopes and the pilot's response to advisories.
//!
//! # Frame and sign conventions (shared by every casx crate)
//! - Units: ft, s, rad (ft/s, ft/s^2, rad/s).
//! - Global frame: `x` east, `y` north, `h` altitude (up). Headings are measured
//!   counter-clockwise from `+x` (so north is `+pi/2`) and wrapped to `[-pi, pi]`; a positive turn
//!   rate is a left (counter-clockwise) turn. This matches the relative frame of the horizontal
//!   and speed logics (FORMULATION section 1).
//!
//! # Flying one aircraft
//! Each second the simulator gives the [`Pilot`] the advisories in force ([`Pilot::update`]),
//! asks it for the command actually flown ([`Pilot::command`], which combines the encounter
//! model's nominal [`Command`] with the responses being followed, see [`flown_command`]), and
//! integrates it ([`integrate`]). Without advisories, [`step`] / [`fly_nominal`] fly the nominal
//! commands within a [`Performance`] model.
//!
//! ```
//! use casx_dynamics::{Advisories, AircraftState, Command, Performance, Pilot, PilotConfig, VerticalAdvisory, integrate};
//! use rand::SeedableRng;
//!
//! let performance = Performance::fixed_wing();
//! // The caller owns the random stream (derived from the encounter's seed and index).
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
//! let mut pilot = Pilot::new(PilotConfig::classic(), &mut rng);
//! let mut state = AircraftState { ground_speed_fps: 250.0, h_ft: 5000.0, ..AircraftState::default() };
//! let climb = Advisories { vertical: Some(VerticalAdvisory::climb_at_least(25.0)), ..Advisories::NONE };
//! for _ in 0..20 {
//!     pilot.update(&climb, 1.0, &mut rng);
//!     let flown = pilot.command(&Command::default(), &state, &performance);
//!     state = integrate(&state, &flown, 1.0);
//! }
//! // 5 s delay, then g/4 to 25 ft/s, reached at t = 8.1 s.
//! assert_eq!(state.vertical_rate_fps, 25.0);
//! ```
#![forbid(unsafe_code)]

mod advisory;
mod error;
mod integrate;
mod performance;
mod pilot;
mod state;
pub mod units;

#[cfg(test)]
mod properties;
#[cfg(any(test, feature = "proptest"))]
pub mod strategies;

pub use advisory::{
    Advisories, Response, Sense, SpeedAdvisory, TurnAdvisory, VerticalAdvisory, VerticalResponse,
    flown_command,
};
pub use error::DynamicsError;
pub use integrate::{FlightCommand, fly_nominal, integrate, step};
pub use performance::{HOVER_SPEED_FPS, Performance};
pub use pilot::{
    DelayModel, DimensionStatus, MAX_DELAY_S, MAX_VERTICAL_ACCEL_FPS2, PerDimension, Pilot,
    PilotConfig,
};
pub use state::{AircraftKind, AircraftState, Command};
pub use units::wrap_angle_rad;
