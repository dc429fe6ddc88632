//! Hand-derived known answers for the integrator and the pilot together.

use std::f64::consts::PI;

use casx_dynamics::units::{
    FIRST_VERTICAL_ACCEL_FPS2, FPS_PER_KT, G_FPS2, ROTORCRAFT_TURN_SPEED_FPS,
    SPEED_ADVISORY_ACCEL_FPS2,
};
use casx_dynamics::{
    Advisories, AircraftState, Command, PerDimension, Performance, Pilot, PilotConfig,
    SpeedAdvisory, TurnAdvisory, VerticalAdvisory, integrate, step,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Fly `seconds` 1 Hz steps with the same advisories and nominal command; returns the states at
/// t = 0..=seconds.
fn fly(
    pilot: &mut Pilot,
    perf: &Performance,
    start: AircraftState,
    nominal: Command,
    advisories: Advisories,
    seconds: usize,
) -> Vec<AircraftState> {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut states = vec![start];
    let mut s = start;
    for _ in 0..seconds {
        pilot.update(&advisories, 1.0, &mut rng);
        s = integrate(&s, &pilot.command(&nominal, &s, perf), 1.0);
        states.push(s);
    }
    states
}

#[test]
fn quarter_g_climb_after_five_seconds() {
    // Level flight, CL1500 issued at t = 0. Classic pilot: nothing for 5 s, then +g/4 = 8.0435
    // ft/s^2 from 0 to 25 ft/s, reached at t = 5 + 25 / 8.0435 = 8.10810 s. Altitude at t = 10:
    // the ramp gains 25^2 / (2 * 8.0435) = 38.85124 ft, then (10 - 8.10810) s at 25 ft/s =
    // 47.29751 ft: 86.14875 ft in all.
    let perf = Performance::fixed_wing();
    let mut pilot = Pilot::with_responding(PilotConfig::classic(), PerDimension::splat(true));
    let start = AircraftState {
        ground_speed_fps: 200.0,
        h_ft: 5000.0,
        ..AircraftState::default()
    };
    let adv = Advisories {
        vertical: Some(VerticalAdvisory::climb_at_least(25.0)),
        ..Advisories::NONE
    };
    let states = fly(&mut pilot, &perf, start, Command::default(), adv, 12);
    let a = FIRST_VERTICAL_ACCEL_FPS2;
    assert!((a - 8.0435).abs() < 1e-12);
    for t in 0..=5 {
        assert_eq!(states[t].h_ft, 5000.0, "t = {t}");
        assert_eq!(states[t].vertical_rate_fps, 0.0, "t = {t}");
    }
    // t = 6, 7, 8: rate 8.0435 * (t - 5), altitude 0.5 * 8.0435 * (t - 5)^2 until the ramp ends.
    for t in 6..=8 {
        let dt = (t - 5) as f64;
        assert!(
            (states[t].vertical_rate_fps - a * dt).abs() < 1e-12,
            "t = {t}"
        );
        assert!(
            (states[t].h_ft - 5000.0 - 0.5 * a * dt * dt).abs() < 1e-9,
            "t = {t}"
        );
    }
    let t_reach = 5.0 + 25.0 / a;
    assert!((t_reach - 8.108_10).abs() < 1e-5);
    assert_eq!(states[9].vertical_rate_fps, 25.0);
    let gain = 25.0 * 25.0 / (2.0 * a) + 25.0 * (10.0 - t_reach);
    assert!((gain - 86.148_75).abs() < 1e-4);
    assert!((states[10].h_ft - 5000.0 - gain).abs() < 1e-9);
    // Level flight continues: 200 ft/s east for 12 s.
    assert!((states[12].x_ft - 2400.0).abs() < 1e-9 && states[12].y_ft.abs() < 1e-9);
}

#[test]
fn hovering_rotorcraft_turn_advisory() {
    // A rotorcraft hovering heading north gets a 3 deg/s left turn at t = 0 with no response
    // delay. It accelerates at 0.0625 g = 2.010875 ft/s^2 to 30 kt = 50.634297 ft/s, reached at
    // t1 = 50.634297 / 2.010875 = 25.18023 s, covering 50.634297^2 / (2 * 2.010875) = 637.4916 ft
    // north without turning; then turns at 3 deg/s at constant speed (nominal accel 0).
    // At t = 30 it has turned (30 - t1) * 3 = 14.4593 deg.
    let perf = Performance::rotorcraft();
    let zero = PilotConfig {
        delay: casx_dynamics::DelayModel::Fixed {
            first_s: 0.0,
            subsequent_s: 0.0,
        },
        ..PilotConfig::classic()
    };
    let mut pilot = Pilot::with_responding(zero, PerDimension::splat(true));
    let start = AircraftState {
        heading_rad: PI / 2.0,
        h_ft: 300.0,
        ..AircraftState::default()
    };
    let adv = Advisories {
        horizontal: Some(TurnAdvisory::from_deg_per_s(3.0)),
        ..Advisories::NONE
    };
    let states = fly(&mut pilot, &perf, start, Command::default(), adv, 30);
    let a = SPEED_ADVISORY_ACCEL_FPS2;
    let gate = ROTORCRAFT_TURN_SPEED_FPS;
    let t1 = gate / a;
    assert!((t1 - 25.180_23).abs() < 1e-5);
    for (t, s) in states.iter().enumerate().take(26) {
        assert_eq!(s.heading_rad, PI / 2.0, "no turn before 30 kt, t = {t}");
        let v = (a * t as f64).min(gate);
        assert!((s.ground_speed_fps - v).abs() < 1e-9, "t = {t}");
        assert!(s.x_ft.abs() < 1e-9);
    }
    assert!((states[25].y_ft - 0.5 * a * 625.0).abs() < 1e-9);
    let turned = (30.0 - t1) * 3.0_f64.to_radians();
    assert!((turned.to_degrees() - 14.459_3).abs() < 1e-4);
    assert!((states[30].heading_rad - (PI / 2.0 + turned)).abs() < 1e-12);
    assert!((states[30].ground_speed_fps - gate).abs() < 1e-12);
    // Position at t = 30: straight ramp 637.4916 ft north, then an arc of radius R = v / omega
    // through `turned` from heading north (left = toward -x): dx = -R (1 - cos), dy = R sin.
    let ramp = gate * gate / (2.0 * a);
    assert!((ramp - 637.491_6).abs() < 1e-4);
    let r = gate / 3.0_f64.to_radians();
    assert!((states[30].x_ft + r * (1.0 - turned.cos())).abs() < 1e-8);
    assert!((states[30].y_ft - ramp - r * turned.sin()).abs() < 1e-8);
}

#[test]
fn speed_advisory_decelerates_within_envelope() {
    // AAM ownship at 60 ft/s, SD issued at t = 0, classic delay 5 s: 55 s later it would be at
    // 60 - 2.010875 * 55 < 50, so it stops at the 50 ft/s envelope minimum, reached at
    // t = 5 + 10 / 2.010875 = 9.97296 s. Distance by t = 20: 60 * 5 + (60 + 50) / 2 * 4.97296 +
    // 50 * (20 - 9.97296) = 300 + 273.51280 + 501.35200 = 1074.86480 ft.
    let perf = Performance::aam_ownship();
    let mut pilot = Pilot::with_responding(PilotConfig::classic(), PerDimension::splat(true));
    let start = AircraftState {
        ground_speed_fps: 60.0,
        ..AircraftState::default()
    };
    let adv = Advisories {
        speed: Some(SpeedAdvisory::DECELERATE),
        ..Advisories::NONE
    };
    let states = fly(&mut pilot, &perf, start, Command::default(), adv, 20);
    let t_min = 5.0 + 10.0 / SPEED_ADVISORY_ACCEL_FPS2;
    assert!((t_min - 9.972_96).abs() < 1e-5);
    let d = 300.0 + 55.0 * (t_min - 5.0) + 50.0 * (20.0 - t_min);
    assert!((d - 1_074.864_8).abs() < 1e-3);
    assert!((states[20].x_ft - d).abs() < 1e-9, "{}", states[20].x_ft);
    assert_eq!(states[20].ground_speed_fps, 50.0);
}

#[test]
fn nominal_commands_within_limits() {
    // Fixed-wing at 100 kt asked to turn at 10 deg/s (limit 8) and climb at 200 ft/s (limit 100)
    // for 1 s: heading +8 deg; the rate ramps at g/2 = 16.087 ft/s^2, so after 1 s it is 16.087
    // ft/s and the altitude gain is 16.087 / 2 = 8.0435 ft.
    let perf = Performance::fixed_wing();
    let s0 = AircraftState {
        ground_speed_fps: 100.0 * FPS_PER_KT,
        ..AircraftState::default()
    };
    let c = Command {
        accel_fps2: 0.0,
        vertical_rate_fps: 200.0,
        turn_rate_radps: 10.0_f64.to_radians(),
    };
    let s1 = step(&s0, &c, &perf, 1.0);
    assert!((s1.heading_rad - 8.0_f64.to_radians()).abs() < 1e-15);
    assert!((s1.vertical_rate_fps - G_FPS2 / 2.0).abs() < 1e-12);
    assert!((s1.h_ft - G_FPS2 / 4.0).abs() < 1e-12);
    // After 10 s the rate is capped at 100 ft/s.
    let mut s = s0;
    for _ in 0..10 {
        s = step(&s, &c, &perf, 1.0);
    }
    assert_eq!(s.vertical_rate_fps, 100.0);
}
