//! `study`: the paper's study (`casx study`), run through the study library.

use std::path::PathBuf;
use std::sync::Mutex;

use casx_study::{StudyObserver, StudyOptions};
use pyo3::prelude::*;

use crate::errors;
use crate::progress::PyProgress;

/// Step lines go to `log(text)`, progress within a step to `progress(done, total)`.
struct PyStudyObserver {
    log: Option<Py<PyAny>>,
    progress: PyProgress,
    /// The first exception `log` raised.
    log_error: Mutex<Option<PyErr>>,
}

impl PyStudyObserver {
    fn say(&self, text: String) {
        let Some(log) = &self.log else { return };
        Python::attach(|py| {
            if let Err(e) = log.call1(py, (text,)) {
                self.log_error.lock().expect("log lock").get_or_insert(e);
            }
        });
    }
}

impl StudyObserver for PyStudyObserver {
    fn step(&self, what: &str) {
        self.say(what.to_string());
    }
    fn reused(&self, what: &str) {
        self.say(format!("reusing {what}"));
    }
    fn progress(&self, done: u64, total: u64) {
        self.progress.report(done, total);
    }
}

/// Run the study into `out` (resuming it when it exists); returns (wall seconds, report path).
#[pyfunction]
#[pyo3(signature = (out, quick = true, n_llcem = None, n_opsuit = None, n_hovering = None, seed = None, threads = None, model_dir = None, log = None, progress = None, operating_point = "default", pilot_delay = "5,3", tiny = false, spec = None))]
fn study(
    py: Python<'_>,
    out: PathBuf,
    quick: bool,
    n_llcem: Option<u64>,
    n_opsuit: Option<u64>,
    n_hovering: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
    model_dir: Option<PathBuf>,
    log: Option<Py<PyAny>>,
    progress: Option<Py<PyAny>>,
    operating_point: &str,
    pilot_delay: &str,
    tiny: bool,
    spec: Option<String>,
) -> PyResult<(f64, PathBuf)> {
    let pilot_delay = casx_dynamics::DelayModel::parse(pilot_delay)
        .map_err(|e| crate::errors::value_error(format!("pilot_delay: {e}")))?;
    let mut options = StudyOptions {
        out,
        quick: quick && !tiny,
        tiny,
        n_llcem,
        n_opsuit,
        n_hovering,
        seed,
        threads,
        model_dir,
        operating_point: casx_study::OperatingPointChoice::parse(operating_point),
        pilot_delay,
        logics: casx_study::LogicFamily::Paper,
        spec: None,
    };
    if let Some(name) = &spec {
        if quick || tiny {
            return Err(crate::errors::value_error(
                "spec names the whole study: it does not go with quick or tiny (the built-in specs paper-quick, paper-tiny, held, ... are their variants)",
            ));
        }
        options
            .choose_spec(name)
            .map_err(|e| crate::errors::value_error(format!("spec: {e}")))?;
    }
    let observer = PyStudyObserver {
        log,
        progress: PyProgress::new(progress),
        log_error: Mutex::new(None),
    };
    let outcome = py.detach(|| {
        crate::with_threads(threads, || {
            casx_study::run(&options, &observer).map_err(anyhow::Error::from)
        })
    })?;
    if let Some(e) = observer.progress.take_error() {
        return Err(e);
    }
    if let Some(e) = observer.log_error.lock().expect("log lock").take() {
        return Err(e);
    }
    let outcome = outcome.map_err(|e| errors::chain(&e))?;
    Ok((outcome.wall_s, outcome.report))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(study, m)?)?;
    Ok(())
}
