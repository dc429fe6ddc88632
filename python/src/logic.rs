//! Logic configurations and the solver: `logic_config`, `logic_presets`, `solve`.

use std::path::PathBuf;

use casx_logics::LogicConfig;
use casx_mdp::solver::{LayerProgress, SolveObserver};
use pyo3::prelude::*;

use crate::errors;
use crate::progress::PyProgress;

/// A configuration from a preset name or a `.toml` file path (`casx solve --logic`'s rule), or
/// from TOML text when `is_toml`.
fn load_config(text: &str, is_toml: bool) -> PyResult<LogicConfig> {
    if is_toml {
        LogicConfig::from_toml_str(text, "the configuration passed to casx").map_err(errors::logics)
    } else {
        casx_logics::presets::load(text).map_err(errors::logics)
    }
}

/// The configuration (a preset name, a `.toml` path, or TOML text when `is_toml`) as JSON text of
/// its canonical form (every key, no comments).
#[pyfunction]
#[pyo3(signature = (name_or_text, is_toml = false))]
fn logic_config_json(name_or_text: &str, is_toml: bool) -> PyResult<String> {
    let config = load_config(name_or_text, is_toml)?;
    let table: toml::Table = toml::from_str(&config.canonical_toml())
        .map_err(|e| errors::value_error(format!("the canonical configuration: {e}")))?;
    serde_json::to_string(&table).map_err(|e| errors::value_error(e.to_string()))
}

/// JSON configuration text (a dict from `logic_config`, edited) as TOML text.
#[pyfunction]
fn config_json_to_toml(json: &str) -> PyResult<String> {
    let table: toml::Table = serde_json::from_str(json).map_err(|e| {
        errors::value_error(format!(
            "the configuration is not a table of strings, numbers, booleans, lists and tables: {e}"
        ))
    })?;
    toml::to_string(&table).map_err(|e| errors::value_error(format!("the configuration: {e}")))
}

/// The built-in presets: (name, kind, summary).
#[pyfunction]
fn logic_presets() -> PyResult<Vec<(String, String, String)>> {
    casx_logics::presets::PRESETS
        .iter()
        .map(|p| {
            let config = casx_logics::presets::preset_config(p.name).map_err(errors::logics)?;
            Ok((
                p.name.to_string(),
                config.kind().as_str().to_string(),
                p.summary.to_string(),
            ))
        })
        .collect()
}

/// Solver progress: one step per warm-start iteration and per layer.
struct SolveProgress<'a> {
    progress: &'a PyProgress,
    done: u64,
    total: u64,
}

impl SolveObserver for SolveProgress<'_> {
    fn warm_start_done(&mut self, _progress: &LayerProgress) {
        self.done += 1;
        self.progress.report(self.done, self.total);
    }
    fn layer_done(&mut self, _progress: &LayerProgress) {
        self.done += 1;
        self.progress.report(self.done, self.total);
    }
}

/// Solve a configuration into a table file at `out`; returns (states, actions, layers, seconds).
#[pyfunction]
#[pyo3(signature = (config, out, is_toml = false, threads = None, max_memory_gib = None, progress = None))]
fn solve(
    py: Python<'_>,
    config: &str,
    out: PathBuf,
    is_toml: bool,
    threads: Option<usize>,
    max_memory_gib: Option<f64>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(usize, usize, usize, f64)> {
    let config = load_config(config, is_toml)?;
    let max_memory_bytes = match max_memory_gib {
        Some(g) if g.is_finite() && g > 0.0 => (g * (1u64 << 30) as f64) as u64,
        Some(g) => {
            return Err(errors::value_error(format!(
                "max_memory_gib must be a positive number of GiB, got {g}"
            )));
        }
        None => casx_mdp::solver::SolveOptions::DEFAULT_MAX_MEMORY_BYTES,
    };
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(errors::os_error(
            std::io::ErrorKind::NotFound,
            format!("output directory {} does not exist", dir.display()),
        ));
    }
    let progress = PyProgress::new(progress);
    let solve = config.solve();
    let total = (solve.warm_start_iterations + solve.tau_layers) as u64;
    let start = std::time::Instant::now();
    let solution = py.detach(|| {
        crate::with_threads(threads, || {
            let mut observer = SolveProgress {
                progress: &progress,
                done: 0,
                total,
            };
            casx_logics::solve(&config, max_memory_bytes, &mut observer)
        })
    })?;
    if let Some(e) = progress.take_error() {
        return Err(e);
    }
    let solution = solution.map_err(errors::logics)?;
    py.detach(|| solution.table.write(&out))
        .map_err(errors::mdp)?;
    let table = &solution.table;
    Ok((
        table.n_states(),
        table.n_actions(),
        table.n_tau(),
        start.elapsed().as_secs_f64(),
    ))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(logic_config_json, m)?)?;
    m.add_function(wrap_pyfunction!(config_json_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(logic_presets, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    Ok(())
}
