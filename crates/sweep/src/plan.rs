//! The resolved plan of a sweep (`sweep.json`): the points, their tables, the sets and the
//! equipage cases. Everything is checked here, before any work starts.

use casx_dynamics::DelayModel;
use std::path::PathBuf;

use rand::Rng;
use serde::{Deserialize, Serialize};

use casx_logics::LogicConfig;

use crate::error::{Result, SweepError};
use crate::settings::{
    SettingValue, Settings, Vary, VaryValues, apply_settings, current_value, describe,
    round_significant,
};

/// How the points are chosen from the `--vary` options.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sample {
    /// Every combination (the first `--vary` varies slowest).
    Grid,
    /// A Latin-hypercube sample of this many points across all keys.
    Lhs(usize),
}

impl Sample {
    /// Parses `grid` or `lhs:N`.
    pub fn parse(text: &str) -> Result<Self> {
        match text.trim() {
            "grid" => Ok(Sample::Grid),
            other => other
                .strip_prefix("lhs:")
                .and_then(|n| n.parse::<usize>().ok())
                .filter(|n| (1..=MAX_POINTS).contains(n))
                .map(Sample::Lhs)
                .ok_or_else(|| {
                    SweepError::Options(format!(
                        "sample `{other}`: expected grid or lhs:N with N from 1 to {MAX_POINTS}"
                    ))
                }),
        }
    }
}

impl std::fmt::Display for Sample {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Sample::Grid => write!(f, "grid"),
            Sample::Lhs(n) => write!(f, "lhs:{n}"),
        }
    }
}

/// Which equipage cases each point is flown in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EquipageChoice {
    /// Equipped against unequipped intruders.
    Eu,
    /// Equipped against equipped intruders (both aircraft run the logic).
    Ee,
    /// Both.
    Both,
}

impl EquipageChoice {
    /// Parses `eu`, `ee` or `both`.
    pub fn parse(text: &str) -> Result<Self> {
        match text.trim() {
            "eu" => Ok(EquipageChoice::Eu),
            "ee" => Ok(EquipageChoice::Ee),
            "both" => Ok(EquipageChoice::Both),
            other => Err(SweepError::Options(format!(
                "equipage `{other}`: expected eu, ee or both"
            ))),
        }
    }

    /// The cases, `eu` first.
    pub fn cases(self) -> Vec<String> {
        match self {
            EquipageChoice::Eu => vec!["eu".into()],
            EquipageChoice::Ee => vec!["ee".into()],
            EquipageChoice::Both => vec!["eu".into(), "ee".into()],
        }
    }
}

/// Encounters per set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetSizes {
    /// LLCEM encounters (the importance-sampled `llcem-close` set of the study): risk ratios.
    pub llcem: u64,
    /// OpSuit encounters: alert rates.
    pub opsuit: u64,
}

impl Default for SetSizes {
    /// The quick study's sizes.
    fn default() -> Self {
        Self {
            llcem: 2_000,
            opsuit: 2_000,
        }
    }
}

impl SetSizes {
    /// Parses `llcem:N,opsuit:N` (either may be left out to keep its default).
    pub fn parse(text: &str) -> Result<Self> {
        let mut sizes = Self::default();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let err = || {
                SweepError::Options(format!(
                    "set sizes `{text}`: `{part}` is not llcem:N or opsuit:N with N from 1 to {MAX_SET_ENCOUNTERS}"
                ))
            };
            let (name, n) = part.split_once(':').ok_or_else(err)?;
            let n = n
                .trim()
                .parse::<u64>()
                .ok()
                .filter(|n| (1..=MAX_SET_ENCOUNTERS).contains(n))
                .ok_or_else(err)?;
            match name.trim() {
                "llcem" => sizes.llcem = n,
                "opsuit" => sizes.opsuit = n,
                _ => return Err(err()),
            }
        }
        Ok(sizes)
    }
}

