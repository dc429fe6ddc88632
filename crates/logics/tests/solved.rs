//! Behaviour of solved tables on the tiny presets: far or diverging traffic gives COC, a close
//! co-altitude head-on gives a turn (horizontal) or a climb/descent (vertical), mirror symmetry,
//! and the speed logic cannot resolve a co-altitude head-on.

use std::f64::consts::PI;
use std::sync::OnceLock;

use casx_logics::presets::preset_config;
use casx_logics::{OnlineLogic, RelativeState, Sense};
use casx_mdp::solver::NoObserver;

fn solved(name: &str) -> OnlineLogic {
    let config = preset_config(name).unwrap();
    let solution = casx_logics::solve(&config, 1 << 30, &mut NoObserver).unwrap();
    OnlineLogic::from_table(solution.table, name).unwrap()
}

fn horizontal() -> &'static OnlineLogic {
    static L: OnceLock<OnlineLogic> = OnceLock::new();
    L.get_or_init(|| solved("horizontal-tiny"))
}

fn vertical() -> &'static OnlineLogic {
    static L: OnceLock<OnlineLogic> = OnceLock::new();
    L.get_or_init(|| solved("vertical-tiny"))
}

fn speed() -> &'static OnlineLogic {
    static L: OnceLock<OnlineLogic> = OnceLock::new();
    L.get_or_init(|| solved("speed-tiny"))
}

/// A co-altitude, level encounter (tau = 0 for the speed and horizontal logics).
fn co_altitude(r: f64, theta: f64, psi: f64, v_own: f64, v_int: f64) -> RelativeState {
    RelativeState {
        r_ft: r,
        theta_rad: theta,
        psi_rad: psi,
        v_own_fps: v_own,
        v_int_fps: v_int,
        ..Default::default()
    }
}

fn advise(logic: &OnlineLogic, s: RelativeState, prev: usize) -> usize {
    logic.advise(&[(1.0, s)], prev, None).unwrap()
}

fn q(logic: &OnlineLogic, s: RelativeState, prev: usize) -> Vec<f64> {
    let mut q = vec![0.0; logic.n_actions()];
    logic.q_values(&[(1.0, s)], prev, &mut q).unwrap();
    q
}

#[test]
fn horizontal_far_or_diverging_is_coc_and_head_on_turns() {
    let l = horizontal();
    assert_eq!(l.dimension(), casx_logics::Dimension::Horizontal);
    // Far away, and diverging (intruder behind, flying away).
    assert_eq!(advise(l, co_altitude(16000.0, 0.5, PI, 200.0, 200.0), 0), 0);
    assert_eq!(advise(l, co_altitude(2000.0, PI, PI, 200.0, 200.0), 0), 0);
    // Not co-altitude and vertically diverging: no threat, COC.
    let mut s = co_altitude(2000.0, 0.0, PI, 200.0, 200.0);
    s.h_ft = 800.0;
    s.int_vertical_rate_fps = 10.0;
    assert_eq!(advise(l, s, 0), 0);
    // Close co-altitude head-on (slightly off-axis): a turn.
    let a = advise(l, co_altitude(4000.0, 0.1, -PI + 0.1, 200.0, 200.0), 0);
    assert!(
        matches!(l.advisories()[a].sense, Sense::Left | Sense::Right),
        "advisory {}",
        l.advisories()[a].name
    );
}

#[test]
fn horizontal_mirror_symmetry_swaps_left_and_right() {
    let l = horizontal();
    let mirror = [0usize, 2, 1, 4, 3];
    for &(r, theta, psi) in &[
        (4000.0, 0.3, -2.8),
        (2000.0, 0.8, -2.0),
        (1000.0, -0.4, 2.9),
        (8000.0, 0.2, 3.0),
    ] {
        for prev in 0..5 {
            let a = q(l, co_altitude(r, theta, psi, 200.0, 200.0), prev);
            let b = q(l, co_altitude(r, -theta, -psi, 200.0, 200.0), mirror[prev]);
            for action in 0..5 {
                assert!(
                    (a[action] - b[mirror[action]]).abs() < 1e-5,
                    "r {r} theta {theta} prev {prev} action {action}: {a:?} vs {b:?}"
                );
            }
        }
    }
}

