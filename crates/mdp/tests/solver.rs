//! The backward-induction solver: hand-derived known answers, warm start, discount, shared rows,
//! thread-count determinism and the memory refusal.

use casx_mdp::MdpError;
use casx_mdp::grid::{Axis, RectilinearGrid};
use casx_mdp::model::{ActionSpace, MAX_AXES, Reward, StateSpace, SuccessorSample, Transition};
use casx_mdp::solver::{
    LayerProgress, NoObserver, SolveObserver, SolveOptions, StructureInfo, solve,
};

fn sample(weight: f64, coords: &[f64]) -> SuccessorSample {
    let mut point = [0.0; MAX_AXES];
    point[..coords.len()].copy_from_slice(coords);
    SuccessorSample { weight, point }
}

/// A 3-state line x in {0, 1, 2} with actions `hold` (stay at x) and `move` (go to x + 0.5,
/// clamped at 2). Reward: -1 at x = 0 in layer 0 only (a terminal cost), and -0.2 for `move` in
/// every layer. `duplicate` splits every sample into two half-weight copies at the same point
/// (the merged structure and the answers must not change).
struct Line {
    grid: RectilinearGrid,
    actions: Vec<String>,
    duplicate: bool,
}

impl Line {
    fn new(duplicate: bool) -> Self {
        Self {
            grid: RectilinearGrid::new(vec![Axis::continuous("x", vec![0.0, 1.0, 2.0]).unwrap()])
                .unwrap(),
            actions: vec!["hold".into(), "move".into()],
            duplicate,
        }
    }
}

impl StateSpace for Line {
    fn state_grid(&self) -> &RectilinearGrid {
        &self.grid
    }
}

impl ActionSpace for Line {
    fn action_names(&self) -> &[String] {
        &self.actions
    }
}

impl Transition for Line {
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        let next = if action == 0 {
            state[0]
        } else {
            state[0] + 0.5
        };
        if self.duplicate {
            out.push(sample(0.5, &[next]));
            out.push(sample(0.5, &[next]));
        } else {
            out.push(sample(1.0, &[next]));
        }
    }
}

impl Reward for Line {
    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64 {
        let terminal = if tau_index == 0 && state[0] == 0.0 {
            -1.0
        } else {
            0.0
        };
        terminal - if action == 1 { 0.2 } else { 0.0 }
    }
}

#[derive(Default)]
struct Record {
    warm: Vec<LayerProgress>,
    layers: Vec<LayerProgress>,
    structure: Option<StructureInfo>,
}

impl SolveObserver for Record {
    fn structure_built(&mut self, info: &StructureInfo) {
        self.structure = Some(*info);
    }
    fn warm_start_done(&mut self, p: &LayerProgress) {
        self.warm.push(*p);
    }
    fn layer_done(&mut self, p: &LayerProgress) {
        self.layers.push(*p);
    }
}