/// What the caller asks for.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// How the user named the logic (a preset name or a file path): names the tables and
    /// appears in the outputs.
    pub logic_label: String,
    /// The logic's configuration before any setting.
    pub base: LogicConfig,
    /// The `--vary` options, in order.
    pub vary: Vec<Vary>,
    /// Grid or Latin hypercube.
    pub sample: Sample,
    /// Encounters per set.
    pub sets: SetSizes,
    /// Equipage cases.
    pub equipage: EquipageChoice,
    /// Master seed of the sets, the flights, the bootstrap and the Latin hypercube.
    pub seed: u64,
    /// Output directory.
    pub out: PathBuf,
    /// Where the MIT LL model files are (else the standard search).
    pub model_dir: Option<PathBuf>,
    /// Bootstrap resamples of each risk ratio's confidence interval.
    pub bootstrap_resamples: usize,
    /// When the pilot starts following an advisory ([`DelayModel::CLASSIC`] in the study).
    pub pilot_delay: DelayModel,
    /// How the sweep was made, recorded in `sweep.html` and `operating_points.json` (`casx
    /// sweep` passes its command line; only the CLI knows command lines).
    pub made_by: String,
}

/// One point of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanPoint {
    /// `p00`, `p01`, ... in plan order.
    pub id: String,
    /// Its settings, in the order of the `--vary` options.
    pub settings: Settings,
    /// The table it flies ([`LogicConfig::config_hash`], hex): points that differ only in online
    /// settings share it.
    pub table_hash: String,
    /// [`LogicConfig::full_hash`] (hex): names its runs.
    pub full_hash: String,
}

/// One encounter set of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSet {
    /// `llcem` or `opsuit`.
    pub name: String,
    /// Generator model (`llcem-close`, `opsuit`).
    pub model: String,
    /// Encounters.
    pub encounters: u64,
}

/// The resolved plan, written to `sweep.json`; a directory holding another plan is refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// Format version.
    pub version: u32,
    /// How the logic was named.
    pub logic: String,
    /// Its kind (`speed`, `horizontal`, `vertical`).
    pub kind: String,
    /// [`LogicConfig::full_hash`] of the base configuration (hex).
    pub base_full_hash: String,
    /// The `--vary` options.
    pub vary: Vec<Vary>,
    /// Grid or Latin hypercube.
    pub sample: Sample,
    /// Master seed.
    pub seed: u64,
    /// The sets.
    pub sets: Vec<PlanSet>,
    /// Equipage cases (`eu`, `ee`).
    pub equipages: Vec<String>,
    /// Bootstrap resamples.
    pub bootstrap_resamples: usize,
    /// Belief samples per QMDP query.
    pub belief_samples: usize,
    /// The pilot's response delays (a plan written before this field had the classic pilot).
    #[serde(default = "classic_pilot", skip_serializing_if = "is_classic_pilot")]
    pub pilot_delay: DelayModel,
    /// The points.
    pub points: Vec<PlanPoint>,
}

pub(crate) fn classic_pilot() -> DelayModel {
    DelayModel::CLASSIC
}

pub(crate) fn is_classic_pilot(delay: &DelayModel) -> bool {
    *delay == DelayModel::CLASSIC
}

/// Format version of `sweep.json`.
pub const PLAN_VERSION: u32 = 1;

/// The most points a sweep may plan (a grid's product or `lhs:N`), checked before the plan is
/// allocated: each point flies every set in every equipage case, so 10,000 points of the quick
/// sets are already days of flights on one machine; a larger study is several sweeps.
pub const MAX_POINTS: usize = 10_000;

use casx_encounters::MAX_SET_ENCOUNTERS;

/// Tag of the Latin hypercube's random stream.
const LHS_STREAM: u64 = 0x4c48_5300;

