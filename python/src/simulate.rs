//! `simulate`: fly a set with logics in the loop, as `casx simulate` does, and return the
//! per-encounter records as columns (the columns and values of its CSV).

use std::path::PathBuf;

use casx_encounters::SetReader;
use casx_sim::{
    AltimetryMode, CSV_HEADER, EncounterRecord, Equipage, LogicSelection, LogicSet, RecordWriter,
    RunObserver, Shard, SimConfig, TableLogic, load_tables, simulate_stream,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::columns::from_json_rows;
use crate::errors;
use crate::progress::PyProgress;

struct RunProgress<'a>(&'a PyProgress);

/// The run's error type: any failure as the Python exception it becomes.
struct RunError(PyErr);

impl From<casx_sim::SimError> for RunError {
    fn from(e: casx_sim::SimError) -> Self {
        Self(errors::sim(e))
    }
}

impl RunObserver for RunProgress<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.0.report(done, total);
    }
}

/// Where the tables come from: a directory (each dimension's table picked by its header, as
/// `casx simulate --tables`), or table files.
fn tables_for(
    wanted: LogicSelection,
    dir: Option<PathBuf>,
    files: Vec<PathBuf>,
) -> PyResult<[Option<TableLogic>; 3]> {
    if !wanted.any() {
        return Ok([None, None, None]);
    }
    if let Some(dir) = dir {
        return load_tables(&dir, wanted).map_err(errors::sim);
    }
    if files.is_empty() {
        return Err(errors::value_error(format!(
            "tables: the logics {wanted} need tables (a directory, or Table objects or table files)"
        )));
    }
    let mut slots: [Option<(PathBuf, TableLogic)>; 3] = [None, None, None];
    for path in files {
        if let Err(e) = std::fs::metadata(&path) {
            return Err(errors::os_error(
                e.kind(),
                format!("table {}: {e}", path.display()),
            ));
        }
        let logic = TableLogic::open(&path).map_err(errors::sim)?;
        let d = casx_sim::AdvisoryLogic::dimension(&logic);
        if let Some((first, _)) = &slots[d.slot()] {
            return Err(errors::value_error(format!(
                "tables: two {} tables, {} and {}; give one per dimension",
                d.name(),
                first.display(),
                path.display()
            )));
        }
        slots[d.slot()] = Some((path, logic));
    }
    for d in wanted.dimensions() {
        if slots[d.slot()].is_none() {
            return Err(errors::value_error(format!(
                "tables: no {} table for the logics {wanted}",
                d.name()
            )));
        }
    }
    Ok(slots.map(|s| {
        s.and_then(|(_, logic)| {
            wanted
                .has(casx_sim::AdvisoryLogic::dimension(&logic))
                .then_some(logic)
        })
    }))
}

/// Fly `encounters` (a set file); returns the records as columns and, with `out`, writes the
/// CSV `casx simulate` writes.
#[pyfunction]
#[pyo3(signature = (encounters, own, intruder = "unequipped", tables_dir = None, table_files = Vec::new(), seed = 0, shard = None, threads = None, belief_samples = 5, altimetry = "analytic", coordination = true, out = None, progress = None))]
fn simulate<'py>(
    py: Python<'py>,
    encounters: PathBuf,
    own: &str,
    intruder: &str,
    tables_dir: Option<PathBuf>,
    table_files: Vec<PathBuf>,
    seed: u64,
    shard: Option<&str>,
    threads: Option<usize>,
    belief_samples: usize,
    altimetry: &str,
    coordination: bool,
    out: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let own_sel: LogicSelection = own
        .parse()
        .map_err(|e| errors::value_error(format!("own: {e}")))?;
    let int_sel: LogicSelection = if intruder.trim().eq_ignore_ascii_case("unequipped") {
        LogicSelection::NONE
    } else {
        intruder
            .parse()
            .map_err(|e| errors::value_error(format!("intruder: {e}")))?
    };
    let shard: Shard = match shard {
        Some(text) => text
            .parse()
            .map_err(|e| errors::value_error(format!("shard: {e}")))?,
        None => Shard::WHOLE,
    };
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
        coordination,
        ..SimConfig::default()
    };
    config.validate().map_err(errors::sim)?;
    let progress = PyProgress::new(progress);
    let records = py.detach(|| -> PyResult<Vec<EncounterRecord>> {
        let reader = SetReader::open(&encounters).map_err(errors::encounters)?;
        let set_count = reader.header().count;
        let mut wanted = own_sel;
        for d in int_sel.dimensions() {
            wanted.active[d.slot()] = true;
        }
        let tables = tables_for(wanted, tables_dir, table_files)?;
        let pick = |sel: LogicSelection| {
            LogicSet::new(sel.dimensions().filter_map(|d| tables[d.slot()].as_ref()))
                .map_err(errors::sim)
        };
        let own_set = pick(own_sel)?;
        let int_set = pick(int_sel)?;
        let range = shard.range(set_count);
        let total = range.end - range.start;
        let stream = reader
            .skip(range.start as usize)
            .take(total as usize)
            .map(|r| r.map_err(|e| RunError(errors::encounters(e))));
        let equipage = Equipage {
            own: &own_set,
            intruder: &int_set,
        };
        let observer = RunProgress(&progress);
        let mut records = Vec::with_capacity(total as usize);
        let flown = crate::with_threads(threads, || {
            simulate_stream(
                stream,
                range.start,
                total,
                equipage,
                &config,
                seed,
                4096,
                &observer,
                |record| {
                    if progress.failed() {
                        // Stop early: the kept error is raised below.
                        return Err(RunError(errors::value_error("interrupted")));
                    }
                    records.push(*record);
                    Ok(())
                },
            )
        })?;
        if let Some(e) = progress.take_error() {
            return Err(e);
        }
        let flown = flown.map_err(|e| e.0)?;
        if flown != total {
            return Err(errors::value_error(format!(
                "the encounter set {} ended after {flown} of the {total} encounters of the shard",
                encounters.display()
            )));
        }
        if let Some(out) = &out {
            write_csv(out, &records)?;
        }
        Ok(records)
    })?;
    let rows = records
        .iter()
        .map(serde_json::to_value)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| errors::value_error(e.to_string()))?;
    let names: Vec<&str> = CSV_HEADER.split(',').collect();
    from_json_rows(&names, &rows).into_dict(py)
}

/// The records as `casx simulate`'s CSV, written to a temporary file and renamed.
fn write_csv(path: &std::path::Path, records: &[EncounterRecord]) -> PyResult<()> {
    let io = |e: std::io::Error| errors::os_error(e.kind(), format!("{}: {e}", path.display()));
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = tempfile_in(&dir).map_err(io)?;
    let mut writer = RecordWriter::new(std::io::BufWriter::new(
        tmp.as_file().try_clone().map_err(io)?,
    ))
    .map_err(io)?;
    for r in records {
        writer.write(r).map_err(io)?;
    }
    std::io::Write::flush(&mut writer.finish().map_err(io)?).map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

fn tempfile_in(dir: &std::path::Path) -> std::io::Result<tempfile::NamedTempFile> {
    tempfile::NamedTempFile::new_in(dir)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
