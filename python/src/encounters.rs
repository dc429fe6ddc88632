//! Encounter sets: `generate_set` (the generators of `casx encounters generate`, built here from
//! the encounters crate's public API), and the columns of `casx encounters export`.

use std::path::{Path, PathBuf};

use casx_encounters::{
    ENCOUNTER_CSV_COLUMNS, Encounter, EncounterGenerator, GenerationObserver, ModelLocator,
    ModelSource, SetHeader, SetReader, SetWriter, TRACK_CSV_COLUMNS, generate_range, generator_for,
};
use pyo3::prelude::*;

use crate::columns::{Column, Columns};
use crate::errors;
use crate::progress::PyProgress;

/// The generator of `model` with generator parameters `params` (`name`, `value` text: every
/// set's `tca_s`, LLCEM's and OpSuit's `extension`, the geometry sets' geometry), built by the
/// encounters crate's catalog exactly as `casx encounters generate` builds it; model files are
/// found by `locator`, and where each came from is pushed onto `sources`.
fn build_generator(
    model: &str,
    params: &[(String, String)],
    locator: &ModelLocator,
    sources: &mut Vec<ModelSource>,
) -> PyResult<Box<dyn EncounterGenerator>> {
    let (generator, found) = generator_for(model, params, locator).map_err(errors::encounters)?;
    sources.extend(found);
    Ok(generator)
}

struct GenerationProgress<'a>(&'a PyProgress);

impl GenerationObserver for GenerationProgress<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.0.report(done, total);
    }
}

/// Generate encounters `first .. first + n` of the set seeded by `seed` into the file `out`;
/// returns (header JSON, sampling counters JSON, model files JSON).
#[pyfunction]
#[pyo3(signature = (model, n, seed, out, params = Vec::new(), first = 0, threads = None, model_dir = None, progress = None))]
fn generate_set(
    py: Python<'_>,
    model: &str,
    n: u64,
    seed: u64,
    out: PathBuf,
    params: Vec<(String, String)>,
    first: u64,
    threads: Option<usize>,
    model_dir: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, String, String)> {
    if n == 0 {
        return Err(errors::value_error("n must be at least 1"));
    }
    let progress = PyProgress::new(progress);
    let result = py.detach(
        || -> PyResult<(SetHeader, casx_encounters::SampleStats, Vec<ModelSource>)> {
            let locator = ModelLocator::standard(model_dir.as_deref());
            let mut sources = Vec::new();
            let generator = build_generator(model, &params, &locator, &mut sources)?;
            let count = match generator.fixed_count() {
                Some(fixed) => n.min(fixed.saturating_sub(first)),
                None => n,
            };
            let header = SetHeader::new(generator.describe(), seed, first, count);
            let mut writer = SetWriter::create(&out, &header).map_err(errors::encounters)?;
            let observer = GenerationProgress(&progress);
            let stats = crate::with_threads(threads, || {
                generate_range(generator.as_ref(), seed, first, count, &observer, |e| {
                    if progress.failed() {
                        // Stop early: the caller raises the kept error.
                        return Err(casx_encounters::EncounterError::CountMismatch {
                            announced: count,
                            written: writer.written(),
                        });
                    }
                    writer.write(&e)
                })
            })?;
            if let Some(e) = progress.take_error() {
                return Err(e);
            }
            let stats = stats.map_err(errors::encounters)?;
            writer.finish().map_err(errors::encounters)?;
            Ok((header, stats, sources))
        },
    )?;
    let (header, stats, sources) = result;
    let sources: Vec<serde_json::Value> = sources
        .iter()
        .map(|s| match s {
            ModelSource::Found(path) => serde_json::json!({"path": path, "downloaded_from": null}),
            ModelSource::Downloaded { path, url } => {
                serde_json::json!({"path": path, "downloaded_from": url})
            }
        })
        .collect();
    let stats = serde_json::json!({
        "all_zero_columns": stats.all_zero_columns,
        "speed_clamps": stats.speed_clamps,
        "rejections": stats.rejections,
    });
    Ok((
        serde_json::to_string(&header).map_err(|e| errors::value_error(e.to_string()))?,
        stats.to_string(),
        serde_json::Value::Array(sources).to_string(),
    ))
}