/// The values of a range on a grid.
fn grid_values(lo: f64, hi: f64, n: usize, log: bool) -> Vec<f64> {
    (0..n)
        .map(|i| {
            if i == 0 {
                return lo;
            }
            if i + 1 == n {
                return hi;
            }
            let t = i as f64 / (n - 1) as f64;
            let v = if log {
                (lo.ln() + t * (hi.ln() - lo.ln())).exp()
            } else {
                lo + t * (hi - lo)
            };
            round_significant(v, 12)
        })
        .collect()
}

/// A number for `key`: an integer when the logic holds an integer there.
fn typed(base: &LogicConfig, key: &str, v: f64) -> SettingValue {
    match current_value(base, key) {
        Some(SettingValue::Integer(_)) => SettingValue::Integer(v.round() as i64),
        _ => SettingValue::Float(v),
    }
}

/// The points' settings.
fn sample_points(options: &SweepOptions) -> Result<Vec<Settings>> {
    let base = &options.base;
    match options.sample {
        Sample::Grid => {
            let mut axes: Vec<(String, Vec<SettingValue>)> = Vec::new();
            for vary in &options.vary {
                let values = match &vary.values {
                    VaryValues::List(values) => values.clone(),
                    VaryValues::Range { lo, hi, n, log } => {
                        let n = n.ok_or_else(|| SweepError::VarySpec {
                            spec: vary.spec.clone(),
                            reason: "a grid needs the number of values: LO..HI:N".into(),
                        })?;
                        grid_values(*lo, *hi, n, *log)
                            .into_iter()
                            .map(|v| typed(base, &vary.key, v))
                            .collect()
                    }
                };
                axes.push((vary.key.clone(), values));
            }
            // The grid's size before it is made: a product of counts can overflow.
            let size = axes
                .iter()
                .try_fold(1usize, |size, (_, values)| size.checked_mul(values.len()))
                .filter(|size| *size <= MAX_POINTS);
            if size.is_none() {
                let counts: Vec<String> = axes.iter().map(|(_, v)| v.len().to_string()).collect();
                return Err(SweepError::Options(format!(
                    "the grid has {} points, more than {MAX_POINTS}: vary fewer values (or sample them with --sample lhs:N)",
                    counts.join(" x ")
                )));
            }
            let mut points: Vec<Settings> = vec![Vec::new()];
            for (key, values) in &axes {
                points = points
                    .into_iter()
                    .flat_map(|prefix| {
                        values.iter().map(move |v| {
                            let mut p = prefix.clone();
                            p.push((key.clone(), v.clone()));
                            p
                        })
                    })
                    .collect();
            }
            Ok(points)
        }
        Sample::Lhs(n) => {
            let mut rng = casx_metrics::stream_rng(options.seed, 0, LHS_STREAM);
            let mut columns: Vec<Vec<SettingValue>> = Vec::new();
            for vary in &options.vary {
                // Stratum k of n holds u in [k/n, (k+1)/n); a random permutation of the strata
                // per key, one random u within each.
                let mut strata: Vec<usize> = (0..n).collect();
                for i in (1..n).rev() {
                    strata.swap(i, rng.random_range(0..=i));
                }
                let column = strata
                    .into_iter()
                    .map(|k| {
                        let u = (k as f64 + rng.random::<f64>()) / n as f64;
                        match &vary.values {
                            VaryValues::List(values) => {
                                Ok(values[((u * values.len() as f64) as usize).min(values.len() - 1)]
                                    .clone())
                            }
                            VaryValues::Range { n: Some(_), .. } => Err(SweepError::VarySpec {
                                spec: vary.spec.clone(),
                                reason: "in a Latin-hypercube sample the number of points comes from --sample lhs:N; write LO..HI".into(),
                            }),
                            VaryValues::Range { lo, hi, log, .. } => {
                                let v = if *log {
                                    (lo.ln() + u * (hi.ln() - lo.ln())).exp()
                                } else {
                                    lo + u * (hi - lo)
                                };
                                Ok(typed(base, &vary.key, round_significant(v, 6)))
                            }
                        }
                    })
                    .collect::<Result<Vec<_>>>()?;
                columns.push(column);
            }
            Ok((0..n)
                .map(|i| {
                    options
                        .vary
                        .iter()
                        .zip(&columns)
                        .map(|(vary, column)| (vary.key.clone(), column[i].clone()))
                        .collect()
                })
                .collect())
        }
    }
}

