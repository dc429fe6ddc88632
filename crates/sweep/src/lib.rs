//! casx-sweep: a logic's safety-versus-alerting trade-off, solved and flown over a grid or a
//! Latin hypercube of its settings.
//!
//! [`run_sweep`] takes a logic configuration and `--vary` options ([`Vary`]), resolves them into
//! a [`SweepPlan`] (every point's configuration validated before any work), solves one table per
//! distinct solve configuration (named by [`casx_logics::LogicConfig::config_hash`]; points that
//! differ only in `[online]` settings share it), generates the study's LLCEM (`llcem-close`) and
//! OpSuit sets once, flies every point on the same encounters with the same seed (paired
//! comparisons), and writes into the output directory:
//!
//! - `sweep.json`: the resolved plan (a directory holding another plan is refused);
//! - `tables/`, `sets/`, `runs/<full hash>-<set>-<equipage>.csv`: the reusable intermediate files;
//! - `sweep.csv`: one row per point and equipage case;
//! - `frontier.svg`: risk ratio (log scale) against alert rate, the non-dominated points joined,
//!   the paper's point for the logic drawn and labelled;
//! - `sweep.html`: the figure, the table and how far the frontier is from the paper's point;
//! - `operating_points.json`: the equipped-unequipped points, for `casx study --operating-point`.
//!
//! Every file is written to a temporary name and renamed when complete; a killed sweep rerun with
//! the same options reuses every finished file and writes the same bytes. No output depends on
//! the wall clock or the thread count.
#![forbid(unsafe_code)]

pub mod behaviour;
mod error;
pub mod operating_points;
mod output;
mod plan;
pub mod sealed;
pub mod settings;
pub mod simulation;
pub mod store;

use std::path::{Path, PathBuf};

use casx_encounters::ModelLocator;
use casx_metrics::{
    BootstrapConfig, DeviationScope, EncounterOutcome, alert_rate, alert_timing, alerts_at_start,
    bootstrap_risk_ratio, induced_risk, path_deviation, weighted_p_nmac, weighted_p_nmac_nominal,
};
use casx_sim::{EncounterRecord, Equipage, LogicSet, SimConfig, TableLogic};
use serde::Serialize;

pub use behaviour::{RunBehaviour, dimension_activity, run_behaviour};
pub use error::{Result, SweepError};
pub use operating_points::{OperatingPoint, OperatingPoints};
pub use output::paper_point;
pub use plan::{
    EquipageChoice, MAX_POINTS, PLAN_VERSION, PlanPoint, PlanSet, Sample, SetSizes, SweepOptions,
    SweepPlan,
};
pub use settings::{SettingValue, Settings, Vary, VaryValues, apply_settings};
pub use store::{Quiet, StepObserver};

/// The metrics of one flight (one set, one equipage case): the one definition of the numbers of
/// `casx sweep`'s `sweep.csv` and `casx study`'s `results.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMetrics {
    /// Encounters flown.
    pub encounters: u64,
    /// Weighted P(NMAC | CAS).
    pub p_nmac: f64,
    /// Weighted P(NMAC | no CAS) of the same encounters.
    pub p_nmac_nominal: f64,
    /// Risk ratio (paper eq. 2); `None` when the set has no nominal risk.
    pub risk_ratio: Option<f64>,
    /// Bootstrap 95% CI, low end.
    pub ci_low: Option<f64>,
    /// Bootstrap 95% CI, high end.
    pub ci_high: Option<f64>,
    /// Induced risk (DEGAS definition).
    pub induced_risk: Option<f64>,
    /// Weighted fraction of encounters with an alert.
    pub alert_rate: f64,
    /// Number of encounters whose flight had an NMAC.
    pub nmac_count: u64,
    /// Weighted median time from first alert to CPA (s).
    pub alert_lead_median_s: Option<f64>,
    /// Weighted mean largest cross-track deviation over alerted encounters (ft).
    pub cross_track_dev_mean_ft: Option<f64>,
    /// Weighted mean largest vertical deviation over alerted encounters (ft).
    pub vertical_dev_mean_ft: Option<f64>,
    /// Weighted mean largest along-track deviation over alerted encounters (ft).
    pub along_track_dev_mean_ft: Option<f64>,
    /// Weighted mean number of advisory changes per alerted encounter.
    pub changes_per_alert: Option<f64>,
    /// Weighted mean number of reversals per alerted encounter.
    pub reversals_per_alert: Option<f64>,
    /// Weighted fraction of the alerted encounters whose first alert is in the first 5 s of
    /// surveillance (the encounter began inside the alerting region); `None` without alerts.
    /// Weighted like the alert rate: on an importance-sampled set it is the model's share.
    pub alerts_at_start: Option<f64>,
    /// The same, unweighted (the share of the encounters flown).
    pub alerts_at_start_unweighted: Option<f64>,
}

