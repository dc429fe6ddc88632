#![allow(dead_code)] // each test binary uses a part of the shared fixtures
//! The fixtures the stepping and agent tests share: the `-tiny` presets solved once per test
//! binary, and four encounters that alert and manoeuvre.

use casx_dynamics::{AircraftKind, AircraftState, Command};
use casx_encounters::{Encounter, EncounterTrack, NominalGeometry};
use casx_sim::{Dimension, LogicSet, TableLogic};
use std::f64::consts::PI;
use std::sync::OnceLock;

pub fn solve(preset: &str) -> TableLogic {
    let config = casx_logics::presets::preset_config(preset).expect("preset");
    let solution =
        casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver).expect("solve");
    TableLogic::new(casx_logics::OnlineLogic::from_table(solution.table, preset).expect("table"))
}

pub fn tables() -> &'static [TableLogic; 3] {
    static TABLES: OnceLock<[TableLogic; 3]> = OnceLock::new();
    TABLES.get_or_init(|| {
        [
            solve("speed-tiny"),
            solve("horizontal-tiny"),
            solve("vertical-tiny"),
        ]
    })
}

pub fn set(dims: &[Dimension]) -> LogicSet<&'static TableLogic> {
    LogicSet::new(dims.iter().map(|d| &tables()[d.slot()])).expect("set")
}

pub fn track(
    x: f64,
    y: f64,
    h: f64,
    heading: f64,
    speed: f64,
    commands: Vec<Command>,
) -> EncounterTrack {
    EncounterTrack {
        kind: AircraftKind::FixedWing,
        initial: AircraftState {
            x_ft: x,
            y_ft: y,
            h_ft: h,
            ground_speed_fps: speed,
            heading_rad: heading,
            vertical_rate_fps: 0.0,
        },
        commands,
    }
}

/// Encounters that alert and manoeuvre: head-on (offset, height), a crossing with the intruder
/// climbing, and an overtake with the intruder turning; 60 to 80 s long.
pub fn encounters() -> Vec<Encounter> {
    let level = |n| vec![Command::default(); n];
    let climbing = |n| {
        vec![
            Command {
                vertical_rate_fps: 15.0,
                ..Command::default()
            };
            n
        ]
    };
    let turning = |n| {
        vec![
            Command {
                turn_rate_radps: 1.5f64.to_radians(),
                accel_fps2: -0.5,
                ..Command::default()
            };
            n
        ]
    };
    let nominal = NominalGeometry {
        hmd_ft: 0.0,
        vmd_ft: 0.0,
        tca_s: 40.0,
        rel_heading_rad: PI,
    };
    let pair = |id, own, intruder| Encounter {
        id,
        weight: 1.0 + id as f64,
        own,
        intruder,
        nominal,
        variables: vec![],
    };
    vec![
        pair(
            0,
            track(0.0, 0.0, 5000.0, 0.0, 200.0, level(60)),
            track(16_000.0, 0.0, 5000.0, PI, 200.0, level(60)),
        ),
        pair(
            1,
            track(0.0, 0.0, 5000.0, 0.0, 200.0, level(60)),
            track(16_000.0, 300.0, 5080.0, PI, 200.0, level(60)),
        ),
        pair(
            2,
            track(0.0, 0.0, 5000.0, 0.0, 220.0, level(70)),
            track(8_800.0, -8_800.0, 4600.0, PI / 2.0, 220.0, climbing(70)),
        ),
        pair(
            3,
            track(0.0, 0.0, 5000.0, 0.0, 250.0, level(80)),
            track(4_000.0, 400.0, 5020.0, 0.1, 150.0, turning(80)),
        ),
    ]
}