/// A point's settings as a hashable key equal exactly when the settings are `==` (a float by
/// its bits, with -0 as 0).
fn exact_key(settings: &Settings) -> Vec<(&str, u8, u64, &str)> {
    settings
        .iter()
        .map(|(key, value)| match value {
            SettingValue::Bool(b) => (key.as_str(), 0, u64::from(*b), ""),
            SettingValue::Integer(i) => (key.as_str(), 1, *i as u64, ""),
            SettingValue::Float(f) => (key.as_str(), 2, (f + 0.0).to_bits(), ""),
            SettingValue::Text(t) => (key.as_str(), 3, 0, t.as_str()),
        })
        .collect()
}

impl SweepPlan {
    /// Resolves and checks the options; returns the plan and each point's configuration. Every
    /// `--vary` value is applied on its own first (an error names the key and the value), then
    /// every point's combination.
    pub fn new(options: &SweepOptions) -> Result<(Self, Vec<LogicConfig>)> {
        if options.vary.is_empty() {
            return Err(SweepError::Options(
                "nothing to sweep: give at least one --vary KEY=V1,V2,...".into(),
            ));
        }
        for (i, vary) in options.vary.iter().enumerate() {
            if options.vary[..i].iter().any(|v| v.key == vary.key) {
                return Err(SweepError::VarySpec {
                    spec: vary.spec.clone(),
                    reason: format!("`{}` is varied twice", vary.key),
                });
            }
        }
        if options.bootstrap_resamples == 0 {
            return Err(SweepError::Options(
                "bootstrap resamples must be at least 1".into(),
            ));
        }
        // Each value alone, so that an error names one key.
        for vary in &options.vary {
            let values: Vec<SettingValue> = match &vary.values {
                VaryValues::List(values) => values.clone(),
                VaryValues::Range { lo, hi, .. } => vec![
                    typed(&options.base, &vary.key, *lo),
                    typed(&options.base, &vary.key, *hi),
                ],
            };
            for value in values {
                apply_settings(&options.base, &[(vary.key.clone(), value)])?;
            }
        }
        let settings = sample_points(options)?;
        // A Latin hypercube over lists, or integer rounding, can repeat a point: fly it once.
        // A hash set on exact keys keeps planning linear in the number of points.
        let mut seen = std::collections::HashSet::new();
        let unique: Vec<Settings> = settings
            .iter()
            .filter(|s| seen.insert(exact_key(s)))
            .cloned()
            .collect();
        let width = (unique.len().max(2) - 1).to_string().len().max(2);
        let mut points = Vec::new();
        let mut configs = Vec::new();
        for (i, s) in unique.into_iter().enumerate() {
            let config = apply_settings(&options.base, &s).map_err(|e| match e {
                SweepError::Setting { key, value, reason } => SweepError::Setting {
                    key,
                    value,
                    reason: format!("{reason} (in the point {})", describe(&s)),
                },
                other => other,
            })?;
            points.push(PlanPoint {
                id: format!("p{i:0width$}"),
                settings: s,
                table_hash: format!("{:016x}", config.config_hash()),
                full_hash: format!("{:016x}", config.full_hash()),
            });
            configs.push(config);
        }
        let plan = SweepPlan {
            version: PLAN_VERSION,
            logic: options.logic_label.clone(),
            kind: options.base.kind().as_str().to_string(),
            base_full_hash: format!("{:016x}", options.base.full_hash()),
            vary: options.vary.clone(),
            sample: options.sample,
            seed: options.seed,
            sets: vec![
                PlanSet {
                    name: "llcem".into(),
                    model: "llcem-close".into(),
                    encounters: options.sets.llcem,
                },
                PlanSet {
                    name: "opsuit".into(),
                    model: "opsuit".into(),
                    encounters: options.sets.opsuit,
                },
            ],
            equipages: options.equipage.cases(),
            bootstrap_resamples: options.bootstrap_resamples,
            belief_samples: casx_sim::SimConfig::default().belief_samples,
            pilot_delay: options.pilot_delay,
            points,
        };
        Ok((plan, configs))
    }