/// Hand derivation (discount g = 0.9, 2 warm-start iterations, layers tau = 0, 1).
///
/// Layer-0 backup: Q(0,hold) = -1 + g U0, Q(0,move) = -1.2 + g (0.5 U0 + 0.5 U1) (x = 0.5 lies
/// halfway between nodes 0 and 1), Q(1,hold) = g U1, Q(1,move) = -0.2 + g (0.5 U1 + 0.5 U2),
/// Q(2,hold) = g U2, Q(2,move) = -0.2 + g U2 (2.5 clamps to 2). From U = 0, U1 and U2 stay 0
/// (holding is free), and U0 evolves as max(-1 + 0.9 U0, -1.2 + 0.45 U0):
///   warm 1: max(-1, -1.2) = -1;  warm 2: max(-1.9, -1.65) = -1.65.
/// Layer 0 (third application): Q(0,hold) = -1 + 0.9 (-1.65) = -2.485,
///   Q(0,move) = -1.2 + 0.45 (-1.65) = -1.9425 -> U0 = -1.9425; Q(1,.) = (0, -0.2); Q(2,.) = (0, -0.2).
/// Layer 1 (no terminal cost): Q(0,hold) = 0.9 (-1.9425) = -1.74825,
///   Q(0,move) = -0.2 + 0.9 (0.5 (-1.9425)) = -1.074125; Q(1,.) = (0, -0.2); Q(2,.) = (0, -0.2).
#[test]
fn known_answer_with_warm_start_and_discount() {
    for duplicate in [false, true] {
        let mdp = Line::new(duplicate);
        let mut options = SolveOptions::new(vec![0.0, 1.0]);
        options.warm_start_iterations = 2;
        options.discount = 0.9;
        let mut record = Record::default();
        let solution = solve(&mdp, &options, &mut record).unwrap();
        let t = &solution.table;
        let expected = [
            [[-2.485, -1.9425], [0.0, -0.2], [0.0, -0.2]],
            [[-1.74825, -1.074125], [0.0, -0.2], [0.0, -0.2]],
        ];
        for (tau, layer) in expected.iter().enumerate() {
            for (s, actions) in layer.iter().enumerate() {
                for (a, &want) in actions.iter().enumerate() {
                    let got = f64::from(t.q(tau, s, a));
                    assert!(
                        (got - want).abs() < 1e-6,
                        "dup {duplicate} tau {tau} s {s} a {a}: {got} vs {want}"
                    );
                }
            }
        }
        // Rows: hold -> 1 corner each (3); move -> 2, 2, 1 corners; duplicates merged.
        let structure = record.structure.unwrap();
        assert_eq!(structure.entries, 8, "dup {duplicate}");
        assert_eq!(structure.rows, 6);
        assert!(!structure.shared_rows);
        assert_eq!(record.warm.len(), 2);
        assert!(record.warm.iter().all(|p| p.tau.is_nan() && p.total == 2));
        assert_eq!(
            record.layers.iter().map(|p| p.tau).collect::<Vec<_>>(),
            vec![0.0, 1.0]
        );
        assert_eq!(solution.stats.updates, 8 * 4);
        assert_eq!(t.tau_values(), &[0.0, 1.0]);
        assert_eq!(t.action_names(), &["hold".to_string(), "move".to_string()]);
    }
}

/// Without warm start and with discount 1: layer 0 is one backup from U = 0, so
/// Q_0 = R_0 exactly: (-1, -1.2), (0, -0.2), (0, -0.2); then U0 = -1 and layer 1 gives
/// Q(0,hold) = -1, Q(0,move) = -0.2 + 0.5 (-1) = -0.7.
#[test]
fn no_warm_start_layer_zero_is_the_reward() {
    let mdp = Line::new(false);
    let solution = solve(&mdp, &SolveOptions::new(vec![0.0, 1.0]), &mut NoObserver).unwrap();
    let t = &solution.table;
    assert_eq!(t.layer(0), &[-1.0, -1.2, 0.0, -0.2, 0.0, -0.2]);
    assert!((t.q(1, 0, 0) + 1.0).abs() < 1e-7);
    assert!((t.q(1, 0, 1) + 0.7).abs() < 1e-7);
}

/// A 2-D MDP whose action only sets the discrete `prev` axis of the successor: the continuous
/// successor of (x, y, prev) depends on prev (the advisory flown), as in HorizontalCAS. Solved
/// with shared rows (claim = true) and without (claim = false), the tables must be bitwise equal.
struct Lagged {
    grid: RectilinearGrid,
    actions: Vec<String>,
    claim: bool,
    /// Make the continuous part depend on the action (breaks the claim).
    cheat: bool,
    /// What `reward_constant_from_layer` declares (the reward really is constant from layer 1).
    constant_from: Option<usize>,
    /// Counts reward calls.
    reward_calls: std::sync::atomic::AtomicUsize,
}

impl Lagged {
    fn new(claim: bool, cheat: bool) -> Self {
        let grid = RectilinearGrid::new(vec![
            Axis::continuous("x", vec![0.0, 1.0, 2.5, 4.0, 6.0, 9.0]).unwrap(),
            Axis::linspace("y", -1.0, 1.0, 7).unwrap(),
            Axis::discrete("prev", 3).unwrap(),
        ])
        .unwrap();
        Self {
            grid,
            actions: vec!["none".into(), "left".into(), "right".into()],
            claim,
            cheat,
            constant_from: None,
            reward_calls: Default::default(),
        }
    }
}

impl StateSpace for Lagged {
    fn state_grid(&self) -> &RectilinearGrid {
        &self.grid
    }
}

impl ActionSpace for Lagged {
    fn action_names(&self) -> &[String] {
        &self.actions
    }
}

