//! QMDP over a table: interpolation including tau, belief weighting, masks and ties.

use casx_mdp::grid::{Axis, RectilinearGrid};
use casx_mdp::policy::{ActionMask, QmdpPolicy, best_action};
use casx_mdp::table::{QTable, TableHeader};

/// States r in {0, 100} (continuous) x prev in {0, 1} (discrete); actions a0, a1; tau in {0, 10}.
/// Q(tau_i, r_j, prev_p, a) = 100 tau_i + 10 r_j + 3 p + a (with tau_i, r_j the node indices), so
/// every value is easy to interpolate by hand.
fn table() -> QTable {
    let grid = RectilinearGrid::new(vec![
        Axis::continuous("r", vec![0.0, 100.0]).unwrap(),
        Axis::discrete("prev", 2).unwrap(),
    ])
    .unwrap();
    let header = TableHeader {
        state_grid: grid,
        action_names: vec!["a0".into(), "a1".into()],
        tau_values: vec![0.0, 10.0],
        logic_hash: 7,
        metadata: String::new(),
    };
    let mut values = Vec::new();
    for tau in 0..2 {
        for p in 0..2 {
            for r in 0..2 {
                for a in 0..2 {
                    values.push((100 * tau + 10 * r + 3 * p + a) as f32);
                }
            }
        }
    }
    QTable::new(header, values).unwrap()
}

#[test]
fn interpolates_state_and_tau() {
    let t = table();
    let policy = QmdpPolicy::new(&t).unwrap();
    let mut q = [0.0; 2];
    // r = 25 (a quarter of the way: 10 * 0.25 = 2.5), prev = 1 (+3), tau = 4 (0.4 of the way:
    // 100 * 0.4 = 40): Q = 45.5 + a.
    policy.q_values_at(&[25.0, 1.0, 4.0], &mut q).unwrap();
    assert!(
        (q[0] - 45.5).abs() < 1e-9 && (q[1] - 46.5).abs() < 1e-9,
        "{q:?}"
    );
    // tau beyond the last layer clamps to it; below the first clamps to layer 0.
    policy.q_values_at(&[0.0, 0.0, 1e9], &mut q).unwrap();
    assert_eq!(q, [100.0, 101.0]);
    policy
        .q_values_at(&[0.0, 0.0, f64::INFINITY], &mut q)
        .unwrap();
    assert_eq!(q, [100.0, 101.0]);
    policy.q_values_at(&[0.0, 0.0, -5.0], &mut q).unwrap();
    assert_eq!(q, [0.0, 1.0]);
}

#[test]
fn belief_weights_combine_samples() {
    let t = table();
    let policy = QmdpPolicy::new(std::sync::Arc::new(t)).unwrap();
    let s1 = [0.0, 0.0, 0.0]; // Q = a
    let s2 = [100.0, 1.0, 10.0]; // Q = 113 + a
    let mut q = [0.0; 2];
    policy
        .q_values(&[(0.75, &s1), (0.25, &s2)], &mut q)
        .unwrap();
    // 0.75 * 0 + 0.25 * 113 = 28.25.
    assert!(
        (q[0] - 28.25).abs() < 1e-9 && (q[1] - 29.25).abs() < 1e-9,
        "{q:?}"
    );
    assert_eq!(
        policy
            .advise(&[(0.75, &s1), (0.25, &s2)], ActionMask::all(2))
            .unwrap(),
        Some(1)
    );
    assert_eq!(
        policy
            .advise(&[(1.0, &s1)], ActionMask::all(2).forbid(1))
            .unwrap(),
        Some(0)
    );
    assert!(policy.q_values(&[(1.0, &s1[..2])], &mut q).is_err());
    assert!(policy.q_values(&[(1.0, &s1)], &mut [0.0; 3]).is_err());
}

#[test]
fn argmax_masks_and_ties() {
    assert_eq!(
        best_action(&[-1.0, -0.5, -0.5, -2.0], ActionMask::all(4)),
        Some(1),
        "tie -> lowest index"
    );
    assert_eq!(
        best_action(&[-1.0, -0.5, -0.5, -2.0], ActionMask::all(4).forbid(1)),
        Some(2)
    );
    assert_eq!(
        best_action(&[-1.0, -0.5, -0.5, -2.0], ActionMask::only(&[0, 3])),
        Some(0)
    );
    assert_eq!(best_action(&[-1.0, f64::NAN], ActionMask::all(2)), Some(0));
    assert_eq!(best_action(&[-1.0, -2.0], ActionMask::none()), None);
    assert_eq!(best_action(&[0.0, 0.0, 0.0], ActionMask::all(3)), Some(0));
    let m = ActionMask::only(&[1, 63]);
    assert!(m.allows(1) && m.allows(63) && !m.allows(0) && !m.allows(64));
    assert_eq!(ActionMask::all(64).bits(), u64::MAX);
}
