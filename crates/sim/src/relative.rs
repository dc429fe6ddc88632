//! The relative state the logics see (FORMULATION section 1 frame), computed from two aircraft's
//! Cartesian kinematics: ownship at the origin heading along +x, bearing `theta` and relative
//! heading `psi` counter-clockwise positive, `h` = intruder altitude minus ownship altitude.

use crate::separation::wrap_pi;
use crate::tracker::Kinematics;
use casx_dynamics::AircraftState;

pub use casx_logics::RelativeState;

impl Kinematics {
    /// The Cartesian form of an aircraft state.
    pub fn from_state(s: &AircraftState) -> Self {
        let (sin, cos) = s.heading_rad.sin_cos();
        Self {
            x_ft: s.x_ft,
            y_ft: s.y_ft,
            h_ft: s.h_ft,
            vx_fps: s.ground_speed_fps * cos,
            vy_fps: s.ground_speed_fps * sin,
            vh_fps: s.vertical_rate_fps,
        }
    }
}

/// The relative state of `intruder` seen from `own`, in the frame of the ownship's heading
/// `own_heading_rad`. The ownship knows its heading from its own attitude sensors; the direction
/// of its (tracked) velocity would be noise when it hovers or flies slowly (2-4 ft/s of velocity
/// noise on a hovering rotorcraft turn the frame at random, and with it every bearing). The
/// intruder's heading is the direction of its velocity; a stationary intruder keeps
/// `intruder_heading_fallback_rad`.
pub fn relative_state(
    own: &Kinematics,
    intruder: &Kinematics,
    own_heading_rad: f64,
    intruder_heading_fallback_rad: f64,
) -> RelativeState {
    let v_own = own.vx_fps.hypot(own.vy_fps);
    let v_int = intruder.vx_fps.hypot(intruder.vy_fps);
    let own_heading = own_heading_rad;
    let int_heading = if v_int > 0.0 {
        intruder.vy_fps.atan2(intruder.vx_fps)
    } else {
        intruder_heading_fallback_rad
    };
    let (dx, dy) = (intruder.x_ft - own.x_ft, intruder.y_ft - own.y_ft);
    let (s, c) = own_heading.sin_cos();
    // Rotate the offset by -heading into the ownship frame.
    let (fx, fy) = (c * dx + s * dy, -s * dx + c * dy);
    RelativeState {
        r_ft: dx.hypot(dy),
        theta_rad: fy.atan2(fx),
        psi_rad: wrap_pi(int_heading - own_heading),
        v_own_fps: v_own,
        v_int_fps: v_int,
        h_ft: intruder.h_ft - own.h_ft,
        own_vertical_rate_fps: own.vh_fps,
        int_vertical_rate_fps: intruder.vh_fps,
    }
}

/// The relative state between two true aircraft states.
pub fn relative_state_of(own: &AircraftState, intruder: &AircraftState) -> RelativeState {
    relative_state(
        &Kinematics::from_state(own),
        &Kinematics::from_state(intruder),
        own.heading_rad,
        intruder.heading_rad,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn state(x: f64, y: f64, h: f64, v: f64, heading: f64) -> AircraftState {
        AircraftState {
            x_ft: x,
            y_ft: y,
            h_ft: h,
            ground_speed_fps: v,
            heading_rad: heading,
            vertical_rate_fps: 0.0,
        }
    }

    #[test]
    fn known_geometries() {
        // Ownship heading north at the origin; intruder 1000 ft west (on its left), heading east
        // (i.e. -90 deg relative: turned clockwise from north).
        let rel = relative_state_of(
            &state(0.0, 0.0, 1000.0, 100.0, FRAC_PI_2),
            &state(-1000.0, 0.0, 1300.0, 150.0, 0.0),
        );
        assert!((rel.r_ft - 1000.0).abs() < 1e-9);
        assert!((rel.theta_rad - FRAC_PI_2).abs() < 1e-12, "{rel:?}");
        assert!((rel.psi_rad + FRAC_PI_2).abs() < 1e-12);
        assert!((rel.h_ft - 300.0).abs() < 1e-12);
        assert!((rel.v_own_fps - 100.0).abs() < 1e-12 && (rel.v_int_fps - 150.0).abs() < 1e-12);
        // Head-on: intruder straight ahead, heading opposite.
        let rel = relative_state_of(
            &state(0.0, 0.0, 0.0, 200.0, 0.0),
            &state(5000.0, 0.0, 0.0, 200.0, PI),
        );
        assert!(rel.theta_rad.abs() < 1e-12 && (rel.psi_rad.abs() - PI).abs() < 1e-12);
    }

    #[test]
    fn a_hovering_ownship_keeps_its_heading_frame() {
        // Hovering heading north with 3.6 ft/s of velocity noise pointing south-east: the frame is
        // the heading, so an intruder 5000 ft east is on the right (-90 deg), heading west is
        // +90 deg relative, whatever the noise.
        let own = Kinematics {
            x_ft: 0.0,
            y_ft: 0.0,
            h_ft: 1000.0,
            vx_fps: 3.0,
            vy_fps: -2.0,
            vh_fps: 0.0,
        };
        let intruder = Kinematics {
            x_ft: 5000.0,
            y_ft: 0.0,
            h_ft: 1000.0,
            vx_fps: -200.0,
            vy_fps: 0.0,
            vh_fps: 0.0,
        };
        let rel = relative_state(&own, &intruder, FRAC_PI_2, PI);
        assert!((rel.theta_rad + FRAC_PI_2).abs() < 1e-12, "{rel:?}");
        assert!((rel.psi_rad - FRAC_PI_2).abs() < 1e-12, "{rel:?}");
        assert!((rel.v_own_fps - 13f64.sqrt()).abs() < 1e-12);
    }
}
