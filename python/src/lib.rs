//! `casx._native`: the extension module behind the Python package `casx` (python/casx). It wraps
//! the library crates directly; the Python modules add pandas, the table view and docstrings.
//!
//! Conventions: NumPy float64 in and out, the GIL released while the libraries work (rayon
//! threads: the global pool, or a pool of `threads` workers), library errors as Python
//! exceptions with the library's messages (`errors`).
// PyO3's macros are compatible with `forbid`: this crate has no `unsafe` of its own.
#![forbid(unsafe_code)]

mod columns;
mod encounters;
mod errors;
mod gym;
mod logic;
mod progress;
mod simulate;
mod stress;
mod study;
mod table;

use pyo3::prelude::*;

/// Run `work` on a pool of `threads` workers, or on rayon's global pool (all cores) for `None`.
pub(crate) fn with_threads<T: Send>(
    threads: Option<usize>,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    match threads {
        None => Ok(work()),
        Some(0) => Err(pyo3::exceptions::PyValueError::new_err(
            "threads must be at least 1 (or None for all cores)",
        )),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| {
                    pyo3::exceptions::PyRuntimeError::new_err(format!(
                        "starting {n} worker threads: {e}"
                    ))
                })?;
            Ok(pool.install(work))
        }
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    table::register(m)?;
    logic::register(m)?;
    encounters::register(m)?;
    simulate::register(m)?;
    study::register(m)?;
    gym::register(m)?;
    stress::register(m)?;
    Ok(())
}
