//! The stepping API against `simulate_encounter` on the same encounters (issue 22's overhead
//! target, inside one process; `casx bench step` times the same modes as whole commands).
//!
//! `cargo bench -p casx-sim --bench stepping`: the tests' four manoeuvring encounters (the shared
//! fixtures) flown once per iteration with V (the `vertical-tiny` preset, solved here) through
//! `casx_sim::bench::fly_set` in each mode; the ratio of a mode's time to `simulate`'s is the
//! overhead.

use casx_sim::bench::{StepApi, fly_set};
use casx_sim::{Dimension, DisturbanceModel, Equipage, SimConfig, SimError};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;

#[path = "../tests/common/mod.rs"]
mod common;

fn bench_modes(c: &mut Criterion) {
    let encounters = common::encounters();
    let seconds: usize = encounters.iter().map(|e| e.own.commands.len()).sum();
    let (own, intruder) = (common::set(&[Dimension::Vertical]), common::set(&[]));
    let equipage = Equipage {
        own: &own,
        intruder: &intruder,
    };
    let config = SimConfig::default();
    let mut group = c.benchmark_group("stepping");
    group.throughput(Throughput::Elements(seconds as u64));
    for (name, api) in [
        ("simulate", StepApi::Simulate),
        (
            "stepper_perturbed",
            StepApi::Stepper(DisturbanceModel::default()),
        ),
        (
            "stepper_as_given",
            StepApi::Stepper(DisturbanceModel::SURVEILLANCE_ONLY),
        ),
        ("agent", StepApi::Agent),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let flown = fly_set(
                    encounters.iter().cloned().map(Ok::<_, SimError>),
                    equipage,
                    &config,
                    1,
                    api,
                )
                .expect("fly");
                black_box(flown.min_hsep_sum_ft)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_modes);
criterion_main!(benches);