/// The header of a set file as JSON text.
#[pyfunction]
fn set_header_json(path: PathBuf) -> PyResult<String> {
    let reader = SetReader::open(&path).map_err(errors::encounters)?;
    serde_json::to_string(reader.header()).map_err(|e| errors::value_error(e.to_string()))
}

/// Every encounter of a set file, in order.
pub(crate) fn read_all(path: &Path) -> PyResult<(SetHeader, Vec<Encounter>)> {
    let reader = SetReader::open(path).map_err(errors::encounters)?;
    let header = reader.header().clone();
    let encounters = reader
        .collect::<Result<Vec<_>, _>>()
        .map_err(errors::encounters)?;
    Ok((header, encounters))
}

/// The columns of `casx encounters export --csv`, one row per encounter.
#[pyfunction]
fn set_columns(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, pyo3::types::PyDict>> {
    let columns = py.detach(|| -> PyResult<Columns> {
        let (header, encounters) = read_all(&path)?;
        let mut out = Columns::default();
        let [id, weight, hmd, vmd, heading, tca] = ENCOUNTER_CSV_COLUMNS;
        out.push(
            id,
            Column::I64(encounters.iter().map(|e| e.id as i64).collect()),
        );
        let f = |g: fn(&Encounter) -> f64| Column::F64(encounters.iter().map(g).collect());
        out.push(weight, f(|e| e.weight));
        out.push(hmd, f(|e| e.nominal.hmd_ft));
        out.push(vmd, f(|e| e.nominal.vmd_ft));
        out.push(heading, f(|e| e.nominal.rel_heading_rad.to_degrees()));
        out.push(tca, f(|e| e.nominal.tca_s));
        for (i, name) in header.variable_names.iter().enumerate() {
            out.push(
                name.clone(),
                Column::F64(
                    encounters
                        .iter()
                        .map(|e| e.variables.get(i).copied().unwrap_or(f64::NAN))
                        .collect(),
                ),
            );
        }
        Ok(out)
    })?;
    columns.into_dict(py)
}

/// The columns of `casx encounters export --tracks`: the 1 Hz states of both aircraft.
#[pyfunction]
fn track_columns(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, pyo3::types::PyDict>> {
    let columns = py.detach(|| -> PyResult<Columns> {
        let (_, encounters) = read_all(&path)?;
        let [id, aircraft, t, x, y, h, gs, heading, vr] = TRACK_CSV_COLUMNS;
        let (mut ids, mut craft, mut times) = (Vec::new(), Vec::new(), Vec::new());
        let mut values: [Vec<f64>; 6] = Default::default();
        for e in &encounters {
            for (k, track) in [(1i64, &e.own), (2, &e.intruder)] {
                for (second, s) in track.states().iter().enumerate() {
                    ids.push(e.id as i64);
                    craft.push(k);
                    times.push(second as i64);
                    for (column, v) in values.iter_mut().zip([
                        s.x_ft,
                        s.y_ft,
                        s.h_ft,
                        s.ground_speed_fps,
                        s.heading_rad.to_degrees(),
                        s.vertical_rate_fps,
                    ]) {
                        column.push(v);
                    }
                }
            }
        }
        let mut out = Columns::default();
        out.push(id, Column::I64(ids));
        out.push(aircraft, Column::I64(craft));
        out.push(t, Column::I64(times));
        for (name, column) in [x, y, h, gs, heading, vr].into_iter().zip(values) {
            out.push(name, Column::F64(column));
        }
        Ok(out)
    })?;
    columns.into_dict(py)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(generate_set, m)?)?;
    m.add_function(wrap_pyfunction!(set_header_json, m)?)?;
    m.add_function(wrap_pyfunction!(set_columns, m)?)?;
    m.add_function(wrap_pyfunction!(track_columns, m)?)?;
    Ok(())
}