impl RunMetrics {
    /// Whether more than 1% of the alerted encounters alert at the start (weighted or
    /// unweighted).
    pub fn alerts_at_start_exceeded(&self) -> bool {
        [self.alerts_at_start, self.alerts_at_start_unweighted]
            .iter()
            .flatten()
            .any(|&f| f > casx_metrics::ALERTS_AT_START_LIMIT)
    }
}

/// One point's results in one equipage case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointResult {
    /// The point of the plan.
    pub point: PlanPoint,
    /// `eu` or `ee`.
    pub equipage: String,
    /// On the LLCEM set: the risk ratio.
    pub llcem: RunMetrics,
    /// On the OpSuit set: the alert rate and the path deviations.
    pub opsuit: RunMetrics,
    /// Whether no other point of the same equipage case has both a lower (or equal) alert rate
    /// and a lower (or equal) risk ratio, one of them strictly.
    pub non_dominated: bool,
}

/// One line of the sweep's results as `casx sweep` prints them: the point, its equipage, its
/// settings, the risk ratio and the alert rate, `*` on the frontier.
impl std::fmt::Display for PointResult {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {} {:<40} risk ratio {}  alert rate {:.4}{}",
            self.point.id,
            self.equipage,
            settings::describe(&self.point.settings),
            self.llcem
                .risk_ratio
                .map_or("-".to_string(), |v| format!("{v:.4}")),
            self.opsuit.alert_rate,
            if self.non_dominated { "  *" } else { "" }
        )
    }
}

/// What a sweep produced.
#[derive(Debug, Clone)]
pub struct SweepOutcome {
    /// The plan.
    pub plan: SweepPlan,
    /// One result per point and equipage case, in plan order (`eu` first).
    pub results: Vec<PointResult>,
    /// Tables solved by this call (the others were reused).
    pub tables_solved: usize,
    /// Flights made by this call (the others were reused).
    pub flights_made: usize,
    /// The files written.
    pub files: SweepFiles,
}

/// The output files of a sweep.
#[derive(Debug, Clone)]
pub struct SweepFiles {
    /// `sweep.csv`.
    pub csv: PathBuf,
    /// `frontier.svg`.
    pub frontier: PathBuf,
    /// `sweep.html`.
    pub html: PathBuf,
    /// `sweep.json`.
    pub plan: PathBuf,
    /// `operating_points.json`.
    pub operating_points: PathBuf,
}

/// The metrics crate's view of a simulation record.
pub fn outcome(r: &EncounterRecord) -> EncounterOutcome {
    EncounterOutcome {
        id: r.id,
        weight: r.weight,
        p_nmac: r.p_nmac,
        p_nmac_nominal: r.p_nmac_nominal,
        nmac: r.nmac,
        alerted: r.alerted,
        alert_lead_s: if r.alerted {
            Some(r.alert_lead_s.unwrap_or(0.0))
        } else {
            None
        },
        first_alert_s: if r.alerted { r.first_alert_s } else { None },
        rel_heading_deg: r.rel_heading_deg,
        min_hsep_ft: r.min_hsep_ft,
        min_vsep_ft: r.min_vsep_ft,
        advisory_changes: r.advisory_changes,
        reversals: r.reversals,
        strengthenings: r.strengthenings,
        cross_track_dev_ft: r.cross_track_dev_ft,
        vertical_dev_ft: r.vertical_dev_ft,
        along_track_dev_ft: r.along_track_dev_ft,
    }
}

