//! casx-study: the paper's whole study (`casx study`) as a library.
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
//!
//! Each step can also run on its own ([`run_task`], `casx study --task`): that is what the
//! Slurm backend's jobs run, one job per table and set, a job array per run, and a last job
//! that assembles the results through the same path as a local run ([`prepare`] and
//! [`Layout`] give a backend the plan's files).
#![forbid(unsafe_code)]

mod encounter;
mod error;
pub mod operating;
mod profile;
mod report;
mod results;
mod resume;
pub mod shards;

pub use error::{Result, StudyError};

use casx_dynamics::DelayModel;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Context, bail};
use casx_encounters::{ModelLocator, SetReader};
use casx_sim::{EncounterRecord, Equipage, LogicSelection, LogicSet, Shard, SimConfig, TableLogic};
use serde::{Deserialize, Serialize};

pub use encounter::{FlownEncounter, encounter_trace};
pub use operating::OperatingPointChoice;
pub use results::ResultRow;

/// The logic sets of the paper, in the order of its figures.
pub const LOGIC_SETS: [&str; 8] = ["none", "V", "H", "S", "V+H", "S+H", "S+V", "S+V+H"];

/// The equipage cases: equipped against unequipped, equipped against equipped.
pub const EQUIPAGES: [&str; 2] = ["eu", "ee"];

/// Which logics the study flies: the paper's, or the variants that hold their advisories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogicFamily {
    /// The paper's logics (`speed`, `horizontal`, `vertical` and their variants).
    #[default]
    Paper,
    /// The logics that hold their advisories (`speed-hold`, `horizontal-hold`, `vertical-hold`
    /// and their variants; docs/decisions/logics.md).
    Held,
}

impl LogicFamily {
    /// The family by its name (`paper`, `held`).
    pub fn parse(name: &str) -> crate::Result<Self> {
        match name {
            "paper" => Ok(Self::Paper),
            "held" => Ok(Self::Held),
            other => bail!("logics: expected paper or held, found `{other}`"),
        }
    }

    /// The family's preset of a logic kind (`speed`, ...) in a variant (`""`, `-quick`, `-tiny`).
    pub fn preset(self, kind: &str, variant: &str) -> String {
        match self {
            Self::Paper => format!("{kind}{variant}"),
            Self::Held => format!("{kind}-hold{variant}"),
        }
    }

    fn is_paper(&self) -> bool {
        *self == Self::Paper
    }
}

/// What the user asked for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyOptions {
    /// The output directory.
    pub out: PathBuf,
    /// The quick variant (smaller tables and sets).
    pub quick: bool,
    /// The tiny variant (the tiny presets, a few hundred encounters: a check of the machinery,
    /// its numbers mean nothing).
    pub tiny: bool,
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
    /// The pilot of every equipped aircraft ([`DelayModel::CLASSIC`] unless asked otherwise).
    pub pilot_delay: DelayModel,
    /// The logics flown: the paper's or the held variants.
    #[serde(default)]
    pub logics: LogicFamily,
}

/// The resolved plan: what the options mean.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyPlan {
    /// Format version of the plan (a directory made by another version is refused).
    pub version: u32,
    /// Quick variant.
    pub quick: bool,
    /// Tiny variant (absent from the plans of the other variants, which stay as they were).
    #[serde(default, skip_serializing_if = "is_false")]
    pub tiny: bool,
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
    /// The pilot's response delays (absent: the classic pilot, so the plans of studies made
    /// before the option stay as they were).
    #[serde(default = "classic_pilot", skip_serializing_if = "is_classic_pilot")]
    pub pilot_delay: DelayModel,
    /// The logics flown (absent: the paper's, so the plans of studies made before the option
    /// stay as they were).
    #[serde(default, skip_serializing_if = "LogicFamily::is_paper")]
    pub logics: LogicFamily,
}

fn classic_pilot() -> DelayModel {
    DelayModel::CLASSIC
}

fn is_classic_pilot(delay: &DelayModel) -> bool {
    *delay == DelayModel::CLASSIC
}

const PLAN_VERSION: u32 = 1;

fn is_false(b: &bool) -> bool {
    !*b
}

