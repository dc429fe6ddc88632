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
mod highest_risk;
pub mod logic;
pub mod operating;
mod profile;
mod report;
mod results;
mod resume;
pub mod shards;
pub mod spec;

pub use error::{Result, StudyError};

use casx_dynamics::DelayModel;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use crate::error::{Context, bail};
use casx_encounters::{ModelLocator, SetReader};
use casx_sim::{AdvisoryLogic, Dimension, EncounterRecord, Equipage, LogicSet, Shard, SimConfig};
use serde::{Deserialize, Serialize};

pub use encounter::{
    EncounterDrawing, FlownEncounter, TraceWindow, draw_encounter, encounter_trace, trace_encounter,
};
pub use logic::{ConfiguredLogic, FlownLogic, StudyLogic};
pub use operating::OperatingPointChoice;
pub use results::ResultRow;
pub use spec::{LogicEntry, LogicSource, Role, SetEntry, StudySpec};

/// The logic combinations of the paper, in the order of its figures (the built-in `paper`
/// spec's `combinations`).
pub const LOGIC_SETS: [&str; 8] = ["none", "V", "H", "S", "V+H", "S+H", "S+V", "S+V+H"];

/// The equipage cases of the paper: equipped against unequipped, equipped against equipped.
pub const EQUIPAGES: [&str; 2] = ["eu", "ee"];

/// Which built-in spec family the study flies: the paper's, or the variants that hold their
/// advisories (`casx study --logics held`, an alias of `--spec held`).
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

    /// The family's built-in spec name (`paper`, `held`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Paper => "paper",
            Self::Held => "held",
        }
    }
}

/// Where the study's spec comes from, besides the built-in one the variant flags choose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpecChoice {
    /// A spec file (`casx study --spec FILE`).
    File(PathBuf),
    /// A spec given by a library caller (it may name logics from code).
    Given(Box<StudySpec>),
}

/// What the user asked for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyOptions {
    /// The output directory.
    pub out: PathBuf,
    /// The quick variant of the built-in spec (`paper-quick`).
    pub quick: bool,
    /// The tiny variant of the built-in spec (`paper-tiny`: a few hundred encounters, a check
    /// of the machinery, its numbers mean nothing).
    pub tiny: bool,
    /// Encounters of the spec's set `llcem` (`None`: the spec's count).
    pub n_llcem: Option<u64>,
    /// Encounters of the set `opsuit`.
    pub n_opsuit: Option<u64>,
    /// Encounters of the set `hovering`.
    pub n_hovering: Option<u64>,
    /// Master seed of sets, simulations and bootstrap (`None`: the spec's).
    pub seed: Option<u64>,
    /// Worker threads (`None`: all cores).
    pub threads: Option<usize>,
    /// Where the MIT LL model files are (else the standard search).
    pub model_dir: Option<PathBuf>,
    /// The logics' settings; [`OperatingPointChoice::Default`] leaves the spec's choice.
    pub operating_point: OperatingPointChoice,
    /// The pilot of every equipped aircraft ([`DelayModel::CLASSIC`] unless asked otherwise).
    pub pilot_delay: DelayModel,
    /// The built-in spec family (`paper`, `held`) when no spec is given.
    #[serde(default)]
    pub logics: LogicFamily,
    /// A spec file or a caller's spec instead of the built-in one.
    #[serde(default)]
    pub spec: Option<SpecChoice>,
}

impl StudyOptions {
    /// The paper's study (the built-in `paper` spec) into `out`, at every default: the spec's
    /// counts and seed, all cores, the standard model search, the presets' own settings, the
    /// classic pilot. Set the fields that differ (`StudyOptions { tiny: true, ..StudyOptions::new(out) }`).
    pub fn new(out: impl Into<PathBuf>) -> Self {
        Self {
            out: out.into(),
            quick: false,
            tiny: false,
            n_llcem: None,
            n_opsuit: None,
            n_hovering: None,
            seed: None,
            threads: None,
            model_dir: None,
            operating_point: OperatingPointChoice::Default,
            pilot_delay: DelayModel::CLASSIC,
            logics: LogicFamily::Paper,
            spec: None,
        }
    }

