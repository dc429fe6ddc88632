//! casx-stress: adaptive stress testing (AST) of collision avoidance logics. A search over the
//! per-second disturbances of the closed loop ([`casx_sim::EncounterStepper`]) for the most likely
//! disturbance sequences that end in an NMAC, with three methods on the same budget of
//! simulations per encounter:
//!
//! - [`Method::Mcts`]: Monte Carlo tree search with double progressive widening over per-second
//!   disturbance seeds (RLESCAS / POMDPStressTesting's seed-action MCTS), after a cross-entropy
//!   stage on a share of its budget whose fitted distributions its seeds then draw from
//!   ([`MctsSettings::ce_stage_share`]);
//! - [`Method::CrossEntropy`]: the cross-entropy method over a per-second Gaussian of the 30
//!   standard-normal values (mean and spread fitted to the elite flights), the likelihood still
//!   measured under the nominal N(0, 1) model;
//! - [`Method::MonteCarlo`]: direct Monte Carlo, each simulation a fresh seed sequence (the
//!   baseline).
//!
//! MCTS and the cross-entropy method search the seconds from [`SearchSettings::window_lead_s`]
//! before the first alert of the encounter's nominal flight, the earlier seconds flown at the
//! models' mode (every value 0); the reward is [`Reward`]'s (AST's). The choices and their
//! measurements: `docs/decisions/stress.md`.
//!
//! The entry points: [`search_encounter`] (one encounter, one method) and [`search`] (encounters
//! in parallel with rayon, every method on each). Each [`MethodResult`] holds POMDPStressTesting's
//! metrics (failures, failure rate, index of the first failure, best log-likelihood), the
//! simulations spent, and every NMAC found as a [`Failure`] (its log-likelihood, miss distances,
//! the ownship's advisories, and for the most likely ones the explicit disturbance sequence that
//! replays it, [`Failure::carried`]). Every random stream derives from (master seed, encounter
//! index, method, iteration), never from the thread: a search finds the same failures at any
//! thread count. The library never prints; [`StressObserver`] receives each encounter as it
//! finishes.
#![forbid(unsafe_code)]

mod ce;
pub mod error;
mod flight;
mod mc;
mod mcts;
pub mod output;
pub mod resume;
pub mod run;

pub use error::StressError;
pub use flight::{Reward, Target};

use casx_encounters::{CarriedDisturbance, Encounter};
use casx_sim::{AdvisoryLogic, DisturbanceModel, Equipage, SimConfig, StepDisturbance};
use rayon::prelude::*;
use std::fmt;
use std::str::FromStr;

/// A search method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Monte Carlo tree search with progressive widening over per-second seeds.
    Mcts,
    /// The cross-entropy method over per-second Gaussians of the disturbance values.
    #[serde(rename = "ce")]
    CrossEntropy,
    /// Direct Monte Carlo (the baseline).
    #[serde(rename = "mc")]
    MonteCarlo,
}

impl Method {
    /// Every method, in the order of the reports.
    pub const ALL: [Method; 3] = [Method::Mcts, Method::CrossEntropy, Method::MonteCarlo];

    /// The method's name on the command line and in the outputs (`mcts`, `ce`, `mc`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Mcts => "mcts",
            Method::CrossEntropy => "ce",
            Method::MonteCarlo => "mc",
        }
    }

    /// The tag of the method's random streams.
    fn tag(self) -> u64 {
        match self {
            Method::Mcts => 1,
            Method::CrossEntropy => 2,
            Method::MonteCarlo => 3,
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Method {
    /// The methods of a comma list (`mcts,ce,mc`), in its order without repeats.
    ///
    /// # Errors
    /// [`StressError::InvalidSetting`] naming the first part that is not a method.
    pub fn parse_list(text: &str) -> Result<Vec<Method>, StressError> {
        let mut out = Vec::new();
        for part in text.split(',') {
            let m: Method = part.parse()?;
            if !out.contains(&m) {
                out.push(m);
            }
        }
        Ok(out)
    }
}

impl FromStr for Method {
    type Err = StressError;

    fn from_str(text: &str) -> Result<Self, StressError> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == text.trim())
            .ok_or_else(|| StressError::InvalidSetting {
                field: "method",
                value: text.to_string(),
                expected: "mcts, ce or mc",
            })
    }
}

