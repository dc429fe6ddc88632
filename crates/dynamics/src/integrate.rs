//! The point-mass integrator.
//!
//! Within one step the along-path acceleration, the turn rate and the vertical acceleration are
//! piecewise constant: the speed changes linearly until it reaches an envelope bound and then
//! holds; the heading turns at a constant rate while the speed is at or above the turn speed; the
//! vertical rate moves linearly toward its target and holds once there. Every piece is integrated
//! in closed form (positions are exact for this motion, to rounding), so the result does not
//! depend on how a second is split into sub-steps.

use serde::{Deserialize, Serialize};

use crate::performance::Performance;
use crate::state::{AircraftState, Command};
use crate::units::wrap_angle_rad;

/// The command actually flown during one step, with every limit resolved: what the integrator
/// needs and nothing else. Build one with [`Performance::nominal_command`] (no advisory) or
/// [`crate::flown_command`] (with the pilot's advisory responses).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightCommand {
    /// Along-path acceleration (ft/s^2).
    pub accel_fps2: f64,
    /// The speed never goes below this bound by acceleration (ft/s).
    pub min_speed_fps: f64,
    /// The speed never goes above this bound by acceleration (ft/s).
    pub max_speed_fps: f64,
    /// Turn rate (rad/s, positive left).
    pub turn_rate_radps: f64,
    /// The aircraft turns only while its ground speed is at or above this (ft/s).
    pub turn_min_speed_fps: f64,
    /// Target vertical rate (ft/s).
    pub target_vertical_rate_fps: f64,
    /// Vertical acceleration magnitude used to reach the target rate (ft/s^2, > 0, may be infinite).
    pub vertical_accel_fps2: f64,
}

/// Below this |turn angle| of one piece (rad) the closed form switches to its Taylor series, whose
/// truncation error there is below 1e-16 relative.
const SERIES_ANGLE_RAD: f64 = 1e-2;

/// Along-path displacement factors of a piece turning through `theta` rad:
/// `s1 = int_0^1 e^{i theta s} ds` and `s2 = int_0^1 s e^{i theta s} ds`, as (re, im) pairs.
#[inline]
fn turn_factors(theta: f64) -> ((f64, f64), (f64, f64)) {
    if theta.abs() < SERIES_ANGLE_RAD {
        let t2 = theta * theta;
        let t4 = t2 * t2;
        let s1 = (
            1.0 - t2 / 6.0 + t4 / 120.0,
            theta * (0.5 - t2 / 24.0 + t4 / 720.0),
        );
        let s2 = (
            0.5 - t2 / 8.0 + t4 / 144.0,
            theta * (1.0 / 3.0 - t2 / 30.0 + t4 / 840.0),
        );
        (s1, s2)
    } else {
        let (sin, cos) = theta.sin_cos();
        let inv = 1.0 / theta;
        let inv2 = inv * inv;
        let s1 = (sin * inv, (1.0 - cos) * inv);
        let s2 = ((cos - 1.0) * inv2 + sin * inv, sin * inv2 - cos * inv);
        (s1, s2)
    }
}

/// Advance the horizontal motion through one piece of `tau` s with initial speed `v0`, constant
/// along-path acceleration `a` and constant turn rate `omega`. Returns (dx, dy, dheading).
#[inline]
fn horizontal_piece(v0: f64, a: f64, heading: f64, omega: f64, tau: f64) -> (f64, f64, f64) {
    let theta = omega * tau;
    let ((s1r, s1i), (s2r, s2i)) = turn_factors(theta);
    // Displacement in the frame of the initial heading: v0 tau s1 + a tau^2 s2.
    let along = v0 * tau * s1r + a * tau * tau * s2r;
    let left = v0 * tau * s1i + a * tau * tau * s2i;
    let (sin, cos) = heading.sin_cos();
    (along * cos - left * sin, along * sin + left * cos, theta)
}

/// Integrate one step of `dt_s` seconds under `command`, returning the new state (heading
/// wrapped to `[-pi, pi]`).
///
/// Non-finite or non-positive `dt_s` returns the state unchanged. The speed never moves further
/// outside `[min_speed_fps, max_speed_fps]` (a state already outside is not corrected, only kept
/// from drifting further) and never below 0.
#[inline]
pub fn integrate(state: &AircraftState, command: &FlightCommand, dt_s: f64) -> AircraftState {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return *state;
    }
    let mut next = *state;
    integrate_horizontal(&mut next, command, dt_s);
    integrate_vertical(&mut next, command, dt_s);
    next
}

