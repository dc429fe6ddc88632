//! `casx study`: the paper's whole study on built-in defaults.
//!
//! The study is a fixed plan of steps, each producing one file in the output directory:
//!
//! 1. `tables/<preset>-<hash>.casxq`: the speed, horizontal and vertical tables, solved from the
//!    built-in presets; the configuration hash in the name (and in the table header) makes a
//!    second run reuse them.
//! 2. `sets/<set>.casxe`: the LLCEM (importance-sampled `llcem-close`), OpSuit and Hovering sets.
//! 3. `runs/<set>-<equipage>-<logics>.csv`: one simulation per (set, equipage, logic set).
//! 4. `results.csv`, `summary.json`, `alerting_profile.csv`, `heading_histograms.csv`,
//!    `pilot_response.csv`, `figures/*.svg` and `report.html`.
//!
//! Every file is written to a temporary name and renamed when complete, so an interrupted study
//! leaves only complete files; rerunning it with the same options skips every file that exists.
//! `study.json` records the options; rerunning with other options in the same directory is refused.

mod operating;
mod profile;
mod report;
mod results;

use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use casx_encounters::{ModelLocator, SetReader};
use casx_sim::{
    EncounterRecord, Equipage, LogicSelection, LogicSet, RecordWriter, RunObserver, SimConfig,
    TableLogic, read_records, simulate_stream,
};
use serde::{Deserialize, Serialize};

pub use operating::OperatingPointChoice;
pub use results::ResultRow;

/// The logic sets of the paper, in the order of its figures.
pub const LOGIC_SETS: [&str; 8] = ["none", "V", "H", "S", "V+H", "S+H", "S+V", "S+V+H"];

/// The equipage cases: equipped against unequipped, equipped against equipped.
pub const EQUIPAGES: [&str; 2] = ["eu", "ee"];

/// What the user asked for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyOptions {
    /// The output directory.
    pub out: PathBuf,
    /// The quick variant (smaller tables and sets).
    pub quick: bool,
    /// LLCEM encounters (`None`: the variant's default).
    pub n_llcem: Option<u64>,
    /// OpSuit encounters.
    pub n_opsuit: Option<u64>,
    /// Hovering encounters.
    pub n_hovering: Option<u64>,
    /// Master seed of sets, simulations and bootstrap.
    pub seed: u64,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Where the MIT LL model files are (else the standard search).
    pub model_dir: Option<PathBuf>,
    /// The logics' settings: the presets', or sweep points at the paper's alert rates.
    pub operating_point: OperatingPointChoice,
}

/// The resolved plan: what the options mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyPlan {
    /// Format version of the plan (a directory made by another version is refused).
    pub version: u32,
    /// Quick variant.
    pub quick: bool,
    /// Master seed.
    pub seed: u64,
    /// The table presets, one per dimension: speed, horizontal, vertical.
    pub tables: [String; 3],
    /// [`casx_logics::LogicConfig::full_hash`] of each preset (hex), online settings included:
    /// a study made by a casx whose presets differ is not resumed with mixed results.
    #[serde(default)]
    pub logic_hashes: [String; 3],
    /// (set name, generator model, encounter count).
    pub sets: Vec<(String, String, u64)>,
    /// Bootstrap resamples of each risk-ratio confidence interval.
    pub bootstrap_resamples: usize,
    /// Belief samples per QMDP query.
    pub belief_samples: usize,
    /// Alerting-profile cell size (NM).
    pub profile_cell_nm: f64,
    /// The sweep points the logics fly at (`--operating-point`); empty: the presets' settings.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub operating_points: Vec<operating::ChosenPoint>,
}

const PLAN_VERSION: u32 = 1;

