//! Whole-set operations on encounter-set files: write a generated set (its size estimated and
//! the disk checked first), summarize one, describe it as text, export it as CSV.

use std::io::BufWriter;
use std::path::Path;

use crate::error::{EncounterError, Result};
use crate::{
    EncounterCsvWriter, EncounterGenerator, GenerationObserver, SampleStats, SetHeader, SetReader,
    SetSummary, SetWriter, TrackCsvWriter, check_disk_space, estimate_set_file, generate_range,
};

/// Encounters generated to estimate a set file's size before writing it.
const SIZE_SAMPLES: u64 = 32;

/// The header of the set of `n` encounters of `generator` from global index `first` with master
/// seed `seed`: fewer than `n` when the generator holds a fixed number of encounters (a
/// DAIDALUS scenario).
///
/// # Errors
/// [`EncounterError::SetRange`]: none of a fixed number of encounters is at `first` or after it,
/// or the last index would exceed `u64::MAX`.
pub fn set_header<G: EncounterGenerator + ?Sized>(
    generator: &G,
    seed: u64,
    first: u64,
    n: u64,
) -> Result<SetHeader> {
    let count = match generator.fixed_count() {
        Some(fixed) => n.min(fixed.saturating_sub(first)),
        None => n,
    };
    if count == 0 {
        return Err(EncounterError::SetRange {
            key: "first",
            value: first,
            expected: format!(
                "the scenario holds {} encounters, none from that index on",
                generator.fixed_count().unwrap_or(0)
            ),
        });
    }
    if first.checked_add(count).is_none() {
        return Err(EncounterError::SetRange {
            key: "first",
            value: first,
            expected: format!(
                "with {count} encounters the last index would exceed {} (encounter indices are u64)",
                u64::MAX
            ),
        });
    }
    Ok(SetHeader::new(generator.describe(), seed, first, count))
}

/// Generates the encounters `header` describes (its seed, first index and count; on the current
/// rayon pool) into the set file `out`, after checking that the file fits on its disk. Returns
/// the path written and the sampling counters.
pub fn write_set<G: EncounterGenerator + ?Sized>(
    generator: &G,
    header: &SetHeader,
    out: &Path,
    observer: &dyn GenerationObserver,
) -> Result<(std::path::PathBuf, SampleStats)> {
    let estimate = estimate_set_file(generator, header, SIZE_SAMPLES)?;
    check_disk_space(out, &estimate)?;
    let mut writer = SetWriter::create(out, header)?;
    let stats = generate_range(
        generator,
        header.seed,
        header.first_index,
        header.count,
        observer,
        |e| writer.write(&e),
    )?;
    Ok((writer.finish()?, stats))
}

/// The header and the summary (counts, weights, histograms) of a set file.
pub fn summarize_set(path: &Path) -> Result<(SetHeader, SetSummary)> {
    let reader = SetReader::open(path)?;
    let header = reader.header().clone();
    let mut summary = SetSummary::default();
    for e in reader {
        summary.add(&e?);
    }
    Ok((header, summary.finish()))
}

/// A set's header and summary as readable text (what `casx encounters info` prints).
pub fn set_info_text(path: &Path, header: &SetHeader, summary: &SetSummary) -> String {
    let mut out = String::new();
    let mut line = |text: String| {
        out.push_str(&text);
        out.push('\n');
    };
    line(format!("file: {}", path.display()));
    line(format!(
        "model: {}  seed: {}  first index: {}",
        header.model, header.seed, header.first_index
    ));
    line(format!("encounters: {}", summary.count));
    let lead = match header.parameters.get("tca_s") {
        Some(v) => format!("tca_s = {v} s"),
        None => "no tca_s parameter (per encounter)".to_string(),
    };
    let extension = header
        .parameters
        .get("extension")
        .map(|v| format!(", extension {}", v.as_str().unwrap_or("?")))
        .unwrap_or_default();
    let span = |lo: f64, hi: f64| {
        if lo == hi {
            format!("{lo} s")
        } else {
            format!("{lo}..{hi} s")
        }
    };
    line(format!(
        "lead time: {lead}{extension}; TCA at {} after the start, tracks {} long",
        span(summary.tca_s_min, summary.tca_s_max),
        span(summary.duration_s_min, summary.duration_s_max)
    ));
    line(format!(
        "weight sum: {}  (min {}, max {})",
        summary.weight_sum, summary.weight_min, summary.weight_max
    ));
    line(format!(
        "NMAC at TCA (hmd < 500 ft, vmd < 100 ft): {} encounters, weighted fraction {:.6}",
        summary.nmac_at_tca, summary.nmac_at_tca_weighted_fraction
    ));
    line(format!("variables: {}", header.variable_names.join(", ")));
    for (name, h) in [
        ("hmd (ft)", &summary.hmd_ft),
        ("vmd (ft)", &summary.vmd_ft),
        ("relative heading (deg)", &summary.rel_heading_deg),
    ] {
        line(format!("{name}:"));
        for (k, (c, w)) in h.counts.iter().zip(&h.weights).enumerate() {
            line(format!(
                "  [{:>9}, {:>9}): {c:>9}  weight {w:.6}",
                h.edges[k],
                h.edges[k + 1]
            ));
        }
    }
    out
}

fn create_output(path: &Path) -> Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    tempfile::NamedTempFile::new_in(dir).map_err(|e| EncounterError::io(dir, e))
}

fn persist(buf: BufWriter<tempfile::NamedTempFile>, path: &Path) -> Result<()> {
    let temp = buf
        .into_inner()
        .map_err(|e| EncounterError::io(path, e.into_error()))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        temp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))
            .map_err(|e| EncounterError::io(path, e))?;
    }
    temp.persist(path)
        .map_err(|e| EncounterError::io(path, e.error))?;
    Ok(())
}

/// Exports the set file `set` as CSV: one row per encounter into `csv` and, when given, every
/// track point into `tracks` (each written to a temporary name, then renamed).
pub fn export_set(set: &Path, csv: &Path, tracks: Option<&Path>) -> Result<()> {
    let reader = SetReader::open(set)?;
    let names = reader.header().variable_names.clone();
    let mut csv_writer = EncounterCsvWriter::new(BufWriter::new(create_output(csv)?), &names)?;
    let mut track_writer = match tracks {
        Some(path) => Some(TrackCsvWriter::new(BufWriter::new(create_output(path)?))?),
        None => None,
    };
    for e in reader {
        let e = e?;
        csv_writer.write(&e)?;
        if let Some(t) = track_writer.as_mut() {
            t.write(&e)?;
        }
    }
    persist(csv_writer.finish()?, csv)?;
    if let (Some(t), Some(path)) = (track_writer, tracks) {
        persist(t.finish()?, path)?;
    }
    Ok(())
}
