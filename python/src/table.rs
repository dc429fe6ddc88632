//! `Table`: a solved Q table opened for queries (`casx.Table` wraps it).

use std::path::PathBuf;
use std::sync::{Arc, RwLock};

use casx_logics::{OnlineLogic, PolicyQuery, policy_columns};
use casx_mdp::QTable;
use casx_mdp::grid::{Axis, Interpolants, RectilinearGrid};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::errors;

/// Rows per parallel work item of the row checks.
const ROWS_PER_CHUNK: usize = 2048;

/// At most this many invalid rows are listed in an error.
const MAX_REPORTED: usize = 5;

/// Advisories and, when asked for, Q values.
type QueryResult<'py> = (Bound<'py, PyArray1<i64>>, Option<Bound<'py, PyArray2<f64>>>);

/// A solved table, memory-mapped.
#[pyclass(frozen, module = "casx._native", name = "Table")]
pub(crate) struct NativeTable {
    path: PathBuf,
    /// `None` once closed. Queries clone the `Arc` and release the lock before working, so a
    /// `close()` from another thread never waits for them (the mapping lives until they end).
    logic: RwLock<Option<Arc<OnlineLogic>>>,
}

impl NativeTable {
    fn logic(&self) -> PyResult<Arc<OnlineLogic>> {
        self.logic
            .read()
            .expect("table lock")
            .clone()
            .ok_or_else(|| {
                errors::value_error(format!(
                    "table {} is closed (open it again with casx.Table)",
                    self.path.display()
                ))
            })
    }
}

/// The rows of a (n, columns) float64 array, copied (row-major) while the GIL is held so that
/// the work without it never reads memory Python code could change.
fn rows_of(
    states: &PyReadonlyArray2<'_, f64>,
    n_columns: usize,
    names: &[&str],
) -> PyResult<Vec<f64>> {
    let shape = states.shape();
    if shape[1] != n_columns {
        return Err(errors::value_error(format!(
            "states has {} columns; this table needs {n_columns}: {}",
            shape[1],
            names.join(", ")
        )));
    }
    let view = states.as_array();
    Ok(match view.as_slice() {
        Some(slice) => slice.to_vec(),
        None => view.iter().copied().collect(),
    })
}

/// The query of row `row` of `data`, or what is wrong with it.
fn query_of(
    logic: &OnlineLogic,
    data: &[f64],
    n_columns: usize,
    row: usize,
) -> Result<PolicyQuery, String> {
    let values = &data[row * n_columns..(row + 1) * n_columns];
    let prev = logic.prev_from_number(values[n_columns - 1])?;
    PolicyQuery::new(logic.dimension(), &values[..n_columns - 1], prev)
}

/// After a failed batch: the first invalid rows and their count, as one message.
fn invalid_rows_message(logic: &OnlineLogic, data: &[f64], n_columns: usize) -> String {
    let n = data.len() / n_columns;
    let mut listed = Vec::new();
    let mut count = 0usize;
    for row in 0..n {
        if let Err(e) = query_of(logic, data, n_columns, row) {
            count += 1;
            if listed.len() < MAX_REPORTED {
                listed.push(format!("row {row}: {e}"));
            }
        }
    }
    let more = count.saturating_sub(listed.len());
    format!(
        "{count} invalid state row(s) of {n}, nothing computed:\n  {}{}",
        listed.join("\n  "),
        if more > 0 {
            format!("\n  ... and {more} more")
        } else {
            String::new()
        }
    )
}

/// The checked queries of every row, in parallel, or the message listing the invalid rows.
fn queries_of(
    logic: &OnlineLogic,
    data: &[f64],
    n_columns: usize,
) -> Result<Vec<PolicyQuery>, String> {
    let n = data.len() / n_columns;
    (0..n)
        .into_par_iter()
        .with_min_len(ROWS_PER_CHUNK)
        .map(|row| query_of(logic, data, n_columns, row))
        .collect::<Result<Vec<_>, String>>()
        .map_err(|_| invalid_rows_message(logic, data, n_columns))
}

#[pymethods]
impl NativeTable {
    /// Open a table file. `verify`: check the payload checksum now (reads the whole file);
    /// otherwise only the header is read and checked.
    #[new]
    #[pyo3(signature = (path, verify = false))]
    fn new(py: Python<'_>, path: PathBuf, verify: bool) -> PyResult<Self> {
        let logic = py.detach(|| -> PyResult<OnlineLogic> {
            let table = if verify {
                QTable::open(&path, None)
            } else {
                QTable::open_deferred(&path, None)
            }
            .map_err(errors::mdp)?;
            OnlineLogic::from_table(table, &path.display().to_string()).map_err(errors::logics)
        })?;
        Ok(Self {
            path,
            logic: RwLock::new(Some(Arc::new(logic))),
        })
    }

    /// The file.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// `True` once `close()` was called.
    #[getter]
    fn closed(&self) -> bool {
        self.logic.read().expect("table lock").is_none()
    }

    /// Release the table (the memory map goes when no query uses it any more).
    fn close(&self) {
        self.logic.write().expect("table lock").take();
    }

