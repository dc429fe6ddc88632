//! Property tests over random performance models, states, commands and advisories (the
//! strategies of [`crate::strategies`]).

use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::strategies::{
    advisories, command, performance, performance_and_state, turn_advisory, vertical_advisory,
};
use crate::{
    Advisories, AircraftState, Command, DelayModel, PerDimension, Pilot, PilotConfig, integrate,
    step,
};
use std::f64::consts::PI;

fn immediate() -> PilotConfig {
    PilotConfig {
        delay: DelayModel::Fixed {
            first_s: 0.0,
            subsequent_s: 0.0,
        },
        ..PilotConfig::classic()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn headings_stay_wrapped_and_speed_in_envelope(
        (perf, start) in performance_and_state(),
        steps in prop::collection::vec((command(), advisories()), 1..60),
        seed in any::<u64>(),
        markov in any::<bool>(),
    ) {
        let config = if markov { PilotConfig::markov() } else { PilotConfig::classic() };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pilot = Pilot::new(config, &mut rng);
        let mut s = start;
        for (nominal, adv) in &steps {
            pilot.update(adv, 1.0, &mut rng);
            s = integrate(&s, &pilot.command(nominal, &s, &perf), 1.0);
            prop_assert!((-PI..=PI).contains(&s.heading_rad), "heading {}", s.heading_rad);
            prop_assert!(
                s.ground_speed_fps >= perf.min_speed_fps && s.ground_speed_fps <= perf.max_speed_fps,
                "speed {} outside {}..{}", s.ground_speed_fps, perf.min_speed_fps, perf.max_speed_fps
            );
            prop_assert!(s.vertical_rate_fps.abs() <= perf.max_vertical_rate_fps + 1e-12);
        }
    }

    #[test]
    fn no_command_is_a_straight_line_at_constant_speed((perf, start) in performance_and_state(), n in 1usize..120) {
        // Zero acceleration, zero turn, target rate = the current rate: constant 3-D velocity.
        let hold = Command { accel_fps2: 0.0, turn_rate_radps: 0.0, vertical_rate_fps: start.vertical_rate_fps };
        let mut s = start;
        for _ in 0..n {
            s = step(&s, &hold, &perf, 1.0);
        }
        let t = n as f64;
        let scale = 1.0 + start.ground_speed_fps * t;
        prop_assert_eq!(s.ground_speed_fps, start.ground_speed_fps);
        prop_assert_eq!(s.heading_rad, start.heading_rad);
        prop_assert_eq!(s.vertical_rate_fps, start.vertical_rate_fps);
        prop_assert!((s.x_ft - start.x_ft - start.ground_speed_fps * t * start.heading_rad.cos()).abs() < 1e-9 * scale.max(start.x_ft.abs()));
        prop_assert!((s.y_ft - start.y_ft - start.ground_speed_fps * t * start.heading_rad.sin()).abs() < 1e-9 * scale.max(start.y_ft.abs()));
        prop_assert!((s.h_ft - start.h_ft - start.vertical_rate_fps * t).abs() < 1e-9 * (1.0 + start.h_ft.abs() + 100.0 * t));
    }

    #[test]
    fn vertical_response_reaches_target_on_time_without_overshoot(
        (perf, start) in performance_and_state(),
        advisory in vertical_advisory(),
    ) {
        // The pilot holds the current rate nominally; a first advisory is followed after 5 s at
        // g/4 toward the nominal rate clamped into the compliant interval. Expected: the rate
        // stays r0 until t = 5, then moves monotonically to the target, reaching it by
        // t = 5 + ceil(|target - r0| / a), and never passes it.
        let config = PilotConfig::classic();
        let a = config.first_vertical_accel_fps2;
        let mut pilot = Pilot::with_responding(config, PerDimension::splat(true));
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let r0 = start.vertical_rate_fps;
        let lo = perf.clamp_vertical_rate(advisory.min_rate_fps);
        let hi = perf.clamp_vertical_rate(advisory.max_rate_fps).max(lo);
        let target = r0.clamp(lo, hi);
        let reach_s = 5 + ((target - r0).abs() / a - 1e-9).ceil().max(0.0) as usize;
        let nominal = Command { vertical_rate_fps: r0, ..Command::default() };
        let adv = Advisories { vertical: Some(advisory), ..Advisories::NONE };
        let mut s = start;
        let mut previous_gap = (target - r0).abs();
        for t in 1..=(reach_s + 5) {
            pilot.update(&adv, 1.0, &mut rng);
            s = integrate(&s, &pilot.command(&nominal, &s, &perf), 1.0);
            let rate = s.vertical_rate_fps;
            if t <= 5 {
                prop_assert_eq!(rate, r0, "moved before the 5 s delay, t = {}", t);
            }
            let gap = (target - rate).abs();
            prop_assert!(gap <= previous_gap + 1e-12, "moved away from the target at t = {}", t);
            prop_assert!((rate - r0) * (target - r0) >= 0.0 && (rate - r0).abs() <= (target - r0).abs() + 1e-12,
                "overshoot: r0 {} target {} rate {} at t = {}", r0, target, rate, t);
            if t >= reach_s {
                prop_assert_eq!(rate, target, "not at the target by t = {}", t);
            }
            previous_gap = gap;
        }
    }

    #[test]
    fn hovering_rotorcraft_never_turns_before_30_kt(
        perf in performance().prop_filter("hover-capable", |p| p.min_speed_fps == 0.0 && p.advisory_turn_min_speed_fps > 0.0),
        heading in -PI..=PI,
        turn in turn_advisory(),
        nominals in prop::collection::vec(command(), 1..80),
    ) {
        let start = AircraftState { heading_rad: heading, h_ft: 500.0, ..AircraftState::default() };
        let mut pilot = Pilot::with_responding(immediate(), PerDimension::splat(true));
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let adv = Advisories { horizontal: Some(turn), ..Advisories::NONE };
        let gate = perf.advisory_turn_min_speed_fps;
        let mut s = start;
        for nominal in &nominals {
            pilot.update(&adv, 1.0, &mut rng);
            s = integrate(&s, &pilot.command(nominal, &s, &perf), 1.0);
            if s.ground_speed_fps < gate {
                prop_assert_eq!(s.heading_rad, heading, "turned at {} ft/s < {}", s.ground_speed_fps, gate);
            } else {
                break;
            }
        }
    }

    #[test]
    fn one_step_equals_substeps((perf, start) in performance_and_state(), c in command(), n in 2usize..9) {
        // The integrator is exact for piecewise-constant commands: splitting a second changes
        // nothing beyond rounding.
        let fc = perf.nominal_command(&c);
        let one = integrate(&start, &fc, 1.0);
        let mut s = start;
        for _ in 0..n {
            s = integrate(&s, &fc, 1.0 / n as f64);
        }
        let tol = 1e-9 * (1.0 + start.x_ft.abs() + start.y_ft.abs() + start.h_ft.abs() + start.ground_speed_fps);
        prop_assert!((one.x_ft - s.x_ft).abs() < tol && (one.y_ft - s.y_ft).abs() < tol && (one.h_ft - s.h_ft).abs() < tol);
        prop_assert!((one.ground_speed_fps - s.ground_speed_fps).abs() < 1e-9);
        prop_assert!((one.vertical_rate_fps - s.vertical_rate_fps).abs() < 1e-9);
        let dh = crate::wrap_angle_rad(one.heading_rad - s.heading_rad);
        prop_assert!(dh.abs() < 1e-12);
    }

    #[test]
    fn pilot_is_deterministic_given_its_stream(
        (perf, start) in performance_and_state(),
        steps in prop::collection::vec((command(), advisories()), 1..40),
        seed in any::<u64>(),
    ) {
        let config = PilotConfig::markov().with_system_non_response(0.3, 3);
        let run = || {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut pilot = Pilot::new(config, &mut rng);
            let mut s = start;
            for (nominal, adv) in &steps {
                pilot.update(adv, 1.0, &mut rng);
                s = integrate(&s, &pilot.command(nominal, &s, &perf), 1.0);
            }
            (s, pilot.status())
        };
        let (a, b) = (run(), run());
        prop_assert_eq!(a.0, b.0);
        prop_assert_eq!(a.1, b.1);
    }
}
