//! The per-state rate of `casx policy`'s lookups in Rust: each state checked
//! ([`PolicyQuery::new`]) and looked up with the table's online settings, one query at a time
//! in input order ([`OnlineLogic::policy`], `1_thread`, `all_threads`) and as a batch in table
//! order ([`OnlineLogic::policy_batch`], `batch_1_thread`, `batch_all_threads`: what the Python
//! package runs). The Rust side of the package's throughput target: `python/bench/bench_table.py`
//! runs this bench and `casx.Table.advisories` on the same table and the same states.
//!
//! `CASX_BENCH_TABLE`: the table (default: `horizontal-tiny`, solved here); `CASX_BENCH_STATES`:
//! a `.npy` file of float64 states, shape (n, columns) in `policy_columns` order with `prev_adv`
//! as the action index (default: 100,000 random states over the table's grid).
//!
//! The one-thread figures are on-CPU time (`/proc/thread-self/schedstat`, as `casx bench`), so
//! that a shared machine's other work does not count; the all-thread figures are wall time.
//!
//! `cargo bench -p casx-logics --bench policy`
#![allow(missing_docs)]

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use casx_logics::{OnlineLogic, PolicyQuery, policy_columns};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;

/// On-CPU time of the calling thread (ns), where Linux tells it.
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

/// `iters` runs of `f` timed on the calling thread's CPU clock (wall time where unknown).
fn on_cpu<T>(iters: u64, mut f: impl FnMut() -> T) -> Duration {
    let (cpu, wall) = (thread_cpu_ns(), Instant::now());
    for _ in 0..iters {
        black_box(f());
    }
    match (cpu, thread_cpu_ns()) {
        (Some(a), Some(b)) if b > a => Duration::from_nanos(b - a),
        _ => wall.elapsed(),
    }
}

/// The float64 values of a C-order `.npy` file of shape (n, columns).
fn read_npy(path: &Path, columns: usize) -> Vec<f64> {
    let bytes = std::fs::read(path).expect("reading CASX_BENCH_STATES");
    assert_eq!(&bytes[..6], b"\x93NUMPY", "not a .npy file");
    let (len, start) = if bytes[6] == 1 {
        (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10)
    } else {
        (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        )
    };
    let header = std::str::from_utf8(&bytes[start..start + len]).expect("npy header");
    assert!(
        header.contains("'descr': '<f8'") && header.contains("'fortran_order': False"),
        "expected a C-order float64 array, got {header}"
    );
    let values: Vec<f64> = bytes[start + len..]
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
        .collect();
    assert_eq!(values.len() % columns, 0, "not (n, {columns}) values");
    values
}

/// `n` states uniform over the table's grid box (SplitMix64, seed 1).
fn random_states(logic: &OnlineLogic, n: usize) -> Vec<f64> {
    let mut state = 1u64;
    let mut uniform = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let axes = logic.table().state_grid().axes();
    let columns = policy_columns(logic.dimension()).len();
    let tau_max = logic.tau_max_s();
    let mut out = Vec::with_capacity(n * columns);
    for _ in 0..n {
        for c in 0..columns - 2 {
            let cuts = axes[c].cuts().expect("continuous axis");
            let (lo, hi) = (cuts[0], cuts[cuts.len() - 1]);
            out.push(lo + (hi - lo) * uniform());
        }
        out.push(tau_max * uniform());
        out.push((uniform() * logic.n_actions() as f64).floor());
    }
    out
}

/// The advisory of row `row` (the checks and the lookup `casx policy` makes).
fn advise(logic: &OnlineLogic, data: &[f64], columns: usize, row: usize, q: &mut [f64]) -> usize {
    let values = &data[row * columns..(row + 1) * columns];
    let prev = logic.prev_from_number(values[columns - 1]).expect("prev");
    let query = PolicyQuery::new(logic.dimension(), &values[..columns - 1], prev).expect("row");
    logic.policy(&query, false, q)
}

fn policy(c: &mut Criterion) {
    let _dir;
    let table = match std::env::var_os("CASX_BENCH_TABLE") {
        Some(path) => std::path::PathBuf::from(path),
        None => {
            _dir = tempfile::tempdir().expect("temporary directory");
            let config = casx_logics::presets::preset_config("horizontal-tiny").expect("preset");
            let solution = casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver)
                .expect("solve");
            let path = _dir.path().join("horizontal-tiny.casxq");
            solution.table.write(&path).expect("write");
            path
        }
    };
    let logic = OnlineLogic::open(&table).expect("table");
    let columns = policy_columns(logic.dimension()).len();
    let data = match std::env::var_os("CASX_BENCH_STATES") {
        Some(path) => read_npy(Path::new(&path), columns),
        None => random_states(&logic, 100_000),
    };
    let n = data.len() / columns;
    let n_actions = logic.n_actions();
    let mut group = c.benchmark_group("policy");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(8));
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("1_thread", |b| {
        b.iter_custom(|iters| {
            on_cpu(iters, || {
                let mut q = vec![0.0; n_actions];
                let mut sum = 0usize;
                for row in 0..n {
                    sum += advise(&logic, black_box(&data), columns, row, &mut q);
                }
                sum
            })
        })
    });
    group.bench_function("all_threads", |b| {
        b.iter(|| {
            (0..n)
                .into_par_iter()
                .with_min_len(2048)
                .map_init(
                    || vec![0.0; n_actions],
                    |q, row| advise(&logic, black_box(&data), columns, row, q),
                )
                .sum::<usize>()
        })
    });
    let run_batch = || {
        let queries: Vec<PolicyQuery> = (0..n)
            .into_par_iter()
            .with_min_len(2048)
            .map(|row| {
                let values = &data[row * columns..(row + 1) * columns];
                let prev = logic.prev_from_number(values[columns - 1]).expect("prev");
                PolicyQuery::new(logic.dimension(), &values[..columns - 1], prev).expect("row")
            })
            .collect();
        let mut advisories = vec![0usize; n];
        logic.policy_batch(black_box(&queries), false, &mut advisories, None);
        advisories
    };
    group.bench_function("batch_all_threads", |b| b.iter(run_batch));
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    // `install` runs the whole measurement on the pool's one worker thread, whose clock is read.
    group.bench_function("batch_1_thread", |b| {
        one.install(|| b.iter_custom(|iters| on_cpu(iters, run_batch)))
    });
    group.finish();
}

criterion_group!(benches, policy);
criterion_main!(benches);
