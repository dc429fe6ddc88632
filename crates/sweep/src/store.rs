//! The resumable file store shared by `casx sweep` and `casx study`: atomic writes, the removal
//! of temporaries a killed run left behind, tables solved once and named by their
//! configuration hash, encounter sets generated once and checked against the generator, and
//! flights (a set flown in one equipage case, or a shard of it) written once.
//!
//! Every output is written to a temporary name in its destination directory and renamed when
//! complete, so a file that exists is complete and is reused.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use casx_encounters::{
    GenerationObserver, ModelLocator, ModelSource, SetHeader, SetReader, SetWriter, generate_range,
};
use casx_logics::LogicConfig;
use casx_sim::{
    AdvisoryLogic, EncounterRecord, Equipage, RecordWriter, Shard, SimConfig, read_records,
    simulate_stream,
};

use crate::error::{Result, SweepError};

/// Reports what a long operation is doing (the CLI's terminal is one observer).
pub trait StepObserver: Sync {
    /// A step starts (`what` is a short description).
    fn step(&self, what: &str) {
        let _ = what;
    }
    /// A step was skipped because its output exists.
    fn reused(&self, what: &str) {
        let _ = what;
    }
    /// Progress within the current step (layers of a solve, encounters of a flight).
    fn progress(&self, done: u64, total: u64) {
        let _ = (done, total);
    }
    /// Something in the results a reader must know about (also written into the report).
    fn warning(&self, what: &str) {
        let _ = what;
    }
}

/// An observer that reports nothing.
pub struct Quiet;
impl StepObserver for Quiet {}

/// Forwards generation and flight progress to a [`StepObserver`].
pub struct ProgressAdapter<'a>(pub &'a dyn StepObserver);

impl GenerationObserver for ProgressAdapter<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.0.progress(done, total);
    }
}

impl casx_sim::RunObserver for ProgressAdapter<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.0.progress(done, total);
    }
}

/// Writes `contents` to `path` through a temporary file in the same directory
/// ([`casx_mdp::atomic::write`]).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    casx_mdp::atomic::write(path, contents).map_err(|e| SweepError::io("writing", path, e))
}

/// Whether a file name is one of the temporaries [`write_atomic`] and the table and set writers
/// use (`.tmp` and 6 characters, the `tempfile` pattern).
pub fn is_temporary_name(name: &str) -> bool {
    name.len() == 10
        && name.starts_with(".tmp")
        && name[4..].chars().all(|c| c.is_ascii_alphanumeric())
}

/// Deletes the temporary files an interrupted run left behind in `dirs` (a killed process cannot
/// remove its own). Call it only once the directory is known to hold this run's plan; two runs
/// writing into one directory at the same time are not supported.
pub fn remove_stale_temporaries(dirs: &[PathBuf]) -> Result<()> {
    for dir in dirs {
        let entries = std::fs::read_dir(dir).map_err(|e| SweepError::io("reading", dir, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| SweepError::io("reading", dir, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if is_temporary_name(&name) && entry.file_type().is_ok_and(|t| t.is_file()) {
                std::fs::remove_file(entry.path()).map_err(|e| {
                    SweepError::io("removing the stale temporary file", &entry.path(), e)
                })?;
            }
        }
    }
    Ok(())
}

struct SolveProgress<'a> {
    observer: &'a dyn StepObserver,
    done: u64,
    total: u64,
}

impl casx_mdp::solver::SolveObserver for SolveProgress<'_> {
    fn warm_start_done(&mut self, _: &casx_mdp::solver::LayerProgress) {
        self.done += 1;
        self.observer.progress(self.done, self.total);
    }
    fn layer_done(&mut self, _: &casx_mdp::solver::LayerProgress) {
        self.done += 1;
        self.observer.progress(self.done, self.total);
    }
}

/// The memory a solve may use: what the machine has available now (`MemAvailable` in
/// `/proc/meminfo`), as `casx solve` does; the solver's default limit where it cannot be read.
pub fn available_memory_bytes() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
            let kb: u64 = line["MemAvailable:".len()..]
                .trim()
                .trim_end_matches("kB")
                .trim()
                .parse()
                .ok()?;
            kb.checked_mul(1024)
        })
        .unwrap_or(casx_mdp::solver::SolveOptions::DEFAULT_MAX_MEMORY_BYTES)
}

/// Refuses, before any work, a table whose solve needs more memory than the machine has
/// available, naming the table and what it would need.
pub fn check_table_memory(label: &str, config: &LogicConfig) -> Result<()> {
    let estimate = casx_logics::estimate_memory(config)?;
    let available = available_memory_bytes();
    let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
    if estimate.total_bytes() > available {
        return Err(SweepError::Options(format!(
            "the table {label} ({:016x}) needs about {:.2} GiB to solve ({}), but {:.2} GiB are available; use fewer tau layers or a coarser grid, or solve it sharded with `casx solve --work DIR --shards N`",
            config.config_hash(),
            gib(estimate.total_bytes()),
            estimate.breakdown(),
            gib(available)
        )));
    }
    Ok(())
}