/// The tree search's settings (see docs/decisions/stress.md for the choices).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MctsSettings {
    /// UCB exploration constant, in units of the spread of the returns seen so far.
    pub exploration: f64,
    /// Progressive widening: a node visited `n` times has at most `ceil(k n^alpha)` children.
    pub widening_k: f64,
    /// Progressive widening exponent.
    pub widening_alpha: f64,
    /// Seconds one tree action covers: an action is a seed (1: RLESCAS's seed per second).
    pub block_s: usize,
    /// Whether a block holds its seed's values for all its seconds (a sustained disturbance)
    /// or second `k` of it flies its own seed `splitmix64(seed ^ k)` (white, as Monte Carlo).
    pub hold: bool,
    /// The deepest level (in actions) the tree holds (deeper blocks are rollouts).
    pub max_depth: usize,
    /// Whether the seconds before the searched window are the tree's first action (its first
    /// child flies them at the mode, every value 0; the others white noise from their seed)
    /// rather than always at the mode.
    #[serde(default)]
    pub prefix_action: bool,
    /// The share of the budget spent first on the cross-entropy loop (the [`CeSettings`]) over
    /// the window's block distributions; the tree then draws its seeds' values from the fitted
    /// distribution (0: no stage, the seeds fly the nominal model). Every stage flight counts.
    #[serde(default = "default_ce_stage_share")]
    pub ce_stage_share: f64,
}

/// The default [`MctsSettings::ce_stage_share`] (for settings files without the key).
fn default_ce_stage_share() -> f64 {
    MctsSettings::default().ce_stage_share
}

impl Default for MctsSettings {
    fn default() -> Self {
        Self {
            exploration: 1.0,
            widening_k: 1.0,
            widening_alpha: 0.5,
            block_s: 2,
            hold: false,
            max_depth: usize::MAX,
            prefix_action: false,
            ce_stage_share: 0.5,
        }
    }
}

/// The cross-entropy method's settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CeSettings {
    /// Simulations per iteration (the budget is spent in `budget / population` iterations).
    pub population: u64,
    /// The fraction of each population refitted to (at least 2 flights).
    pub elite_fraction: f64,
    /// Weight of the new fit against the previous distribution (1: no smoothing).
    pub smoothing: f64,
    /// The smallest standard deviation a value's distribution may shrink to.
    pub min_sd: f64,
    /// Seconds that share one distribution per value (the mean shift is piecewise constant).
    pub block_s: usize,
    /// Whether a block's value is drawn once and held for its seconds (a sustained
    /// disturbance) or drawn every second.
    pub hold: bool,
}

impl Default for CeSettings {
    fn default() -> Self {
        Self {
            population: 100,
            elite_fraction: 0.1,
            smoothing: 0.7,
            min_sd: 0.05,
            block_s: 2,
            hold: false,
        }
    }
}

/// Everything a search needs besides the encounter, the logics and the simulator settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SearchSettings {
    /// Simulations per encounter and method.
    pub budget: u64,
    /// Master seed: the per-encounter draws of the simulator (as `casx simulate --seed`) and
    /// every stream of the searches.
    pub seed: u64,
    /// The command perturbations' spread.
    pub model: DisturbanceModel,
    /// The reward the searches maximise.
    pub reward: Reward,
    /// How many of each method's most likely failures per encounter keep their disturbance
    /// sequence (every failure keeps its likelihood, miss distances and advisories).
    pub keep_sequences: usize,
    /// Where the searched window begins, in seconds before the first alert of the encounter's
    /// nominal flight with the logics (`None`: the whole encounter). MCTS and the cross-entropy
    /// method fly the seconds before it at the models' mode (every value 0, the most likely
    /// disturbance); Monte Carlo always draws every second.
    pub window_lead_s: Option<f64>,
    /// MCTS settings.
    pub mcts: MctsSettings,
    /// Cross-entropy settings.
    pub ce: CeSettings,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            budget: 1000,
            seed: 0,
            model: DisturbanceModel::default(),
            reward: Reward::default(),
            keep_sequences: 10,
            window_lead_s: Some(20.0),
            mcts: MctsSettings::default(),
            ce: CeSettings::default(),
        }
    }
}