impl StudyPlan {
    /// The plan for the options (the defaults live here, documented in docs/decisions/study.md).
    pub fn new(options: &StudyOptions) -> anyhow::Result<Self> {
        let (tables, n_llcem, n_opsuit, n_hovering, resamples, cell) = if options.quick {
            (
                ["speed-quick", "horizontal-quick", "vertical-quick"],
                2_000,
                2_000,
                1_000,
                200,
                0.5,
            )
        } else {
            (
                ["speed", "horizontal", "vertical"],
                10_000,
                10_000,
                5_000,
                1_000,
                0.25,
            )
        };
        let sets = vec![
            (
                "llcem".to_string(),
                "llcem-close".to_string(),
                options.n_llcem.unwrap_or(n_llcem),
            ),
            (
                "opsuit".to_string(),
                "opsuit".to_string(),
                options.n_opsuit.unwrap_or(n_opsuit),
            ),
            (
                "hovering".to_string(),
                "hovering".to_string(),
                options.n_hovering.unwrap_or(n_hovering),
            ),
        ];
        let operating_points = operating::choose(&options.operating_point)?;
        let mut logic_hashes: [String; 3] = Default::default();
        for (hash, preset) in logic_hashes.iter_mut().zip(tables) {
            *hash = format!(
                "{:016x}",
                operating::configured(preset, &operating_points)?.full_hash()
            );
        }
        for (name, _, n) in &sets {
            if *n == 0 {
                bail!("--n-{name} must be at least 1");
            }
        }
        Ok(Self {
            version: PLAN_VERSION,
            quick: options.quick,
            seed: options.seed,
            tables: tables.map(String::from),
            logic_hashes,
            sets,
            bootstrap_resamples: resamples,
            belief_samples: SimConfig::default().belief_samples,
            profile_cell_nm: cell,
            operating_points,
        })
    }
}

/// The output directory's layout.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The directory itself.
    pub root: PathBuf,
}

impl Layout {
    fn create(root: &Path) -> anyhow::Result<Self> {
        for sub in ["", "tables", "sets", "runs", "figures"] {
            let dir = root.join(sub);
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        Ok(Self {
            root: root.to_path_buf(),
        })
    }
    /// Delete the temporary files an interrupted run left behind: every output is written to a
    /// temporary name (`.tmp` and 6 characters, the `tempfile` pattern) and renamed when
    /// complete, and a killed process cannot remove its own. Called only once the directory is
    /// known to hold this study (after the manifest check), and only in the study's own
    /// directories. Two studies writing into one directory at the same time are not supported.
    fn remove_stale_temporaries(&self) -> anyhow::Result<()> {
        let dirs: Vec<PathBuf> = ["", "tables", "sets", "runs", "figures"]
            .iter()
            .map(|sub| self.root.join(sub))
            .collect();
        Ok(casx_sweep::store::remove_stale_temporaries(&dirs)?)
    }

    fn tables(&self) -> PathBuf {
        self.root.join("tables")
    }
    fn set(&self, name: &str) -> PathBuf {
        self.root.join("sets").join(format!("{name}.casxe"))
    }
    fn run(&self, set: &str, equipage: &str, logics: &str) -> PathBuf {
        self.root
            .join("runs")
            .join(format!("{set}-{equipage}-{}.csv", run_tag(logics)))
    }
    pub(crate) fn file(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
}

/// `S+V+H` -> `svh`, `none` -> `none` (file-name friendly).
fn run_tag(logics: &str) -> String {
    if logics == "none" {
        return "none".into();
    }
    logics.split('+').map(|p| p.to_ascii_lowercase()).collect()
}

/// Writes `contents` to `path` through a temporary file in the same directory.
pub(crate) fn write_atomic(path: &Path, contents: &[u8]) -> anyhow::Result<()> {
    Ok(casx_sweep::store::write_atomic(path, contents)?)
}

/// Reports what the study is doing (the CLI's terminal is one observer): the same trait as the
/// shared store's and the sweep's, so one observer serves tables, sets, flights and warnings.
pub use casx_sweep::StepObserver as StudyObserver;

struct ProgressAdapter<'a>(&'a dyn StudyObserver);

impl RunObserver for ProgressAdapter<'_> {
    fn progress(&self, done: u64, total: u64) {
        self.0.progress(done, total);
    }
}