/// The file a configuration's table has in `dir`: `<label>-<config hash>.casxq`.
pub fn table_path(dir: &Path, label: &str, config: &LogicConfig) -> PathBuf {
    dir.join(format!("{label}-{:016x}.casxq", config.config_hash()))
}

/// Solves (or reuses) the table of `config` in `dir`, named `<label>-<config hash>.casxq`;
/// returns its path. An existing file whose header carries another hash (or that cannot be
/// opened) is solved again.
pub fn ensure_table(
    dir: &Path,
    label: &str,
    config: &LogicConfig,
    observer: &dyn StepObserver,
) -> Result<PathBuf> {
    let hash = config.config_hash();
    let path = table_path(dir, label, config);
    if path.exists() {
        match casx_mdp::table::QTable::open(&path, Some(hash)) {
            Ok(_) => {
                observer.reused(&format!("table {label} ({})", path.display()));
                return Ok(path);
            }
            Err(e) => observer.step(&format!(
                "table {} is unusable ({e}); solving it again",
                path.display()
            )),
        }
    }
    observer.step(&format!("solving table {label} ({hash:016x})"));
    let mut progress = SolveProgress {
        observer,
        done: 0,
        total: (config.solve().warm_start_iterations + config.solve().tau_layers) as u64,
    };
    let solution = casx_logics::solve(config, available_memory_bytes(), &mut progress)?;
    solution.table.write(&path)?;
    Ok(path)
}

/// Generates (or reuses) the set `name` at `path` from `model` with its default parameters: `n`
/// encounters from index 0 under `seed`. An existing file is reused only when its model, seed,
/// count and generator parameters are the current generator's; otherwise it is refused (remove it
/// or use a new directory), naming what differs.
pub fn ensure_set(
    path: &Path,
    name: &str,
    model: &str,
    n: u64,
    seed: u64,
    locator: &ModelLocator,
    observer: &dyn StepObserver,
) -> Result<PathBuf> {
    ensure_set_with(path, name, model, &[], n, seed, locator, observer)
}

/// [`ensure_set`] with generator parameters (`casx encounters generate --param K=V`): a study
/// spec's set may set them; the set's header records them, so a set made with others is refused.
#[allow(clippy::too_many_arguments)]
pub fn ensure_set_with(
    path: &Path,
    name: &str,
    model: &str,
    params: &[(String, String)],
    n: u64,
    seed: u64,
    locator: &ModelLocator,
    observer: &dyn StepObserver,
) -> Result<PathBuf> {
    let (generator, sources) = casx_encounters::generator_for(model, params, locator)?;
    for source in &sources {
        if let ModelSource::Downloaded { path, url } = source {
            observer.step(&format!(
                "downloaded {url}, verified its SHA-256 and stored it at {}",
                path.display()
            ));
        }
    }
    let description = generator.describe();
    if path.exists() {
        let reader = SetReader::open(path)?;
        let h = reader.header();
        if h.model == model && h.seed == seed && h.count == n && h.first_index == 0 {
            // A set written by a casx whose generator differs (another version's defaults) is
            // not reused. The current parameters go through the header's JSON form first, so
            // that a float compares as it was stored.
            let json = |e| SweepError::Json {
                context: format!("the parameters of generator {model}"),
                source: e,
            };
            let current: BTreeMap<String, serde_json::Value> = serde_json::from_str(
                &serde_json::to_string(&description.parameters).map_err(json)?,
            )
            .map_err(json)?;
            let differing: Vec<&str> = current
                .iter()
                .filter(|(k, v)| h.parameters.get(*k) != Some(v))
                .map(|(k, _)| k.as_str())
                .chain(
                    h.parameters
                        .keys()
                        .filter(|k| !current.contains_key(*k))
                        .map(String::as_str),
                )
                .collect();
            if !differing.is_empty() {
                return Err(SweepError::Directory {
                    path: path.to_path_buf(),
                    reason: format!(
                        "was generated with other {model} parameters ({}); remove it or use a new --out directory",
                        differing.join(", ")
                    ),
                });
            }
            observer.reused(&format!("set {name} ({} encounters)", h.count));
            return Ok(path.to_path_buf());
        }
        return Err(SweepError::Directory {
            path: path.to_path_buf(),
            reason: format!(
                "holds another set (model {}, seed {}, {} encounters); remove it or use a new --out directory",
                h.model, h.seed, h.count
            ),
        });
    }
    let header = SetHeader::new(description, seed, 0, n);
    // The count's bound and the disk it needs, before any work (a full disk would stop the
    // write part-way).
    let estimate = casx_encounters::estimate_set_file(generator.as_ref(), &header, 64)?;
    casx_encounters::check_disk_space(path, &estimate)?;
    observer.step(&format!("generating {n} {name} encounters ({model})"));
    let mut writer = SetWriter::create(path, &header)?;
    generate_range(
        generator.as_ref(),
        seed,
        0,
        n,
        &ProgressAdapter(observer),
        |e| writer.write(&e),
    )?;
    writer.finish()?;
    Ok(path.to_path_buf())
}