impl SearchSettings {
    /// Check the settings.
    ///
    /// # Errors
    /// [`StressError::InvalidSetting`] naming the first setting out of range.
    pub fn validate(&self) -> Result<(), StressError> {
        let bad = |field, value: String, expected| {
            Err(StressError::InvalidSetting {
                field,
                value,
                expected,
            })
        };
        if self.budget == 0 {
            return bad("budget", "0".into(), "at least 1 simulation per encounter");
        }
        self.model.validate()?;
        let r = &self.reward;
        let weight_ok = |w: f64| w.is_finite() && w >= 0.0;
        if !weight_ok(r.miss_penalty) || !weight_ok(r.nmac_bonus) {
            return bad("reward", format!("{r:?}"), "finite weights >= 0");
        }
        let m = &self.mcts;
        let mcts_ok = weight_ok(m.exploration)
            && weight_ok(m.widening_k)
            && m.widening_k > 0.0
            && (0.0..=1.0).contains(&m.widening_alpha)
            && m.max_depth > 0
            && m.block_s > 0
            && (0.0..1.0).contains(&m.ce_stage_share);
        if !mcts_ok {
            return bad(
                "mcts",
                format!("{m:?}"),
                "exploration >= 0, widening k > 0, alpha in [0, 1], depth >= 1, ce stage share in [0, 1)",
            );
        }
        if let Some(lead) = self.window_lead_s
            && !(lead.is_finite() && lead >= 0.0)
        {
            return bad("window_lead_s", lead.to_string(), "a finite lead >= 0 s");
        }
        let c = &self.ce;
        if c.population < 2
            || c.block_s == 0
            || !(c.elite_fraction > 0.0 && c.elite_fraction <= 1.0)
            || !(c.smoothing > 0.0 && c.smoothing <= 1.0)
            || !(c.min_sd.is_finite() && c.min_sd >= 0.0)
        {
            return bad(
                "ce",
                format!("{c:?}"),
                "population >= 2, elite fraction and smoothing in (0, 1], min sd >= 0",
            );
        }
        Ok(())
    }
}

/// One advisory the ownship's logic put in force.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdvisoryChange {
    /// The second it was first in force.
    pub t_s: f64,
    /// The dimension (`speed`, `horizontal`, `vertical`).
    pub dimension: String,
    /// The advisory's name.
    pub advisory: String,
}

/// One NMAC a search found.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Failure {
    /// The simulation that found it (1-based, within the method's budget).
    pub iteration: u64,
    /// The log-likelihood of its disturbances from the start to the NMAC's second.
    pub log_likelihood: f64,
    /// The end of the second in which the NMAC occurred (s).
    pub nmac_s: f64,
    /// Horizontal miss distance at TCA of the replayed flight (ft).
    pub hmd_ft: f64,
    /// Vertical miss distance at TCA (ft).
    pub vmd_ft: f64,
    /// The ownship's advisories, each when it came into force.
    pub advisories: Vec<AdvisoryChange>,
    /// The disturbance of each second to the NMAC (kept for the most likely failures; the
    /// seconds after it fly every value 0).
    pub disturbances: Option<Vec<StepDisturbance>>,
}

impl Failure {
    /// The sequence as a set file carries it (`None` when it was not kept).
    pub fn carried(&self, seed: u64, model: &DisturbanceModel) -> Option<CarriedDisturbance> {
        self.disturbances.as_ref().map(|d| CarriedDisturbance {
            seed,
            command_sds: model.to_sds(),
            seconds: d.iter().map(StepDisturbance::to_values).collect(),
        })
    }
}

