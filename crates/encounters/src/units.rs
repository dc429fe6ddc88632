//! Unit conversions (FORMULATION section 1).

/// ft/s per knot.
pub const FPS_PER_KT: f64 = 1.687_809_9;
/// ft per nautical mile.
pub const FT_PER_NM: f64 = 6_076.115_5;
/// ft/s per ft/min.
pub const FPS_PER_FPM: f64 = 1.0 / 60.0;
/// Standard gravity (ft/s^2).
pub const G_FPS2: f64 = 32.174;

/// Wraps an angle (rad) to `[-pi, pi]`.
#[inline]
pub fn wrap_pi(angle: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut a = angle % two_pi;
    if a > std::f64::consts::PI {
        a -= two_pi;
    } else if a < -std::f64::consts::PI {
        a += two_pi;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wraps() {
        assert!((wrap_pi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_pi(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        assert_eq!(wrap_pi(0.5), 0.5);
    }
}
