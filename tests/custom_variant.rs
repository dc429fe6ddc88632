//! The reuse example `examples/custom_variant.rs` (an ACAS sXu-like vertical logic defined on the
//! library traits), included as a module: its MDP's known answers, and the solved policy and its
//! closed-loop flights behaving as a collision avoidance logic must.

#[allow(dead_code)]
#[path = "../examples/custom_variant.rs"]
mod custom_variant;

use casx::mdp::model::{ActionSpace, Reward, StateSpace, SuccessorSample, Transition};
use casx::sim::{RelativeState, Sense};
use custom_variant::{
    Figures, RESPONSE_ACCEL_FPS2, SuasAdvisory, SuasVerticalMdp, horizontal_tau_s, run,
};
use std::sync::OnceLock;

/// The example's figures, computed once for all tests (solve + 84 flights).
fn figures() -> &'static Figures {
    static FIGURES: OnceLock<Figures> = OnceLock::new();
    FIGURES.get_or_init(|| run().expect("the example runs"))
}

#[test]
fn mdp_grid_actions_and_known_transition() {
    let mdp = SuasVerticalMdp::new().unwrap();
    // 25 h cuts x 9 own rates x 9 intruder rates x 5 previous advisories.
    assert_eq!(mdp.state_grid().len(), 25 * 9 * 9 * 5);
    assert_eq!(
        mdp.action_names(),
        ["COC", "CL500", "DES500", "CL1000", "DES1000"]
    );

    // Level and co-altitude, advised CL500 (climb >= 8.333 ft/s): the ownship is not compliant,
    // so it accelerates at g/4 = 8.0435 ft/s^2 (< 8.333, not capped) whatever its noise: own rate
    // 8.0435 in all 9 samples. The intruder's rate is 0 or +-sqrt(3) * 3 = +-5.196 ft/s (weights
    // 1/6, 2/3, 1/6), and h' = (int' - own') / 2 (trapezoid from two zero rates).
    let mut out: Vec<SuccessorSample> = Vec::new();
    mdp.successors(&[0.0, 0.0, 0.0, 0.0], 1, &mut out);
    assert_eq!(out.len(), 9);
    let total: f64 = out.iter().map(|s| s.weight).sum();
    assert!((total - 1.0).abs() < 1e-12, "weights sum to {total}");
    let z = 3.0f64.sqrt() * 3.0;
    for s in &out {
        let own = s.point[1];
        assert!((own - RESPONSE_ACCEL_FPS2).abs() < 1e-12, "{own}");
        let int = s.point[2];
        assert!([-z, 0.0, z].iter().any(|v| (int - v).abs() < 1e-9), "{int}");
        assert!((s.point[0] - 0.5 * (int - own)).abs() < 1e-9);
        assert_eq!(s.point[3], 1.0, "the previous advisory becomes CL500");
    }
    // Weight of the intruder's zero-acceleration samples: 3 own points (1/6 + 2/3 + 1/6) x 2/3.
    let w0: f64 = out
        .iter()
        .filter(|s| s.point[2] == 0.0)
        .map(|s| s.weight)
        .sum();
    assert!((w0 - 2.0 / 3.0).abs() < 1e-12);

    // Already climbing at 16.67 ft/s under CL500: compliant, noise kept inside [8.333, 16.67].
    out.clear();
    mdp.successors(&[0.0, 1000.0 / 60.0, 0.0, 1.0], 1, &mut out);
    assert!(
        out.iter()
            .all(|s| s.point[1] >= 500.0 / 60.0 && s.point[1] <= 1000.0 / 60.0 + 1e-12)
    );
}

#[test]
fn reward_known_answers() {
    let mdp = SuasVerticalMdp::new().unwrap();
    let c = mdp.costs;
    // The NMAC penalty counts only at tau = 0, weighted by the chance of a true |h| < 100 ft
    // given the reported h (altimetry errors at 5000 ft, ownship equipped, intruder not).
    let coc = |h: f64, tau: usize| mdp.reward(&[h, 0.0, 0.0, 0.0], 0, tau);
    let p = |h: f64| casx::sim::altimetry::p_nmac(0.0, h, 5000.0, true, false);
    for h in [-300.0, -50.0, 0.0, 50.0, 150.0, 300.0] {
        assert_eq!(coc(h, 0), -c.nmac * p(h), "h = {h}");
        assert_eq!(coc(h, 3), 0.0, "h = {h}");
    }
    // The probability falls with the reported separation and is symmetric in its sign; a
    // reported co-altitude is an NMAC more often than not, 1000 ft almost never.
    assert!(p(0.0) > 0.5 && p(0.0) <= 1.0, "{}", p(0.0));
    assert!(p(0.0) > p(50.0) && p(50.0) > p(150.0) && p(150.0) > p(300.0));
    assert_eq!(p(150.0), p(-150.0));
    assert!(p(1000.0) < 1e-3, "{}", p(1000.0));
    // New CL500 after COC: per-second alert cost + new-alert cost.
    let r = mdp.reward(&[500.0, 0.0, 0.0, 0.0], 1, 5);
    assert!((r + c.alert_per_s + c.new_alert).abs() < 1e-15, "{r}");
    // CL500 -> DES1000 is a reversal to a strong advisory.
    let r = mdp.reward(&[500.0, 0.0, 0.0, 1.0], 4, 5);
    assert!(
        (r + c.alert_per_s + c.strong_per_s + c.reversal).abs() < 1e-15,
        "{r}"
    );
    // CL500 -> CL1000 is a strengthening.
    let r = mdp.reward(&[500.0, 0.0, 0.0, 1.0], 3, 5);
    assert!(
        (r + c.alert_per_s + c.strong_per_s + c.strengthening).abs() < 1e-15,
        "{r}"
    );
}

