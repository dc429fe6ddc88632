//! The shared aircraft state and command types.

use serde::{Deserialize, Serialize};

/// The kinematic state of one aircraft (point mass) in the global frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct AircraftState {
    /// East position (ft).
    pub x_ft: f64,
    /// North position (ft).
    pub y_ft: f64,
    /// Altitude (ft).
    pub h_ft: f64,
    /// Horizontal ground speed (ft/s), never negative.
    pub ground_speed_fps: f64,
    /// Heading (rad), counter-clockwise from east, wrapped to `[-pi, pi]`.
    pub heading_rad: f64,
    /// Vertical rate (ft/s), positive up.
    pub vertical_rate_fps: f64,
}

/// What the encounter model (or a pilot) commands for one second of flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Command {
    /// Along-path acceleration (ft/s^2).
    pub accel_fps2: f64,
    /// Target vertical rate (ft/s).
    pub vertical_rate_fps: f64,
    /// Turn rate (rad/s), positive = left.
    pub turn_rate_radps: f64,
}

/// The performance class of an aircraft.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum AircraftKind {
    /// A fixed-wing aircraft (cannot hover).
    #[default]
    FixedWing,
    /// A rotorcraft (can hover; must reach 30 kt before a horizontal advisory takes effect).
    Rotorcraft,
}