/// The metrics of one flight; the bootstrap is seeded from the master seed, so every point's
/// (and every logic set's) interval resamples the same encounters.
pub fn run_metrics(records: &[EncounterRecord], seed: u64, resamples: usize) -> Result<RunMetrics> {
    let outcomes: Vec<EncounterOutcome> = records.iter().map(outcome).collect();
    let p_nmac = weighted_p_nmac(&outcomes)?;
    let p_nmac_nominal = weighted_p_nmac_nominal(&outcomes)?;
    let (risk_ratio, ci_low, ci_high, induced) = if p_nmac_nominal > 0.0 {
        let estimate = bootstrap_risk_ratio(
            &outcomes,
            &BootstrapConfig {
                seed,
                resamples,
                confidence: 0.95,
            },
        )?;
        (
            Some(estimate.risk_ratio),
            Some(estimate.ci_low),
            Some(estimate.ci_high),
            Some(induced_risk(&outcomes)?),
        )
    } else {
        (None, None, None, None)
    };
    let alerted: Vec<&EncounterOutcome> = outcomes
        .iter()
        .filter(|o| o.alerted && o.weight > 0.0)
        .collect();
    let per_alert = |f: fn(&EncounterOutcome) -> f64| {
        let w: f64 = alerted.iter().map(|o| o.weight).sum();
        (w > 0.0).then(|| alerted.iter().map(|o| o.weight * f(o)).sum::<f64>() / w)
    };
    let deviation = path_deviation(&outcomes, DeviationScope::AlertedOnly)?;
    let at_start = alerts_at_start(&outcomes)?;
    Ok(RunMetrics {
        encounters: records.len() as u64,
        p_nmac,
        p_nmac_nominal,
        risk_ratio,
        ci_low,
        ci_high,
        induced_risk: induced,
        alert_rate: alert_rate(&outcomes)?,
        nmac_count: outcomes.iter().filter(|o| o.nmac).count() as u64,
        alert_lead_median_s: alert_timing(&outcomes)?.map(|s| s.median),
        cross_track_dev_mean_ft: deviation.map(|d| d.cross_track_ft.mean),
        vertical_dev_mean_ft: deviation.map(|d| d.vertical_ft.mean),
        along_track_dev_mean_ft: deviation.map(|d| d.along_track_ft.mean),
        changes_per_alert: per_alert(|o| f64::from(o.advisory_changes)),
        reversals_per_alert: per_alert(|o| f64::from(o.reversals)),
        alerts_at_start: at_start.map(|a| a.weighted_fraction),
        alerts_at_start_unweighted: at_start.map(|a| a.fraction),
    })
}

/// Checks or writes `sweep.json` so that a directory only ever holds one plan's files.
fn check_manifest(path: &Path, plan: &SweepPlan) -> Result<()> {
    let json = |context: String| move |source| SweepError::Json { context, source };
    if path.exists() {
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::io("reading", path, e))?;
        let existing: SweepPlan =
            serde_json::from_str(&text).map_err(|_| SweepError::Directory {
                path: path.to_path_buf(),
                reason: "is not a casx sweep plan; use a new --out directory".into(),
            })?;
        if &existing != plan {
            return Err(SweepError::Directory {
                path: path.parent().unwrap_or(Path::new(".")).to_path_buf(),
                reason: format!(
                    "holds a sweep with other options ({}); rerun it with the same options to resume it, or use a new --out directory",
                    serde_json::to_string(&existing).unwrap_or_default()
                ),
            });
        }
        return Ok(());
    }
    let text = serde_json::to_string_pretty(plan).map_err(json("the sweep plan".into()))?;
    store::write_atomic(path, format!("{text}\n").as_bytes())
}

