//! A run's outputs: `failures.csv` (every failure), `failures.casxe` (the kept ones, with the
//! disturbance sequences that replay them), `summary.json` (the metrics per encounter and
//! method, and their totals), and the most likely failure's flight (`most_likely_trace.csv`).
//! Every file is written to a temporary name and renamed.

use crate::{EncounterResult, Failure, Method, SearchSettings, StressError};
use casx_encounters::{CarriedDisturbance, Encounter, SetHeader, SetWriter};
use casx_sim::{AdvisoryLogic, EncounterRun, Equipage, LogicSelection, SimConfig, TraceStep};
use std::fmt::Write as _;
use std::path::Path;

/// What a run searched, as `summary.json` records it.
#[derive(Debug, Clone, Copy)]
pub struct RunDescription<'a> {
    /// The encounter-set file, as given.
    pub encounters_file: &'a Path,
    /// The index selection, as given.
    pub index: &'a str,
    /// The ownship's logics.
    pub own: LogicSelection,
    /// The intruder's logics (none: unequipped).
    pub intruder: LogicSelection,
}

/// The most likely failure of a run that replays (it was kept with its disturbance sequence).
#[derive(Debug, Clone)]
pub struct MostLikely<'a> {
    /// Its encounter.
    pub encounter: &'a Encounter,
    /// The encounter's index in the searched set.
    pub index: u64,
    /// The disturbance sequence that replays it.
    pub carried: CarriedDisturbance,
}

#[derive(serde::Serialize)]
struct SummaryRow {
    encounter: u64,
    id: u64,
    method: Method,
    simulations: u64,
    failures: u64,
    failure_rate: f64,
    first_failure_index: Option<u64>,
    best_log_likelihood: Option<f64>,
    min_miss_distance: f64,
}

#[derive(serde::Serialize)]
struct MethodTotals {
    method: Method,
    encounters: usize,
    encounters_with_failures: usize,
    failures: u64,
    simulations: u64,
}

#[derive(serde::Serialize)]
struct Summary {
    encounters_file: String,
    index: String,
    own: String,
    intruder: String,
    seed: u64,
    budget: u64,
    settings: SearchSettings,
    totals: Vec<MethodTotals>,
    results: Vec<SummaryRow>,
}

pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), StressError> {
    casx_mdp::atomic::write(path, bytes).map_err(|source| StressError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn advisories_text(f: &Failure) -> String {
    f.advisories
        .iter()
        .map(|a| format!("{}:{}:{}", a.t_s, a.dimension, a.advisory))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Writes `failures.csv`, `failures.casxe` and `summary.json` into `out` for `results` (one
/// per entry of `encounters`, in order); returns the most likely failure that replays, if any.
pub fn write_failures<'a>(
    out: &Path,
    header: &SetHeader,
    encounters: &'a [(u64, Encounter)],
    results: &[EncounterResult],
    settings: &SearchSettings,
    run: &RunDescription<'_>,
) -> Result<Option<MostLikely<'a>>, StressError> {
    // failures.csv and failures.casxe: every failure; the kept ones into the set, in order.
    let mut csv = String::from(
        "encounter,id,method,rank,iteration,log_likelihood,nmac_s,hmd_ft,vmd_ft,replay_index,advisories\n",
    );
    let mut exported: Vec<(u64, &Encounter, CarriedDisturbance)> = Vec::new();
    let mut best: Option<(f64, usize)> = None;
    for (r, (index, encounter)) in results.iter().zip(encounters) {
        for m in &r.methods {
            for (rank, f) in m.found.iter().enumerate() {
                let replay = f.carried(settings.seed, &settings.model).map(|c| {
                    exported.push((*index, encounter, c));
                    exported.len() - 1
                });
                if let Some(at) = replay
                    && best.is_none_or(|(ll, _)| f.log_likelihood > ll)
                {
                    best = Some((f.log_likelihood, at));
                }
                writeln!(
                    csv,
                    "{},{},{},{},{},{},{},{},{},{},{}",
                    r.index,
                    r.id,
                    m.method,
                    rank + 1,
                    f.iteration,
                    f.log_likelihood,
                    f.nmac_s,
                    f.hmd_ft,
                    f.vmd_ft,
                    replay.map_or(String::new(), |i| i.to_string()),
                    advisories_text(f)
                )
                .expect("writing to a String");
            }
        }
    }
    write_file(&out.join("failures.csv"), csv.as_bytes())?;
    let mut set_header = header.clone();
    set_header.first_index = 0;
    set_header.count = exported.len() as u64;
    set_header.generator = concat!("casx stress ", env!("CARGO_PKG_VERSION")).to_string();
    let mut set = SetWriter::create_carrying(&out.join("failures.casxe"), &set_header)?;
    for (_, e, c) in &exported {
        set.write_carrying(e, Some(c))?;
    }
    set.finish()?;

    let rows: Vec<SummaryRow> = results
        .iter()
        .flat_map(|r| {
            r.methods.iter().map(|m| SummaryRow {
                encounter: r.index,
                id: r.id,
                method: m.method,
                simulations: m.simulations,
                failures: m.failures,
                failure_rate: m.failure_rate,
                first_failure_index: m.first_failure_index,
                best_log_likelihood: m.best_log_likelihood,
                min_miss_distance: m.min_miss_distance,
            })
        })
        .collect();
    let methods: Vec<Method> = results
        .first()
        .map(|r| r.methods.iter().map(|m| m.method).collect())
        .unwrap_or_default();
    let totals = methods
        .iter()
        .map(|&method| {
            let of: Vec<&SummaryRow> = rows.iter().filter(|r| r.method == method).collect();
            MethodTotals {
                method,
                encounters: of.len(),
                encounters_with_failures: of.iter().filter(|r| r.failures > 0).count(),
                failures: of.iter().map(|r| r.failures).sum(),
                simulations: of.iter().map(|r| r.simulations).sum(),
            }
        })
        .collect();
    let summary = Summary {
        encounters_file: run.encounters_file.display().to_string(),
        index: run.index.to_string(),
        own: run.own.to_string(),
        intruder: if run.intruder.any() {
            run.intruder.to_string()
        } else {
            "unequipped".into()
        },
        seed: settings.seed,
        budget: settings.budget,
        settings: *settings,
        totals,
        results: rows,
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|source| StressError::Json {
        what: "the summary",
        source,
    })?;
    write_file(&out.join("summary.json"), format!("{json}\n").as_bytes())?;

    Ok(best.map(|(_, at)| {
        let (index, encounter, carried) = exported.swap_remove(at);
        MostLikely {
            encounter,
            index,
            carried,
        }
    }))
}

/// The most likely failure's trace as CSV, one row a second: the columns of `casx simulate
/// --trace` but the ownship's nominal path (a disturbed flight has none to draw against).
fn trace_csv(index: u64, steps: &[TraceStep]) -> String {
    use casx_sweep::simulation::{TraceColumns, trace_header, trace_rows};
    let mut text = String::from(trace_header(TraceColumns::Flown));
    trace_rows(&mut text, index, steps, TraceColumns::Flown);
    text
}

/// Flies the most likely failure again (its carried disturbances) and writes its second-by-second
/// trace to `out/most_likely_trace.csv`; returns the flight for a caller that draws it.
pub fn trace_most_likely<L: AdvisoryLogic>(
    out: &Path,
    most_likely: &MostLikely<'_>,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
) -> Result<(EncounterRun, Vec<TraceStep>), StressError> {
    let (run, steps) = casx_sim::simulate_carried_traced(
        most_likely.encounter,
        most_likely.index,
        equipage,
        config,
        &most_likely.carried,
    )?;
    write_file(
        &out.join("most_likely_trace.csv"),
        trace_csv(most_likely.index, &steps).as_bytes(),
    )?;
    Ok((run, steps))
}