    /// The number of distinct tables the plan solves.
    pub fn distinct_tables(&self) -> usize {
        let mut hashes: Vec<&str> = self.points.iter().map(|p| p.table_hash.as_str()).collect();
        hashes.sort_unstable();
        hashes.dedup();
        hashes.len()
    }

    /// The plan in one line: the logic, its points and distinct tables, the equipage cases
    /// ([`crate::run_sweep`]'s first step).
    pub fn summary(&self) -> String {
        format!(
            "sweep of {}: {} points, {} distinct tables, equipage {}",
            self.logic,
            self.points.len(),
            self.distinct_tables(),
            self.equipages.join("+")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(vary: &[&str], sample: Sample) -> SweepOptions {
        SweepOptions {
            logic_label: "horizontal-tiny".into(),
            base: casx_logics::presets::preset_config("horizontal-tiny").unwrap(),
            vary: vary.iter().map(|s| Vary::parse(s).unwrap()).collect(),
            sample,
            sets: SetSizes::default(),
            equipage: EquipageChoice::Eu,
            seed: 1,
            out: "unused".into(),
            model_dir: None,
            bootstrap_resamples: 100,
            pilot_delay: DelayModel::CLASSIC,
            made_by: String::new(),
        }
    }

    #[test]
    fn a_grid_is_every_combination_and_shares_tables() {
        let (plan, configs) = SweepPlan::new(&options(
            &[
                "reward.alert_cost=1e-4..1e-2:3:log",
                "online.alert_threshold=0,0.02",
            ],
            Sample::Grid,
        ))
        .unwrap();
        assert_eq!(plan.points.len(), 6);
        assert_eq!(configs.len(), 6);
        assert_eq!(plan.distinct_tables(), 3);
        assert_eq!(plan.points[0].id, "p00");
        assert_eq!(
            plan.points[2].settings,
            vec![
                ("reward.alert_cost".into(), SettingValue::Float(1e-3)),
                ("online.alert_threshold".into(), SettingValue::Integer(0)),
            ]
        );
        assert_eq!(plan.points[2].table_hash, plan.points[3].table_hash);
        assert_ne!(plan.points[2].full_hash, plan.points[3].full_hash);
    }

    /// The pilot is part of the plan, and a plan written before the field existed reads back
    /// with the classic pilot (so its directory still resumes).
    #[test]
    fn the_pilot_delay_is_part_of_the_plan() {
        let mut automated = options(&["online.alert_threshold=0.01"], Sample::Grid);
        automated.pilot_delay = DelayModel::Fixed {
            first_s: 0.0,
            subsequent_s: 0.0,
        };
        let (plan, _) = SweepPlan::new(&automated).unwrap();
        let (classic, _) =
            SweepPlan::new(&options(&["online.alert_threshold=0.01"], Sample::Grid)).unwrap();
        assert_ne!(plan, classic);
        let mut json: serde_json::Value = serde_json::to_value(&classic).unwrap();
        json.as_object_mut().unwrap().remove("pilot_delay");
        let old: SweepPlan = serde_json::from_value(json).unwrap();
        assert_eq!(old, classic);
    }

    #[test]
    fn a_latin_hypercube_puts_one_point_in_each_stratum() {
        let (plan, _) = SweepPlan::new(&options(
            &[
                "reward.alert_cost=0..0.01",
                "reward.coc_cost=0.001..0.1:log",
            ],
            Sample::Lhs(5),
        ))
        .unwrap();
        assert_eq!(plan.points.len(), 5);
        let mut strata: Vec<usize> = plan
            .points
            .iter()
            .map(|p| (p.settings[0].1.as_f64().unwrap() / 0.002) as usize)
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, [0, 1, 2, 3, 4]);
        // Reproducible from the seed.
        let (again, _) = SweepPlan::new(&options(
            &[
                "reward.alert_cost=0..0.01",
                "reward.coc_cost=0.001..0.1:log",
            ],
            Sample::Lhs(5),
        ))
        .unwrap();
        assert_eq!(plan, again);
    }

    #[test]
    fn bad_options_are_refused_before_any_work() {
        for (vary, sample, expected) in [
            (vec!["reward.alert_cost=0..1"], Sample::Grid, "LO..HI:N"),
            (
                vec!["reward.alert_cost=0..1:3"],
                Sample::Lhs(3),
                "write LO..HI",
            ),
            (vec!["reward.nope=1"], Sample::Grid, "setting `reward.nope`"),
            (
                vec!["reward.alert_cost=-1,1"],
                Sample::Grid,
                "setting `reward.alert_cost` = -1",
            ),
            (
                vec!["solve.discount=0.5..1.5:3"],
                Sample::Grid,
                "setting `solve.discount` = 1.5",
            ),
            (
                vec!["reward.alert_cost=1", "reward.alert_cost=2"],
                Sample::Grid,
                "varied twice",
            ),
            (vec![], Sample::Grid, "nothing to sweep"),
        ] {
            let err = SweepPlan::new(&options(&vary, sample))
                .unwrap_err()
                .to_string();
            assert!(err.contains(expected), "{vary:?}: {err}");
        }
        assert!(Sample::parse("lhs:0").is_err());
        assert!(SetSizes::parse("llcem:0").is_err());
        assert_eq!(
            SetSizes::parse("opsuit:50").unwrap(),
            SetSizes {
                llcem: 2000,
                opsuit: 50
            }
        );
        assert!(EquipageChoice::parse("ue").is_err());
    }

    /// Issue 23: sizes are refused before the plan is allocated, naming the option and the bound.
    #[test]
    fn sizes_beyond_the_bounds_are_refused_before_any_allocation() {
        let err = Vary::parse("reward.alert_cost=1e-4..1e-3:1000000000").unwrap_err();
        assert!(err.to_string().contains("from 2 to 10000"), "{err}");
        let err = Vary::parse("reward.alert_cost=1e-4..1e-3:4:log:log").unwrap_err();
        assert!(err.to_string().contains(":log twice"), "{err}");
        let err = Sample::parse("lhs:1000000000").unwrap_err();
        assert!(err.to_string().contains("from 1 to 10000"), "{err}");
        let err = SetSizes::parse("llcem:18446744073709551615").unwrap_err();
        assert!(err.to_string().contains("from 1 to 1000000000"), "{err}");
        let err = SweepPlan::new(&options(
            &[
                "reward.alert_cost=1e-4..1e-2:100",
                "online.alert_threshold=0..0.1:101",
            ],
            Sample::Grid,
        ))
        .unwrap_err();
        assert!(err.to_string().contains("100 x 101 points"), "{err}");
    }

    /// Duplicates are removed on exact values (first kept, plan order unchanged).
    #[test]
    fn repeated_points_are_flown_once_in_plan_order() {
        let (plan, _) = SweepPlan::new(&options(
            &["online.alert_threshold=0.02,0,0.02,0.01,0"],
            Sample::Grid,
        ))
        .unwrap();
        let values: Vec<String> = plan
            .points
            .iter()
            .map(|p| p.settings[0].1.to_string())
            .collect();
        assert_eq!(values, ["0.02", "0", "0.01"]);
    }
}