impl Transition for Lagged {
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>) {
        let flown = [0.0, 0.15, -0.15][state[2] as usize];
        let extra = if self.cheat && action == 2 { 0.01 } else { 0.0 };
        for (dy, w) in [(0.0, 0.34), (0.07, 0.33), (-0.07, 0.33)] {
            for (dx, v) in [(-0.8, 0.5), (-1.3, 0.25), (-0.3, 0.25)] {
                out.push(sample(
                    w * v,
                    &[state[0] + dx, state[1] + flown + dy + extra, action as f64],
                ));
            }
        }
    }

    fn action_changes_only_discrete_axes(&self) -> bool {
        self.claim
    }
}

impl Reward for Lagged {
    fn reward_constant_from_layer(&self) -> Option<usize> {
        self.constant_from
    }

    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64 {
        self.reward_calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let near = if tau_index == 0 {
            -(-state[0] / 2.0).exp() * (1.0 - state[1].abs())
        } else {
            0.0
        };
        let alert = if action == 0 { 0.0 } else { -1e-3 };
        let reversal = if action != 0 && state[2] != 0.0 && action as f64 != state[2] {
            -0.05
        } else {
            0.0
        };
        near + alert + reversal
    }
}

fn lagged_options() -> SolveOptions {
    let mut options = SolveOptions::new((0..8).map(f64::from).collect());
    options.warm_start_iterations = 5;
    options.chunk_states = 7; // many small chunks, so threads really split the work
    options
}

#[test]
fn shared_rows_give_the_same_table() {
    let mut shared_record = Record::default();
    let shared = solve(
        &Lagged::new(true, false),
        &lagged_options(),
        &mut shared_record,
    )
    .unwrap();
    let mut plain_record = Record::default();
    let plain = solve(
        &Lagged::new(false, false),
        &lagged_options(),
        &mut plain_record,
    )
    .unwrap();
    let (s, p) = (
        shared_record.structure.unwrap(),
        plain_record.structure.unwrap(),
    );
    assert!(s.shared_rows && !p.shared_rows);
    assert_eq!(
        s.entries * 3,
        p.entries,
        "one shared row per state instead of one per action"
    );
    assert_eq!(shared.stats.updates, plain.stats.updates);
    let a: Vec<u32> = shared.table.values().iter().map(|v| v.to_bits()).collect();
    let b: Vec<u32> = plain.table.values().iter().map(|v| v.to_bits()).collect();
    assert_eq!(a, b);
}

#[test]
fn a_broken_shared_row_claim_is_caught() {
    let err = solve(&Lagged::new(true, true), &lagged_options(), &mut NoObserver).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, MdpError::InvalidMdp { .. }), "{text}");
    assert!(text.contains("action 2") && text.contains("`y`"), "{text}");
}

#[test]
fn bitwise_identical_at_1_2_and_8_threads() {
    let mdp = Lagged::new(true, false);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let solution = pool
            .install(|| solve(&mdp, &lagged_options(), &mut NoObserver))
            .unwrap();
        assert_eq!(solution.stats.threads, threads);
        solution
            .table
            .values()
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<u32>>()
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(8));
    // The unshared variant as well (other code path).
    let plain = Lagged::new(false, false);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(8)
        .build()
        .unwrap();
    let eight = pool
        .install(|| solve(&plain, &lagged_options(), &mut NoObserver))
        .unwrap();
    assert_eq!(
        one,
        eight
            .table
            .values()
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<u32>>()
    );
}

#[test]
fn memory_estimate_and_refusal() {
    let mdp = Lagged::new(false, false);
    let options = lagged_options();
    let estimate = casx_mdp::solver::estimate_memory(&mdp, &options).unwrap();
    let states = mdp.grid.len() as u64;
    assert_eq!(estimate.table_bytes, 4 * 8 * states * 3);
    assert_eq!(estimate.value_bytes, 2 * 8 * states);
    let mut record = Record::default();
    let solution = solve(&mdp, &options, &mut record).unwrap();
    let actual = record.structure.unwrap().bytes as f64;
    let ratio = estimate.structure_bytes as f64 / actual;
    assert!(
        (0.8..1.6).contains(&ratio),
        "structure estimate {} vs actual {actual}",
        estimate.structure_bytes
    );
    assert_eq!(solution.stats.estimate, estimate);

    let mut tight = options.clone();
    tight.max_memory_bytes = 10_000;
    let err = solve(&mdp, &tight, &mut NoObserver).unwrap_err();
    let text = err.to_string();
    match err {
        MdpError::MemoryLimit {
            estimate_bytes,
            limit_bytes,
            ..
        } => {
            assert_eq!(estimate_bytes, estimate.total_bytes());
            assert_eq!(limit_bytes, 10_000);
        }
        other => panic!("expected MemoryLimit, got {other}"),
    }
    assert!(
        text.contains(&estimate.total_bytes().to_string()) && text.contains("10000"),
        "{text}"
    );
}