    /// The header as JSON text (the Python side parses it).
    fn info_json(&self) -> PyResult<String> {
        let logic = self.logic()?;
        let table = logic.table();
        let axes: Vec<serde_json::Value> = table
            .state_grid()
            .axes()
            .iter()
            .map(|axis| match axis.cuts() {
                Some(cuts) => serde_json::json!({
                    "name": axis.name(), "kind": "continuous", "points": axis.len(), "cuts": cuts,
                }),
                None => serde_json::json!({ "name": axis.name(), "kind": "discrete", "points": axis.len() }),
            })
            .collect();
        let config = logic.config();
        let config_toml: toml::Table = toml::from_str(&config.canonical_toml())
            .map_err(|e| errors::value_error(format!("the table's configuration: {e}")))?;
        let out = serde_json::json!({
            "file": self.path.display().to_string(),
            "format_version": casx_mdp::table::FORMAT_VERSION,
            "value_type": "f32",
            "kind": config.kind().as_str(),
            "name": config.name(),
            "axes": axes,
            "states_per_layer": table.n_states(),
            "actions": table.action_names(),
            "tau": table.tau_values(),
            "value_count": table.values().len(),
            "logic_hash": format!("{:#018x}", table.logic_hash()),
            "memory_mapped": table.is_memory_mapped(),
            "payload_checked_at_open": !table.payload_deferred(),
            "columns": policy_columns(logic.dimension()),
            "config": config_toml,
            "online": config_toml.get("online"),
        });
        Ok(out.to_string())
    }

    /// The query columns, in order.
    #[getter]
    fn columns(&self) -> PyResult<Vec<&'static str>> {
        Ok(policy_columns(self.logic()?.dimension()).to_vec())
    }

    /// The action names, in index order.
    #[getter]
    fn actions(&self) -> PyResult<Vec<String>> {
        Ok(self.logic()?.table().action_names().to_vec())
    }

    /// The number of f32 values (the payload of the file, which ends the file).
    #[getter]
    fn value_count(&self) -> PyResult<usize> {
        Ok(self.logic()?.table().values().len())
    }

    /// The shape of the values in C order: `(n_tau, n_{k-1}, ..., n_0, n_actions)`, the shape of
    /// `casx table export --npy` (the first state axis varies fastest).
    #[getter]
    fn shape(&self) -> PyResult<Vec<usize>> {
        let logic = self.logic()?;
        let table = logic.table();
        let mut shape = vec![table.n_tau()];
        shape.extend(table.state_grid().axes().iter().rev().map(Axis::len));
        shape.push(table.n_actions());
        Ok(shape)
    }

    /// Check the payload checksum (reads every value).
    fn verify(&self, py: Python<'_>) -> PyResult<()> {
        let logic = self.logic()?;
        py.detach(|| logic.table().verify_payload())
            .map_err(errors::mdp)
    }

    /// Advisories (int64, n) and, with `with_q`, Q values (float64, n x actions) of the rows of
    /// `states` (float64, n x columns).
    #[pyo3(signature = (states, online = true, with_q = false, threads = None))]
    fn query<'py>(
        &self,
        py: Python<'py>,
        states: PyReadonlyArray2<'py, f64>,
        online: bool,
        with_q: bool,
        threads: Option<usize>,
    ) -> PyResult<QueryResult<'py>> {
        let logic = self.logic()?;
        let names = policy_columns(logic.dimension());
        let data = rows_of(&states, names.len(), names)?;
        drop(states);
        let n = data.len() / names.len();
        let n_actions = logic.n_actions();
        let (advisories, q) = py
            .detach(|| {
                crate::with_threads(threads, || {
                    let queries = queries_of(&logic, &data, names.len())?;
                    let mut advisories = vec![0usize; n];
                    let mut q = with_q.then(|| vec![0.0f64; n * n_actions]);
                    logic.policy_batch(&queries, !online, &mut advisories, q.as_deref_mut());
                    let advisories: Vec<i64> = advisories.into_iter().map(|a| a as i64).collect();
                    Ok::<_, String>((advisories, q))
                })
            })?
            .map_err(errors::value_error)?;
        let q = match q {
            Some(q) => Some(q.into_pyarray(py).reshape([n, n_actions])?),
            None => None,
        };
        Ok((advisories.into_pyarray(py), q))
    }

    /// The Q values of the layer at `tau` (interpolated between the two nearest layers as a
    /// query interpolates tau), float64 of shape `shape[1:]`.
    fn values<'py>(&self, py: Python<'py>, tau: f64) -> PyResult<Bound<'py, PyAny>> {
        let logic = self.logic()?;
        let table = logic.table();
        let taus = table.tau_values();
        let (first, last) = (taus[0], taus[taus.len() - 1]);
        if !(tau >= first && tau <= last) {
            return Err(errors::value_error(format!(
                "tau {tau} s is outside the table's layers ({first} .. {last} s)"
            )));
        }
        let grid = RectilinearGrid::new(vec![
            Axis::continuous("tau", taus.to_vec()).map_err(errors::mdp)?,
        ])
        .map_err(errors::mdp)?;
        let mut interp = Interpolants::new();
        grid.interpolants(&[tau], &mut interp);
        let corners: Vec<(usize, f64)> = interp.iter().collect();
        let per_layer = table.n_states() * table.n_actions();
        let out = py.detach(|| {
            let mut out = vec![0.0f64; per_layer];
            let layers: Vec<(&[f32], f64)> =
                corners.iter().map(|&(i, w)| (table.layer(i), w)).collect();
            out.par_chunks_mut(1 << 16)
                .enumerate()
                .for_each(|(c, chunk)| {
                    let at = c << 16;
                    for (k, x) in chunk.iter_mut().enumerate() {
                        // The same sum, in the same order, as a query's interpolation.
                        for &(layer, w) in &layers {
                            *x += w * f64::from(layer[at + k]);
                        }
                    }
                });
            out
        });
        let mut shape: Vec<usize> = table
            .state_grid()
            .axes()
            .iter()
            .rev()
            .map(Axis::len)
            .collect();
        shape.push(table.n_actions());
        Ok(out.into_pyarray(py).reshape(shape)?.into_any())
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeTable>()?;
    Ok(())
}
