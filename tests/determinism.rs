//! Cross-crate determinism of the closed-loop simulation: the per-encounter CSV is byte-identical
//! at 1, 2 and 8 threads, and between a sharded run (shards concatenated in order) and an
//! unsharded one. Uses the logics' `-tiny` presets solved here and a seeded mix of geometries.

use casx::dynamics::{AircraftKind, AircraftState, Command};
use casx::encounters::{Encounter, EncounterTrack, NominalGeometry};
use casx::sim::{
    Dimension, Equipage, LogicSet, RecordWriter, Shard, SimConfig, TableLogic, simulate_batch,
};
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;

fn solve(preset: &str) -> TableLogic {
    let config = casx::logics::presets::preset_config(preset).expect("preset");
    let solution =
        casx::logics::solve(&config, u64::MAX, &mut casx::mdp::solver::NoObserver).expect("solve");
    TableLogic::new(casx::logics::OnlineLogic::from_table(solution.table, preset).expect("table"))
}

/// Encounters converging at t = 30 s with random headings, offsets, altitudes and manoeuvres.
fn encounters(n: u64) -> Vec<Encounter> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2024);
    (0..n)
        .map(|id| {
            let v_own: f64 = rng.random_range(120.0..230.0);
            let v_int: f64 = rng.random_range(60.0..230.0);
            let psi: f64 = rng.random_range(-PI..PI);
            let offset: f64 = rng.random_range(-1500.0..1500.0);
            let dh: f64 = rng.random_range(-400.0..400.0);
            let t_cpa = 30.0;
            // Intruder position at CPA: `offset` to the left of the ownship's CPA point.
            let (cx, cy) = (v_own * t_cpa, offset);
            let start = (
                cx - v_int * psi.cos() * t_cpa,
                cy - v_int * psi.sin() * t_cpa,
            );
            let turn: f64 = rng.random_range(-0.02..0.02);
            let climb: f64 = rng.random_range(-10.0..10.0);
            let commands = |turn: f64, climb: f64| -> Vec<Command> {
                (0..50)
                    .map(|k| Command {
                        accel_fps2: 0.0,
                        vertical_rate_fps: if k > 10 { climb } else { 0.0 },
                        turn_rate_radps: if k > 20 { turn } else { 0.0 },
                    })
                    .collect()
            };
            Encounter {
                id: 1000 + id,
                weight: rng.random_range(0.5..2.0),
                own: EncounterTrack {
                    kind: AircraftKind::FixedWing,
                    initial: AircraftState {
                        x_ft: 0.0,
                        y_ft: 0.0,
                        h_ft: 4000.0,
                        ground_speed_fps: v_own,
                        heading_rad: 0.0,
                        vertical_rate_fps: 0.0,
                    },
                    commands: commands(turn, climb),
                },
                intruder: EncounterTrack {
                    kind: AircraftKind::FixedWing,
                    initial: AircraftState {
                        x_ft: start.0,
                        y_ft: start.1,
                        h_ft: 4000.0 + dh,
                        ground_speed_fps: v_int,
                        heading_rad: psi,
                        vertical_rate_fps: 0.0,
                    },
                    commands: commands(-turn, -climb),
                },
                nominal: NominalGeometry {
                    hmd_ft: offset.abs(),
                    vmd_ft: dh.abs(),
                    tca_s: t_cpa,
                    rel_heading_rad: psi,
                },
                variables: vec![],
            }
        })
        .collect()
}

fn csv_bytes(records: &[casx::sim::EncounterRecord]) -> Vec<u8> {
    let mut w = RecordWriter::new(Vec::new()).expect("writer");
    for r in records {
        w.write(r).expect("write");
    }
    w.finish().expect("finish")
}

#[test]
fn bitwise_identical_across_threads_and_shards() {
    let tables = [
        solve("speed-tiny"),
        solve("horizontal-tiny"),
        solve("vertical-tiny"),
    ];
    let set =
        |dims: &[Dimension]| LogicSet::new(dims.iter().map(|d| &tables[d.slot()])).expect("set");
    let encounters = encounters(120);
    let config = SimConfig::default();
    let cases = [
        (
            set(&[Dimension::Speed, Dimension::Vertical, Dimension::Horizontal]),
            set(&[]),
        ),
        (
            set(&[Dimension::Vertical, Dimension::Horizontal]),
            set(&[Dimension::Vertical, Dimension::Horizontal]),
        ),
    ];
    for (own, intruder) in &cases {
        let equipage = Equipage { own, intruder };
        let run_with = |threads: usize, shard: Shard| {
            let range = shard.range(encounters.len() as u64);
            let slice = &encounters[range.start as usize..range.end as usize];
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("pool");
            pool.install(|| simulate_batch(slice, range.start, equipage, &config, 77))
                .expect("run")
        };
        let reference = csv_bytes(&run_with(1, Shard::WHOLE));
        let alerts = run_with(1, Shard::WHOLE)
            .iter()
            .filter(|r| r.alerted)
            .count();
        assert!(
            alerts > 10,
            "the case should exercise the logics ({alerts} alerts)"
        );
        for threads in [2, 8] {
            assert!(
                csv_bytes(&run_with(threads, Shard::WHOLE)) == reference,
                "{threads} threads differ from 1"
            );
        }
        let mut sharded = Vec::new();
        for index in 0..3 {
            sharded.extend(run_with(2, Shard { index, count: 3 }));
        }
        assert!(
            csv_bytes(&sharded) == reference,
            "3 shards differ from the unsharded run"
        );
        // A different master seed changes the noisy runs (the streams really depend on it).
        let other = {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(2)
                .build()
                .expect("pool");
            pool.install(|| simulate_batch(&encounters, 0, equipage, &config, 78))
                .expect("run")
        };
        assert!(csv_bytes(&other) != reference);
    }
}