#[test]
fn invalid_options_are_rejected() {
    let mdp = Line::new(false);
    let mut o = SolveOptions::new(vec![0.0, 1.0]);
    o.discount = 0.0;
    assert!(matches!(
        solve(&mdp, &o, &mut NoObserver),
        Err(MdpError::InvalidOption {
            option: "discount",
            ..
        })
    ));
    let o = SolveOptions::new(vec![]);
    assert!(matches!(
        solve(&mdp, &o, &mut NoObserver),
        Err(MdpError::InvalidOption {
            option: "tau_values",
            ..
        })
    ));
    let o = SolveOptions::new(vec![1.0, 0.0]);
    assert!(matches!(
        solve(&mdp, &o, &mut NoObserver),
        Err(MdpError::InvalidOption {
            option: "tau_values",
            ..
        })
    ));
    // User-given sizes have maxima, refused by name (before any sweep or allocation).
    use casx_mdp::solver::{MAX_TAU_LAYERS, MAX_WARM_START_ITERATIONS};
    let too_many: Vec<f64> = (0..=MAX_TAU_LAYERS).map(|i| i as f64).collect();
    let err = solve(&mdp, &SolveOptions::new(too_many), &mut NoObserver).unwrap_err();
    assert!(
        matches!(
            err,
            MdpError::InvalidOption {
                option: "tau_values",
                ..
            }
        ) && err.to_string().contains("at most 10000"),
        "{err}"
    );
    let mut o = SolveOptions::new(vec![0.0, 1.0]);
    o.warm_start_iterations = MAX_WARM_START_ITERATIONS + 1;
    let err = casx_mdp::solver::estimate_memory(&mdp, &o).unwrap_err();
    assert!(
        matches!(
            err,
            MdpError::InvalidOption {
                option: "warm_start_iterations",
                ..
            }
        ),
        "{err}"
    );
    o.warm_start_iterations = MAX_WARM_START_ITERATIONS;
    assert!(casx_mdp::solver::estimate_memory(&mdp, &o).is_ok());
}

/// The estimate's sums saturate instead of wrapping to a small number that would pass the
/// memory check.
#[test]
fn memory_estimate_totals_saturate() {
    let e = casx_mdp::solver::MemoryEstimate {
        structure_bytes: u64::MAX - 5,
        value_bytes: 10,
        table_bytes: u64::MAX,
        scratch_bytes: 1,
        reward_cache_bytes: 1,
        entries_per_row: 1.0,
        shared_rows: true,
    };
    assert_eq!(e.total_bytes(), u64::MAX);
}

/// Successor samples with NaN coordinates or weights above 1 are MDP bugs, reported as such.
#[test]
fn bad_successors_are_reported() {
    struct Bad(RectilinearGrid, Vec<String>, bool);
    impl StateSpace for Bad {
        fn state_grid(&self) -> &RectilinearGrid {
            &self.0
        }
    }
    impl ActionSpace for Bad {
        fn action_names(&self) -> &[String] {
            &self.1
        }
    }
    impl Transition for Bad {
        fn successors(&self, state: &[f64], _action: usize, out: &mut Vec<SuccessorSample>) {
            if self.2 {
                out.push(sample(1.0, &[if state[0] > 0.5 { f64::NAN } else { 0.0 }]));
            } else {
                out.push(sample(0.7, &[0.0]));
                out.push(sample(0.7, &[1.0]));
            }
        }
    }
    impl Reward for Bad {
        fn reward(&self, _: &[f64], _: usize, _: usize) -> f64 {
            0.0
        }
    }
    let grid = RectilinearGrid::new(vec![Axis::continuous("x", vec![0.0, 1.0]).unwrap()]).unwrap();
    let nan = Bad(grid.clone(), vec!["a".into()], true);
    let err = solve(&nan, &SolveOptions::new(vec![0.0]), &mut NoObserver).unwrap_err();
    assert!(
        err.to_string().contains("state 1") && err.to_string().contains("`x` = NaN"),
        "{err}"
    );
    let heavy = Bad(grid, vec!["a".into()], false);
    let err = solve(&heavy, &SolveOptions::new(vec![0.0]), &mut NoObserver).unwrap_err();
    assert!(err.to_string().contains("sum to 1.4"), "{err}");
}

