//! Progress reports to a Python callable `progress(done, total)` from library observers, which
//! run on worker threads while the GIL is released: each report attaches to the interpreter for
//! the call. An exception raised by the callback, or a pending signal (Ctrl-C), is kept and
//! raised when the work returns; operations that can stop early (generation, simulation) stop at
//! the next report.

use std::sync::Mutex;

use pyo3::prelude::*;

/// A Python progress callable (or none) and the first error it raised.
pub(crate) struct PyProgress {
    callback: Option<Py<PyAny>>,
    error: Mutex<Option<PyErr>>,
}

impl PyProgress {
    pub(crate) fn new(callback: Option<Py<PyAny>>) -> Self {
        Self {
            callback,
            error: Mutex::new(None),
        }
    }

    /// Report `done` of `total`; returns `false` once the callback failed or a signal is pending.
    pub(crate) fn report(&self, done: u64, total: u64) -> bool {
        if self.failed() {
            return false;
        }
        let result = Python::attach(|py| {
            py.check_signals()?;
            if let Some(callback) = &self.callback {
                callback.call1(py, (done, total))?;
            }
            Ok::<(), PyErr>(())
        });
        match result {
            Ok(()) => true,
            Err(e) => {
                self.error.lock().expect("progress lock").get_or_insert(e);
                false
            }
        }
    }

    /// `true` once the callback raised or a signal arrived.
    pub(crate) fn failed(&self) -> bool {
        self.error.lock().expect("progress lock").is_some()
    }

    /// The kept error, if any.
    pub(crate) fn take_error(&self) -> Option<PyErr> {
        self.error.lock().expect("progress lock").take()
    }
}
