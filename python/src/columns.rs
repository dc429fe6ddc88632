//! Named columns of numbers, handed to Python as a dict of NumPy arrays (in column order) that
//! the Python side turns into a DataFrame.

use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// One column's values.
pub(crate) enum Column {
    F64(Vec<f64>),
    I64(Vec<i64>),
    Bool(Vec<bool>),
}

/// Columns in order.
#[derive(Default)]
pub(crate) struct Columns {
    pub(crate) columns: Vec<(String, Column)>,
}

impl Columns {
    pub(crate) fn push(&mut self, name: impl Into<String>, column: Column) {
        self.columns.push((name.into(), column));
    }

    /// A dict (insertion-ordered) of 1-D arrays.
    pub(crate) fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let dict = PyDict::new(py);
        for (name, column) in self.columns {
            match column {
                Column::F64(v) => dict.set_item(name, v.into_pyarray(py))?,
                Column::I64(v) => dict.set_item(name, v.into_pyarray(py))?,
                Column::Bool(v) => dict.set_item(name, v.into_pyarray(py))?,
            }
        }
        Ok(dict)
    }
}

/// Columns from rows of JSON objects (serialised records): each column takes the type of its
/// values: all booleans -> bool, all unsigned or signed integers -> int64, else float64 with
/// `null` (an absent optional value) as NaN.
pub(crate) fn from_json_rows(names: &[&str], rows: &[serde_json::Value]) -> Columns {
    let mut out = Columns::default();
    for &name in names {
        let values: Vec<&serde_json::Value> = rows
            .iter()
            .map(|r| r.get(name).unwrap_or(&serde_json::Value::Null))
            .collect();
        let all_bool = !values.is_empty() && values.iter().all(|v| v.is_boolean());
        let all_int = !values.is_empty() && values.iter().all(|v| v.is_i64() || v.is_u64());
        let column = if all_bool {
            Column::Bool(
                values
                    .iter()
                    .map(|v| v.as_bool().unwrap_or(false))
                    .collect(),
            )
        } else if all_int {
            Column::I64(
                values
                    .iter()
                    .map(|v| v.as_i64().unwrap_or_else(|| v.as_u64().unwrap_or(0) as i64))
                    .collect(),
            )
        } else {
            Column::F64(
                values
                    .iter()
                    .map(|v| v.as_f64().unwrap_or(f64::NAN))
                    .collect(),
            )
        };
        out.push(name, column);
    }
    out
}