/// One method's search of one encounter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MethodResult {
    /// The method.
    pub method: Method,
    /// Simulations spent.
    pub simulations: u64,
    /// NMACs found (each simulation that ended in one).
    pub failures: u64,
    /// `failures / simulations`.
    pub failure_rate: f64,
    /// The simulation of the first failure (1-based), if any.
    pub first_failure_index: Option<u64>,
    /// The highest log-likelihood of a failure, if any.
    pub best_log_likelihood: Option<f64>,
    /// The smallest miss distance of any simulation (NMAC-cylinder units, 0 for an NMAC): how
    /// close a search came when it found nothing.
    pub min_miss_distance: f64,
    /// Every failure, the most likely first.
    pub found: Vec<Failure>,
}

/// Every method's search of one encounter.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EncounterResult {
    /// Its index in the set.
    pub index: u64,
    /// Its id.
    pub id: u64,
    /// One result per method, in the order asked.
    pub methods: Vec<MethodResult>,
}

/// Receives each encounter's results as it finishes (every method has a default that does
/// nothing; called from the search's threads).
pub trait StressObserver: Sync {
    /// `result` is done; `done` of `total` encounters are.
    fn encounter_done(&self, result: &EncounterResult, done: u64, total: u64) {
        let _ = (result, done, total);
    }

    /// A run ([`run::run`]) reuses `reused` of its `total` encounters' finished results; the
    /// others are searched next.
    fn resumed(&self, reused: u64, total: u64) {
        let _ = (reused, total);
    }
}

/// An observer that ignores every report.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl StressObserver for NoObserver {}

/// Search one encounter with one method.
///
/// # Errors
/// [`StressError::InvalidSetting`] for bad settings, [`StressError::Unsearchable`] for an
/// encounter without per-second commands on both tracks, a simulator error.
pub fn search_encounter<L: AdvisoryLogic>(
    encounter: &Encounter,
    index: u64,
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    method: Method,
    settings: &SearchSettings,
) -> Result<MethodResult, StressError> {
    settings.validate()?;
    let target = Target::new(encounter, index, equipage, config, settings)?;
    let mut log = flight::FailureLog::default();
    let simulations = match method {
        Method::Mcts => mcts::run(&target, settings, &mut log)?,
        Method::CrossEntropy => ce::run(&target, settings, &mut log)?,
        Method::MonteCarlo => mc::run(&target, settings, &mut log)?,
    };
    log.finish(&target, method, simulations, settings.keep_sequences)
}

/// Search every encounter with every method, encounters in parallel (the caller's rayon pool);
/// results in input order, the same at any thread count. `encounters` pairs each encounter with
/// its index in its set.
///
/// # Errors
/// The first (lowest-position) encounter's error.
pub fn search<L: AdvisoryLogic>(
    encounters: &[(u64, Encounter)],
    equipage: Equipage<'_, L>,
    config: &SimConfig,
    methods: &[Method],
    settings: &SearchSettings,
    observer: &dyn StressObserver,
) -> Result<Vec<EncounterResult>, StressError> {
    settings.validate()?;
    if methods.is_empty() {
        return Err(StressError::InvalidSetting {
            field: "method",
            value: "none".into(),
            expected: "at least one of mcts, ce, mc",
        });
    }
    for (index, e) in encounters {
        flight::check_searchable(e, *index)?;
    }
    let done = std::sync::atomic::AtomicU64::new(0);
    let total = encounters.len() as u64;
    encounters
        .par_iter()
        .map(|(index, e)| {
            let methods = methods
                .iter()
                .map(|&m| search_encounter(e, *index, equipage, config, m, settings))
                .collect::<Result<Vec<_>, _>>()?;
            let result = EncounterResult {
                index: *index,
                id: e.id,
                methods,
            };
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            observer.encounter_done(&result, n, total);
            Ok(result)
        })
        .collect()
}

/// The seed of iteration `iteration` of `method` on encounter `index` under `master`: a chained
/// SplitMix64 of the four, so no two (encounter, method, iteration) share a stream.
pub fn stream_seed(master: u64, index: u64, method: Method, iteration: u64) -> u64 {
    use casx_sim::rng::splitmix64;
    splitmix64(
        splitmix64(splitmix64(splitmix64(master ^ 0x5354_5245_5353) ^ index) ^ method.tag())
            ^ iteration,
    )
}