/// Flies the encounters `range` of the set at `set_path` (`None`: all of them) in `equipage`;
/// returns their records in index order. Every encounter's random streams come from `seed` and
/// its index, so a shard's records are the whole flight's records of its range.
pub fn fly<L: AdvisoryLogic>(
    set_path: &Path,
    range: Option<Shard>,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
    observer: &dyn StepObserver,
) -> Result<Vec<EncounterRecord>> {
    let reader = SetReader::open(set_path)?;
    let range = range.unwrap_or(Shard::WHOLE).range(reader.header().count);
    let total = range.end - range.start;
    let mut records = Vec::with_capacity(total as usize);
    simulate_stream(
        reader
            .skip(range.start as usize)
            .take(total as usize)
            .map(|e| e.map_err(SweepError::from)),
        range.start,
        total,
        equipage,
        config,
        seed,
        256,
        &ProgressAdapter(observer),
        |r: &EncounterRecord| -> Result<()> {
            records.push(*r);
            Ok(())
        },
    )?;
    if records.len() as u64 != total {
        return Err(SweepError::Directory {
            path: set_path.to_path_buf(),
            reason: format!(
                "ended after {} of the {total} encounters of the flight",
                records.len()
            ),
        });
    }
    Ok(records)
}

/// Writes records as a simulation CSV (temporary name, then rename), then its seal
/// ([`crate::sealed`]).
pub fn write_records(path: &Path, records: &[EncounterRecord]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let temp = tempfile::NamedTempFile::new_in(dir)
        .map_err(|e| SweepError::io("creating a temporary file in", dir, e))?;
    let mut writer = RecordWriter::new(std::io::BufWriter::new(temp))
        .map_err(|e| SweepError::io("writing", path, e))?;
    for r in records {
        writer
            .write(r)
            .map_err(|e| SweepError::io("writing", path, e))?;
    }
    let temp = writer
        .finish()
        .map_err(|e| SweepError::io("writing", path, e))?
        .into_inner()
        .map_err(|e| SweepError::io("writing", path, e.into_error()))?;
    temp.persist(path)
        .map_err(|e| SweepError::io("renaming the finished", path, e.error))?;
    crate::sealed::seal(path)
}

/// Flies (or reuses, when its seal checks) one flight into `path`: the whole set at `set_path` in `equipage`. Returns
/// its records and whether it was flown now (`false`: read back from `path`). `what` names it
/// for the observer.
pub fn ensure_flight<L: AdvisoryLogic>(
    path: &Path,
    set_path: &Path,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    seed: u64,
    observer: &dyn StepObserver,
    what: &str,
) -> Result<(Vec<EncounterRecord>, bool)> {
    if path.exists() {
        match crate::sealed::check(path) {
            Ok(()) => {
                observer.reused(what);
                return Ok((read_records(path)?, false));
            }
            Err(reason) => observer.step(&format!(
                "{what}: {} {reason}: flying it again",
                path.display()
            )),
        }
    }
    observer.step(&format!("flying {what}"));
    let records = fly(set_path, None, equipage, config, seed, observer)?;
    write_records(path, &records)?;
    Ok((records, true))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_temporary_files_of_the_tempfile_pattern_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        for name in [".tmpAb3xY9", ".tmpnotes.txt", "llcem-eu-s.csv", ".tmp12345"] {
            std::fs::write(dir.path().join(name), b"x").unwrap();
        }
        std::fs::create_dir(dir.path().join(".tmpDir001")).unwrap();
        remove_stale_temporaries(&[dir.path().to_path_buf()]).unwrap();
        let mut left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [".tmp12345", ".tmpDir001", ".tmpnotes.txt", "llcem-eu-s.csv"]
        );
    }

    #[test]
    fn a_table_is_solved_once_per_configuration_hash() {
        let dir = tempfile::tempdir().unwrap();
        let config = casx_logics::presets::preset_config("vertical-tiny").unwrap();
        let path = ensure_table(dir.path(), "v", &config, &Quiet).unwrap();
        let modified = std::fs::metadata(&path).unwrap().modified().unwrap();
        assert_eq!(
            ensure_table(dir.path(), "v", &config, &Quiet).unwrap(),
            path
        );
        assert_eq!(
            std::fs::metadata(&path).unwrap().modified().unwrap(),
            modified
        );
    }
}