#[test]
fn horizontal_tau_known_answers() {
    let kt = casx::dynamics::units::FPS_PER_KT;
    let rel = |r: f64, theta: f64, psi: f64| RelativeState {
        r_ft: r,
        theta_rad: theta,
        psi_rad: psi,
        v_own_fps: 60.0 * kt,
        v_int_fps: 100.0 * kt,
        h_ft: 0.0,
        own_vertical_rate_fps: 0.0,
        int_vertical_rate_fps: 0.0,
    };
    let pi = std::f64::consts::PI;
    // Head-on 3000 ft apart closing at 160 kt = 270.05 ft/s: 2500 ft to the 500 ft circle.
    let tau = horizontal_tau_s(&rel(3000.0, 0.0, pi)).unwrap();
    assert!((tau - 2500.0 / (160.0 * kt)).abs() < 1e-9, "{tau}");
    // Inside the circle: 0. Behind and flying away: never.
    assert_eq!(horizontal_tau_s(&rel(300.0, 0.0, pi)), Some(0.0));
    assert_eq!(horizontal_tau_s(&rel(3000.0, pi, pi)), None);
    // Abeam at 1000 ft on parallel tracks, intruder faster: the relative velocity is along x
    // only, so the lateral 1000 ft never closes below 500 ft.
    assert_eq!(horizontal_tau_s(&rel(1000.0, pi / 2.0, 0.0)), None);
}

#[test]
fn solved_policy_alerts_only_when_threatened() {
    let f = figures();
    assert_eq!((f.states, f.actions, f.layers), (25 * 9 * 9 * 5, 5, 41));
    let p = &f.policy;
    // About 9 s from the 500 ft circle at co-altitude: an alert.
    assert_ne!(p.close_head_on, SuasAdvisory::Coc, "{p:?}");
    // Intruder above: descend; below: climb (moving away from it is cheaper than crossing).
    assert_eq!(p.intruder_above.sense(), Sense::Down, "{p:?}");
    assert_eq!(p.intruder_below.sense(), Sense::Up, "{p:?}");
    // Far away, diverging, or 800 ft of vertical separation: clear of conflict.
    assert_eq!(p.far_head_on, SuasAdvisory::Coc, "{p:?}");
    assert_eq!(p.diverging, SuasAdvisory::Coc, "{p:?}");
    assert_eq!(p.well_separated, SuasAdvisory::Coc, "{p:?}");
}

#[test]
fn flying_the_logic_reduces_head_on_risk() {
    let f = figures();
    let h = &f.head_on;
    // Co-altitude head-on, hmd = vmd = 0: the unequipped flight meets at CPA.
    assert!(!h.unequipped.alerted);
    assert!(h.unequipped.min_hsep_ft < 1.0, "{h:?}");
    assert!(h.unequipped.p_nmac > 0.5, "{h:?}");
    // Equipped: COC while the intruder is far (it starts 38 s from the 500 ft circle), an alert
    // at least 5 s before CPA (40 s), and well clear of the 100 ft NMAC height at CPA.
    assert!(h.equipped.alerted, "{h:?}");
    let (t, _) = h.equipped.first_alert.expect("first alert");
    assert!(t > 5.0 && t < 35.0, "first alert at {t} s");
    // One noise draw (seed 2026): 139 ft since the simulator positions the belief stream per
    // report; 120 ft is still more than the NMAC height with the altimetry margin.
    assert!(h.equipped.vsep_at_cpa_ft > 120.0, "{h:?}");
    // One noise draw: 0.33 of 0.66. The climb the logic commands gives about 140 ft at CPA,
    // where the altimetry error (Laplace, 35-60 ft) still leaves half of the risk.
    assert!(
        h.equipped.p_nmac < 0.6 * h.unequipped.p_nmac,
        "P(NMAC) {} equipped vs {} unequipped",
        h.equipped.p_nmac,
        h.unequipped.p_nmac
    );
    // Also at the closest approach (independent of where the simulator puts its TCA).
    assert!(h.unequipped.p_nmac_at_cpa > 0.5, "{h:?}");
    assert!(
        h.equipped.p_nmac_at_cpa < 0.5 * h.unequipped.p_nmac_at_cpa,
        "{h:?}"
    );
    // 1500 ft of vertical separation: no alert, no risk either way.
    let n = &f.non_threat;
    assert!(!n.equipped.alerted, "{n:?}");
    assert!(
        n.equipped.p_nmac < 1e-6 && n.unequipped.p_nmac < 1e-6,
        "{n:?}"
    );
    // The random-offset head-ons: risk reduced on average.
    let s = &f.set;
    assert!(s.p_nmac_unequipped > 0.1, "{s:?}");
    assert!(s.p_nmac_equipped < 0.5 * s.p_nmac_unequipped, "{s:?}");
    assert!(
        s.p_nmac_at_cpa_equipped < 0.5 * s.p_nmac_at_cpa_unequipped,
        "{s:?}"
    );
    assert!(s.alert_rate > 0.5, "{s:?}");
}
