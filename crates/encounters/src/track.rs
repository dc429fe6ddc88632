//! Flying an encounter track: every encounter of this crate is constructed by flying its commands
//! with the dynamics crate's point-mass integrator ([`casx_dynamics::fly_nominal`] within
//! [`Performance::for_kind`]), the same integration the simulator uses, so the nominal geometry
//! recorded at TCA is what the simulator reproduces without a CAS.
//!
//! (That integrator holds the along-path acceleration and turn rate constant within each second
//! and integrates the arc exactly; the vertical rate moves toward the commanded one at the
//! performance model's nominal vertical acceleration. MIT LL's and SISLES's models instead take
//! 1 s Euler steps with instant vertical-rate changes: see the LLCEM validation test.)

use casx_dynamics::{AircraftState, Command, Performance, fly_nominal};

use crate::encounter::EncounterTrack;
use crate::units::wrap_pi;

/// The 1 Hz states (`t = 0..=commands.len()`) of a track flown with its kind's performance model.
pub fn fly(track: &EncounterTrack) -> Vec<AircraftState> {
    fly_nominal(
        &track.initial,
        &track.commands,
        &Performance::for_kind(track.kind),
    )
}

/// The states of `initial` under `commands` for aircraft `kind`, up to and including second
/// `until` (clamped to the track length).
pub fn fly_until(track: &EncounterTrack, until: usize) -> Vec<AircraftState> {
    let k = until.min(track.commands.len());
    fly_nominal(
        &track.initial,
        &track.commands[..k],
        &Performance::for_kind(track.kind),
    )
}

impl EncounterTrack {
    /// The 1 Hz states of the track (`commands.len() + 1` of them), see [`fly`].
    pub fn states(&self) -> Vec<AircraftState> {
        fly(self)
    }
}

/// Rigidly moves a state: rotate the horizontal plane by `angle` (rad, counter-clockwise) about
/// `pivot` (x, y), then translate by `shift` (x, y, h). The integrator is invariant under this
/// motion (speeds, rates and the commands do not change), so a track whose initial state is moved
/// flies the moved trajectory.
pub fn move_rigidly(
    state: &AircraftState,
    pivot: (f64, f64),
    angle: f64,
    shift: (f64, f64, f64),
) -> AircraftState {
    let (s, c) = angle.sin_cos();
    let (px, py) = (state.x_ft - pivot.0, state.y_ft - pivot.1);
    AircraftState {
        x_ft: pivot.0 + c * px - s * py + shift.0,
        y_ft: pivot.1 + s * px + c * py + shift.1,
        h_ft: state.h_ft + shift.2,
        heading_rad: wrap_pi(state.heading_rad + angle),
        ..*state
    }
}

/// A track of `steps` seconds with constant commands.
pub fn constant_track(
    kind: casx_dynamics::AircraftKind,
    initial: AircraftState,
    command: Command,
    steps: usize,
) -> EncounterTrack {
    EncounterTrack {
        kind,
        initial,
        commands: vec![command; steps],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use casx_dynamics::AircraftKind;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    #[test]
    fn straight_level_track_is_a_line() {
        // 10 s at 200 ft/s heading north from (1, 2, 3000): ends at (1, 2002, 3000).
        let t = constant_track(
            AircraftKind::FixedWing,
            AircraftState {
                x_ft: 1.0,
                y_ft: 2.0,
                h_ft: 3000.0,
                ground_speed_fps: 200.0,
                heading_rad: PI / 2.0,
                vertical_rate_fps: 0.0,
            },
            Command::default(),
            10,
        );
        let s = t.states();
        assert_eq!(s.len(), 11);
        assert!(
            (s[10].x_ft - 1.0).abs() < 1e-9
                && (s[10].y_ft - 2002.0).abs() < 1e-9
                && s[10].h_ft == 3000.0
        );
    }

    proptest! {
        #[test]
        fn rigid_motion_commutes_with_flying(angle in -PI..PI, sx in -1e4..1e4f64, sh in -1e4..1e4f64,
                                             turns in proptest::collection::vec(-0.1..0.1f64, 1..30),
                                             climbs in proptest::collection::vec(-50.0..50.0f64, 30)) {
            let initial = AircraftState { ground_speed_fps: 150.0, h_ft: 5000.0, ..Default::default() };
            let commands: Vec<Command> = turns.iter().zip(&climbs)
                .map(|(&w, &c)| Command { turn_rate_radps: w, accel_fps2: 0.5, vertical_rate_fps: c })
                .collect();
            let track = EncounterTrack { kind: AircraftKind::FixedWing, initial, commands };
            let states = track.states();
            let pivot = (states[states.len() / 2].x_ft, states[states.len() / 2].y_ft);
            let moved = EncounterTrack { initial: move_rigidly(&initial, pivot, angle, (sx, 0.0, sh)), ..track.clone() };
            for (s, m) in states.iter().zip(&moved.states()) {
                let e = move_rigidly(s, pivot, angle, (sx, 0.0, sh));
                prop_assert!((e.x_ft - m.x_ft).abs() < 1e-6 && (e.y_ft - m.y_ft).abs() < 1e-6);
                prop_assert!((e.h_ft - m.h_ft).abs() < 1e-6);
                prop_assert!(wrap_pi(e.heading_rad - m.heading_rad).abs() < 1e-9);
            }
        }
    }
}