/// Runs a sweep (see the crate documentation). Call it inside a rayon pool to bound its threads;
/// the results do not depend on their number. Its first step is the plan's summary.
pub fn run_sweep(options: &SweepOptions, observer: &dyn StepObserver) -> Result<SweepOutcome> {
    let (plan, configs) = SweepPlan::new(options)?;
    observer.step(&plan.summary());
    let root = &options.out;
    let dirs: Vec<PathBuf> = ["", "tables", "sets", "runs"]
        .iter()
        .map(|sub| root.join(sub))
        .collect();
    for dir in &dirs {
        std::fs::create_dir_all(dir).map_err(|e| SweepError::io("creating", dir, e))?;
    }
    let plan_path = root.join("sweep.json");
    check_manifest(&plan_path, &plan)?;
    store::remove_stale_temporaries(&dirs)?;

    // Tables first, each distinct solve configuration once, in plan order; every table still
    // to solve is checked against the machine's memory before the first solve.
    let tables_dir = root.join("tables");
    for config in &configs {
        if !store::table_path(&tables_dir, &table_label(&plan.logic), config).exists() {
            store::check_table_memory(&table_label(&plan.logic), config)?;
        }
    }
    let mut table_paths: Vec<PathBuf> = Vec::new();
    let mut tables_solved = 0;
    for config in &configs {
        let path = store::table_path(&tables_dir, &table_label(&plan.logic), config);
        if !table_paths.contains(&path) {
            let existed = path.exists();
            store::ensure_table(&tables_dir, &table_label(&plan.logic), config, observer)?;
            tables_solved += usize::from(!existed);
            table_paths.push(path);
        }
    }

    let locator = ModelLocator::standard(options.model_dir.as_deref());
    let mut set_paths = Vec::new();
    for set in &plan.sets {
        set_paths.push(store::ensure_set(
            &root.join("sets").join(format!("{}.casxe", set.name)),
            &set.name,
            &set.model,
            set.encounters,
            plan.seed,
            &locator,
            observer,
        )?);
    }

    let sim = SimConfig {
        belief_samples: plan.belief_samples,
        pilot: casx_dynamics::PilotConfig {
            delay: plan.pilot_delay,
            ..casx_dynamics::PilotConfig::classic()
        },
        ..SimConfig::default()
    };
    let mut results = Vec::new();
    let mut flights_made = 0;
    for equipage in &plan.equipages {
        for (point, config) in plan.points.iter().zip(&configs) {
            let table = store::table_path(&tables_dir, &table_label(&plan.logic), config);
            let logic =
                casx_logics::OnlineLogic::open(&table)?.with_online(config.online().clone())?;
            let own = LogicSet::new([TableLogic::new(logic)])?;
            let unequipped = LogicSet::default();
            let mut metrics = Vec::new();
            for (set, set_path) in plan.sets.iter().zip(&set_paths) {
                let path = root
                    .join("runs")
                    .join(format!("{}-{}-{equipage}.csv", point.full_hash, set.name));
                let what = format!(
                    "{} {} {equipage} ({})",
                    point.id,
                    set.name,
                    settings::describe(&point.settings)
                );
                let (records, made) = store::ensure_flight(
                    &path,
                    set_path,
                    Equipage {
                        own: &own,
                        intruder: if equipage == "ee" { &own } else { &unequipped },
                    },
                    &sim,
                    plan.seed,
                    observer,
                    &what,
                )?;
                flights_made += usize::from(made);
                metrics.push(run_metrics(&records, plan.seed, plan.bootstrap_resamples)?);
            }
            let opsuit = metrics.pop().expect("two sets");
            let llcem = metrics.pop().expect("two sets");
            results.push(PointResult {
                point: point.clone(),
                equipage: equipage.clone(),
                llcem,
                opsuit,
                non_dominated: false,
            });
        }
    }
    output::mark_non_dominated(&mut results);
    for r in &results {
        for (set, m) in [("llcem", &r.llcem), ("opsuit", &r.opsuit)] {
            if m.alerts_at_start_exceeded() {
                observer.warning(&format!(
                    "{} {set} {}: {:.1}% of the alerted encounters ({:.1}% by weight) alert within {} s of the first surveillance report (limit {}%): these encounters begin inside the alerting region",
                    r.point.id,
                    r.equipage,
                    100.0 * m.alerts_at_start_unweighted.unwrap_or(0.0),
                    100.0 * m.alerts_at_start.unwrap_or(0.0),
                    casx_metrics::ALERT_AT_START_WINDOW_S,
                    100.0 * casx_metrics::ALERTS_AT_START_LIMIT
                ));
            }
        }
    }
    observer.step("writing sweep.csv, frontier.svg, sweep.html and operating_points.json");
    let files =
        output::write_outputs(root, &plan, &results, options.base.kind(), &options.made_by)?;
    Ok(SweepOutcome {
        plan,
        results,
        tables_solved,
        flights_made,
        files: SweepFiles {
            plan: plan_path,
            ..files
        },
    })
}

/// The file-name label of the logic's tables: the preset name, or a file's stem.
fn table_label(logic: &str) -> String {
    let stem = Path::new(logic)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| logic.to_string());
    stem.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}
