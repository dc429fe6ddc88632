//! Stepping throughput: one aircraft-second per iteration element.
//!
//! `cargo bench -p casx-dynamics --bench step` reports the time per 1000-step track; steps per
//! second = 1000 / that time.

use std::hint::black_box;

use casx_dynamics::{
    Advisories, AircraftState, Command, PerDimension, Performance, Pilot, PilotConfig,
    TurnAdvisory, VerticalAdvisory, integrate, step,
};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const STEPS: usize = 1000;

fn commands() -> Vec<Command> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    (0..STEPS)
        .map(|_| Command {
            accel_fps2: rng.random_range(-2.0..2.0),
            vertical_rate_fps: rng.random_range(-30.0..30.0),
            turn_rate_radps: rng.random_range(-0.05..0.05),
        })
        .collect()
}

fn bench_step(c: &mut Criterion) {
    let perf = Performance::fixed_wing();
    let cmds = commands();
    let start = AircraftState {
        ground_speed_fps: 300.0,
        h_ft: 8000.0,
        ..AircraftState::default()
    };
    let mut group = c.benchmark_group("dynamics");
    group.throughput(Throughput::Elements(STEPS as u64));
    group.bench_function("nominal_step_x1000", |b| {
        b.iter(|| {
            let mut s = start;
            for cmd in &cmds {
                s = step(&s, black_box(cmd), &perf, 1.0);
            }
            black_box(s)
        })
    });
    let advisories = Advisories {
        horizontal: Some(TurnAdvisory::from_deg_per_s(3.0)),
        vertical: Some(VerticalAdvisory::climb_at_least(25.0)),
        ..Advisories::NONE
    };
    group.bench_function("pilot_markov_step_x1000", |b| {
        b.iter(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(11);
            let mut pilot =
                Pilot::with_responding(PilotConfig::markov(), PerDimension::splat(true));
            let mut s = start;
            for cmd in &cmds {
                pilot.update(black_box(&advisories), 1.0, &mut rng);
                s = integrate(&s, &pilot.command(cmd, &s, &perf), 1.0);
            }
            black_box(s)
        })
    });
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