#[test]
fn vertical_far_is_coc_and_co_altitude_climbs_or_descends() {
    let l = vertical();
    // Horizontal tau: head-on at 500 + 400 * 10 ft, closing 400 ft/s: tau = 10 s.
    let base = RelativeState {
        r_ft: 4500.0,
        theta_rad: 0.0,
        psi_rad: PI,
        v_own_fps: 200.0,
        v_int_fps: 200.0,
        ..Default::default()
    };
    assert!((l.tau_s(&base).unwrap() - 10.0).abs() < 1e-9);
    // 2000 ft apart vertically and level: COC.
    assert_eq!(
        advise(
            l,
            RelativeState {
                h_ft: 2000.0,
                ..base
            },
            0
        ),
        0
    );
    // Horizontally diverging: no threat.
    assert_eq!(
        advise(
            l,
            RelativeState {
                psi_rad: 0.0,
                v_int_fps: 300.0,
                ..base
            },
            0
        ),
        0
    );
    // Co-altitude, level: a climb or a descent (not a level-off).
    let a = advise(l, RelativeState { h_ft: 0.0, ..base }, 0);
    let adv = &l.advisories()[a];
    assert!(
        matches!(adv.sense, Sense::Up | Sense::Down),
        "advisory {}",
        adv.name
    );
    assert!(
        !matches!(adv.name.as_str(), "DNC" | "DND"),
        "advisory {}",
        adv.name
    );
    // Intruder 150 ft above, level: the ownship descends (or is told not to climb).
    let a = advise(
        l,
        RelativeState {
            h_ft: 150.0,
            ..base
        },
        0,
    );
    assert_eq!(
        l.advisories()[a].sense,
        Sense::Down,
        "advisory {}",
        l.advisories()[a].name
    );
}

#[test]
fn vertical_mirror_symmetry_swaps_up_and_down() {
    let l = vertical();
    // Mirror: COC<->COC, DNC<->DND, DES1500<->CL1500, SDES1500<->SCL1500, SDES2500<->SCL2500.
    let mirror = [0usize, 2, 1, 4, 3, 6, 5, 8, 7];
    let base = RelativeState {
        r_ft: 4500.0,
        theta_rad: 0.0,
        psi_rad: PI,
        v_own_fps: 200.0,
        v_int_fps: 200.0,
        ..Default::default()
    };
    for &(h, own, int) in &[
        (150.0, 0.0, 0.0),
        (300.0, 10.0, -10.0),
        (-600.0, 25.0, 0.0),
        (50.0, -5.0, 20.0),
    ] {
        for prev in 0..9 {
            let s = RelativeState {
                h_ft: h,
                own_vertical_rate_fps: own,
                int_vertical_rate_fps: int,
                ..base
            };
            let m = RelativeState {
                h_ft: -h,
                own_vertical_rate_fps: -own,
                int_vertical_rate_fps: -int,
                ..base
            };
            let a = q(l, s, prev);
            let b = q(l, m, mirror[prev]);
            for action in 0..9 {
                assert!(
                    (a[action] - b[mirror[action]]).abs() < 1e-5,
                    "h {h} prev {prev} action {action}: {a:?} vs {b:?}"
                );
            }
        }
    }
}