    /// Names the spec as a user does (`casx study --spec NAME`, the Python package's `spec=`): a
    /// built-in spec's name (`paper`, `held-quick`, ...; [`spec::BUILTIN`]) chooses the family and
    /// the variant, anything else must be a spec file.
    pub fn choose_spec(&mut self, name: &str) -> crate::Result<()> {
        if spec::BUILTIN.contains(&name) {
            let (family, variant) = name.split_once('-').unwrap_or((name, ""));
            self.logics = LogicFamily::parse(family)?;
            self.quick = variant == "quick";
            self.tiny = variant == "tiny";
            self.spec = None;
        } else {
            let path = PathBuf::from(name);
            if !path.is_file() {
                bail!(
                    "spec `{name}`: no such file, and not a built-in spec (expected one of {}, or a spec TOML file)",
                    spec::BUILTIN.join(", ")
                );
            }
            self.spec = Some(SpecChoice::File(path));
        }
        Ok(())
    }
}

/// The resolved plan: what the options mean (`study.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyPlan {
    /// Format version of the plan (a directory made by another version is refused).
    pub version: u32,
    /// A quick variant (the spec's name ends in `-quick`, as `paper-quick`'s, `--quick`): for
    /// the readers of `study.json`, such as the Python package's `load_study`.
    pub quick: bool,
    /// A tiny variant (the name ends in `-tiny`, `--tiny`).
    pub tiny: bool,
    /// The master seed (the spec's, with `--seed` applied: `spec.seed`).
    pub seed: u64,
    /// The spec, with the options' overrides applied.
    pub spec: StudySpec,
    /// Each logic's [`StudyLogic::fingerprint`], in the spec's order: a study made by a casx
    /// whose presets differ is not resumed with mixed results.
    pub logic_hashes: Vec<String>,
    /// Each logic's table step name ([`StudyLogic::table_name`]), in the spec's order.
    pub tables: Vec<String>,
    /// Belief samples per QMDP query.
    pub belief_samples: usize,
    /// The sweep points the logics fly at; empty: their own settings.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub operating_points: Vec<operating::ChosenPoint>,
    /// The pilot's response delays.
    pub pilot_delay: DelayModel,
}

const PLAN_VERSION: u32 = 2;

impl StudyPlan {
    /// The spec the options name, with their overrides (counts, seed, operating point).
    pub fn spec(options: &StudyOptions) -> crate::Result<StudySpec> {
        if options.quick && options.tiny {
            bail!("the quick and tiny variants exclude each other: choose one");
        }
        let mut spec = match &options.spec {
            None => {
                let variant = if options.tiny {
                    "-tiny"
                } else if options.quick {
                    "-quick"
                } else {
                    ""
                };
                StudySpec::builtin(&format!("{}{variant}", options.logics.name()))?
            }
            Some(choice) => {
                if options.quick || options.tiny || options.logics != LogicFamily::Paper {
                    bail!(
                        "the quick and tiny variants and the logic family choose a built-in spec; with a spec of your own, set its sizes and logics in it"
                    );
                }
                match choice {
                    SpecChoice::File(path) => StudySpec::from_file(path)?,
                    SpecChoice::Given(spec) => (**spec).clone(),
                }
            }
        };
        for (name, n) in [
            ("llcem", options.n_llcem),
            ("opsuit", options.n_opsuit),
            ("hovering", options.n_hovering),
        ] {
            let Some(n) = n else { continue };
            let max = casx_encounters::MAX_SET_ENCOUNTERS;
            if n == 0 || n > max {
                bail!("set {name}: the count must be 1 to {max}, got {n}");
            }
            let set = spec
                .sets
                .iter_mut()
                .find(|s| s.name == name)
                .with_context(|| {
                    format!("set {name}: a count is given, but the spec has no such set")
                })?;
            set.count = n;
        }
        if let Some(seed) = options.seed {
            spec.seed = seed;
        }
        if options.operating_point != OperatingPointChoice::Default {
            spec.operating_points = match &options.operating_point {
                OperatingPointChoice::Paper => spec::OperatingPointsEntry::Named("paper".into()),
                OperatingPointChoice::Files(files) => {
                    spec::OperatingPointsEntry::Files(files.clone())
                }
                OperatingPointChoice::Default => unreachable!("checked above"),
            };
        }
        check_spec(&spec)?;
        Ok(spec)
    }

