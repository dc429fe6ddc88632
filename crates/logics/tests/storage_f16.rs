//! What storing Q values as f16 (the storage option for tables that do not fit, see
//! docs/decisions/mdp.md) does to the policy: the best action at every grid point and tau layer
//! of the f16-rounded table against the f32 table. `CASX_STORAGE_LOGICS=a,b` measures other
//! presets (the decision record's figures for `speed-quick` come from that).

use casx_mdp::table::f16::round_to_f16;

/// Best action of one corner's values, ties to the lowest index (as `casx_mdp::best_action`).
fn best(q: impl Iterator<Item = f32>) -> usize {
    let mut best = (0, f32::NEG_INFINITY);
    for (a, v) in q.enumerate() {
        if v > best.1 {
            best = (a, v);
        }
    }
    best.0
}

#[test]
fn f16_q_values_keep_the_best_action_almost_everywhere() {
    let logics = std::env::var("CASX_STORAGE_LOGICS")
        .unwrap_or_else(|_| "speed-tiny,horizontal-tiny,vertical-tiny".into());
    for name in logics.split(',') {
        let config = casx_logics::presets::load(name).unwrap();
        let solution =
            casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver).unwrap();
        let table = solution.table;
        let a = table.n_actions();
        let (mut points, mut same, mut alert_same, mut max_rel) = (0usize, 0usize, 0usize, 0f64);
        for corner in table.values().chunks_exact(a) {
            let b32 = best(corner.iter().copied());
            let b16 = best(corner.iter().map(|&v| round_to_f16(v)));
            points += 1;
            same += usize::from(b32 == b16);
            alert_same += usize::from((b32 == 0) == (b16 == 0));
            for &v in corner {
                // Relative error is bounded for normal binary16 values (|v| >= 2^-14).
                if v.abs() >= 2f32.powi(-14) && v.abs() < 65504.0 {
                    max_rel = max_rel.max(f64::from((round_to_f16(v) - v).abs() / v.abs()));
                }
            }
        }
        let agreement = same as f64 / points as f64;
        let alert_agreement = alert_same as f64 / points as f64;
        println!(
            "{name}: f16 vs f32 best action agrees at {same}/{points} grid points x layers ({:.4}%), alert/COC at {:.4}%, largest relative rounding {max_rel:.2e}",
            100.0 * agreement,
            100.0 * alert_agreement
        );
        assert!(
            max_rel <= 2f64.powi(-11) * 1.0001,
            "{name}: rounding {max_rel}"
        );
        // Measured: 97.9% (vertical-tiny) to 99.7% (speed-tiny); the changes are near-ties.
        assert!(agreement > 0.97, "{name}: agreement {agreement}");
    }
}
