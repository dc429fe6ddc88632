//! The logics a study flies: [`StudyLogic`], which the built-in logics implement through their
//! presets and TOML configurations ([`ConfiguredLogic`]) and any crate can implement (the
//! sXu-like vertical logic of `examples/custom_study.rs`).

use std::path::{Path, PathBuf};

use casx_logics::LogicConfig;
use casx_sim::logic::ActionMask;
use casx_sim::{AdvisoryInfo, AdvisoryLogic, Dimension, RelativeState, SimError, TableLogic};

use crate::StudyObserver;
use crate::error::{Context, bail};
use crate::spec::LogicSource;

/// A logic of a study: its tag and dimension, how its table is made (solved into the study's
/// `tables/`, or an existing file opened), the online logic the simulator flies from that table,
/// and its settings by key (for sweeps and operating points).
pub trait StudyLogic: Send + Sync {
    /// Its tag (`S`): combinations, results rows and run file names use it.
    fn tag(&self) -> &str;

    /// Its advisory dimension (a combination flies at most one logic per dimension).
    fn dimension(&self) -> Dimension;

    /// Where it comes from (recorded in `study.json`).
    fn source(&self) -> LogicSource;

    /// A hex digest of everything that decides its flights (table and online settings):
    /// `study.json` records it, so that a directory is not resumed with another logic's runs.
    fn fingerprint(&self) -> String;

    /// The name of its table step (`casx study --task table:NAME`) and of its table file's stem.
    fn table_name(&self) -> String;

    /// Where its table is in the study's `tables` directory.
    fn table_path(&self, tables: &Path) -> PathBuf;

    /// Makes its table at [`Self::table_path`] unless a valid one is there; returns the path.
    ///
    /// # Errors
    /// When the solve (or the check of an existing file) fails.
    fn ensure_table(&self, tables: &Path, observer: &dyn StudyObserver) -> crate::Result<PathBuf>;

    /// The online logic the simulator flies, from its table file.
    ///
    /// # Errors
    /// When the file cannot be opened or is not this logic's.
    fn online(&self, table: &Path) -> crate::Result<FlownLogic>;

    /// The logic with settings set by their dotted keys (`online.clear_hold_s`, the keys of
    /// `casx sweep --vary`). The default refuses: a logic from code has no keys.
    ///
    /// # Errors
    /// An unknown key or a value out of range.
    fn with_settings(&self, settings: &casx_sweep::Settings) -> crate::Result<Box<dyn StudyLogic>> {
        let _ = settings;
        bail!(
            "logic {} has no settings by key (only preset and TOML logics have them)",
            self.tag()
        )
    }

    /// Its logic configuration, when it has one (the built-ins): memory estimates of a Slurm
    /// table job and the operating points' logic kind use it.
    fn config(&self) -> Option<&LogicConfig> {
        None
    }
}

/// What the simulator flies: a built-in table, or a logic from code.
// A study holds a handful of these, queried in the hot loop: the table stays inline.
#[allow(clippy::large_enum_variant)]
pub enum FlownLogic {
    /// An online table of the logics crate.
    Table(TableLogic),
    /// Any other logic (boxed: one virtual call per query, next to a table interpolation).
    Code(Box<dyn AdvisoryLogic + Send>),
}

impl FlownLogic {
    fn inner(&self) -> &dyn AdvisoryLogic {
        match self {
            FlownLogic::Table(t) => t,
            FlownLogic::Code(c) => c.as_ref(),
        }
    }
}