    /// The plan for the options (the defaults live in the built-in specs, documented in
    /// docs/decisions/study.md), with `code` the logics from code the spec names.
    pub fn new(options: &StudyOptions) -> crate::Result<Self> {
        Self::with_logics(options, &[]).map(|(plan, _)| plan)
    }

    /// [`Self::new`], returning the study's logics too (operating points applied).
    pub fn with_logics(
        options: &StudyOptions,
        code: &[Arc<dyn StudyLogic>],
    ) -> crate::Result<(Self, Vec<Arc<dyn StudyLogic>>)> {
        let spec = Self::spec(options)?;
        let choice = match &spec.operating_points {
            spec::OperatingPointsEntry::Named(n) if n == "paper" => OperatingPointChoice::Paper,
            spec::OperatingPointsEntry::Named(_) => OperatingPointChoice::Default,
            spec::OperatingPointsEntry::Files(files) => OperatingPointChoice::Files(files.clone()),
        };
        let presets: Vec<String> = spec
            .logics
            .iter()
            .filter_map(|l| match &l.source {
                LogicSource::Preset(p) => Some(p.clone()),
                _ => None,
            })
            .collect();
        let presets: Vec<&str> = presets.iter().map(String::as_str).collect();
        let operating_points = operating::choose(&choice, &presets, options.pilot_delay)?;
        let mut logics: Vec<Arc<dyn StudyLogic>> = Vec::new();
        for entry in &spec.logics {
            let logic: Arc<dyn StudyLogic> = match &entry.source {
                LogicSource::Code(name) => {
                    let found = code
                        .iter()
                        .find(|l| l.tag() == entry.tag)
                        .with_context(|| {
                            format!(
                                "logic {}: the spec names the logic from code `{name}`, and none with tag {} was given",
                                entry.tag, entry.tag
                            )
                        })?;
                    Arc::clone(found)
                }
                source => {
                    let logic = ConfiguredLogic::new(&entry.tag, source.clone())?;
                    operating::configured(logic, &operating_points)?
                }
            };
            if logic.dimension() != entry.dimension {
                bail!(
                    "logic {}: the spec says {}, the logic is {}",
                    entry.tag,
                    entry.dimension.name(),
                    logic.dimension().name()
                );
            }
            logics.push(logic);
        }
        Ok((
            Self {
                version: PLAN_VERSION,
                quick: spec.name.ends_with("-quick"),
                tiny: spec.name.ends_with("-tiny"),
                seed: spec.seed,
                logic_hashes: logics.iter().map(|l| l.fingerprint()).collect(),
                tables: logics.iter().map(|l| l.table_name()).collect(),
                spec,
                belief_samples: SimConfig::default().belief_samples,
                operating_points,
                pilot_delay: options.pilot_delay,
            },
            logics,
        ))
    }

    /// The spec's set of a name.
    pub fn set(&self, name: &str) -> Option<&SetEntry> {
        self.spec.sets.iter().find(|s| s.name == name)
    }

    /// The index of a logic by tag.
    pub fn logic_index(&self, tag: &str) -> Option<usize> {
        self.spec.logics.iter().position(|l| l.tag == tag)
    }