#[inline]
fn integrate_horizontal(s: &mut AircraftState, c: &FlightCommand, dt: f64) {
    let v0 = s.ground_speed_fps.max(0.0);
    let floor = c.min_speed_fps.max(0.0);
    // Acceleration only acts while it moves the speed toward or within the envelope.
    let (a, t_sat, v_sat) = if c.accel_fps2 > 0.0 && v0 < c.max_speed_fps {
        (
            c.accel_fps2,
            (c.max_speed_fps - v0) / c.accel_fps2,
            c.max_speed_fps,
        )
    } else if c.accel_fps2 < 0.0 && v0 > floor {
        (c.accel_fps2, (floor - v0) / c.accel_fps2, floor)
    } else {
        (0.0, f64::INFINITY, v0)
    };
    let speed_at = |t: f64| if t >= t_sat { v_sat } else { v0 + a * t };
    let omega = c.turn_rate_radps;
    let gate = c.turn_min_speed_fps;
    // Breakpoints: saturation and the crossing of the turn speed.
    let mut cuts = [dt; 2];
    if t_sat < dt {
        cuts[0] = t_sat;
    }
    if omega != 0.0 && a != 0.0 {
        let t_gate = (gate - v0) / a;
        if t_gate > 0.0 && t_gate < dt.min(t_sat) {
            cuts[1] = t_gate;
        }
    }
    if cuts[1] < cuts[0] {
        cuts.swap(0, 1);
    }
    let (mut x, mut y, mut heading) = (s.x_ft, s.y_ft, s.heading_rad);
    let mut t0 = 0.0;
    for t1 in [cuts[0], cuts[1], dt] {
        if t1 <= t0 {
            continue;
        }
        let tau = t1 - t0;
        let v_start = speed_at(t0);
        let a_piece = if t0 < t_sat { a } else { 0.0 };
        let turning = omega != 0.0 && speed_at(0.5 * (t0 + t1)) >= gate;
        let w = if turning { omega } else { 0.0 };
        let (dx, dy, dh) = horizontal_piece(v_start, a_piece, heading, w, tau);
        x += dx;
        y += dy;
        heading += dh;
        t0 = t1;
    }
    s.x_ft = x;
    s.y_ft = y;
    s.heading_rad = wrap_angle_rad(heading);
    s.ground_speed_fps = speed_at(dt).max(0.0);
}

#[inline]
fn integrate_vertical(s: &mut AircraftState, c: &FlightCommand, dt: f64) {
    let r0 = s.vertical_rate_fps;
    let target = c.target_vertical_rate_fps;
    let gap = target - r0;
    if gap == 0.0 {
        s.h_ft += r0 * dt;
        return;
    }
    let accel = c.vertical_accel_fps2.abs();
    let t_reach = if accel.is_infinite() {
        0.0
    } else {
        gap.abs() / accel
    };
    if t_reach >= dt {
        let a = accel.copysign(gap);
        s.h_ft += r0 * dt + 0.5 * a * dt * dt;
        s.vertical_rate_fps = r0 + a * dt;
    } else {
        // Ramp to the target (average rate (r0 + target) / 2), then hold it.
        s.h_ft += 0.5 * (r0 + target) * t_reach + target * (dt - t_reach);
        s.vertical_rate_fps = target;
    }
}

/// Fly one step of an encounter-model command within `performance` (no advisory).
#[inline]
pub fn step(
    state: &AircraftState,
    command: &Command,
    performance: &Performance,
    dt_s: f64,
) -> AircraftState {
    integrate(state, &performance.nominal_command(command), dt_s)
}