/// Solve, write, memory-map back and query through QMDP: at grid nodes and layer tau values the
/// policy returns exactly the stored Q values; between layers it interpolates tau linearly.
#[test]
fn solve_write_open_and_query() {
    use casx_mdp::policy::{ActionMask, QmdpPolicy};
    use casx_mdp::table::QTable;
    let mdp = Lagged::new(true, false);
    let mut solution = solve(&mdp, &lagged_options(), &mut NoObserver).unwrap();
    solution.table.set_logic(99, "kind = \"lagged\"");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lagged.casxq");
    solution.table.write(&path).unwrap();
    let table = QTable::open(&path, Some(99)).unwrap();
    assert_eq!(table.metadata(), "kind = \"lagged\"");
    let policy = QmdpPolicy::new(&table).unwrap();
    let grid = table.state_grid();
    let mut coords = vec![0.0; grid.dims() + 1];
    let mut q = vec![0.0; 3];
    for state in (0..grid.len()).step_by(11) {
        grid.point(state, &mut coords);
        for tau_index in [0usize, 3, 7] {
            coords[grid.dims()] = table.tau_values()[tau_index];
            policy.q_values_at(&coords, &mut q).unwrap();
            for a in 0..3 {
                assert_eq!(
                    q[a],
                    f64::from(table.q(tau_index, state, a)),
                    "state {state} tau {tau_index} a {a}"
                );
            }
        }
        coords[grid.dims()] = 2.25; // a quarter of the way from layer 2 to layer 3
        policy.q_values_at(&coords, &mut q).unwrap();
        for a in 0..3 {
            let want =
                0.75 * f64::from(table.q(2, state, a)) + 0.25 * f64::from(table.q(3, state, a));
            assert!((q[a] - want).abs() < 1e-9);
        }
        assert!(
            policy
                .advise(&[(1.0, &coords)], ActionMask::all(3))
                .unwrap()
                .is_some()
        );
    }
}

/// Reward caching never changes the table, and computes each cached layer once: 8 layers after
/// 5 warm-start iterations is 13 sweeps; without caching every sweep calls the reward for every
/// (state, action); with the layer-0 cache only layers 1..8 do (plus the one cached layer 0);
/// declaring the reward constant from layer 1 leaves two computed layers in all.
#[test]
fn reward_caching_is_exact_and_counts() {
    use std::sync::atomic::Ordering;
    let states_actions = Lagged::new(true, false).grid.len() * 3;
    let mut tables = Vec::new();
    for (cache, constant_from, layers_computed) in [
        (false, None, 13),
        (true, None, 1 + 7),
        (true, Some(1), 2),
        (false, Some(1), 13),
    ] {
        let mut mdp = Lagged::new(true, false);
        mdp.constant_from = constant_from;
        let mut options = lagged_options();
        options.cache_rewards = cache;
        let estimate = casx_mdp::solver::estimate_memory(&mdp, &options).unwrap();
        mdp.reward_calls.store(0, Ordering::Relaxed);
        let solution = solve(&mdp, &options, &mut NoObserver).unwrap();
        assert_eq!(
            mdp.reward_calls.load(Ordering::Relaxed),
            layers_computed * states_actions,
            "cache {cache} constant_from {constant_from:?}"
        );
        let cached_layers = match (cache, constant_from) {
            (false, _) => 0,
            (true, None) => 1,
            (true, Some(_)) => 2,
        };
        assert_eq!(
            estimate.reward_cache_bytes,
            cached_layers * 8 * states_actions as u64
        );
        tables.push(
            solution
                .table
                .values()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<u32>>(),
        );
    }
    assert!(tables.iter().all(|t| *t == tables[0]));
}
