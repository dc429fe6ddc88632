//! Physical constants, unit conversions and angle wrapping (FORMULATION section 1).

use std::f64::consts::{PI, TAU};

/// Standard gravity (ft/s^2). casx uses 32.174 everywhere in this crate (VerticalCAS and the
/// speed-logic prototype use 32.2; see `docs/decisions/dynamics.md`).
pub const G_FPS2: f64 = 32.174;

/// Feet per second in one knot.
pub const FPS_PER_KT: f64 = 1.687_809_9;

/// Feet in one nautical mile.
pub const FT_PER_NM: f64 = 6_076.115_5;

/// Feet per second in one foot per minute.
pub const FPS_PER_FPM: f64 = 1.0 / 60.0;

/// The paper's speed-advisory acceleration magnitude, 0.0625 g (ft/s^2).
pub const SPEED_ADVISORY_ACCEL_FPS2: f64 = 0.0625 * G_FPS2;

/// The classic ACAS X pilot's vertical acceleration for a first advisory, g/4 (ft/s^2).
pub const FIRST_VERTICAL_ACCEL_FPS2: f64 = G_FPS2 / 4.0;

/// The classic ACAS X pilot's vertical acceleration for a subsequent advisory, g/3 (ft/s^2).
pub const SUBSEQUENT_VERTICAL_ACCEL_FPS2: f64 = G_FPS2 / 3.0;

/// The minimum ground speed at which a rotorcraft follows a horizontal advisory, 30 kt (ft/s).
pub const ROTORCRAFT_TURN_SPEED_FPS: f64 = 30.0 * FPS_PER_KT;

/// Wrap an angle (rad) to `[-pi, pi]`.
///
/// Angles already in range are returned unchanged (bit for bit), so wrapping is idempotent.
/// Non-finite input is returned as is.
#[inline]
pub fn wrap_angle_rad(angle_rad: f64) -> f64 {
    if (-PI..=PI).contains(&angle_rad) || !angle_rad.is_finite() {
        return angle_rad;
    }
    let wrapped = (angle_rad + PI).rem_euclid(TAU) - PI;
    // rem_euclid may round up to exactly TAU for inputs just below a multiple of 2 pi.
    wrapped.clamp(-PI, PI)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_known_values() {
        assert_eq!(wrap_angle_rad(0.5), 0.5);
        assert_eq!(wrap_angle_rad(PI), PI);
        assert_eq!(wrap_angle_rad(-PI), -PI);
        // 3 pi / 2 is -pi / 2 after one turn.
        assert!((wrap_angle_rad(1.5 * PI) + 0.5 * PI).abs() < 1e-15);
        // -5 pi / 2 is -pi / 2 after one turn the other way.
        assert!((wrap_angle_rad(-2.5 * PI) + 0.5 * PI).abs() < 1e-15);
        assert!((wrap_angle_rad(7.0 * TAU + 0.25) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn constants_by_hand() {
        // 0.0625 * 32.174 = 2.010875 ft/s^2; 32.174 / 4 = 8.0435; 30 kt = 50.634297 ft/s.
        assert!((SPEED_ADVISORY_ACCEL_FPS2 - 2.010_875).abs() < 1e-12);
        assert!((FIRST_VERTICAL_ACCEL_FPS2 - 8.043_5).abs() < 1e-12);
        assert!((ROTORCRAFT_TURN_SPEED_FPS - 50.634_297).abs() < 1e-9);
    }
}
