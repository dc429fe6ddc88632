//! proptest strategies for aircraft states, commands, performance models and advisories
//! (feature `proptest`), for reuse by other crates' property tests.

use std::f64::consts::PI;

use proptest::prelude::*;

use crate::advisory::{Advisories, SpeedAdvisory, TurnAdvisory, VerticalAdvisory};
use crate::performance::Performance;
use crate::state::{AircraftKind, AircraftState, Command};
use crate::units::{FPS_PER_KT, G_FPS2, SPEED_ADVISORY_ACCEL_FPS2};

/// One of the presets ([`Performance::fixed_wing`], [`Performance::rotorcraft`],
/// [`Performance::aam_ownship`]) or a random valid custom model.
pub fn performance() -> impl Strategy<Value = Performance> {
    prop_oneof![
        Just(Performance::fixed_wing()),
        Just(Performance::rotorcraft()),
        Just(Performance::aam_ownship()),
        custom_performance(),
    ]
}

/// A random valid performance model.
pub fn custom_performance() -> impl Strategy<Value = Performance> {
    (
        any::<bool>(),
        0.0..150.0_f64,
        20.0..800.0_f64,
        10.0..120.0_f64,
        1.0..40.0_f64,
        0.0..10.0_f64,
        0.0..60.0_f64,
    )
        .prop_map(|(rotor, min, span, vmax, vacc, turn_deg, gate)| {
            let max_speed = min + span;
            Performance {
                kind: if rotor {
                    AircraftKind::Rotorcraft
                } else {
                    AircraftKind::FixedWing
                },
                min_speed_fps: if rotor { 0.0 } else { min },
                max_speed_fps: max_speed,
                max_vertical_rate_fps: vmax,
                nominal_vertical_accel_fps2: vacc,
                max_turn_rate_radps: turn_deg.to_radians(),
                nominal_turn_min_speed_fps: if rotor { 0.1 } else { 0.0 },
                advisory_turn_min_speed_fps: if rotor { gate.min(max_speed) } else { 0.0 },
                advisory_turn_accel_fps2: SPEED_ADVISORY_ACCEL_FPS2,
            }
        })
}

/// A state inside `performance`'s envelope: position within 20 NM / 0..50,000 ft, speed within
/// the speed envelope, heading in `[-pi, pi]`, vertical rate within the maximum.
pub fn state_within(performance: Performance) -> impl Strategy<Value = AircraftState> {
    let rate = performance.max_vertical_rate_fps;
    (
        -120_000.0..120_000.0_f64,
        -120_000.0..120_000.0_f64,
        0.0..50_000.0_f64,
        performance.min_speed_fps..=performance.max_speed_fps,
        -PI..=PI,
        -rate..=rate,
    )
        .prop_map(
            |(x_ft, y_ft, h_ft, ground_speed_fps, heading_rad, vertical_rate_fps)| AircraftState {
                x_ft,
                y_ft,
                h_ft,
                ground_speed_fps,
                heading_rad,
                vertical_rate_fps,
            },
        )
}

/// A performance model and a state inside its envelope.
pub fn performance_and_state() -> impl Strategy<Value = (Performance, AircraftState)> {
    performance().prop_flat_map(|p| (Just(p), state_within(p)))
}

/// Any plausible state of a fixed-wing aircraft (speed 0..1100 ft/s, rates +-100 ft/s).
pub fn aircraft_state() -> impl Strategy<Value = AircraftState> {
    state_within(Performance {
        min_speed_fps: 0.0,
        max_speed_fps: 1100.0,
        ..Performance::fixed_wing()
    })
}

/// An encounter-model-like command: along-path acceleration +-5 kt/s, target vertical rate
/// +-6000 ft/min, turn rate +-10 deg/s (beyond the presets' limits, to exercise them).
pub fn command() -> impl Strategy<Value = Command> {
    let accel = 5.0 * FPS_PER_KT;
    (-accel..=accel, -100.0..=100.0_f64, -10.0..=10.0_f64).prop_map(
        |(accel_fps2, vertical_rate_fps, turn_deg)| Command {
            accel_fps2,
            vertical_rate_fps,
            turn_rate_radps: turn_deg.to_radians(),
        },
    )
}

/// A speed advisory: the paper's SA / SD or maintain, or another magnitude up to g/4.
pub fn speed_advisory() -> impl Strategy<Value = SpeedAdvisory> {
    prop_oneof![
        Just(SpeedAdvisory::ACCELERATE),
        Just(SpeedAdvisory::DECELERATE),
        Just(SpeedAdvisory::Maintain),
        (0.1..G_FPS2 / 4.0).prop_map(SpeedAdvisory::Accelerate),
        (0.1..G_FPS2 / 4.0).prop_map(SpeedAdvisory::Decelerate),
    ]
}

/// A turn advisory: +-1.5 or +-3 deg/s, or any rate within +-6 deg/s.
pub fn turn_advisory() -> impl Strategy<Value = TurnAdvisory> {
    prop_oneof![
        prop::sample::select(vec![1.5, -1.5, 3.0, -3.0]).prop_map(TurnAdvisory::from_deg_per_s),
        (-6.0..6.0_f64).prop_map(TurnAdvisory::from_deg_per_s),
    ]
}

/// A vertical advisory: the VerticalCAS set (DNC, DND, climb / descend 1500 and 2500 ft/min) or
/// a random one-sided interval.
pub fn vertical_advisory() -> impl Strategy<Value = VerticalAdvisory> {
    prop_oneof![
        Just(VerticalAdvisory::do_not_climb()),
        Just(VerticalAdvisory::do_not_descend()),
        Just(VerticalAdvisory::climb_at_least(25.0)),
        Just(VerticalAdvisory::descend_at_least(25.0)),
        Just(VerticalAdvisory::climb_at_least(2500.0 / 60.0)),
        Just(VerticalAdvisory::descend_at_least(2500.0 / 60.0)),
        (-40.0..40.0_f64).prop_map(VerticalAdvisory::climb_at_least),
        (-40.0..40.0_f64).prop_map(|r| VerticalAdvisory {
            min_rate_fps: f64::NEG_INFINITY,
            max_rate_fps: r
        }),
    ]
}

/// Advisories in any subset of the three dimensions.
pub fn advisories() -> impl Strategy<Value = Advisories> {
    (
        proptest::option::of(speed_advisory()),
        proptest::option::of(turn_advisory()),
        proptest::option::of(vertical_advisory()),
    )
        .prop_map(|(speed, horizontal, vertical)| Advisories {
            speed,
            horizontal,
            vertical,
        })
}
