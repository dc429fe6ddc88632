//! Closed-loop throughput per core: LLCEM encounters flown with H and S+V+H (5 belief samples).
//!
//! `cargo bench -p casx-sim --bench closed_loop`. Tables: the Q-table files in
//! `$CASX_BENCH_TABLES` (one per dimension, for example the default presets solved with
//! `casx solve`), else the `-tiny` presets solved here. Encounters: `$CASX_BENCH_ENCOUNTERS`
//! (a `.casxe` file), else 2000 LLCEM encounters generated from the shared model files.
//! Prints encounters/s and encounter-steps/s on one thread, and the peak resident memory.

use casx_encounters::{Encounter, SetReader};
use casx_sim::bench::measure_throughput;
use casx_sim::{Dimension, Equipage, LogicSelection, LogicSet, SimConfig, TableLogic, load_tables};
use std::path::PathBuf;

fn solve(preset: &str) -> TableLogic {
    let config = casx_logics::presets::preset_config(preset).expect("preset");
    let solution =
        casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver).expect("solve");
    TableLogic::new(casx_logics::OnlineLogic::from_table(solution.table, preset).expect("table"))
}

fn encounters() -> Option<Vec<Encounter>> {
    if let Some(path) = std::env::var_os("CASX_BENCH_ENCOUNTERS") {
        let reader = SetReader::open(&PathBuf::from(path)).expect("encounter set");
        return Some(reader.map(|e| e.expect("encounter")).collect());
    }
    let dir = casx_testutil::encounter_model_dir()?;
    let model =
        casx_encounters::BayesNetModel::from_file(&dir.join("cor_v1.txt")).expect("cor_v1.txt");
    let generator = casx_encounters::LlcemGenerator::new(
        casx_encounters::LlcemModel::new(model).expect("llcem"),
    );
    let mut out = Vec::new();
    casx_encounters::generate_range(&generator, 1, 0, 2000, &casx_encounters::NoObserver, |e| {
        out.push(e);
        Ok(())
    })
    .expect("generate");
    Some(out)
}

fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn main() {
    let Some(encounters) = encounters() else {
        eprintln!("no encounters (set CASX_BENCH_ENCOUNTERS or provide the shared model files)");
        return;
    };
    let all: LogicSelection = "S+V+H".parse().expect("selection");
    let tables: [Option<TableLogic>; 3] = match std::env::var_os("CASX_BENCH_TABLES") {
        Some(dir) => load_tables(&PathBuf::from(dir), all).expect("tables"),
        None => [
            Some(solve("speed-tiny")),
            Some(solve("horizontal-tiny")),
            Some(solve("vertical-tiny")),
        ],
    };
    let names: Vec<String> = tables
        .iter()
        .flatten()
        .map(|t| t.inner().config().name().to_string())
        .collect();
    println!(
        "tables: {}; encounters: {}",
        names.join(", "),
        encounters.len()
    );
    let config = SimConfig::default();
    let none = LogicSet::<&TableLogic>::default();
    for dims in [
        &[Dimension::Horizontal][..],
        &[Dimension::Speed, Dimension::Vertical, Dimension::Horizontal],
    ] {
        let own = LogicSet::new(
            dims.iter()
                .map(|d| tables[d.slot()].as_ref().expect("table")),
        )
        .expect("set");
        let t = measure_throughput(
            &encounters,
            Equipage {
                own: &own,
                intruder: &none,
            },
            &config,
            1,
            5.0,
        )
        .expect("run");
        println!(
            "{:>6}: {:8.0} encounters/s/core, {:10.0} encounter-steps/s/core ({} encounters in {:.2} s)",
            own.selection().to_string(),
            t.encounters_per_s,
            t.steps_per_s,
            t.encounters,
            t.seconds
        );
    }
    if let Some(mib) = peak_rss_mib() {
        println!("peak resident memory: {mib:.0} MiB");
    }
}