/// Checks or writes `study.json` so that a directory only ever holds one plan's files.
fn check_manifest(layout: &Layout, plan: &StudyPlan) -> anyhow::Result<()> {
    let path = layout.file("study.json");
    if path.exists() {
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let existing: StudyPlan = serde_json::from_str(&text).with_context(|| {
            format!(
                "{} is not a casx study plan; use a new --out directory",
                path.display()
            )
        })?;
        if &existing != plan {
            bail!(
                "{} holds a study with other options ({}); rerun with the same options to resume it, or use a new --out directory",
                layout.root.display(),
                serde_json::to_string(&existing)?
            );
        }
        return Ok(());
    }
    write_atomic(&path, serde_json::to_string_pretty(plan)?.as_bytes())
}

/// Solves (or reuses) the table of a preset's configuration (its settings at the study's
/// operating point); returns its path, `tables/<preset>-<hash>.casxq`.
fn ensure_table(
    layout: &Layout,
    preset: &str,
    config: &casx_logics::LogicConfig,
    observer: &dyn StudyObserver,
) -> anyhow::Result<PathBuf> {
    casx_sweep::store::ensure_table(&layout.tables(), preset, config, observer)
        .with_context(|| format!("solving preset {preset}"))
}

/// Generates (or reuses) a set; returns its path.
fn ensure_set(
    layout: &Layout,
    name: &str,
    model: &str,
    n: u64,
    seed: u64,
    locator: &ModelLocator,
    observer: &dyn StudyObserver,
) -> anyhow::Result<PathBuf> {
    Ok(casx_sweep::store::ensure_set(
        &layout.set(name),
        name,
        model,
        n,
        seed,
        locator,
        observer,
    )?)
}

/// The loaded tables, one per dimension slot (speed, horizontal, vertical).
struct Tables {
    slots: [TableLogic; 3],
}

impl Tables {
    fn logic_set(&self, logics: &str) -> anyhow::Result<LogicSet<&TableLogic>> {
        let selection: LogicSelection = logics.parse()?;
        let chosen = self
            .slots
            .iter()
            .filter(|t| selection.has(casx_sim::AdvisoryLogic::dimension(*t)));
        Ok(LogicSet::new(chosen)?)
    }
}

/// Simulates (or reuses) one run; returns its records.
fn ensure_run(
    layout: &Layout,
    set: &str,
    set_path: &Path,
    equipage: &str,
    logics: &str,
    tables: &Tables,
    config: &SimConfig,
    seed: u64,
    observer: &dyn StudyObserver,
) -> anyhow::Result<Vec<EncounterRecord>> {
    let path = layout.run(set, equipage, logics);
    if path.exists() {
        observer.reused(&format!("run {set} {equipage} {logics}"));
        return Ok(read_records(&path)?);
    }
    observer.step(&format!("simulating {set} {equipage} {logics}"));
    let own = tables.logic_set(logics)?;
    let unequipped: LogicSet<&TableLogic> = LogicSet::default();
    let intruder = if equipage == "ee" {
        tables.logic_set(logics)?
    } else {
        LogicSet::default()
    };
    let intruder = if logics == "none" {
        &unequipped
    } else {
        &intruder
    };
    let reader = SetReader::open(set_path)?;
    let total = reader.header().count;
    let mut records = Vec::with_capacity(total as usize);
    simulate_stream(
        reader.map(|e| e.map_err(anyhow::Error::from)),
        0,
        total,
        Equipage {
            own: &own,
            intruder,
        },
        config,
        seed,
        256,
        &ProgressAdapter(observer),
        |r: &EncounterRecord| -> anyhow::Result<()> {
            records.push(*r);
            Ok(())
        },
    )?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let temp = tempfile::NamedTempFile::new_in(dir)?;
    let mut writer = RecordWriter::new(BufWriter::new(temp))?;
    for r in &records {
        writer.write(r)?;
    }
    let temp = writer.finish()?.into_inner().map_err(|e| e.into_error())?;
    temp.persist(&path)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(records)
}