    /// The equipage the unequipped baseline is flown in (once, reported under every equipage).
    pub fn baseline_equipage(&self) -> &str {
        &self.spec.equipages[0]
    }
}

/// The checks of a spec that a library caller's spec needs too (a spec file's are made with
/// line numbers when it is parsed).
fn check_spec(spec: &StudySpec) -> crate::Result<()> {
    for (i, l) in spec.logics.iter().enumerate() {
        if spec.logics[..i]
            .iter()
            .any(|o| o.tag.eq_ignore_ascii_case(&l.tag))
        {
            bail!("spec {}: duplicate logic tag `{}`", spec.name, l.tag);
        }
    }
    for c in &spec.combinations {
        if c == "none" {
            continue;
        }
        let mut dims = Vec::new();
        for tag in c.split('+') {
            let logic = spec.logic(tag).with_context(|| {
                format!(
                    "spec {}: combination `{c}`: no logic has tag `{tag}`",
                    spec.name
                )
            })?;
            if dims.contains(&logic.dimension) {
                bail!(
                    "spec {}: combination `{c}` has two {} logics",
                    spec.name,
                    logic.dimension.name()
                );
            }
            dims.push(logic.dimension);
        }
    }
    if spec.equipages.is_empty() || spec.sets.is_empty() {
        bail!(
            "spec {}: expected at least one equipage and one set",
            spec.name
        );
    }
    Ok(())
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
pub(crate) fn run_tag(logics: &str) -> String {
    if logics == "none" {
        return "none".into();
    }
    logics.split('+').map(|p| p.to_ascii_lowercase()).collect()
}

/// One simulation of the plan: a set flown with a logic combination in one equipage case.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunKey {
    /// The set's name (`llcem`, `opsuit`, `hovering`).
    pub set: String,
    /// `eu` or `ee`.
    pub equipage: String,
    /// One of the spec's combinations (`S+V+H`).
    pub logics: String,
}

impl RunKey {
    /// The run's file stem, `<set>-<equipage>-<tag>` (`llcem-eu-svh`); also its name in
    /// `casx study --task run:<stem>`.
    pub fn stem(&self) -> String {
        format!("{}-{}-{}", self.set, self.equipage, run_tag(&self.logics))
    }

    /// Which of the plan's logics (in the spec's order) the run flies with.
    pub fn table_slots(&self, plan: &StudyPlan) -> crate::Result<Vec<bool>> {
        let mut slots = vec![false; plan.spec.logics.len()];
        if self.logics != "none" {
            for tag in self.logics.split('+') {
                let i = plan
                    .logic_index(tag)
                    .with_context(|| format!("run {}: no logic has tag {tag}", self.stem()))?;
                slots[i] = true;
            }
        }
        Ok(slots)
    }
}

