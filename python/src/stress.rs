//! `stress`: adaptive stress testing of logics (`casx_stress::search`, what `casx stress` runs):
//! every failure found as the rows of `casx stress`'s `failures.csv`, and each method's metrics
//! per encounter as the rows of its `summary.json`.

use std::path::PathBuf;

use casx_sim::{
    AltimetryMode, Equipage, LogicSelection, LogicSet, SimConfig, TableLogic, load_tables,
};
use casx_stress::{EncounterResult, Method, SearchSettings, StressObserver};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors;
use crate::progress::PyProgress;

pub(crate) fn stress_error(e: casx_stress::StressError) -> PyErr {
    match e {
        casx_stress::StressError::Sim(e) => errors::sim(e),
        other => errors::value_error(other.to_string()),
    }
}

struct SearchProgress<'a>(&'a PyProgress);

impl StressObserver for SearchProgress<'_> {
    fn encounter_done(&self, _result: &EncounterResult, done: u64, total: u64) {
        self.0.report(done, total);
    }
}

/// The `advisories` column of `failures.csv`: `t_s:dimension:advisory`, space-separated.
fn advisories_text(f: &casx_stress::Failure) -> String {
    f.advisories
        .iter()
        .map(|a| format!("{}:{}:{}", a.t_s, a.dimension, a.advisory))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Search encounters `indices` of the set file `encounters`; returns (failures, summary) as
/// dicts of columns.
#[pyfunction]
#[pyo3(signature = (encounters, indices, own, intruder, tables_dir, budget, methods, seed = 0, keep = 10, settings_json = None, threads = None, belief_samples = 5, altimetry = "analytic", progress = None))]
#[allow(clippy::too_many_arguments)]
fn stress<'py>(
    py: Python<'py>,
    encounters: PathBuf,
    indices: Vec<u64>,
    own: &str,
    intruder: &str,
    tables_dir: PathBuf,
    budget: u64,
    methods: Vec<String>,
    seed: u64,
    keep: usize,
    settings_json: Option<&str>,
    threads: Option<usize>,
    belief_samples: usize,
    altimetry: &str,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let own_sel: LogicSelection = own
        .parse()
        .map_err(|e| errors::value_error(format!("own: {e}")))?;
    if !own_sel.any() {
        return Err(errors::value_error(
            "own: `none`; a search needs the ownship's logics (S, H, V joined by `+`)",
        ));
    }
    let int_sel: LogicSelection = if intruder.trim().eq_ignore_ascii_case("unequipped") {
        LogicSelection::NONE
    } else {
        intruder
            .parse()
            .map_err(|e| errors::value_error(format!("intruder: {e}")))?
    };
    let mut parsed = Vec::new();
    for m in &methods {
        let method: Method = m.parse().map_err(stress_error)?;
        if !parsed.contains(&method) {
            parsed.push(method);
        }
    }
    if keep == 0 {
        return Err(errors::value_error(
            "keep must be at least 1 (the most likely failures keep their disturbances)",
        ));
    }
    // As `casx stress --settings`: the searches' settings from JSON, the budget, seed and kept
    // sequences from the arguments.
    let base = match settings_json {
        Some(text) => serde_json::from_str::<SearchSettings>(text).map_err(|e| {
            errors::value_error(format!(
                "settings: expected casx_stress::SearchSettings (reward, mcts, ce, model, window_lead_s): {e}"
            ))
        })?,
        None => SearchSettings::default(),
    };
    let settings = SearchSettings {
        budget,
        seed,
        keep_sequences: keep,
        ..base
    };
    settings.validate().map_err(stress_error)?;
    let config = SimConfig {
        belief_samples,
        altimetry: match altimetry {
            "analytic" => AltimetryMode::Analytic,
            "sampled" => AltimetryMode::Sampled,
            "none" => AltimetryMode::None,
            other => {
                return Err(errors::value_error(format!(
                    "altimetry `{other}`: expected analytic, sampled or none"
                )));
            }
        },
        ..SimConfig::default()
    };
    config.validate().map_err(errors::sim)?;
    let progress = PyProgress::new(progress);
    let results = py.detach(|| -> PyResult<Vec<EncounterResult>> {
        let (_, all) = crate::encounters::read_all(&encounters)?;
        let count = all.len() as u64;
        let mut chosen = Vec::with_capacity(indices.len());
        for &i in &indices {
            let Some(e) = all.get(i as usize) else {
                return Err(errors::value_error(format!(
                    "index {i} is not in {} (it has {count} encounters, indices 0..{count})",
                    encounters.display()
                )));
            };
            chosen.push((i, e.clone()));
        }
        let mut wanted = own_sel;
        for d in int_sel.dimensions() {
            wanted.active[d.slot()] = true;
        }
        let tables: [Option<TableLogic>; 3] =
            load_tables(&tables_dir, wanted).map_err(errors::sim)?;
        let pick = |sel: LogicSelection| {
            LogicSet::new(sel.dimensions().filter_map(|d| tables[d.slot()].as_ref()))
                .map_err(errors::sim)
        };
        let own_set = pick(own_sel)?;
        let int_set = pick(int_sel)?;
        let equipage = Equipage {
            own: &own_set,
            intruder: &int_set,
        };
        let observer = SearchProgress(&progress);
        let found = crate::with_threads(threads, || {
            casx_stress::search(&chosen, equipage, &config, &parsed, &settings, &observer)
        })?;
        if let Some(e) = progress.take_error() {
            return Err(e);
        }
        found.map_err(stress_error)
    })?;

    // failures.csv's rows; `replay_index` numbers the failures that keep their disturbances,
    // in row order, as `failures.casxe` holds them.
    let failures = PyDict::new(py);
    let (mut encounter, mut id, mut method, mut rank, mut iteration) =
        (vec![], vec![], vec![], vec![], vec![]);
    let (mut log_likelihood, mut nmac_s, mut hmd, mut vmd, mut replay, mut advisories) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut kept = 0i64;
    for r in &results {
        for m in &r.methods {
            for (k, f) in m.found.iter().enumerate() {
                encounter.push(r.index as i64);
                id.push(r.id as i64);
                method.push(m.method.name().to_string());
                rank.push(k as i64 + 1);
                iteration.push(f.iteration as i64);
                log_likelihood.push(f.log_likelihood);
                nmac_s.push(f.nmac_s);
                hmd.push(f.hmd_ft);
                vmd.push(f.vmd_ft);
                replay.push(if f.disturbances.is_some() {
                    kept += 1;
                    (kept - 1) as f64
                } else {
                    f64::NAN
                });
                advisories.push(advisories_text(f));
            }
        }
    }
    failures.set_item("encounter", encounter.into_pyarray(py))?;
    failures.set_item("id", id.into_pyarray(py))?;
    failures.set_item("method", method)?;
    failures.set_item("rank", rank.into_pyarray(py))?;
    failures.set_item("iteration", iteration.into_pyarray(py))?;
    failures.set_item("log_likelihood", log_likelihood.into_pyarray(py))?;
    failures.set_item("nmac_s", nmac_s.into_pyarray(py))?;
    failures.set_item("hmd_ft", hmd.into_pyarray(py))?;
    failures.set_item("vmd_ft", vmd.into_pyarray(py))?;
    failures.set_item("replay_index", replay.into_pyarray(py))?;
    failures.set_item("advisories", advisories)?;

    // POMDPStressTesting's metrics per encounter and method.
    let summary = PyDict::new(py);
    let (mut encounter, mut id, mut method, mut simulations, mut count) =
        (vec![], vec![], vec![], vec![], vec![]);
    let (mut rate, mut first, mut best, mut miss) = (vec![], vec![], vec![], vec![]);
    for r in &results {
        for m in &r.methods {
            encounter.push(r.index as i64);
            id.push(r.id as i64);
            method.push(m.method.name().to_string());
            simulations.push(m.simulations as i64);
            count.push(m.failures as i64);
            rate.push(m.failure_rate);
            first.push(m.first_failure_index.map_or(f64::NAN, |i| i as f64));
            best.push(m.best_log_likelihood.unwrap_or(f64::NAN));
            miss.push(m.min_miss_distance);
        }
    }
    summary.set_item("encounter", encounter.into_pyarray(py))?;
    summary.set_item("id", id.into_pyarray(py))?;
    summary.set_item("method", method)?;
    summary.set_item("simulations", simulations.into_pyarray(py))?;
    summary.set_item("failures", count.into_pyarray(py))?;
    summary.set_item("failure_rate", rate.into_pyarray(py))?;
    summary.set_item("first_failure_index", first.into_pyarray(py))?;
    summary.set_item("best_log_likelihood", best.into_pyarray(py))?;
    summary.set_item("min_miss_distance", miss.into_pyarray(py))?;
    Ok((failures, summary))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(stress, m)?)?;
    Ok(())
}