#[test]
fn speed_logic_cannot_resolve_a_co_altitude_head_on() {
    let l = speed();
    // Co-altitude head-on, 4000 ft, 100 ft/s each: the encounter reaches the NMAC radius within
    // 20 s whatever the ownship's speed (50..237 ft/s), so even the best action's value is
    // dominated by the NMAC cost (-1): a speed change can only delay the collision.
    let head_on = q(l, co_altitude(4000.0, 0.0, PI, 100.0, 100.0), 0);
    let best = head_on.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert!(best < -0.5, "head-on values {head_on:?}");
    // By contrast, when the vertical conflict is still 40 s away (intruder 500 ft above,
    // descending 10 ft/s onto the ownship's altitude, range 8000 ft closing 200 ft/s), a speed
    // change moves the point of vertical coincidence away from the intruder (accelerating at
    // 2 ft/s^2 for 40 s, the aircraft have passed each other by about 1600 ft when the altitudes
    // meet): the best advisory is clearly better than COC (the soft NMAC cost still charges
    // for passing within a few hundred feet of 500 ft).
    let mut delayed = co_altitude(8000.0, 0.0, PI, 100.0, 100.0);
    delayed.h_ft = 500.0;
    delayed.int_vertical_rate_fps = -10.0;
    assert!((l.tau_s(&delayed).unwrap() - 40.0).abs() < 1e-9);
    let crossing = q(l, delayed, 0);
    let best_delayed = crossing.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        best_delayed > crossing[0] + 0.1,
        "tau 40 s head-on {crossing:?}"
    );
    assert!(
        best_delayed > best + 0.3,
        "tau 40 s {crossing:?} vs co-altitude {head_on:?}"
    );
    // Far traffic: COC.
    assert_eq!(
        advise(l, co_altitude(40000.0, 0.0, 0.0, 100.0, 100.0), 0),
        0
    );
}

#[test]
fn coordination_masks() {
    let l = vertical();
    let mask = l.coordination_mask(Sense::Up);
    // The other aircraft climbs: only COC and the down-sense advisories remain.
    for (a, allowed) in l.advisories().iter().zip(&mask) {
        assert_eq!(
            *allowed,
            matches!(a.sense, Sense::None | Sense::Down),
            "{}",
            a.name
        );
    }
    let s = speed().coordination_mask(Sense::Accelerate);
    assert_eq!(
        s,
        vec![true, true, false, true],
        "COC, SD and MA remain when the other accelerates"
    );
}

#[test]
fn belief_of_mostly_no_threat_is_coc_and_queries_are_checked() {
    let l = horizontal();
    let threat = co_altitude(4000.0, 0.1, -PI + 0.1, 200.0, 200.0);
    let mut no_threat = threat;
    no_threat.h_ft = 2000.0;
    assert_ne!(l.advise(&[(1.0, threat)], 0, None).unwrap(), 0);
    assert_eq!(
        l.advise(&[(0.4, threat), (0.6, no_threat)], 0, None)
            .unwrap(),
        0
    );
    assert!(l.advise(&[], 0, None).is_err());
    assert!(l.advise(&[(1.0, threat)], 7, None).is_err());
    assert!(l.advise(&[(1.0, threat)], 0, Some(&[true])).is_err());
    // Masking every advisory but COC gives COC.
    assert_eq!(
        l.advise(
            &[(1.0, threat)],
            0,
            Some(&[true, false, false, false, false])
        )
        .unwrap(),
        0
    );
}

#[test]
fn online_logic_can_be_shared_between_threads() {
    fn shared<T: Send + Sync>() {}
    shared::<OnlineLogic>();
}

/// A co-altitude, level encounter 10 s (straight line) before closest approach with the intruder
/// passing `hmd` abeam, both at 200 ft/s head-on.
fn head_on_passing_abeam(hmd: f64) -> RelativeState {
    let along: f64 = 400.0 * 10.0;
    RelativeState {
        r_ft: along.hypot(hmd),
        theta_rad: hmd.atan2(along),
        psi_rad: PI,
        v_own_fps: 200.0,
        v_int_fps: 200.0,
        ..Default::default()
    }
}