/// Every run of the plan, in the study's order.
pub fn plan_runs(plan: &StudyPlan) -> Vec<RunKey> {
    let mut runs = Vec::new();
    for set in &plan.spec.sets {
        for logics in &plan.spec.combinations {
            for equipage in &plan.spec.equipages {
                // The unequipped baseline is the same in every equipage case: fly it once.
                if logics == "none" && equipage != plan.baseline_equipage() {
                    continue;
                }
                runs.push(RunKey {
                    set: set.name.clone(),
                    equipage: equipage.clone(),
                    logics: logics.clone(),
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
                "{} is not a casx study plan of this version; use a new --out directory",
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
    /// The plan's logics in the spec's order, at the plan's operating points, resolved once.
    logics: Vec<Arc<dyn StudyLogic>>,
}

/// Resolves the plan, creates the directory and checks (or writes) its manifest; removes the
/// temporaries of an interrupted run when `remove_temporaries`.
pub fn prepare(options: &StudyOptions, remove_temporaries: bool) -> crate::Result<Prepared> {
    prepare_with(options, &[], remove_temporaries)
}

/// [`prepare`] with the logics from code the spec names.
pub fn prepare_with(
    options: &StudyOptions,
    code: &[Arc<dyn StudyLogic>],
    remove_temporaries: bool,
) -> crate::Result<Prepared> {
    let (plan, logics) = StudyPlan::with_logics(options, code)?;
    let layout = Layout::create(&options.out)?;
    check_manifest(&layout, &plan)?;
    if remove_temporaries {
        layout.remove_stale_temporaries()?;
    }
    Ok(Prepared {
        plan,
        layout,
        logics,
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

/// The path of a logic's table file, `tables/<preset>-<hash>.casxq`, and its configuration (a
/// logic from code has none: an error).
pub fn table_file(
    prepared: &Prepared,
    slot: usize,
) -> crate::Result<(PathBuf, casx_logics::LogicConfig)> {
    let logic = prepared
        .logics
        .get(slot)
        .with_context(|| format!("the study has no logic {slot}"))?;
    let config = logic
        .config()
        .with_context(|| format!("logic {} is a logic from code", logic.tag()))?
        .clone();
    Ok((logic.table_path(&prepared.layout.tables()), config))
}

/// Solves (or reuses) the table of a logic at the study's operating point; returns its path.
fn ensure_table(
    prepared: &Prepared,
    slot: usize,
    missing: Missing,
    observer: &dyn StudyObserver,
) -> crate::Result<PathBuf> {
    let logic = &prepared.logics[slot];
    let tables = prepared.layout.tables();
    require(&logic.table_path(&tables), missing, "table")?;
    logic.ensure_table(&tables, observer)
}

/// The plan's set `name`, made (or reused, or refused when missing) in the layout.
fn ensure_plan_set(
    prepared: &Prepared,
    options: &StudyOptions,
    name: &str,
    missing: Missing,
    observer: &dyn StudyObserver,
) -> crate::Result<PathBuf> {
    let set = prepared
        .plan
        .set(name)
        .with_context(|| format!("the study has no set {name}"))?;
    let path = prepared.layout.set(name);
    require(&path, missing, "set")?;
    let locator = ModelLocator::standard(options.model_dir.as_deref());
    let params: Vec<(String, String)> = set
        .params
        .iter()
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    Ok(casx_sweep::store::ensure_set_with(
        &path,
        name,
        &set.model,
        &params,
        set.count,
        prepared.plan.spec.seed,
        &locator,
        observer,
    )?)
}

/// The opened logics, in the spec's order; a run on its own opens only the ones it flies with.
struct Tables {
    slots: Vec<Option<FlownLogic>>,
    tags: Vec<String>,
}

impl Tables {
    /// Opens the logics of the `wanted` slots (solving the missing tables, or refusing them).
    fn open(
        prepared: &Prepared,
        wanted: &[bool],
        missing: Missing,
        observer: &dyn StudyObserver,
    ) -> crate::Result<Self> {
        let mut slots = Vec::new();
        for (slot, logic) in prepared.logics.iter().enumerate() {
            if !wanted[slot] {
                slots.push(None);
                continue;
            }
            let path = ensure_table(prepared, slot, missing, observer)?;
            let flown = logic.online(&path)?;
            let got = AdvisoryLogic::dimension(&flown);
            if got != logic.dimension() {
                bail!(
                    "logic {} is {} but flies a {} logic",
                    logic.tag(),
                    logic.dimension().name(),
                    got.name()
                );
            }
            slots.push(Some(flown));
        }
        Ok(Self {
            slots,
            tags: prepared
                .plan
                .spec
                .logics
                .iter()
                .map(|l| l.tag.clone())
                .collect(),
        })
    }

    fn get(&self, tag: &str) -> crate::Result<&FlownLogic> {
        let i = self
            .tags
            .iter()
            .position(|t| t == tag)
            .with_context(|| format!("no logic has tag {tag}"))?;
        self.slots[i]
            .as_ref()
            .with_context(|| format!("the table of logic {tag} is not open"))
    }

    fn logic_set(&self, logics: &str) -> crate::Result<LogicSet<&FlownLogic>> {
        if logics == "none" {
            return Ok(LogicSet::default());
        }
        let chosen = logics
            .split('+')
            .map(|tag| self.get(tag))
            .collect::<crate::Result<Vec<_>>>()?;
        Ok(LogicSet::new(chosen)?)
    }

    /// The alerting profile's logics with their dimensions.
    fn profile(&self, plan: &StudyPlan) -> crate::Result<Vec<(Dimension, &FlownLogic)>> {
        plan.spec
            .profile
            .iter()
            .map(|tag| {
                let logic = self.get(tag)?;
                Ok((AdvisoryLogic::dimension(logic), logic))
            })
            .collect()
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
    let own = tables.logic_set(&key.logics)?;
    let intruder = if key.equipage == "ee" {
        tables.logic_set(&key.logics)?
    } else {
        LogicSet::default()
    };
    let equipage = Equipage {
        own: &own,
        intruder: &intruder,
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
        plan.spec.seed,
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

impl std::fmt::Display for StudyOutcome {
    /// The summary a caller prints: the report, then each risk-ratio row (the sets with a
    /// nominal risk, as the paper's LLCEM and Hovering) of an equipped logic set.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "study done in {:.0} s: {}",
            self.wall_s,
            self.report.display()
        )?;
        for row in self.rows.iter().filter(|r| r.logics != "none") {
            if let Some(rr) = row.risk_ratio {
                write!(
                    f,
                    "\n  {:<9} {} {:<6} risk ratio {rr:.4}  alert rate {:.3}",
                    row.set, row.equipage, row.logics, row.alert_rate
                )?;
            }
        }
        Ok(())
    }
}

/// Runs the whole study.
pub fn run(options: &StudyOptions, observer: &dyn StudyObserver) -> crate::Result<StudyOutcome> {
    run_with(options, &[], observer)
}

/// Runs the whole study with logics from code: the spec ([`SpecChoice::Given`]) names each
/// under its tag with [`LogicSource::Code`], and `code` holds them.
pub fn run_with(
    options: &StudyOptions,
    code: &[Arc<dyn StudyLogic>],
    observer: &dyn StudyObserver,
) -> crate::Result<StudyOutcome> {
    let start = Instant::now();
    let prepared = prepare_with(options, code, true)?;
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
    let tables = Tables::open(
        prepared,
        &vec![true; prepared.logics.len()],
        missing,
        observer,
    )?;
    let mut set_paths = Vec::new();
    for set in &plan.spec.sets {
        set_paths.push(ensure_plan_set(
            prepared, options, &set.name, missing, observer,
        )?);
    }
    let mut runs = Vec::new();
    for key in plan_runs(plan) {
        let set_path = &set_paths[plan
            .spec
            .sets
            .iter()
            .position(|s| s.name == key.set)
            .expect("a run's set is in the plan")];
        let records = ensure_run(prepared, &key, set_path, &tables, missing, observer)?;
        runs.push(((key.set, key.equipage, key.logics), records));
    }
    let runs = RunRecords { runs };

    observer.step("computing metrics");
    let rows = results::result_rows(plan, &runs)?;
    let warnings = results::alerts_at_start_warnings(&rows);
    for w in &warnings {
        observer.warning(w);
    }
    results::write_results(layout, &rows)?;
    let histograms = results::heading_histograms(plan, &runs)?;
    results::write_histograms(layout, &histograms)?;
    let pilot = results::pilot_response(plan, &rows)?;
    if let Some(pilot) = &pilot {
        results::write_pilot_response(layout, pilot)?;
    }

    let profile = if plan.spec.profile.is_empty() {
        None
    } else {
        observer.step("alerting profile");
        let profile = profile::alerting_profile(
            &tables.profile(plan)?,
            plan.spec.profile_cell_nm,
            plan.spec.seed,
        )?;
        profile::write_profile(layout, &profile)?;
        Some(profile)
    };

    observer.step("drawing the highest-risk encounters");
    let highest = highest_risk::highest_risk_encounters(layout, plan, &runs, &tables, |name| {
        let i = plan.spec.sets.iter().position(|s| s.name == name)?;
        Some(set_paths[i].clone())
    })?;

    observer.step("writing the report");
    let wall_s = start.elapsed().as_secs_f64();
    let report = report::write_report(
        layout,
        plan,
        &rows,
        &histograms,
        profile.as_ref(),
        pilot.as_ref(),
        &highest,
        &warnings,
        wall_s,
    )?;
    results::write_summary(layout, plan, &rows, pilot.as_ref(), wall_s)?;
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

/// The options of a step run on its own: the plan is the directory's (`study.json` records the
/// spec), so a job needs no spec file and no size flags; without a `study.json` the options'
/// own plan is made.
fn directory_options(options: &StudyOptions) -> crate::Result<StudyOptions> {
    let path = options.out.join("study.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(options.clone());
    };
    let plan: StudyPlan = serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a casx study plan of this version; use a new --out directory",
            path.display()
        )
    })?;
    // Only where and how it runs comes from the options; what it is, from the plan.
    Ok(StudyOptions {
        threads: options.threads,
        model_dir: options.model_dir.clone(),
        pilot_delay: plan.pilot_delay,
        spec: Some(SpecChoice::Given(Box::new(plan.spec))),
        ..StudyOptions::new(options.out.clone())
    })
}

/// Runs one step of the plan on its own; the inputs it needs must exist (the Slurm backend
/// starts it after the jobs that make them). The plan is read from the directory's
/// `study.json` when it has one. Returns the study's outcome for [`StudyTask::Assemble`].
pub fn run_task(
    options: &StudyOptions,
    task: &StudyTask,
    observer: &dyn StudyObserver,
) -> crate::Result<Option<StudyOutcome>> {
    let start = Instant::now();
    let options = &directory_options(options)?;
    // No removal of temporaries: the other steps of the submission are writing theirs.
    let prepared = prepare(options, false)?;
    let plan = &prepared.plan;
    match task {
        StudyTask::Table(preset) => {
            let slots: Vec<usize> = (0..plan.tables.len())
                .filter(|&i| plan.tables[i] == *preset)
                .collect();
            if slots.is_empty() {
                bail!(
                    "the study has no table {preset} (its tables: {})",
                    plan.tables.join(", ")
                );
            }
            for slot in slots {
                ensure_table(&prepared, slot, Missing::Make, observer)?;
            }
        }
        StudyTask::Set(name) => {
            ensure_plan_set(&prepared, options, name, Missing::Make, observer)?;
        }
        StudyTask::Run { stem, shard } => {
            let key = find_run(plan, stem)?;
            let set_path =
                ensure_plan_set(&prepared, options, &key.set, Missing::Refuse, observer)?;
            let tables = Tables::open(
                &prepared,
                &key.table_slots(plan)?,
                Missing::Refuse,
                observer,
            )?;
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
                        plan.spec.seed,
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
    crate::error::ensure!(shards >= 1, "a merge needs at least 1 shard");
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
    use super::{Layout, StudyObserver, StudyOptions, StudyPlan};
    use casx_encounters::{EncounterGenerator, HoveringGenerator, SetHeader, SetWriter};
    use std::path::PathBuf;

    fn ensure_set(
        layout: &Layout,
        name: &str,
        model: &str,
        n: u64,
        seed: u64,
        locator: &casx_encounters::ModelLocator,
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
            quick: true,
            seed: Some(1),
            ..StudyOptions::new("unused")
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