impl StudyPlan {
    /// The plan for the options (the defaults live here, documented in docs/decisions/study.md).
    pub fn new(options: &StudyOptions) -> crate::Result<Self> {
        if options.quick && options.tiny {
            bail!("--quick and --tiny are two variants: choose one");
        }
        let (variant, n_llcem, n_opsuit, n_hovering, resamples, cell) = if options.tiny {
            // Small enough for a CI run through Slurm on 2 cores (docs/decisions/study.md).
            ("-tiny", 300, 300, 200, 50, 1.0)
        } else if options.quick {
            ("-quick", 2_000, 2_000, 1_000, 200, 0.5)
        } else {
            ("", 10_000, 10_000, 5_000, 1_000, 0.25)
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
        let presets =
            ["speed", "horizontal", "vertical"].map(|kind| options.logics.preset(kind, variant));
        let tables = [
            presets[0].as_str(),
            presets[1].as_str(),
            presets[2].as_str(),
        ];
        let operating_points =
            operating::choose(&options.operating_point, &tables, options.pilot_delay)?;
        let mut logic_hashes: [String; 3] = Default::default();
        for (hash, preset) in logic_hashes.iter_mut().zip(tables) {
            *hash = format!(
                "{:016x}",
                operating::configured(preset, &operating_points)?.full_hash()
            );
        }
        for (name, _, n) in &sets {
            let max = casx_encounters::MAX_SET_ENCOUNTERS;
            if *n == 0 || *n > max {
                bail!("--n-{name} must be 1 to {max}, got {n}");
            }
        }
        Ok(Self {
            version: PLAN_VERSION,
            quick: options.quick,
            tiny: options.tiny,
            seed: options.seed,
            tables: tables.map(String::from),
            logic_hashes,
            sets,
            bootstrap_resamples: resamples,
            belief_samples: SimConfig::default().belief_samples,
            profile_cell_nm: cell,
            operating_points,
            pilot_delay: options.pilot_delay,
            logics: options.logics,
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
    /// Creates the directory and its subdirectories.
    pub fn create(root: &Path) -> crate::Result<Self> {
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
    /// known to hold this study (after the manifest check), only in the study's own directories,
    /// and never by a step run on its own (`--task`): the steps of one Slurm submission write
    /// into the directory at the same time. Two studies writing into one directory at the same
    /// time are not supported.
    fn remove_stale_temporaries(&self) -> crate::Result<()> {
        let mut dirs: Vec<PathBuf> = ["", "tables", "sets", "runs", "figures"]
            .iter()
            .map(|sub| self.root.join(sub))
            .collect();
        if let Ok(entries) = std::fs::read_dir(self.shards_root()) {
            dirs.extend(entries.filter_map(|e| e.ok().map(|e| e.path())));
        }
        Ok(casx_sweep::store::remove_stale_temporaries(&dirs)?)
    }

    /// `tables/`.
    pub fn tables(&self) -> PathBuf {
        self.root.join("tables")
    }
    /// `sets/<name>.casxe`.
    pub fn set(&self, name: &str) -> PathBuf {
        self.root.join("sets").join(format!("{name}.casxe"))
    }
    /// `runs/<stem>.csv`.
    pub fn run(&self, key: &RunKey) -> PathBuf {
        self.root.join("runs").join(format!("{}.csv", key.stem()))
    }
    /// `runs/shards/`.
    pub fn shards_root(&self) -> PathBuf {
        self.root.join("runs").join("shards")
    }
    /// `runs/shards/<run>/<I>-of-<N>.csv`: one shard of a run flown by a Slurm array task.
    pub fn run_shard(&self, key: &RunKey, shard: Shard) -> PathBuf {
        self.shards_root()
            .join(key.stem())
            .join(format!("{}-of-{}.csv", shard.index, shard.count))
    }
    /// A file at the top of the directory (`results.csv`).
    pub fn file(&self, name: &str) -> PathBuf {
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

/// One simulation of the plan: a set flown with a logic set in one equipage case.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunKey {
    /// The set's name (`llcem`, `opsuit`, `hovering`).
    pub set: String,
    /// `eu` or `ee`.
    pub equipage: &'static str,
    /// One of [`LOGIC_SETS`].
    pub logics: &'static str,
}

impl RunKey {
    /// The run's file stem, `<set>-<equipage>-<tag>` (`llcem-eu-svh`); also its name in
    /// `casx study --task run:<stem>`.
    pub fn stem(&self) -> String {
        format!("{}-{}-{}", self.set, self.equipage, run_tag(self.logics))
    }

    /// The table slots (speed, horizontal, vertical) the run flies with.
    pub fn table_slots(&self) -> crate::Result<[bool; 3]> {
        let selection: LogicSelection = self.logics.parse()?;
        Ok(casx_sim::Dimension::ALL.map(|d| selection.has(d)))
    }
}

/// Every run of the plan, in the study's order.
pub fn plan_runs(plan: &StudyPlan) -> Vec<RunKey> {
    let mut runs = Vec::new();
    for (set, _, _) in &plan.sets {
        for logics in LOGIC_SETS {
            for equipage in EQUIPAGES {
                // The unequipped baseline is the same in both equipage cases: fly it once.
                if logics == "none" && equipage == "ee" {
                    continue;
                }
                runs.push(RunKey {
                    set: set.clone(),
                    equipage,
                    logics,
                });
            }
        }
    }
    runs
}

/// Writes `contents` to `path` through a temporary file in the same directory.
pub(crate) fn write_atomic(path: &Path, contents: &[u8]) -> crate::Result<()> {
    Ok(casx_sweep::store::write_atomic(path, contents)?)
}

/// Reports what the study is doing (the CLI's terminal is one observer): the same trait as the
/// shared store's and the sweep's, so one observer serves tables, sets, flights and warnings.
pub use casx_sweep::StepObserver as StudyObserver;

/// Checks or writes `study.json` so that a directory only ever holds one plan's files.
fn check_manifest(layout: &Layout, plan: &StudyPlan) -> crate::Result<()> {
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

/// The plan and the directory, checked against each other (`study.json`).
pub struct Prepared {
    /// The resolved plan.
    pub plan: StudyPlan,
    /// Its directory.
    pub layout: Layout,
    /// Each table slot's configuration at the plan's operating points (speed, horizontal,
    /// vertical), resolved once.
    configs: [casx_logics::LogicConfig; 3],
}

/// Resolves the plan, creates the directory and checks (or writes) its manifest; removes the
/// temporaries of an interrupted run when `remove_temporaries`.
pub fn prepare(options: &StudyOptions, remove_temporaries: bool) -> crate::Result<Prepared> {
    let plan = StudyPlan::new(options)?;
    let layout = Layout::create(&options.out)?;
    check_manifest(&layout, &plan)?;
    if remove_temporaries {
        layout.remove_stale_temporaries()?;
    }
    let [s, h, v] = &plan.tables;
    let configs = [
        operating::configured(s, &plan.operating_points)?,
        operating::configured(h, &plan.operating_points)?,
        operating::configured(v, &plan.operating_points)?,
    ];
    Ok(Prepared {
        plan,
        layout,
        configs,
    })
}

/// What a step does when an input it needs is not there.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Missing {
    /// Make it (the local run).
    Make,
    /// Fail, naming it: the job that makes it did not finish (a Slurm job's inputs).
    Refuse,
}

fn require(path: &Path, missing: Missing, what: &str) -> crate::Result<()> {
    if missing == Missing::Refuse && !path.exists() {
        bail!(
            "{what} {} is missing: the step that makes it has not finished",
            path.display()
        );
    }
    Ok(())
}

/// The path of a table slot's file, `tables/<preset>-<hash>.casxq`, and its configuration.
pub fn table_file(
    prepared: &Prepared,
    slot: usize,
) -> crate::Result<(PathBuf, casx_logics::LogicConfig)> {
    let preset = &prepared.plan.tables[slot];
    let config = prepared.configs[slot].clone();
    Ok((
        casx_sweep::store::table_path(&prepared.layout.tables(), preset, &config),
        config,
    ))
}

/// Solves (or reuses) the table of a slot's preset at the study's operating point; returns its
/// path.
fn ensure_table(
    prepared: &Prepared,
    slot: usize,
    missing: Missing,
    observer: &dyn StudyObserver,
) -> crate::Result<PathBuf> {
    let preset = &prepared.plan.tables[slot];
    let (path, config) = table_file(prepared, slot)?;
    require(&path, missing, "table")?;
    casx_sweep::store::ensure_table(&prepared.layout.tables(), preset, &config, observer)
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
) -> crate::Result<PathBuf> {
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

/// The plan's set `name`, made (or reused, or refused when missing) in the layout.
fn ensure_plan_set(
    prepared: &Prepared,
    options: &StudyOptions,
    name: &str,
    missing: Missing,
    observer: &dyn StudyObserver,
) -> crate::Result<PathBuf> {
    let (_, model, n) = prepared
        .plan
        .sets
        .iter()
        .find(|(set, _, _)| set == name)
        .with_context(|| format!("the study has no set {name}"))?;
    require(&prepared.layout.set(name), missing, "set")?;
    let locator = ModelLocator::standard(options.model_dir.as_deref());
    ensure_set(
        &prepared.layout,
        name,
        model,
        *n,
        prepared.plan.seed,
        &locator,
        observer,
    )
}

/// The opened tables, by dimension slot (speed, horizontal, vertical); a run on its own opens
/// only the ones it flies with.
struct Tables {
    slots: [Option<TableLogic>; 3],
}

impl Tables {
    /// Opens the tables of the `wanted` slots (solving the missing ones, or refusing them).
    fn open(
        prepared: &Prepared,
        wanted: [bool; 3],
        missing: Missing,
        observer: &dyn StudyObserver,
    ) -> crate::Result<Self> {
        let mut slots: [Option<TableLogic>; 3] = [None, None, None];
        for (slot, want) in ["speed", "horizontal", "vertical"].into_iter().enumerate() {
            if !wanted[slot] {
                continue;
            }
            let path = ensure_table(prepared, slot, missing, observer)?;
            // The table is named by its solve-only hash; the preset's online settings apply on
            // top.
            let online = prepared.configs[slot].online().clone();
            let logic = casx_logics::OnlineLogic::open(&path)
                .and_then(|l| l.with_online(online))
                .with_context(|| format!("opening {}", path.display()))?;
            let table = TableLogic::new(logic);
            let got = casx_sim::AdvisoryLogic::dimension(&table).name();
            if got != want {
                bail!("the {want} preset solved into a {got} table");
            }
            slots[slot] = Some(table);
        }
        Ok(Self { slots })
    }

    fn logic_set(&self, logics: &str) -> crate::Result<LogicSet<&TableLogic>> {
        let selection: LogicSelection = logics.parse()?;
        let mut chosen = Vec::new();
        for d in selection.dimensions() {
            chosen.push(
                self.slots[d.slot()]
                    .as_ref()
                    .with_context(|| format!("the {} table is not open", d.name()))?,
            );
        }
        Ok(LogicSet::new(chosen)?)
    }

    fn all(&self) -> crate::Result<[&TableLogic; 3]> {
        let [Some(s), Some(h), Some(v)] = &self.slots else {
            bail!("the alerting profile needs all three tables");
        };
        Ok([s, h, v])
    }
}

/// Flies the encounters `range` of a set in one run's equipage; returns their records.
fn fly(
    key: &RunKey,
    set_path: &Path,
    range: Option<Shard>,
    tables: &Tables,
    config: &SimConfig,
    seed: u64,
    observer: &dyn StudyObserver,
) -> crate::Result<Vec<EncounterRecord>> {
    let own = tables.logic_set(key.logics)?;
    let unequipped: LogicSet<&TableLogic> = LogicSet::default();
    let intruder = if key.equipage == "ee" && key.logics != "none" {
        tables.logic_set(key.logics)?
    } else {
        LogicSet::default()
    };
    let equipage = Equipage {
        own: &own,
        intruder: if key.logics == "none" {
            &unequipped
        } else {
            &intruder
        },
    };
    Ok(casx_sweep::store::fly(
        set_path, range, equipage, config, seed, observer,
    )?)
}

fn sim_config(plan: &StudyPlan) -> SimConfig {
    SimConfig {
        belief_samples: plan.belief_samples,
        pilot: casx_dynamics::PilotConfig {
            delay: plan.pilot_delay,
            ..casx_dynamics::PilotConfig::classic()
        },
        ..SimConfig::default()
    }
}

/// Simulates (or reuses) one run; returns its records.
fn ensure_run(
    prepared: &Prepared,
    key: &RunKey,
    set_path: &Path,
    tables: &Tables,
    missing: Missing,
    observer: &dyn StudyObserver,
) -> crate::Result<Vec<EncounterRecord>> {
    let path = prepared.layout.run(key);
    let what = format!("run {} {} {}", key.set, key.equipage, key.logics);
    if path.exists()
        && let Some(records) = resume::reusable_run(&path, &what, missing, observer)?
    {
        return Ok(records);
    }
    require(&path, missing, "run")?;
    observer.step(&format!(
        "simulating {} {} {}",
        key.set, key.equipage, key.logics
    ));
    let plan = &prepared.plan;
    let records = fly(
        key,
        set_path,
        None,
        tables,
        &sim_config(plan),
        plan.seed,
        observer,
    )?;
    casx_sweep::store::write_records(&path, &records)?;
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
pub fn run(options: &StudyOptions, observer: &dyn StudyObserver) -> crate::Result<StudyOutcome> {
    let start = Instant::now();
    let prepared = prepare(options, true)?;
    execute(&prepared, options, Missing::Make, start, observer)
}

/// Every step in order: tables, sets, runs, then the results from the runs' files.
fn execute(
    prepared: &Prepared,
    options: &StudyOptions,
    missing: Missing,
    start: Instant,
    observer: &dyn StudyObserver,
) -> crate::Result<StudyOutcome> {
    let plan = &prepared.plan;
    let layout = &prepared.layout;
    let tables = Tables::open(prepared, [true; 3], missing, observer)?;
    let mut set_paths = Vec::new();
    for (name, _, _) in &plan.sets {
        set_paths.push(ensure_plan_set(prepared, options, name, missing, observer)?);
    }
    let mut runs = Vec::new();
    for key in plan_runs(plan) {
        let set_path = &set_paths[plan
            .sets
            .iter()
            .position(|(name, _, _)| *name == key.set)
            .expect("a run's set is in the plan")];
        let records = ensure_run(prepared, &key, set_path, &tables, missing, observer)?;
        runs.push((
            (
                key.set.clone(),
                key.equipage.to_string(),
                key.logics.to_string(),
            ),
            records,
        ));
    }
    let runs = RunRecords { runs };

    observer.step("computing metrics");
    let rows = results::result_rows(plan, &runs)?;
    let warnings = results::alerts_at_start_warnings(&rows);
    for w in &warnings {
        observer.warning(w);
    }
    results::write_results(layout, &rows)?;
    let histograms = results::hovering_histograms(&runs)?;
    results::write_histograms(layout, &histograms)?;
    let pilot = results::pilot_response(&rows)?;
    results::write_pilot_response(layout, &pilot)?;

    observer.step("alerting profile");
    let profile = profile::alerting_profile(tables.all()?, plan.profile_cell_nm, plan.seed)?;
    profile::write_profile(layout, &profile)?;

    observer.step("writing the report");
    let wall_s = start.elapsed().as_secs_f64();
    let report = report::write_report(
        layout,
        plan,
        &rows,
        &histograms,
        &profile,
        &pilot,
        &warnings,
        wall_s,
    )?;
    results::write_summary(layout, plan, &rows, &pilot, wall_s)?;
    Ok(StudyOutcome {
        rows,
        wall_s,
        report,
    })
}

/// One step of the plan on its own (`casx study --task`), as a Slurm job runs it.
#[derive(Debug, Clone, PartialEq)]
pub enum StudyTask {
    /// Solve (or check) the table of a preset of the plan (`table:<preset>`).
    Table(String),
    /// Generate (or check) a set (`set:<name>`).
    Set(String),
    /// Fly a run (`run:<stem>`), or one shard of it into `runs/shards/<stem>/` (`--shard I/N`).
    Run {
        /// The run's stem (`llcem-eu-svh`).
        stem: String,
        /// The shard, or the whole run.
        shard: Option<Shard>,
    },
    /// Join a run's `shards` shard files into its run file (`merge:<stem>`, `--shards N`).
    Merge {
        /// The run's stem.
        stem: String,
        /// How many shards it was flown in.
        shards: u64,
    },
    /// The results, figures and report from the finished steps' files (`assemble`); a missing
    /// table, set or run is an error, not made here.
    Assemble {
        /// When the study began (`--started-at`, the Slurm submission's time): the report's wall
        /// time counts from it rather than from this step's start.
        started_at: Option<std::time::SystemTime>,
    },
}

impl StudyTask {
    /// Parses `--task` (with `--shard` for a run, `--shards` for a merge and `--started-at`,
    /// seconds since the Unix epoch, for the assembly).
    pub fn parse(
        text: &str,
        shard: Option<&str>,
        shards: Option<u64>,
        started_at: Option<u64>,
    ) -> crate::Result<Self> {
        let (kind, name) = text.split_once(':').unwrap_or((text, ""));
        let named = |what: &str| -> crate::Result<String> {
            crate::error::ensure!(
                !name.is_empty(),
                "--task {kind}:NAME: the {what} is missing"
            );
            Ok(name.to_string())
        };
        let task = match kind {
            "table" => StudyTask::Table(named("preset")?),
            "set" => StudyTask::Set(named("set")?),
            "run" => StudyTask::Run {
                stem: named("run")?,
                shard: shard
                    .map(|s| s.parse::<Shard>().context("--shard"))
                    .transpose()?,
            },
            "merge" => StudyTask::Merge {
                stem: named("run")?,
                shards: shards.context("--task merge:RUN needs --shards N")?,
            },
            "assemble" => StudyTask::Assemble {
                started_at: started_at
                    .map(|s| std::time::UNIX_EPOCH + std::time::Duration::from_secs(s)),
            },
            _ => bail!(
                "--task `{text}`: expected table:PRESET, set:NAME, run:RUN [--shard I/N], merge:RUN --shards N or assemble"
            ),
        };
        if shard.is_some() && !matches!(task, StudyTask::Run { .. }) {
            bail!("--shard goes with --task run:RUN");
        }
        Ok(task)
    }
}

fn find_run(plan: &StudyPlan, stem: &str) -> crate::Result<RunKey> {
    let runs = plan_runs(plan);
    runs.iter()
        .find(|k| k.stem() == stem)
        .cloned()
        .with_context(|| {
            format!(
                "the study has no run {stem} (its runs: {})",
                runs.iter().map(RunKey::stem).collect::<Vec<_>>().join(", ")
            )
        })
}

/// Runs one step of the plan on its own; the inputs it needs must exist (the Slurm backend
/// starts it after the jobs that make them). Returns the study's outcome for [`StudyTask::Assemble`].
pub fn run_task(
    options: &StudyOptions,
    task: &StudyTask,
    observer: &dyn StudyObserver,
) -> crate::Result<Option<StudyOutcome>> {
    let start = Instant::now();
    // No removal of temporaries: the other steps of the submission are writing theirs.
    let prepared = prepare(options, false)?;
    let plan = &prepared.plan;
    match task {
        StudyTask::Table(preset) => {
            let slot = plan
                .tables
                .iter()
                .position(|p| p == preset)
                .with_context(|| {
                    format!(
                        "the study has no table {preset} (its tables: {})",
                        plan.tables.join(", ")
                    )
                })?;
            ensure_table(&prepared, slot, Missing::Make, observer)?;
        }
        StudyTask::Set(name) => {
            ensure_plan_set(&prepared, options, name, Missing::Make, observer)?;
        }
        StudyTask::Run { stem, shard } => {
            let key = find_run(plan, stem)?;
            let set_path =
                ensure_plan_set(&prepared, options, &key.set, Missing::Refuse, observer)?;
            let tables = Tables::open(&prepared, key.table_slots()?, Missing::Refuse, observer)?;
            match shard {
                None => {
                    ensure_run(&prepared, &key, &set_path, &tables, Missing::Make, observer)?;
                }
                Some(shard) => {
                    let path = prepared.layout.run_shard(&key, *shard);
                    let dir = path.parent().expect("a shard file has a directory");
                    std::fs::create_dir_all(dir)
                        .with_context(|| format!("creating {}", dir.display()))?;
                    observer.step(&format!(
                        "simulating {} {} {} shard {shard}",
                        key.set, key.equipage, key.logics
                    ));
                    let records = fly(
                        &key,
                        &set_path,
                        Some(*shard),
                        &tables,
                        &sim_config(plan),
                        plan.seed,
                        observer,
                    )?;
                    casx_sweep::store::write_records(&path, &records)?;
                }
            }
        }
        StudyTask::Merge { stem, shards } => {
            let key = find_run(plan, stem)?;
            merge_shards(&prepared, &key, *shards, observer)?;
        }
        StudyTask::Assemble { started_at } => {
            let ago = started_at
                .and_then(|t| t.elapsed().ok())
                .unwrap_or_default();
            let start = start.checked_sub(ago).unwrap_or(start);
            return execute(&prepared, options, Missing::Refuse, start, observer).map(Some);
        }
    }
    Ok(None)
}

/// Joins a run's shard files into its run file (the bytes of the run flown whole, `casx
/// merge`'s join), then removes them.
fn merge_shards(
    prepared: &Prepared,
    key: &RunKey,
    shards: u64,
    observer: &dyn StudyObserver,
) -> crate::Result<()> {
    crate::error::ensure!(shards >= 1, "--shards must be at least 1");
    let path = prepared.layout.run(key);
    let set_path = prepared.layout.set(&key.set);
    let files: Vec<PathBuf> = (0..shards)
        .map(|index| {
            prepared.layout.run_shard(
                key,
                Shard {
                    index,
                    count: shards,
                },
            )
        })
        .collect();
    observer.step(&format!("merging {} shards of {}", shards, key.stem()));
    // A merge cannot fly a shard again: a shard not written whole is refused by name.
    for file in &files {
        casx_sweep::sealed::require(file)?;
    }
    let (text, rows) = shards::join_shard_files(&files)?;
    let count = SetReader::open(&set_path)?.header().count;
    crate::error::ensure!(
        rows == count,
        "the {shards} shards of {} hold {rows} encounters but {} has {count}",
        key.stem(),
        set_path.display()
    );
    write_atomic(&path, text.as_bytes())?;
    casx_sweep::sealed::seal(&path)?;
    let dir = prepared.shards_dir(key);
    std::fs::remove_dir_all(&dir).with_context(|| format!("removing {}", dir.display()))?;
    Ok(())
}

impl Prepared {
    fn shards_dir(&self, key: &RunKey) -> PathBuf {
        self.layout.shards_root().join(key.stem())
    }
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
            tiny: false,
            n_llcem: None,
            n_opsuit: None,
            n_hovering: None,
            seed: 1,
            threads: None,
            model_dir: None,
            operating_point: super::OperatingPointChoice::Default,
            pilot_delay: casx_dynamics::DelayModel::CLASSIC,
            logics: crate::LogicFamily::Paper,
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
    fn a_task_is_parsed_with_its_shard_or_refused_naming_the_forms() {
        use super::StudyTask;
        use casx_sim::Shard;
        assert_eq!(
            StudyTask::parse("run:llcem-eu-svh", Some("1/3"), None, None).unwrap(),
            StudyTask::Run {
                stem: "llcem-eu-svh".into(),
                shard: Some(Shard { index: 1, count: 3 })
            }
        );
        assert_eq!(
            StudyTask::parse("merge:hovering-ee-s", None, Some(4), None).unwrap(),
            StudyTask::Merge {
                stem: "hovering-ee-s".into(),
                shards: 4
            }
        );
        assert_eq!(
            StudyTask::parse("table:speed", None, None, None).unwrap(),
            StudyTask::Table("speed".into())
        );
        for (text, shard, expected) in [
            ("simulate:x", None, "expected table:PRESET"),
            ("table:", None, "the preset is missing"),
            ("set:llcem", Some("0/2"), "--shard goes with --task run:RUN"),
            ("run:llcem-eu-s", Some("2/2"), "--shard"),
        ] {
            let err = format!(
                "{:#}",
                StudyTask::parse(text, shard, None, None).unwrap_err()
            );
            assert!(err.contains(expected), "{text}: {err}");
        }
        assert!(
            StudyTask::parse("merge:llcem-eu-s", None, None, None)
                .unwrap_err()
                .to_string()
                .contains("needs --shards N")
        );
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
