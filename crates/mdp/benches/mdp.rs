//! Criterion benches of the figures `casx bench` reports: multilinear interpolation on 15^k f32
//! grids (k = 3, 5, 6; random points strictly inside the grid, one lookup per iteration), the 6-D
//! lookup on a 5^6 grid that stays in cache (its arithmetic alone), the memory floor under the
//! 15^6 lookup (one thread's independent loads of random cache lines), and one backup sweep of
//! the 5-D, 9-successor `casx_mdp::bench::BackupBenchMdp`.
//!
//! Run with `cargo bench -p casx-mdp`.
#![allow(missing_docs)]

use std::hint::black_box;

use casx_mdp::bench::{BackupBenchMdp, interp_workload};
use casx_mdp::solver::{NoObserver, SolveOptions, solve};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

fn interpolation(c: &mut Criterion) {
    let mut group = c.benchmark_group("interpolate_15pts");
    for dims in [3usize, 5, 6] {
        let lookups = 4096;
        let (grid, values, points) = interp_workload(dims, 15, lookups, 42).expect("workload");
        group.throughput(Throughput::Elements(lookups as u64));
        group.bench_function(format!("{dims}d"), |b| {
            b.iter(|| {
                let mut sum = 0.0;
                for p in points.chunks_exact(dims) {
                    sum += grid.interpolate(black_box(&values), p);
                }
                sum
            })
        });
        let mut out = vec![0.0; lookups];
        group.bench_function(format!("{dims}d_batch"), |b| {
            b.iter(|| grid.interpolate_batch(black_box(&values), &points, &mut out))
        });
    }
    let lookups = 4096;
    let (grid, values, points) = interp_workload(6, 5, lookups, 42).expect("workload");
    group.throughput(Throughput::Elements(lookups as u64));
    group.bench_function("6d_in_cache_5pts", |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for p in points.chunks_exact(6) {
                sum += grid.interpolate(black_box(&values), p);
            }
            sum
        })
    });
    group.finish();
}

/// One thread's independent loads of random 64-byte lines of the 15^6 f32 values (45 MB): times
/// 32 lines, the least a random 15^6 lookup can cost.
fn random_cache_lines(c: &mut Criterion) {
    let (_, values, _) = interp_workload(6, 15, 1, 42).expect("workload");
    let per_line = 16;
    let lines = values.len() / per_line;
    let loads = 4096u64;
    let mut group = c.benchmark_group("memory_floor_15pts_6d");
    group.throughput(Throughput::Elements(loads));
    let mut state = 1u64;
    group.bench_function("random_cache_line", |b| {
        b.iter(|| {
            let values = black_box(&values);
            let mut sum = 0.0f32;
            for _ in 0..loads {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let line = (((state >> 32) * lines as u64) >> 32) as usize;
                sum += values[line * per_line];
            }
            sum
        })
    });
    group.finish();
}

fn backup(c: &mut Criterion) {
    let mdp = BackupBenchMdp::new(12, 21, 21).expect("mdp");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    // A solve = structure build + sweeps; the difference between the two benches is 4 sweeps
    // (`casx bench` times the sweeps alone through the solver's observer).
    let mut group = c.benchmark_group("backup_5d_9succ");
    group.sample_size(10);
    for warm in [0usize, 4] {
        group.bench_function(format!("solve_{}_sweeps", warm + 1), |b| {
            b.iter(|| {
                let mut options = SolveOptions::new(vec![0.0]);
                options.warm_start_iterations = warm;
                pool.install(|| solve(&mdp, &options, &mut NoObserver))
                    .expect("solve")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, interpolation, random_cache_lines, backup);
criterion_main!(benches);