impl AdvisoryLogic for FlownLogic {
    fn dimension(&self) -> Dimension {
        self.inner().dimension()
    }
    fn advisories(&self) -> &[AdvisoryInfo] {
        self.inner().advisories()
    }
    fn advise(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        mask: ActionMask,
    ) -> Result<usize, SimError> {
        match self {
            FlownLogic::Table(t) => t.advise(belief, previous, mask),
            FlownLogic::Code(c) => c.advise(belief, previous, mask),
        }
    }
    fn advise_alerting(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        alerting_s: f64,
        mask: ActionMask,
    ) -> Result<usize, SimError> {
        match self {
            FlownLogic::Table(t) => t.advise_alerting(belief, previous, alerting_s, mask),
            FlownLogic::Code(c) => c.advise_alerting(belief, previous, alerting_s, mask),
        }
    }
    fn hold_s(&self) -> f64 {
        self.inner().hold_s()
    }
    fn clear_hold_s(&self) -> f64 {
        self.inner().clear_hold_s()
    }
    fn may_threaten(&self, bounds: &casx_logics::BeliefBounds) -> bool {
        match self {
            FlownLogic::Table(t) => t.may_threaten(bounds),
            FlownLogic::Code(c) => c.may_threaten(bounds),
        }
    }
}

/// A logic from a logic configuration (a built-in preset or a TOML file): its table is solved
/// with the logics crate into `tables/<label>-<config hash>.casxq`.
#[derive(Debug, Clone)]
pub struct ConfiguredLogic {
    /// Its tag.
    pub tag: String,
    /// The preset's name or the file's path.
    pub source: LogicSource,
    /// The table file's stem (the preset's name, the file's stem).
    pub label: String,
    /// Its configuration (operating point applied).
    pub config: LogicConfig,
}

impl ConfiguredLogic {
    /// A preset (`speed-quick`) or TOML file logic under a tag.
    ///
    /// # Errors
    /// An unknown preset or a file that does not parse.
    pub fn new(tag: &str, source: LogicSource) -> crate::Result<Self> {
        let (label, config) = match &source {
            LogicSource::Preset(name) => (name.clone(), casx_logics::presets::preset_config(name)?),
            LogicSource::File(path) => (
                path.file_stem()
                    .map_or("logic".into(), |s| s.to_string_lossy().into_owned()),
                LogicConfig::from_file(path)?,
            ),
            LogicSource::Code(name) => {
                bail!("logic {tag}: `{name}` is a logic from code, not a configuration")
            }
        };
        Ok(Self {
            tag: tag.to_string(),
            source,
            label,
            config,
        })
    }
}

impl StudyLogic for ConfiguredLogic {
    fn tag(&self) -> &str {
        &self.tag
    }
    fn dimension(&self) -> Dimension {
        match self.config.kind() {
            casx_logics::LogicKind::Speed => Dimension::Speed,
            casx_logics::LogicKind::Horizontal => Dimension::Horizontal,
            casx_logics::LogicKind::Vertical => Dimension::Vertical,
        }
    }
    fn source(&self) -> LogicSource {
        self.source.clone()
    }
    fn fingerprint(&self) -> String {
        format!("{:016x}", self.config.full_hash())
    }
    fn table_name(&self) -> String {
        self.label.clone()
    }
    fn table_path(&self, tables: &Path) -> PathBuf {
        casx_sweep::store::table_path(tables, &self.label, &self.config)
    }
    fn ensure_table(&self, tables: &Path, observer: &dyn StudyObserver) -> crate::Result<PathBuf> {
        casx_sweep::store::ensure_table(tables, &self.label, &self.config, observer)
            .with_context(|| format!("solving preset {}", self.label))
    }
    fn online(&self, table: &Path) -> crate::Result<FlownLogic> {
        // The table is named by its solve-only hash; the configuration's online settings apply
        // on top.
        let logic = casx_logics::OnlineLogic::open(table)
            .and_then(|l| l.with_online(self.config.online().clone()))
            .with_context(|| format!("opening {}", table.display()))?;
        let table_logic = TableLogic::new(logic);
        let got = AdvisoryLogic::dimension(&table_logic);
        if got != self.dimension() {
            bail!(
                "the {} logic {} solved into a {} table",
                self.dimension().name(),
                self.label,
                got.name()
            );
        }
        Ok(FlownLogic::Table(table_logic))
    }
    fn with_settings(&self, settings: &casx_sweep::Settings) -> crate::Result<Box<dyn StudyLogic>> {
        Ok(Box::new(Self {
            config: casx_sweep::apply_settings(&self.config, settings)?,
            ..self.clone()
        }))
    }
    fn config(&self) -> Option<&LogicConfig> {
        Some(&self.config)
    }
}