#[test]
fn hmd_gate_filters_passes_abeam() {
    let plain = solved("vertical-tiny");
    let gated = solved("vertical-tiny")
        .with_online(casx_logics::OnlineConfig {
            hmd_gate_ft: Some(2000.0),
            ..Default::default()
        })
        .unwrap();
    let near = head_on_passing_abeam(1000.0);
    let abeam = head_on_passing_abeam(3000.0);
    // Without the gate the vertical logic cannot tell the two apart: both alert.
    assert_ne!(advise(&plain, near, 0), 0);
    assert_ne!(advise(&plain, abeam, 0), 0);
    // With it, the pass 3000 ft abeam is no threat and the one 1000 ft abeam still alerts.
    assert_eq!(gated.tau_s(&abeam), None);
    assert!(gated.tau_s(&near).is_some());
    assert_eq!(advise(&gated, abeam, 0), 0);
    assert_ne!(advise(&gated, near, 0), 0);
    // Inside 500 ft the gate does not apply (tau 0).
    let inside = RelativeState {
        r_ft: 400.0,
        theta_rad: PI / 2.0,
        psi_rad: 0.0,
        ..head_on_passing_abeam(0.0)
    };
    assert_eq!(gated.tau_s(&inside), Some(0.0));
    // A horizontal logic takes the same gate (its tau is vertical, 0 for these level,
    // co-altitude passes): the pass abeam is no threat, the near one is.
    let horizontal = solved("horizontal-tiny")
        .with_online(casx_logics::OnlineConfig {
            hmd_gate_ft: Some(2000.0),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(horizontal.tau_s(&abeam), None);
    assert_eq!(horizontal.tau_s(&near), Some(0.0));
    assert_eq!(horizontal.tau_s(&inside), Some(0.0));
    // A gate must be a positive distance.
    let refused = solved("horizontal-tiny").with_online(casx_logics::OnlineConfig {
        hmd_gate_ft: Some(-5.0),
        ..Default::default()
    });
    assert!(
        refused
            .unwrap_err()
            .to_string()
            .contains("online.hmd_gate_ft")
    );
}

#[test]
fn the_coaltitude_band_takes_level_traffic_inside_it_as_co_altitude() {
    // A head-on pass 1000 ft abeam, level, 200 ft below: no vertical closure, so with the
    // NMAC's 100 ft it is no threat; with a 250 ft band it is co-altitude (tau 0) and alerts.
    let below = RelativeState {
        h_ft: -200.0,
        ..head_on_passing_abeam(0.0)
    };
    let plain = solved("horizontal-tiny");
    assert_eq!(plain.coaltitude_ft(), 100.0);
    assert_eq!(plain.tau_s(&below), None);
    assert_eq!(advise(&plain, below, 0), 0);
    let banded = solved("horizontal-tiny")
        .with_online(casx_logics::OnlineConfig {
            coaltitude_ft: Some(250.0),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(banded.tau_s(&below), Some(0.0));
    assert_ne!(advise(&banded, below, 0), 0);
    // The Q values are those of the co-altitude state: the band moves where tau counts to, not
    // the table.
    let level = RelativeState { h_ft: 0.0, ..below };
    assert_eq!(q(&banded, below, 0), q(&plain, level, 0));
    // Closing traffic outside the band counts down to the band's edge: 400 ft at 20 ft/s is
    // 7.5 s to 250 ft (15 s to 100 ft).
    let closing = RelativeState {
        h_ft: -400.0,
        int_vertical_rate_fps: 20.0,
        ..below
    };
    assert_eq!(banded.tau_s(&closing), Some(7.5));
    assert_eq!(plain.tau_s(&closing), Some(15.0));
    // The bounds the simulator uses to skip lookups agree: a belief 200 ft below with no
    // closure may threaten the banded logic, not the plain one.
    let bounds = casx_logics::BeliefBounds {
        vertical_separation_min_ft: 200.0,
        vertical_closing_max_fps: 0.0,
        ..casx_logics::BeliefBounds::NONE
    };
    assert!(banded.may_threaten(&bounds));
    assert!(!plain.may_threaten(&bounds));
    // Below the NMAC's 100 ft, or on a vertical logic, the band is refused by name.
    for (logic, band) in [("horizontal-tiny", 50.0), ("vertical-tiny", 250.0)] {
        let err = solved(logic)
            .with_online(casx_logics::OnlineConfig {
                coaltitude_ft: Some(band),
                ..Default::default()
            })
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("online.coaltitude_ft"),
            "{logic} {band}: {err}"
        );
    }
}

#[test]
fn alert_threshold_delays_only_first_alerts() {
    let l = horizontal();
    let s = co_altitude(4000.0, 0.1, -PI + 0.1, 200.0, 200.0);
    let q0 = q(l, s, 0);
    let best = (1..q0.len())
        .max_by(|&a, &b| q0[a].total_cmp(&q0[b]))
        .unwrap();
    let gain = q0[best] - q0[0];
    assert!(gain > 0.0 && advise(l, s, 0) == best, "gain {gain}");
    let with = |threshold: f64| {
        solved("horizontal-tiny")
            .with_online(casx_logics::OnlineConfig {
                alert_threshold: threshold,
                ..Default::default()
            })
            .unwrap()
    };
    // Just below the gain the alert stands; just above it, COC.
    assert_eq!(advise(&with(gain * 0.99), s, 0), best);
    let strict = with(gain * 1.01);
    assert_eq!(advise(&strict, s, 0), 0);
    // An advisory already active is continued whatever the threshold (prev != COC).
    let q1 = q(&strict, s, best);
    let cont = (0..q1.len())
        .max_by(|&a, &b| q1[a].total_cmp(&q1[b]).then(b.cmp(&a)))
        .unwrap();
    assert_eq!(advise(&strict, s, best), cont);
    assert_ne!(cont, 0);
}

#[test]
fn similar_intruder_speeds_blend_scaled_encounters() {
    let plain = solved("speed-tiny");
    let similar = solved("speed-tiny")
        .with_online(casx_logics::OnlineConfig {
            similar_intruder_speeds: true,
            ..Default::default()
        })
        .unwrap();
    let cuts = plain.table().state_grid().axes()[4]
        .cuts()
        .unwrap()
        .to_vec();
    let (lo, hi) = cuts
        .windows(2)
        .map(|w| (w[0], w[1]))
        .find(|&(lo, _)| lo > 0.0)
        .expect("two positive intruder-speed cut points");
    let v = lo + 0.25 * (hi - lo);
    let base = RelativeState {
        r_ft: 6000.0,
        theta_rad: 0.4,
        psi_rad: -2.0,
        v_own_fps: 120.0,
        v_int_fps: v,
        ..Default::default()
    };
    // The blend of the two scaled encounters, by hand: 0.75 of the one scaled to `lo` and 0.25
    // of the one scaled to `hi` (range and ownship speed divided by v / node).
    let scaled = |node: f64| {
        let k = v / node;
        q(
            &plain,
            RelativeState {
                r_ft: base.r_ft / k,
                v_own_fps: base.v_own_fps / k,
                v_int_fps: node,
                ..base
            },
            0,
        )
    };
    let (q_lo, q_hi) = (scaled(lo), scaled(hi));
    let blended = q(&similar, base, 0);
    for a in 0..blended.len() {
        let expected = 0.75 * q_lo[a] + 0.25 * q_hi[a];
        assert!(
            (blended[a] - expected).abs() < 1e-9,
            "action {a}: {} vs {expected}",
            blended[a]
        );
    }
    // On a cut point, and below the first positive one, it is the plain lookup.
    for v_int in [lo, 0.5 * cuts[1].min(lo)] {
        let s = RelativeState {
            v_int_fps: v_int,
            ..base
        };
        assert_eq!(q(&similar, s, 0), q(&plain, s, 0), "v_int {v_int}");
    }
}

#[test]
fn beyond_the_last_range_cut_point_is_no_threat() {
    let l = speed();
    let mut q = vec![0.0; l.n_actions()];
    let r_max = *l.table().state_grid().axes()[0]
        .cuts()
        .unwrap()
        .last()
        .unwrap();
    // Co-altitude head-on inside and beyond the grid's last range (no speed overflow).
    let inside = co_altitude(r_max - 100.0, 0.0, PI, 150.0, 150.0);
    let beyond = co_altitude(r_max + 100.0, 0.0, PI, 150.0, 150.0);
    assert_eq!(l.q_values(&[(1.0, inside)], 0, &mut q).unwrap(), 1.0);
    assert_eq!(l.q_values(&[(1.0, beyond)], 0, &mut q).unwrap(), 0.0);
    assert_eq!(advise(l, beyond, 0), 0);
    // With overflow scaling the scaled range counts: at twice the grid's top speed a range
    // of 1.9 r_max scales to 0.95 r_max, inside.
    let v_max = *l.table().state_grid().axes()[3]
        .cuts()
        .unwrap()
        .last()
        .unwrap();
    let fast = co_altitude(1.9 * r_max, 0.0, PI, 2.0 * v_max, 100.0);
    assert_eq!(l.q_values(&[(1.0, fast)], 0, &mut q).unwrap(), 1.0);
}

#[test]
fn similar_intruder_speeds_fall_back_where_the_scaled_encounters_are_not_similar() {
    let plain = solved("speed-tiny");
    let similar = solved("speed-tiny")
        .with_online(casx_logics::OnlineConfig {
            similar_intruder_speeds: true,
            ..Default::default()
        })
        .unwrap();
    let axes = plain.table().state_grid().axes();
    let r_max = *axes[0].cuts().unwrap().last().unwrap();
    let v_own_max = *axes[3].cuts().unwrap().last().unwrap();
    let base = RelativeState {
        r_ft: 6000.0,
        theta_rad: 0.4,
        psi_rad: -2.0,
        v_own_fps: 120.0,
        v_int_fps: 150.0,
        ..Default::default()
    };
    // Where it applies, it differs from the plain lookup...
    assert_ne!(q(&similar, base, 0), q(&plain, base, 0));
    // ...but not near the NMAC radius (the 500 ft radius does not scale), nor where a scaled
    // range or ownship speed would leave the grid.
    for s in [
        RelativeState {
            r_ft: 1400.0,
            ..base
        },
        RelativeState {
            r_ft: 0.9 * r_max,
            ..base
        },
        RelativeState {
            v_own_fps: 0.9 * v_own_max,
            ..base
        },
    ] {
        assert_eq!(q(&similar, s, 0), q(&plain, s, 0), "{s:?}");
    }
}

#[test]
fn an_advisory_in_force_is_kept_while_any_sample_is_a_threat() {
    let plain = horizontal();
    let keeping = solved("horizontal-tiny")
        .with_online(casx_logics::OnlineConfig {
            keep_advisory_while_threat: true,
            ..Default::default()
        })
        .unwrap();
    // A co-altitude head-on (a threat: tau 0) and the same geometry 150 ft apart vertically
    // without closure (no threat: the aircraft never come within 100 ft vertically).
    let threat = co_altitude(4000.0, 0.1, -PI + 0.1, 200.0, 200.0);
    let level_apart = RelativeState {
        h_ft: 150.0,
        ..threat
    };
    assert_eq!(keeping.tau_s(&level_apart), None);
    let turn = advise(plain, threat, 0);
    assert_ne!(turn, 0);
    // 40% of the belief is a threat.
    let belief = [(0.4, threat), (0.6, level_apart)];
    let advise_belief = |l: &OnlineLogic, prev: usize| l.advise(&belief, prev, None).unwrap();
    // A first alert needs half of the weight, with or without the option.
    assert_eq!(advise_belief(plain, 0), 0);
    assert_eq!(advise_belief(&keeping, 0), 0);
    // An advisory in force: the plain rule drops it, the option keeps it (QMDP over the threat
    // sample, which is that sample's own best continuation).
    assert_eq!(advise_belief(plain, turn), 0);
    let continued = advise(&keeping, threat, turn);
    assert_ne!(continued, 0);
    assert_eq!(advise_belief(&keeping, turn), continued);
    // No threat at all ends it.
    assert_eq!(
        keeping.advise(&[(1.0, level_apart)], turn, None).unwrap(),
        0
    );
}

#[test]
fn a_first_alert_is_decided_at_the_projected_state() {
    let plain = horizontal();
    let lead = 4.0;
    let leading = solved("horizontal-tiny")
        .with_online(casx_logics::OnlineConfig {
            first_alert_lead_s: lead,
            ..Default::default()
        })
        .unwrap();
    // Level, converging, 300 ft apart vertically and closing 20 ft/s: tau 10 s now, 6 s ahead.
    let states = [
        RelativeState {
            h_ft: 300.0,
            int_vertical_rate_fps: -20.0,
            ..co_altitude(6000.0, 0.1, -PI + 0.1, 200.0, 200.0)
        },
        co_altitude(2500.0, 0.3, -PI + 0.4, 150.0, 250.0),
        co_altitude(9000.0, -0.5, 2.5, 200.0, 100.0),
    ];
    let mut compared = 0;
    for s in states {
        let ahead = s.projected(lead);
        // From COC: the belief as it will be when the table's lag ends.
        assert_eq!(q(&leading, s, 0), q(plain, ahead, 0), "{s:?}");
        assert_eq!(advise(&leading, s, 0), advise(plain, ahead, 0), "{s:?}");
        // An alert long established: the belief as it is.
        for prev in 1..plain.n_actions() {
            assert_eq!(q(&leading, s, prev), q(plain, s, prev), "{s:?} prev {prev}");
        }
        // An alert 1 s old (the pilot has not started): what is left of the lead, 3 s.
        let mut q_young = vec![0.0; plain.n_actions()];
        leading
            .q_values_alerting(&[(1.0, s)], 1, 1.0, &mut q_young)
            .unwrap();
        assert_eq!(q_young, q(plain, s.projected(lead - 1.0), 1), "{s:?}");
        compared += usize::from(q(plain, ahead, 0) != q(plain, s, 0));
    }
    // The projection changed what the table was asked: the comparisons above could fail.
    assert!(compared > 0);
    assert_eq!(leading.response_lead_s(0, 0.0), lead);
    assert_eq!(leading.response_lead_s(2, 1.5), lead - 1.5);
    assert_eq!(leading.response_lead_s(2, 10.0), 0.0);
    // Out-of-range leads are refused, naming the setting.
    for bad in [-1.0, f64::NAN, 61.0] {
        let err = solved("horizontal-tiny")
            .with_online(casx_logics::OnlineConfig {
                first_alert_lead_s: bad,
                ..Default::default()
            })
            .unwrap_err()
            .to_string();
        assert!(err.contains("online.first_alert_lead_s"), "{bad}: {err}");
    }
}

#[test]
fn a_table_with_pending_states_weighs_them_by_the_alerts_age() {
    let start = 1.0 / 6.0;
    let mut config = match preset_config("horizontal-tiny").unwrap() {
        casx_logics::LogicConfig::Horizontal(c) => c,
        _ => unreachable!(),
    };
    config.dynamics.first_alert_start_probability = Some(start);
    let config = casx_logics::LogicConfig::Horizontal(config);
    let solution = casx_logics::solve(&config, 1 << 30, &mut NoObserver).unwrap();
    let n = solution.table.action_names().len();
    assert_eq!(solution.table.state_grid().axes()[5].len(), 2 * n - 1);
    let l = OnlineLogic::from_table(solution.table, "pending").unwrap();
    let s = co_altitude(3000.0, 0.1, -PI + 0.1, 200.0, 200.0);
    let at = |prev: usize| {
        let mut coords = [0.0; casx_mdp::model::MAX_AXES];
        let k = l.table_coordinates(&s, prev, 0.0, &mut coords);
        let mut out = vec![0.0; n];
        l.q_at(&coords[..k], &mut out);
        out
    };
    let turn = 1;
    let (flown, pending) = (at(turn), at(n + turn - 1));
    assert_ne!(
        flown, pending,
        "the pending state must differ for the check to mean anything"
    );
    // Long established: the advisory being flown. Two seconds old: (1 - start)^2 of it pending.
    assert_eq!(q(&l, s, turn), flown);
    let mut young = vec![0.0; n];
    l.q_values_alerting(&[(1.0, s)], turn, 2.0, &mut young)
        .unwrap();
    let w = (1.0 - start).powi(2);
    for a in 0..n {
        let expected = w * pending[a] + (1.0 - w) * flown[a];
        assert!(
            (young[a] - expected).abs() < 1e-12,
            "{a}: {} vs {expected}",
            young[a]
        );
    }
    // From COC there is nothing pending.
    assert_eq!(q(&l, s, 0), at(0));
}

#[test]
fn change_threshold_keeps_the_advisory_in_force_unless_a_change_pays() {
    // Co-altitude encounters ahead: find an advisory in force that the table's argmax changes
    // to another advisory (a strengthening, weakening or reversal), and the gain of the change.
    let l = horizontal();
    let mut found = None;
    'search: for r in [1500.0, 2500.0, 4000.0, 6000.0] {
        for theta in [-0.6, -0.3, -0.1, 0.1, 0.3, 0.6] {
            let s = co_altitude(r, theta, -PI + 0.1, 200.0, 200.0);
            for prev in 1..l.n_actions() {
                let best = advise(l, s, prev);
                if best != prev && best != 0 {
                    found = Some((s, prev, best));
                    break 'search;
                }
            }
        }
    }
    let (s, prev, best) = found.expect("the tiny table changes some advisory in force");
    let qs = q(l, s, prev);
    let gain = qs[best] - qs[prev];
    assert!(gain > 0.0, "{qs:?}");
    let with = |threshold: f64| {
        solved("horizontal-tiny")
            .with_online(casx_logics::OnlineConfig {
                change_threshold: threshold,
                ..Default::default()
            })
            .unwrap()
    };
    // Just below the gain the change is made; just above it, the advisory stays in force.
    assert_eq!(advise(&with(gain * 0.99), s, prev), best);
    let strict = with(gain * 1.01);
    assert_eq!(advise(&strict, s, prev), prev);
    // A first alert is not a change: the threshold leaves it alone.
    assert_eq!(advise(&strict, s, 0), advise(l, s, 0));
    // A mask that no longer allows the advisory in force (coordination) lets the logic change.
    let mut mask = vec![true; l.n_actions()];
    mask[prev] = false;
    assert_ne!(
        strict
            .advise(&[(1.0, s)], prev, Some(mask.as_slice()))
            .unwrap(),
        prev
    );
}

#[test]
fn hold_settings_out_of_range_are_refused_by_name() {
    let bad: [(&str, casx_logics::OnlineConfig); 7] = [
        (
            "online.min_advisory_s",
            casx_logics::OnlineConfig {
                min_advisory_s: -1.0,
                ..Default::default()
            },
        ),
        (
            "online.min_advisory_s",
            casx_logics::OnlineConfig {
                min_advisory_s: f64::NAN,
                ..Default::default()
            },
        ),
        (
            "online.min_advisory_s",
            casx_logics::OnlineConfig {
                min_advisory_s: 121.0,
                ..Default::default()
            },
        ),
        (
            "online.clear_hold_s",
            casx_logics::OnlineConfig {
                clear_hold_s: -0.5,
                ..Default::default()
            },
        ),
        (
            "online.clear_hold_s",
            casx_logics::OnlineConfig {
                clear_hold_s: f64::INFINITY,
                ..Default::default()
            },
        ),
        (
            "online.change_threshold",
            casx_logics::OnlineConfig {
                change_threshold: -1e-3,
                ..Default::default()
            },
        ),
        (
            "online.change_threshold",
            casx_logics::OnlineConfig {
                change_threshold: f64::NAN,
                ..Default::default()
            },
        ),
    ];
    for (key, online) in bad {
        let err = solved("vertical-tiny")
            .with_online(online)
            .unwrap_err()
            .to_string();
        assert!(err.contains(key), "{key}: {err}");
        let range = if key == "online.change_threshold" {
            ">= 0"
        } else {
            "0..=120"
        };
        assert!(err.contains(range), "{key}: {err}");
    }
    // In a configuration file too, before any solve.
    let text = casx_logics::presets::preset("vertical-hold-tiny")
        .unwrap()
        .toml
        .replace("clear_hold_s = ", "clear_hold_s = -");
    let err = casx_logics::LogicConfig::from_toml_str(&text, "held.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("online.clear_hold_s") && err.contains("0..=120"),
        "{err}"
    );
}
