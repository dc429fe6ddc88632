//! The three searches on small encounters with the `-tiny` presets solved in the test: the same
//! failures at 1 and 2 threads; every kept failure replays to its NMAC bit for bit through
//! `casx_sim::simulate_carried` (the function `casx simulate` flies a carried sequence with);
//! the metrics agree with the failures; bad settings and unsearchable encounters are refused.

use casx_dynamics::{AircraftKind, AircraftState, Command};
use casx_encounters::{Encounter, EncounterTrack, NominalGeometry};
use casx_sim::{Equipage, LogicSet, SimConfig, TableLogic};
use casx_stress::{Method, NoObserver, SearchSettings, StressError, search, search_encounter};
use std::f64::consts::PI;
use std::sync::OnceLock;

fn solve(preset: &str) -> TableLogic {
    let config = casx_logics::presets::preset_config(preset).expect("preset");
    let solution =
        casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver).expect("solve");
    TableLogic::new(casx_logics::OnlineLogic::from_table(solution.table, preset).expect("table"))
}

fn vertical() -> &'static LogicSet<&'static TableLogic> {
    static TABLE: OnceLock<TableLogic> = OnceLock::new();
    static SET: OnceLock<LogicSet<&'static TableLogic>> = OnceLock::new();
    SET.get_or_init(|| LogicSet::new([TABLE.get_or_init(|| solve("vertical-tiny"))]).expect("set"))
}

fn none() -> &'static LogicSet<&'static TableLogic> {
    static SET: OnceLock<LogicSet<&'static TableLogic>> = OnceLock::new();
    SET.get_or_init(|| LogicSet::new([]).expect("empty set"))
}

fn track(x: f64, y: f64, h: f64, heading: f64, n: usize) -> EncounterTrack {
    EncounterTrack {
        kind: AircraftKind::FixedWing,
        initial: AircraftState {
            x_ft: x,
            y_ft: y,
            h_ft: h,
            ground_speed_fps: 200.0,
            heading_rad: heading,
            vertical_rate_fps: 0.0,
        },
        commands: vec![Command::default(); n],
    }
}

/// Head-on encounters 40 s to CPA, offset laterally and vertically so that the logic usually
/// resolves them and a search has something to find.
fn encounters() -> Vec<(u64, Encounter)> {
    [
        (8000.0, 0.0, 0.0),
        (8000.0, 300.0, 80.0),
        (6000.0, 150.0, 40.0),
        (6000.0, 400.0, 110.0),
        (10000.0, 200.0, 120.0),
    ]
    .into_iter()
    .enumerate()
    .map(|(i, (x, dy, dh))| {
        (
            i as u64,
            Encounter {
                id: 100 + i as u64,
                weight: 1.0,
                own: track(0.0, 0.0, 5000.0, 0.0, 50),
                intruder: track(x, dy, 5000.0 + dh, PI, 50),
                nominal: NominalGeometry::default(),
                variables: vec![],
            },
        )
    })
    .collect()
}

fn settings(budget: u64) -> SearchSettings {
    let mut s = SearchSettings {
        budget,
        seed: 5,
        keep_sequences: 3,
        ..SearchSettings::default()
    };
    s.ce.population = 20;
    s
}

#[test]
fn searches_are_deterministic_and_failures_replay() {
    let config = SimConfig::default();
    let equipage = Equipage {
        own: vertical(),
        intruder: none(),
    };
    let settings = settings(60);
    let set = encounters();
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                search(
                    &set,
                    equipage,
                    &config,
                    &Method::ALL,
                    &settings,
                    &NoObserver,
                )
            })
            .expect("search")
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one, two, "1 and 2 threads differ");
    let mut failures = 0;
    for (result, (_, encounter)) in one.iter().zip(&set) {
        for m in &result.methods {
            eprintln!(
                "encounter {} {}: {} failures, first {:?}, best ll {:?}",
                result.index, m.method, m.failures, m.first_failure_index, m.best_log_likelihood
            );
            assert_eq!(m.simulations, 60);
            assert_eq!(m.failures as usize, m.found.len());
            assert_eq!(m.failure_rate, m.failures as f64 / 60.0);
            assert_eq!(
                m.best_log_likelihood,
                m.found.first().map(|f| f.log_likelihood)
            );
            assert_eq!(
                m.first_failure_index,
                m.found.iter().map(|f| f.iteration).min()
            );
            for (rank, f) in m.found.iter().enumerate() {
                failures += 1;
                assert!(f.log_likelihood <= m.best_log_likelihood.unwrap());
                assert_eq!(f.disturbances.is_some(), rank < 3);
                let Some(carried) = f.carried(settings.seed, &settings.model) else {
                    continue;
                };
                // Replayed under another --seed: the carried seed decides.
                let replay = casx_sim::simulate_carried(
                    encounter,
                    result.index,
                    equipage,
                    &config,
                    &carried,
                )
                .expect("replay");
                assert!(replay.record.nmac, "failure {} did not replay", f.iteration);
                assert_eq!(replay.record.hmd_ft.to_bits(), f.hmd_ft.to_bits());
                assert_eq!(replay.record.vmd_ft.to_bits(), f.vmd_ft.to_bits());
            }
        }
    }
    assert!(
        failures > 0,
        "no search found a failure: the test shows nothing"
    );
}

#[test]
fn bad_settings_and_unsearchable_encounters_are_refused() {
    let config = SimConfig::default();
    let equipage = Equipage {
        own: vertical(),
        intruder: none(),
    };
    let set = encounters();
    let zero = SearchSettings {
        budget: 0,
        ..SearchSettings::default()
    };
    let err = search_encounter(&set[0].1, 0, equipage, &config, Method::Mcts, &zero).unwrap_err();
    assert!(err.to_string().contains("budget"), "{err}");
    for share in [1.0, -0.1, f64::NAN] {
        let mut bad = settings(5);
        bad.mcts.ce_stage_share = share;
        let err =
            search_encounter(&set[0].1, 0, equipage, &config, Method::Mcts, &bad).unwrap_err();
        assert!(err.to_string().contains("ce stage share"), "{share}: {err}");
    }
    assert!("beam".parse::<Method>().is_err());
    assert_eq!("ce".parse::<Method>().unwrap(), Method::CrossEntropy);
    assert_eq!(
        Method::parse_list("mc, mcts,mc").unwrap(),
        vec![Method::MonteCarlo, Method::Mcts]
    );
    let err = Method::parse_list("mcts,beam").unwrap_err().to_string();
    assert!(err.contains("`method` = beam"), "{err}");
    let mut empty = set[0].1.clone();
    empty.own.commands.clear();
    let err = search_encounter(
        &empty,
        7,
        equipage,
        &config,
        Method::MonteCarlo,
        &settings(5),
    )
    .unwrap_err();
    assert!(
        matches!(err, StressError::Unsearchable { index: 7, .. }),
        "{err}"
    );
}