/// Fly a nominal track at 1 Hz: `commands[k]` from `t = k` to `t = k + 1` s. Returns the
/// `commands.len() + 1` states at `t = 0, 1, ..`.
pub fn fly_nominal(
    initial: &AircraftState,
    commands: &[Command],
    performance: &Performance,
) -> Vec<AircraftState> {
    let mut states = Vec::with_capacity(commands.len() + 1);
    let mut state = *initial;
    states.push(state);
    for command in commands {
        state = step(&state, command, performance, 1.0);
        states.push(state);
    }
    states
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn level(v: f64, heading: f64) -> AircraftState {
        AircraftState {
            ground_speed_fps: v,
            heading_rad: heading,
            ..AircraftState::default()
        }
    }

    fn cmd(accel: f64, turn: f64) -> FlightCommand {
        FlightCommand {
            accel_fps2: accel,
            min_speed_fps: 0.0,
            max_speed_fps: 1000.0,
            turn_rate_radps: turn,
            turn_min_speed_fps: 0.0,
            target_vertical_rate_fps: 0.0,
            vertical_accel_fps2: 10.0,
        }
    }

    #[test]
    fn constant_turn_is_a_circular_arc() {
        // A quarter circle: 90 deg/s for 1 s at 100 ft/s from heading east; radius
        // R = v / omega = 200 / pi ft, ending at (R, R) heading north.
        let s = integrate(&level(100.0, 0.0), &cmd(0.0, PI / 2.0), 1.0);
        let r = 200.0 / PI;
        assert!(
            (s.x_ft - r).abs() < 1e-10 && (s.y_ft - r).abs() < 1e-10,
            "{s:?}"
        );
        assert!((s.heading_rad - PI / 2.0).abs() < 1e-15);
    }

    #[test]
    fn straight_acceleration_is_quadratic() {
        // 100 ft/s, +2 ft/s^2 heading north for 3 s: 300 + 0.5 * 2 * 9 = 309 ft north, 106 ft/s.
        let mut s = level(100.0, PI / 2.0);
        s = integrate(&s, &cmd(2.0, 0.0), 3.0);
        assert!((s.y_ft - 309.0).abs() < 1e-12 && s.x_ft.abs() < 1e-12);
        assert!((s.ground_speed_fps - 106.0).abs() < 1e-12);
    }

    #[test]
    fn saturating_acceleration_splits_the_step() {
        // 990 ft/s, +20 ft/s^2, cap 1000: 0.5 s to reach 1000 ft/s (covering 990*0.5 + 10*0.25
        // = 497.5 ft), then 0.5 s at 1000 (500 ft): 997.5 ft.
        let s = integrate(&level(990.0, 0.0), &cmd(20.0, 0.0), 1.0);
        assert!((s.x_ft - 997.5).abs() < 1e-10);
        assert_eq!(s.ground_speed_fps, 1000.0);
    }

    #[test]
    fn accelerating_turn_matches_fine_euler() {
        let c = cmd(3.0, 0.05);
        let exact = integrate(&level(50.0, 1.0), &c, 1.0);
        // Midpoint rule at 1e5 sub-steps (error O(1e-10) ft).
        let n = 100_000;
        let h = 1.0 / n as f64;
        let (mut x, mut y) = (0.0, 0.0);
        for k in 0..n {
            let t = (k as f64 + 0.5) * h;
            let v = 50.0 + 3.0 * t;
            let psi = 1.0 + 0.05 * t;
            x += v * psi.cos() * h;
            y += v * psi.sin() * h;
        }
        assert!((exact.x_ft - x).abs() < 1e-8 && (exact.y_ft - y).abs() < 1e-8);
        // The series branch (theta = 0.05 * 1 > 1e-2 uses the closed form; check a tiny turn too).
        let tiny = integrate(&level(50.0, 1.0), &cmd(3.0, 1e-3), 1.0);
        let (mut x, mut y) = (0.0, 0.0);
        for k in 0..n {
            let t = (k as f64 + 0.5) * h;
            let psi = 1.0 + 1e-3 * t;
            x += (50.0 + 3.0 * t) * psi.cos() * h;
            y += (50.0 + 3.0 * t) * psi.sin() * h;
        }
        assert!((tiny.x_ft - x).abs() < 1e-8 && (tiny.y_ft - y).abs() < 1e-8);
    }

    #[test]
    fn substeps_agree_with_one_step() {
        let c = FlightCommand {
            turn_min_speed_fps: 5.0,
            ..cmd(4.0, 0.1)
        };
        let one = integrate(&level(3.0, 0.3), &c, 1.0);
        let mut s = level(3.0, 0.3);
        for _ in 0..8 {
            s = integrate(&s, &c, 0.125);
        }
        assert!((one.x_ft - s.x_ft).abs() < 1e-11 && (one.y_ft - s.y_ft).abs() < 1e-11);
        assert!((one.heading_rad - s.heading_rad).abs() < 1e-14);
    }

    #[test]
    fn turn_gate_delays_the_turn() {
        // From 0 ft/s at 2 ft/s^2 with a 1 ft/s gate: turning starts at t = 0.5 s, so the heading
        // changes by 0.1 rad/s * 0.5 s = 0.05 rad.
        let c = FlightCommand {
            turn_min_speed_fps: 1.0,
            ..cmd(2.0, 0.1)
        };
        let s = integrate(&level(0.0, 0.0), &c, 1.0);
        assert!((s.heading_rad - 0.05).abs() < 1e-15);
    }

    #[test]
    fn vertical_ramp_then_hold() {
        // From 0 to 10 ft/s at 8 ft/s^2 in a 2 s step: 1.25 s ramp (avg 5 ft/s: 6.25 ft) then
        // 0.75 s at 10 ft/s (7.5 ft): 13.75 ft.
        let c = FlightCommand {
            target_vertical_rate_fps: 10.0,
            vertical_accel_fps2: 8.0,
            ..cmd(0.0, 0.0)
        };
        let s = integrate(&level(100.0, 0.0), &c, 2.0);
        assert!((s.h_ft - 13.75).abs() < 1e-12);
        assert_eq!(s.vertical_rate_fps, 10.0);
        // Instant change: the whole step at the target.
        let c = FlightCommand {
            vertical_accel_fps2: f64::INFINITY,
            ..c
        };
        let s = integrate(&level(100.0, 0.0), &c, 2.0);
        assert!((s.h_ft - 20.0).abs() < 1e-12);
    }

    #[test]
    fn bad_time_step_is_a_no_op() {
        let s = level(100.0, 0.0);
        assert_eq!(integrate(&s, &cmd(1.0, 0.1), 0.0), s);
        assert_eq!(integrate(&s, &cmd(1.0, 0.1), f64::NAN), s);
    }
}