/// Every run's records, keyed by (set, equipage, logics).
pub struct RunRecords {
    runs: Vec<((String, String, String), Vec<EncounterRecord>)>,
}

impl RunRecords {
    /// The records of one run.
    pub fn get(&self, set: &str, equipage: &str, logics: &str) -> Option<&[EncounterRecord]> {
        self.runs
            .iter()
            .find(|((s, e, l), _)| s == set && e == equipage && l == logics)
            .map(|(_, r)| r.as_slice())
    }
}

/// What the study produced (for the caller's summary line and tests).
#[derive(Debug, Clone, Serialize)]
pub struct StudyOutcome {
    /// One row per (set, equipage, logic set).
    pub rows: Vec<ResultRow>,
    /// Wall time (s).
    pub wall_s: f64,
    /// The report.
    pub report: PathBuf,
}

/// Runs the whole study.
pub fn run(options: &StudyOptions, observer: &dyn StudyObserver) -> anyhow::Result<StudyOutcome> {
    let start = Instant::now();
    let plan = StudyPlan::new(options)?;
    let layout = Layout::create(&options.out)?;
    check_manifest(&layout, &plan)?;
    layout.remove_stale_temporaries()?;

    let table_paths = plan
        .tables
        .iter()
        .map(|preset| {
            let config = operating::configured(preset, &plan.operating_points)?;
            ensure_table(&layout, preset, &config, observer)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    // The table is named by its solve-only hash; the preset's online settings apply on top.
    let slots = table_paths
        .iter()
        .zip(&plan.tables)
        .map(|(p, preset)| {
            let online = operating::configured(preset, &plan.operating_points)?
                .online()
                .clone();
            let logic = casx_logics::OnlineLogic::open(p)
                .and_then(|l| l.with_online(online))
                .with_context(|| format!("opening {}", p.display()))?;
            Ok(TableLogic::new(logic))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let [speed, horizontal, vertical]: [TableLogic; 3] = slots
        .try_into()
        .map_err(|_| anyhow::anyhow!("expected three tables"))?;
    for (table, want) in [
        (&speed, "speed"),
        (&horizontal, "horizontal"),
        (&vertical, "vertical"),
    ] {
        let got = casx_sim::AdvisoryLogic::dimension(table).name();
        if got != want {
            bail!("the {want} preset solved into a {got} table");
        }
    }
    let tables = Tables {
        slots: [speed, horizontal, vertical],
    };

    let locator = ModelLocator::standard(options.model_dir.as_deref());
    let mut set_paths = Vec::new();
    for (name, model, n) in &plan.sets {
        set_paths.push(ensure_set(
            &layout, name, model, *n, plan.seed, &locator, observer,
        )?);
    }

    let config = SimConfig {
        belief_samples: plan.belief_samples,
        ..SimConfig::default()
    };
    let mut runs = Vec::new();
    for ((set, _, _), set_path) in plan.sets.iter().zip(&set_paths) {
        for logics in LOGIC_SETS {
            for equipage in EQUIPAGES {
                // The unequipped baseline is the same in both equipage cases: fly it once.
                if logics == "none" && equipage == "ee" {
                    continue;
                }
                let records = ensure_run(
                    &layout, set, set_path, equipage, logics, &tables, &config, plan.seed, observer,
                )?;
                runs.push((
                    (set.clone(), equipage.to_string(), logics.to_string()),
                    records,
                ));
            }
        }
    }
    let runs = RunRecords { runs };

    observer.step("computing metrics");
    let rows = results::result_rows(&plan, &runs)?;
    let warnings = results::alerts_at_start_warnings(&rows);
    for w in &warnings {
        observer.warning(w);
    }
    results::write_results(&layout, &rows)?;
    let histograms = results::hovering_histograms(&runs)?;
    results::write_histograms(&layout, &histograms)?;
    let pilot = results::pilot_response(&rows)?;
    results::write_pilot_response(&layout, &pilot)?;

    observer.step("alerting profile");
    let profile = profile::alerting_profile(&tables.slots, plan.profile_cell_nm, plan.seed)?;
    profile::write_profile(&layout, &profile)?;

    observer.step("writing the report");
    let wall_s = start.elapsed().as_secs_f64();
    let report = report::write_report(
        &layout,
        &plan,
        &rows,
        &histograms,
        &profile,
        &pilot,
        &warnings,
        wall_s,
    )?;
    results::write_summary(&layout, &plan, &rows, &pilot, wall_s)?;
    Ok(StudyOutcome {
        rows,
        wall_s,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::{Layout, StudyObserver, StudyOptions, StudyPlan, ensure_set};
    use casx_encounters::{EncounterGenerator, HoveringGenerator, SetHeader, SetWriter};

    struct Quiet;
    impl StudyObserver for Quiet {}

    #[test]
    fn a_set_from_other_generator_parameters_is_not_reused() {
        let dir = tempfile::tempdir().unwrap();
        let layout = Layout::create(dir.path()).unwrap();
        let locator = casx_encounters::ModelLocator {
            search_dirs: Vec::new(),
            cache_dir: dir.path().join("no-cache"),
            base_url: String::new(),
            allow_download: false,
        };
        // A set the study made itself is reused.
        let path = ensure_set(&layout, "hovering", "hovering", 3, 1, &locator, &Quiet).unwrap();
        let again = ensure_set(&layout, "hovering", "hovering", 3, 1, &locator, &Quiet).unwrap();
        assert_eq!(path, again);
        // The same model, seed and count from a generator with other parameters (another
        // version's defaults) is refused, naming the parameter.
        let other = HoveringGenerator {
            max_hmd_ft: 4000.0,
            ..HoveringGenerator::default()
        };
        let header = SetHeader::new(other.describe(), 1, 0, 3);
        let mut writer = SetWriter::create(&path, &header).unwrap();
        let mut stats = Default::default();
        for index in 0..3 {
            writer.write(&other.generate(1, index, &mut stats)).unwrap();
        }
        writer.finish().unwrap();
        let err = ensure_set(&layout, "hovering", "hovering", 3, 1, &locator, &Quiet)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("generated with other hovering parameters (max_hmd_ft)"),
            "{err}"
        );
    }

    #[test]
    fn the_plan_records_each_presets_full_hash() {
        let options = StudyOptions {
            out: "unused".into(),
            quick: true,
            n_llcem: None,
            n_opsuit: None,
            n_hovering: None,
            seed: 1,
            threads: None,
            model_dir: None,
            operating_point: super::OperatingPointChoice::Default,
        };
        let plan = StudyPlan::new(&options).unwrap();
        for (preset, recorded) in plan.tables.iter().zip(&plan.logic_hashes) {
            let config = casx_logics::presets::preset_config(preset).unwrap();
            assert_eq!(
                *recorded,
                format!("{:016x}", config.full_hash()),
                "{preset}"
            );
            // Every general preset has online settings, so the full hash is not the table's.
            assert_ne!(config.full_hash(), config.config_hash(), "{preset}");
        }
    }

    #[test]
    fn only_temporary_files_of_the_tempfile_pattern_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let layout = Layout::create(dir.path()).unwrap();
        let runs = dir.path().join("runs");
        for name in [".tmpAb3xY9", ".tmpnotes.txt", "llcem-eu-s.csv", ".tmp12345"] {
            std::fs::write(runs.join(name), b"x").unwrap();
        }
        std::fs::create_dir(runs.join(".tmpDir001")).unwrap();
        layout.remove_stale_temporaries().unwrap();
        let mut left: Vec<String> = std::fs::read_dir(&runs)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [".tmp12345", ".tmpDir001", ".tmpnotes.txt", "llcem-eu-s.csv"]
        );
    }
}
