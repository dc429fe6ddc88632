//! Criterion benches of the figures `casx bench` reports: multilinear interpolation on 15^k f32
//! grids (k = 3, 5, 6; random points strictly inside the grid, one lookup per iteration) and one
//! backup sweep of the 5-D, 9-successor `casx_mdp::bench::BackupBenchMdp`.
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

criterion_group!(benches, interpolation, backup);
criterion_main!(benches);
