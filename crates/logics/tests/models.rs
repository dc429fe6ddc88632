//! Reward and transition functions of the reference configurations against hand-computed values.

use std::f64::consts::PI;

use casx_logics::presets::preset_config;
use casx_logics::{HorizontalMdp, LogicConfig, SpeedMdp, VerticalMdp};
use casx_mdp::model::{Reward, SuccessorSample, Transition};

fn hcas() -> HorizontalMdp {
    match preset_config("hcas-v6").unwrap() {
        LogicConfig::Horizontal(c) => HorizontalMdp::new(c).unwrap(),
        _ => unreachable!(),
    }
}

fn dasc() -> VerticalMdp {
    match preset_config("vcas-dasc").unwrap() {
        LogicConfig::Vertical(c) => VerticalMdp::new(c).unwrap(),
        _ => unreachable!(),
    }
}

fn speed() -> SpeedMdp {
    match preset_config("speed").unwrap() {
        LogicConfig::Speed(c) => SpeedMdp::new(c).unwrap(),
        _ => unreachable!(),
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn hcas_rewards_by_hand() {
    let m = hcas();
    // Head-on at 1000 ft, 200 ft/s each (actions COC=0 WL=1 WR=2 SL=3 SR=4).
    let s = |prev: f64| [1000.0, 0.0, PI, 200.0, 200.0, prev];
    // COC from COC at tau = 0: NMAC term -exp(-(1000-500)/500) = -exp(-1); closing 400 ft/s so
    // tCPA = 2.5 s, dCPA = 0: COC term -1e-2 * exp(0) * exp(-0.25) / 1.
    let expected = -(-1.0f64).exp() - 1e-2 * (-0.25f64).exp();
    assert!(
        close(m.reward(&s(0.0), 0, 0), expected, 1e-12),
        "{}",
        m.reward(&s(0.0), 0, 0)
    );
    // Same at tau > 0: no NMAC term.
    assert!(close(
        m.reward(&s(0.0), 0, 5),
        -1e-2 * (-0.25f64).exp(),
        1e-12
    ));
    // COC after WL: the COC term is divided by the factor 0.1.
    assert!(close(
        m.reward(&s(1.0), 0, 5),
        -1e-1 * (-0.25f64).exp(),
        1e-12
    ));
    // First alert WL from COC: -5e-4 (alert) - 1e-3 (strengthening).
    assert!(close(m.reward(&s(0.0), 1, 5), -1.5e-3, 1e-15));
    // WL -> SR: factor 0.1: -5e-5 - 2e-4 (strong) - 5e-2 (reversal).
    assert!(close(m.reward(&s(1.0), 4, 5), -0.05025, 1e-15));
    // WL -> SL: -5e-5 - 2e-4 - 1e-3 (strengthening).
    assert!(close(m.reward(&s(1.0), 3, 5), -1.25e-3, 1e-15));
    // SL -> WL: -5e-5 - 2e-4 (weakening).
    assert!(close(m.reward(&s(3.0), 1, 5), -2.5e-4, 1e-15));
    // WL -> WL: -5e-5 only.
    assert!(close(m.reward(&s(1.0), 1, 5), -5e-5, 1e-15));
    // Inside the NMAC radius at tau = 0, any advisory: -1 - 5e-4 - 1e-3.
    assert!(close(
        m.reward(&[400.0, 0.0, PI, 200.0, 200.0, 0.0], 1, 0),
        -1.0015,
        1e-12
    ));
}

fn samples(t: &impl Transition, state: &[f64], action: usize) -> Vec<SuccessorSample> {
    let mut out = Vec::new();
    t.successors(state, action, &mut out);
    out
}

#[test]
fn hcas_transitions_by_hand() {
    let m = hcas();
    // Head-on at 1000 ft, previous advisory COC, new advisory WL: the COC turn sigma points are
    // flown (one-step lag). Both move 200 ft: range 600 ft.
    let out = samples(&m, &[1000.0, 0.0, PI, 200.0, 200.0, 0.0], 1);
    assert_eq!(out.len(), 9);
    assert!(close(out.iter().map(|s| s.weight).sum::<f64>(), 1.0, 1e-12));
    // Sample 0: no turns, weight 0.34 * 0.34.
    let s0 = out[0];
    assert!(close(s0.weight, 0.1156, 1e-15));
    assert!(
        close(s0.point[0], 600.0, 1e-9)
            && close(s0.point[1], 0.0, 1e-9)
            && close(s0.point[2], PI, 1e-12)
    );
    assert_eq!(
        s0.point[5], 1.0,
        "the new advisory becomes the previous advisory"
    );
    // Sample 3: ownship +1.5 deg/s, intruder 0: theta' = -1.5 deg, psi' = pi - 1.5 deg.
    let s3 = out[3];
    let turn = 1.5 * PI / 180.0;
    assert!(close(s3.weight, 0.33 * 0.34, 1e-15));
    assert!(close(s3.point[1], -turn, 1e-9) && close(s3.point[2], PI - turn, 1e-12));
    // Sample 1: intruder +1.5 deg/s: psi' = pi + 1.5 deg wraps to -pi + 1.5 deg.
    assert!(close(out[1].point[2], -PI + turn, 1e-12));
    // Previous advisory SL: the ownship flies 3, 4, 2 deg/s with 0.5, 0.25, 0.25.
    let out = samples(&m, &[1000.0, 0.0, PI, 200.0, 200.0, 3.0], 0);
    assert!(close(out[0].weight, 0.5 * 0.34, 1e-15));
    assert!(close(out[0].point[2], PI - 3.0 * PI / 180.0, 1e-12));
    assert!(close(out[3].point[2], PI - 4.0 * PI / 180.0, 1e-12));
    assert!(m.action_changes_only_discrete_axes());
}

#[test]
fn dasc_transitions_by_hand() {
    let m = dasc();
    let g = 32.2;
    // Level, co-altitude, previous COC: ownship sigma points 0, -g/3, +g/3; intruder 0, -g/8, +g/8.
    let out = samples(&m, &[0.0, 0.0, 0.0, 0.0], 4);
    assert_eq!(out.len(), 9);
    // Sample (own -g/3, intruder +g/8) is index 1 * 3 + 2 = 5:
    // h' = 0 - 0 - 0.5 (-g/3) + 0 + 0.5 (g/8) = g/6 + g/16.
    let s = out[5];
    assert!(close(s.weight, 0.33 * 0.33, 1e-15));
    assert!(
        close(s.point[0], g / 6.0 + g / 16.0, 1e-12),
        "{}",
        s.point[0]
    );
    assert!(close(s.point[1], -g / 3.0, 1e-12) && close(s.point[2], g / 8.0, 1e-12));
    assert_eq!(s.point[3], 4.0);
    // At the +-100 ft/s edges COC and the intruder do not accelerate: h' = 0 - 100 + (-100).
    for s in samples(&m, &[0.0, 100.0, -100.0, 0.0], 0) {
        assert_eq!(
            (s.point[0], s.point[1], s.point[2]),
            (-200.0, 100.0, -100.0)
        );
    }
    // Previous DNC (non-compliant for rates in (0, 100)) at +10 ft/s: -g/3 would overshoot 0 and
    // is clipped to -10 (new rate 0); the wrong-way point +g/3 gives 10 + g/3.
    let out = samples(&m, &[0.0, 10.0, 0.0, 1.0], 0);
    assert!(close(out[0].point[1], 0.0, 1e-12));
    assert!(
        close(out[0].point[0], -10.0 + 5.0, 1e-12),
        "h' = -10 - 0.5 (-10) = -5"
    );
    assert!(close(out[6].point[1], 10.0 + g / 3.0, 1e-12));
    // Previous DNC while already descending (compliant): no acceleration at all.
    for s in samples(&m, &[0.0, -5.0, 0.0, 1.0], 0) {
        assert_eq!(s.point[1], -5.0);
    }
}

#[test]
fn dasc_rewards_by_hand() {
    let m = dasc();
    // Co-altitude, level, COC -> COC at tau = 0: collision -1.5, COC near a conflict -0.5,
    // COC bonus +1e-9.
    assert!(close(
        m.reward(&[0.0, 0.0, 0.0, 0.0], 0, 0),
        -2.0 + 1e-9,
        1e-12
    ));
    // COC -> CL1500 (index 4) at tau = 10: collision -1.5 exp(-10/3); corrective (0 in
    // (-100, 25)) -1e-5; strengthening -5e-3; low closure -2.3e-5; rate change 25 ft/s * 3e-5.
    let expected = -1.5 * (-10.0f64 / 3.0).exp() - 1e-5 - 5e-3 - 2.3e-5 - 25.0 * 3e-5;
    assert!(close(
        m.reward(&[0.0, 0.0, 0.0, 0.0], 4, 10),
        expected,
        1e-12
    ));
    // COC -> SCL1500 is not an allowed transition: the same terms (strengthening, corrective,
    // dV = 25) plus -10.
    let expected = -1.5 * (-10.0f64 / 3.0).exp() - 10.0 - 1e-5 - 5e-3 - 2.3e-5 - 25.0 * 3e-5;
    assert!(close(
        m.reward(&[0.0, 0.0, 0.0, 0.0], 6, 10),
        expected,
        1e-12
    ));
    // Ending CL1500 with the intruder 1000 ft above, closing 20 ft/s, at tau = 20:
    // h at tau = 1000 + (0 - 20) * 20 = 600: -exp(-600/100) exp(-2); collision -1.5 exp(-5) exp(-20/3).
    let expected =
        -1.5 * (-5.0f64).exp() * (-20.0f64 / 3.0).exp() - (-6.0f64).exp() * (-2.0f64).exp() + 1e-9;
    assert!(close(
        m.reward(&[1000.0, 20.0, 0.0, 4.0], 0, 20),
        expected,
        1e-12
    ));
}

#[test]
fn speed_transitions_and_rewards_by_hand() {
    let m = speed();
    let accel = 0.0625 * 32.174;
    let dv = accel * 10.0;
    let dv1 = 3.0f64.sqrt() * 3.64;
    // Head-on 5000 ft, both 100 ft/s. A non-COC speed response is deterministic, so 3 noisy
    // variables (own heading, intruder speed, intruder heading) give 6 sigma points of weight
    // 1/6 at +-sqrt(3) sd. The pilot delay (5 s for a first advisory, 3 s for a change, none when
    // the advisory continues) shortens the new response in the step that issues it: during a
    // first advisory's delay the ownship keeps its speed, during a change's it keeps flying the
    // previous advisory (SD's deceleration, SA's acceleration). By hand, as
    // (previous, action, speed after the step, distance the ownship flies):
    let cases = [
        // SA continued: 100 + 10a; 1000 + 50a.
        (2.0, 2, 100.0 + dv, 1000.0 + 0.5 * dv * 10.0),
        // SA first: 5 s at 100, then 5 s of a: 100 + 5a; 500 + (100 + 100 + 5a) / 2 * 5.
        (
            0.0,
            2,
            100.0 + 5.0 * accel,
            500.0 + 0.5 * (200.0 + 5.0 * accel) * 5.0,
        ),
        // SD reversed to SA: 3 s of -a (to 100 - 3a), then 7 s of +a (to 100 + 4a).
        (
            1.0,
            2,
            100.0 + 4.0 * accel,
            0.5 * (200.0 - 3.0 * accel) * 3.0 + 0.5 * (200.0 + accel) * 7.0,
        ),
        // SA changed to MA: 3 s more of +a, then the speed 100 + 3a is held.
        (
            2.0,
            3,
            100.0 + 3.0 * accel,
            0.5 * (200.0 + 3.0 * accel) * 3.0 + (100.0 + 3.0 * accel) * 7.0,
        ),
    ];
    for (prev, action, speed, own) in cases {
        let out = samples(&m, &[5000.0, 0.0, PI, 100.0, 100.0, prev], action);
        assert_eq!(out.len(), 6);
        for s in &out {
            assert!(close(s.weight, 1.0 / 6.0, 1e-15));
            assert!(
                close(s.point[3], speed, 1e-12),
                "prev {prev} action {action}: speed {} vs {speed}",
                s.point[3]
            );
            assert_eq!(s.point[5], action as f64);
        }
        // The intruder-speed point +sqrt(3) 3.64: both fly straight; the intruder flies
        // 10 (100 + dv1 / 2).
        let s = out
            .iter()
            .find(|s| close(s.point[4], 100.0 + dv1, 1e-9))
            .expect("intruder speed point");
        let expected_r = 5000.0 - own - 10.0 * (100.0 + dv1 / 2.0);
        assert!(
            close(s.point[0], expected_r, 1e-9),
            "prev {prev} action {action}: {} vs {expected_r}",
            s.point[0]
        );
        assert!(close(s.point[1], 0.0, 1e-9) && close(s.point[2].abs(), PI, 1e-9));
    }
    assert!(close(
        5000.0 - 1000.0 - 0.5 * dv * 10.0 - 10.0 * (100.0 + dv1 / 2.0),
        5000.0 - 10.0 * (100.0 + dv / 2.0) - 10.0 * (100.0 + dv1 / 2.0),
        1e-9
    ));
    // COC: 4 noisy variables, 8 points of 1/8, own speed +-2 * 1.64.
    let out = samples(&m, &[5000.0, 0.0, PI, 100.0, 100.0, 0.0], 0);
    assert_eq!(out.len(), 8);
    let speeds: Vec<f64> = out.iter().map(|s| s.point[3]).collect();
    assert!(
        speeds.iter().any(|v| close(*v, 103.28, 1e-9))
            && speeds.iter().any(|v| close(*v, 96.72, 1e-9))
    );
    // SD at the bottom of the envelope (0 ft/s, hovering) stays at 0: the ownship does not move.
    // SD from 10 ft/s (a first advisory: 5 s at 10 ft/s, then -2.01 ft/s^2 until it stops at 0)
    // is clamped at 0 after the step; its distance uses the clamped speed change.
    let out = samples(&m, &[5000.0, 0.0, PI, 0.0, 0.0, 0.0], 1);
    let straight = out
        .iter()
        .find(|s| s.point[4] > 0.0)
        .expect("intruder speed point");
    assert_eq!(straight.point[3], 0.0);
    assert!(close(straight.point[0], 5000.0 - 10.0 * dv1 / 2.0, 1e-9));
    let out = samples(&m, &[5000.0, 0.0, PI, 10.0, 0.0, 0.0], 1);
    let straight = out
        .iter()
        .find(|s| s.point[4] > 0.0)
        .expect("intruder speed point");
    assert_eq!(straight.point[3], 0.0);
    assert!(close(
        straight.point[0],
        5000.0 - (100.0 - 0.5 * 10.0 * 5.0) - 10.0 * dv1 / 2.0,
        1e-9
    ));
    assert!(!m.action_changes_only_discrete_axes());
    // Rewards (COC=0 SD=1 SA=2 MA=3): SD -> SA reverses (factor 0.1): -5e-5 - 5e-2;
    // SD -> MA weakens: -5e-5 - 2e-4; COC -> MA strengthens: -5e-4 - 1e-3.
    let st = |prev: f64| [20000.0, 0.0, PI, 100.0, 100.0, prev];
    assert!(close(m.reward(&st(1.0), 2, 3), -0.05005, 1e-15));
    assert!(close(m.reward(&st(1.0), 3, 3), -2.5e-4, 1e-15));
    assert!(close(m.reward(&st(0.0), 3, 3), -1.5e-3, 1e-15));
}

#[test]
fn xu_rewards_are_constant_from_layer_one() {
    // The solver computes layer >= 1 rewards once when the MDP says so: check the promise.
    let h = hcas();
    let s = speed();
    assert_eq!(h.reward_constant_from_layer(), Some(1));
    assert_eq!(s.reward_constant_from_layer(), Some(1));
    assert_eq!(
        dasc().reward_constant_from_layer(),
        None,
        "the vertical reward depends on tau"
    );
    for &(r, theta, psi) in &[(300.0, 0.2, 3.0), (1500.0, -1.0, 0.5), (20000.0, 2.5, -2.0)] {
        for prev in 0..4 {
            for action in 0..4 {
                let x = [r, theta, psi, 200.0, 150.0, prev as f64];
                for tau in 2..10 {
                    assert_eq!(h.reward(&x, action, 1), h.reward(&x, action, tau));
                    assert_eq!(s.reward(&x, action, 1), s.reward(&x, action, tau));
                }
                assert_ne!(
                    h.reward(
                        &[r.min(400.0), theta, psi, 200.0, 150.0, prev as f64],
                        action,
                        0
                    ),
                    h.reward(&x, action, 1)
                );
            }
        }
    }
}

#[test]
fn a_pending_first_advisory_is_flown_after_the_pilots_start() {
    let q = 1.0 / 6.0;
    let mut config = match preset_config("hcas-v6").unwrap() {
        LogicConfig::Horizontal(c) => c,
        _ => unreachable!(),
    };
    config.dynamics.first_alert_start_probability = Some(q);
    assert_eq!(config.previous_advisory_values(), 9);
    let pending = HorizontalMdp::new(config).unwrap();
    let plain = hcas();
    let n = 5;
    let state = |prev: usize| [3000.0, 0.3, -PI + 0.2, 200.0, 200.0, prev as f64];
    // From COC, SL (3) starts with probability q and is pending (index 5 + 3 - 1 = 7) otherwise;
    // the turns flown meanwhile are COC's, as in the plain model.
    let first = samples(&pending, &state(0), 3);
    let coc = samples(&plain, &state(0), 3);
    assert_eq!(first.len(), 2 * coc.len());
    for (k, c) in coc.iter().enumerate() {
        let (started, waiting) = (&first[2 * k], &first[2 * k + 1]);
        assert_eq!(started.point[..5], c.point[..5]);
        assert_eq!(waiting.point[..5], c.point[..5]);
        assert_eq!((started.point[5], waiting.point[5]), (3.0, 7.0));
        assert!(close(started.weight, c.weight * q, 1e-15));
        assert!(close(waiting.weight, c.weight * (1.0 - q), 1e-15));
    }
    // Pending SL: still COC's turns; continuing it splits again, COC ends it at once.
    let still = samples(&pending, &state(7), 3);
    assert_eq!(still, first);
    let ended = samples(&pending, &state(7), 0);
    assert_eq!(ended.len(), coc.len());
    assert!(ended.iter().all(|s| s.point[5] == 0.0));
    // SL being flown: SL's turns and the one-step lag, as in the plain model.
    assert_eq!(
        samples(&pending, &state(3), 3),
        samples(&plain, &state(3), 3)
    );
    assert_eq!(
        samples(&pending, &state(3), 4),
        samples(&plain, &state(3), 4)
    );
    // A pending advisory costs what the advisory in force costs.
    for action in 0..n {
        assert_eq!(
            pending.reward(&state(7), action, 3),
            plain.reward(&state(3), action, 3),
            "action {action}"
        );
    }
    // Out-of-range probabilities are refused, naming the key.
    for bad in [0.0, 1.5, f64::NAN] {
        let mut c = match preset_config("hcas-v6").unwrap() {
            LogicConfig::Horizontal(c) => c,
            _ => unreachable!(),
        };
        c.dynamics.first_alert_start_probability = Some(bad);
        let err = HorizontalMdp::new(c).unwrap_err().to_string();
        assert!(
            err.contains("dynamics.first_alert_start_probability"),
            "{bad}: {err}"
        );
    }
}
