//! One simulation run into files (what `casx simulate` and `casx merge` write): the
//! per-encounter CSV, the summary JSON beside it with the run's figures, the ownship's advisory
//! behaviour and its provenance, and the second-by-second trace of chosen encounters; and the
//! setting of a loaded table's online settings by key for one run.

use std::io::Write;
use std::path::{Path, PathBuf};

use casx_encounters::SetReader;
use casx_sim::{
    Dimension, Equipage, LogicSelection, LogicSet, RecordWriter, RunObserver, Shard, SimConfig,
    SummaryAccumulator, TableLogic, TraceStep, simulate_stream,
};

use crate::error::{Result, SweepError};

/// The summary JSON: the run's figures and what produced them.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub struct SummaryFile {
    /// The figures.
    #[serde(flatten)]
    pub summary: casx_sim::Summary,
    /// The alerted encounters whose first alert is in the first 5 s of surveillance (`null`
    /// when nothing alerted).
    #[serde(default)]
    pub alerts_at_start: Option<casx_metrics::AlertsAtStart>,
    /// The ownship's advisory behaviour over its alerted encounters, for each dimension flown.
    #[serde(default)]
    pub advisory_behaviour: Vec<DimensionBehaviourSummary>,
    /// What produced them.
    pub run: RunInfo,
}

/// One dimension's advisory behaviour in a run's summary (`null` figures: the dimension never
/// alerted).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DimensionBehaviourSummary {
    /// The dimension (`speed`, `horizontal`, `vertical`).
    pub dimension: String,
    /// Every alerted encounter counted once: the figures the text summary prints.
    pub per_encounter: Option<casx_metrics::AdvisoryBehaviour>,
    /// Each alerted encounter counted with its importance weight.
    pub by_weight: Option<casx_metrics::AdvisoryBehaviour>,
}

impl SummaryFile {
    /// The summary's figures as the lines `casx simulate` and `casx merge` print.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let s = &self.summary;
        let mut out = String::new();
        let mut line =
            |l: std::fmt::Arguments<'_>| writeln!(out, "{l}").expect("writing to a String");
        line(format_args!("encounters       {}", s.encounters));
        line(format_args!(
            "P(NMAC) weighted {:.6e} (no CAS {:.6e})",
            s.p_nmac_weighted, s.p_nmac_nominal_weighted
        ));
        match s.risk_ratio {
            Some(r) => line(format_args!("risk ratio       {r:.4}")),
            None => line(format_args!("risk ratio       n/a (no nominal risk)")),
        }
        line(format_args!("alert rate       {:.4}", s.alert_rate));
        match &self.alerts_at_start {
            Some(a) => {
                let over = a.exceeds(casx_metrics::ALERTS_AT_START_LIMIT);
                line(format_args!(
                    "alerts at start  {:.4} of {} alerted encounters (weighted {:.4}) first alert within {} s of the first report{}",
                    a.fraction,
                    a.alerted,
                    a.weighted_fraction,
                    casx_metrics::ALERT_AT_START_WINDOW_S,
                    if over {
                        " -- over 1%: these encounters begin inside the alerting region; use a longer lead time (--param tca_s=...)"
                    } else {
                        ""
                    }
                ));
            }
            None => line(format_args!("alerts at start  n/a (no alerts)")),
        }
        line(format_args!(
            "NMACs            {} (no CAS {})",
            s.nmac_count, s.nmac_nominal_count
        ));
        for d in &self.advisory_behaviour {
            let name = format!("{} advisories", d.dimension);
            match &d.per_encounter {
                Some(b) => line(format_args!(
                    "{name:<16} {} alerted encounters: changes median {} mean {:.2}; strengthened {:.1}%, reversed {:.1}%, alerted again after COC {:.1}%, changed within {} s of the first alert {:.1}%; alert {:.1} s with an advisory (first alert to last clear {:.1} s)",
                    b.alerted,
                    b.changes_median,
                    b.changes_mean,
                    100.0 * b.strengthened,
                    100.0 * b.reversed,
                    100.0 * b.realerted,
                    casx_metrics::EARLY_CHANGE_WINDOW_S,
                    100.0 * b.changed_early,
                    b.alert_s_mean,
                    b.alert_span_s_mean,
                )),
                None => line(format_args!("{name:<16} n/a (no alerts)")),
            }
        }
        out
    }
}

/// Provenance of a simulation summary.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunInfo {
    /// The encounter-set file.
    pub encounters_file: String,
    /// Encounters in the whole set.
    pub set_encounters: u64,
    /// The shard flown (`null` for the whole set or a merge).
    pub shard: Option<String>,
    /// The ownship's logics.
    pub own: String,
    /// The intruder's logics (`unequipped`).
    pub intruder: String,
    /// Master seed.
    pub seed: u64,
    /// Belief samples.
    pub belief_samples: usize,
    /// Altimetry mode.
    pub altimetry: String,
    /// Coordination on.
    pub coordination: bool,
    /// Reports before a track is established.
    #[serde(default)]
    pub track_initiation_reports: u32,
    /// The pilot's response delays (`FIRST,SUBSEQUENT` or `markov`).
    #[serde(default = "classic_pilot_delay")]
    pub pilot_delay: String,
    /// The online-setting overrides (`DIM.KEY=VALUE`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub online_overrides: Vec<String>,
    /// The tables used, by dimension.
    pub tables: Vec<String>,
}

fn classic_pilot_delay() -> String {
    "5,3".to_owned()
}

/// Collects the alerted encounters' activity of the dimensions flown, one record at a time.
pub struct BehaviourCollector {
    dimensions: Vec<(Dimension, Vec<casx_metrics::DimensionActivity>)>,
}

impl BehaviourCollector {
    /// A collector for the dimensions of `flown`.
    pub fn new(flown: LogicSelection) -> Self {
        Self {
            dimensions: flown.dimensions().map(|d| (d, Vec::new())).collect(),
        }
    }

    /// Adds one record.
    pub fn add(&mut self, r: &casx_sim::EncounterRecord) {
        for (d, alerted) in &mut self.dimensions {
            let a = crate::dimension_activity(r, *d);
            if a.first_alert_s.is_some() {
                alerted.push(a);
            }
        }
    }

    /// The summaries, in dimension order.
    ///
    /// # Errors
    /// A record the metrics refuse (a negative weight, inconsistent counts).
    pub fn finish(&self) -> Result<Vec<DimensionBehaviourSummary>> {
        use casx_metrics::{BehaviourWeighting, advisory_behaviour};
        self.dimensions
            .iter()
            .map(|(d, alerted)| {
                Ok(DimensionBehaviourSummary {
                    dimension: d.name().to_owned(),
                    per_encounter: advisory_behaviour(alerted, BehaviourWeighting::PerEncounter)?,
                    by_weight: advisory_behaviour(alerted, BehaviourWeighting::ByWeight)?,
                })
            })
            .collect()
    }
}

/// Sets one online setting (`key` of the `[online]` section, `value` as written) of the loaded
/// table of `dimension` for this run, through [`crate::apply_settings`] (the one way to set a
/// logic's settings by key) on the table's configuration with the online settings in use. The
/// table itself is not changed.
pub fn set_online(
    tables: &mut [Option<TableLogic>; 3],
    dimension: Dimension,
    key: &str,
    value: &str,
) -> Result<()> {
    let Some(logic) = tables[dimension.slot()].take() else {
        return Err(SweepError::Options(format!(
            "no {} logic is flown in this run",
            dimension.name()
        )));
    };
    let inner = logic.into_inner();
    let mut config = inner.config().clone();
    *config.online_mut() = inner.online().clone();
    let setting = (format!("online.{key}"), crate::SettingValue::parse(value));
    let config = crate::apply_settings(&config, &[setting])?;
    let inner = inner.with_online(config.online().clone())?;
    tables[dimension.slot()] = Some(TableLogic::new(inner));
    Ok(())
}

/// Sets one online setting given as `DIM.KEY=VALUE` (for example
/// `horizontal.alert_threshold=0.02`, as `casx simulate --online` takes it) through
/// [`set_online`].
///
/// # Errors
/// [`SweepError::OnlineSetting`] naming the text: not `DIM.KEY=VALUE`, an unknown dimension, a
/// dimension not flown, a setting the logic refuses.
pub fn apply_online_setting(tables: &mut [Option<TableLogic>; 3], text: &str) -> Result<()> {
    let refused = |reason: String| SweepError::OnlineSetting {
        text: text.to_owned(),
        reason,
    };
    let parsed = text.split_once('=').and_then(|(path, value)| {
        let (dim, key) = path.split_once('.')?;
        Some((dim.trim(), key.trim(), value.trim()))
    });
    let Some((dim, key, value)) = parsed else {
        return Err(refused(
            "expected DIM.KEY=VALUE, for example horizontal.alert_threshold=0.02".into(),
        ));
    };
    let Some(dimension) = Dimension::ALL.into_iter().find(|d| d.name() == dim) else {
        return Err(refused(format!(
            "`{dim}` is not a dimension (speed, horizontal or vertical)"
        )));
    };
    set_online(tables, dimension, key, value).map_err(|e| refused(e.to_string()))
}

/// The logics of `selection` from the loaded tables (by dimension slot).
///
/// # Errors
/// A table missing for a selected dimension.
pub fn logic_set(
    tables: &[Option<TableLogic>; 3],
    selection: LogicSelection,
) -> std::result::Result<LogicSet<&TableLogic>, casx_sim::SimError> {
    LogicSet::new(
        selection
            .dimensions()
            .filter_map(|d| tables[d.slot()].as_ref()),
    )
}

/// The loaded tables as `dimension: logic name`, in dimension order (what a summary and a
/// `casx stress` fingerprint record).
pub fn table_names(tables: &[Option<TableLogic>; 3]) -> Vec<String> {
    Dimension::ALL
        .iter()
        .filter_map(|d| {
            tables[d.slot()]
                .as_ref()
                .map(|t| format!("{}: {}", d.name(), t.inner().config().name()))
        })
        .collect()
}

/// The file `<stem>.<suffix>` beside a simulation CSV.
fn beside(csv: &Path, suffix: &str) -> PathBuf {
    let stem = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "simulation".into());
    csv.with_file_name(format!("{stem}.{suffix}"))
}

/// The summary path beside a CSV: `dir/stem.summary.json`.
pub fn summary_path(csv: &Path) -> PathBuf {
    beside(csv, "summary.json")
}

/// The trace file of a simulation CSV: `<stem>.trace.csv` beside it.
pub fn trace_path(csv: &Path) -> PathBuf {
    beside(csv, "trace.csv")
}

/// Writes the summary JSON beside `csv` (atomically); returns its path.
pub fn write_summary(csv: &Path, file: &SummaryFile) -> Result<PathBuf> {
    let json = serde_json::to_string_pretty(file).map_err(|source| SweepError::Json {
        context: "the simulation summary".into(),
        source,
    })?;
    let path = summary_path(csv);
    crate::store::write_atomic(&path, format!("{json}\n").as_bytes())?;
    Ok(path)
}

/// One simulation run: a set (or a shard of it) flown with the ownship's and the intruder's
/// logics, written to `out` with its summary beside it.
pub struct Simulation<'a> {
    /// The encounter set.
    pub encounters: &'a Path,
    /// The ownship's logics.
    pub own: LogicSelection,
    /// The intruder's logics.
    pub intruder: LogicSelection,
    /// The loaded tables (with any online overrides) by dimension slot.
    pub tables: &'a [Option<TableLogic>; 3],
    /// The shard flown (`None`: the whole set).
    pub shard: Option<Shard>,
    /// The simulation settings.
    pub config: &'a SimConfig,
    /// Master seed.
    pub seed: u64,
    /// Encounters (their indices) whose second-by-second flights go to `<stem>.trace.csv`.
    pub trace: &'a [u64],
    /// The per-encounter CSV to write.
    pub out: &'a Path,
    /// The pilot's delays as given (for the summary).
    pub pilot_delay: &'a str,
    /// The online overrides as given (for the summary).
    pub online_overrides: &'a [String],
}

/// Flies `run`, writes its CSV (temporary name, renamed), its trace (when asked) and its
/// summary JSON; returns the summary. The caller has checked that `trace`'s indices are in
/// the set.
pub fn simulate_to_files(run: &Simulation<'_>, observer: &dyn RunObserver) -> Result<SummaryFile> {
    let reader = SetReader::open(run.encounters)?;
    let set_count = reader.header().count;
    let own_set = logic_set(run.tables, run.own)?;
    let int_set = logic_set(run.tables, run.intruder)?;
    let shard = run.shard.unwrap_or(Shard::WHOLE);
    let range = shard.range(set_count);
    let total = range.end - range.start;
    let out_dir = casx_mdp::atomic::destination_dir(run.out);
    let tmp = tempfile::NamedTempFile::new_in(out_dir)
        .map_err(|e| SweepError::io("creating a file in", out_dir, e))?;
    let file = tmp
        .as_file()
        .try_clone()
        .map_err(|e| SweepError::io("writing", run.out, e))?;
    let mut writer = RecordWriter::new(std::io::BufWriter::new(file))
        .map_err(|e| SweepError::io("writing", run.out, e))?;
    let mut acc = SummaryAccumulator::default();
    let mut at_start = casx_metrics::AlertsAtStartCounter::default();
    let mut behaviour = BehaviourCollector::new(run.own);
    let equipage = Equipage {
        own: &own_set,
        intruder: &int_set,
    };
    let mut sink = |record: &casx_sim::EncounterRecord| {
        acc.add(record);
        at_start.add(record.first_alert_s, record.weight);
        behaviour.add(record);
        writer
            .write(record)
            .map_err(|e| SweepError::io("writing", run.out, e))
    };
    let flown = if reader.carries_disturbances() {
        // A failure set (`casx stress`): each encounter flies the disturbance it carries (its
        // own seed and values), whatever the run's seed; such sets are small, so read whole.
        let pairs = reader
            .carrying()
            .skip(range.start as usize)
            .take(total as usize)
            .collect::<std::result::Result<Vec<_>, _>>()?;
        let runs =
            casx_sim::simulate_batch_carried(&pairs, range.start, equipage, run.config, run.seed)?;
        for flown in &runs {
            sink(&flown.record)?;
        }
        observer.progress(runs.len() as u64, total);
        runs.len() as u64
    } else {
        let encounters = reader
            .skip(range.start as usize)
            .take(total as usize)
            .map(|r| r.map_err(SweepError::from));
        simulate_stream(
            encounters,
            range.start,
            total,
            equipage,
            run.config,
            run.seed,
            4096,
            observer,
            &mut sink,
        )?
    };
    if flown != total {
        return Err(SweepError::Options(format!(
            "the encounter set {} ended after {flown} of the {total} encounters of the shard",
            run.encounters.display()
        )));
    }
    writer
        .finish()
        .and_then(|mut w| w.flush())
        .map_err(|e| SweepError::io("writing", run.out, e))?;
    tmp.persist(run.out)
        .map_err(|e| SweepError::io("renaming into", run.out, e.error))?;
    if !run.trace.is_empty() {
        let text = trace_csv(run.encounters, run.trace, equipage, run.config, run.seed)?;
        crate::store::write_atomic(&trace_path(run.out), text.as_bytes())?;
    }
    let file = SummaryFile {
        summary: acc.finish(),
        alerts_at_start: at_start.finish(),
        advisory_behaviour: behaviour.finish()?,
        run: RunInfo {
            encounters_file: run.encounters.display().to_string(),
            set_encounters: set_count,
            shard: run.shard.map(|s| s.to_string()),
            own: run.own.to_string(),
            intruder: if run.intruder.any() {
                run.intruder.to_string()
            } else {
                "unequipped".into()
            },
            seed: run.seed,
            belief_samples: run.config.belief_samples,
            altimetry: format!("{:?}", run.config.altimetry).to_lowercase(),
            coordination: run.config.coordination,
            track_initiation_reports: run.config.track_initiation_reports,
            pilot_delay: run.pilot_delay.trim().to_owned(),
            online_overrides: run.online_overrides.to_vec(),
            tables: table_names(run.tables),
        },
    };
    write_summary(run.out, &file)?;
    Ok(file)
}

/// The columns of a trace CSV: `casx simulate --trace` also writes the ownship's nominal path
/// (the flight without advisories); `casx stress`'s most likely failure flies disturbed, so it
/// has none to draw against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceColumns {
    /// True states, the ownship's nominal path, separations and advisories.
    WithNominal,
    /// True states, separations and advisories.
    Flown,
}

/// The header line of a trace CSV with `columns`.
pub fn trace_header(columns: TraceColumns) -> &'static str {
    match columns {
        TraceColumns::WithNominal => {
            "index,t_s,own_x_ft,own_y_ft,own_h_ft,own_speed_fps,own_heading_deg,own_vertical_rate_fps,\
int_x_ft,int_y_ft,int_h_ft,int_speed_fps,int_heading_deg,int_vertical_rate_fps,\
own_nominal_x_ft,own_nominal_y_ft,own_nominal_h_ft,hsep_ft,vsep_ft,\
own_speed_adv,own_horizontal_adv,own_vertical_adv,int_speed_adv,int_horizontal_adv,int_vertical_adv\n"
        }
        TraceColumns::Flown => {
            "index,t_s,own_x_ft,own_y_ft,own_h_ft,own_speed_fps,own_heading_deg,own_vertical_rate_fps,\
int_x_ft,int_y_ft,int_h_ft,int_speed_fps,int_heading_deg,int_vertical_rate_fps,hsep_ft,vsep_ft,\
own_speed_adv,own_horizontal_adv,own_vertical_adv,int_speed_adv,int_horizontal_adv,int_vertical_adv\n"
        }
    }
}

/// Appends the rows of encounter `index`'s trace `steps` (one a second) with `columns` to `text`.
pub fn trace_rows(text: &mut String, index: u64, steps: &[TraceStep], columns: TraceColumns) {
    use std::fmt::Write as _;
    let adv = |a: &Option<String>| a.clone().unwrap_or_default();
    for s in steps {
        let (o, i, n) = (&s.own, &s.intruder, &s.own_nominal);
        write!(
            text,
            "{index},{},{},{},{},{},{},{},{},{},{},{},{},{},",
            s.t_s,
            o.x_ft,
            o.y_ft,
            o.h_ft,
            o.ground_speed_fps,
            o.heading_rad.to_degrees(),
            o.vertical_rate_fps,
            i.x_ft,
            i.y_ft,
            i.h_ft,
            i.ground_speed_fps,
            i.heading_rad.to_degrees(),
            i.vertical_rate_fps,
        )
        .expect("writing to a String");
        if columns == TraceColumns::WithNominal {
            write!(text, "{},{},{},", n.x_ft, n.y_ft, n.h_ft).expect("writing to a String");
        }
        writeln!(
            text,
            "{},{},{},{},{},{},{},{}",
            (i.x_ft - o.x_ft).hypot(i.y_ft - o.y_ft),
            (i.h_ft - o.h_ft).abs(),
            adv(&s.own_advisories[0]),
            adv(&s.own_advisories[1]),
            adv(&s.own_advisories[2]),
            adv(&s.intruder_advisories[0]),
            adv(&s.intruder_advisories[1]),
            adv(&s.intruder_advisories[2]),
        )
        .expect("writing to a String");
    }
}

/// The second-by-second flights of the encounters `indices` of the set (the same runs bit for
/// bit as in the CSV) as CSV text: true states, the ownship's nominal path and the advisories
/// in force.
pub fn trace_csv(
    set: &Path,
    indices: &[u64],
    equipage: Equipage<'_, &TableLogic>,
    config: &SimConfig,
    seed: u64,
) -> Result<String> {
    let reader = SetReader::open(set)?;
    let mut text = String::from(trace_header(TraceColumns::WithNominal));
    let last = indices.iter().copied().max().unwrap_or(0);
    for (index, encounter) in reader.enumerate().take(last as usize + 1) {
        let index = index as u64;
        let encounter = encounter?;
        if !indices.contains(&index) {
            continue;
        }
        let mut steps = Vec::new();
        casx_sim::simulate_encounter_traced(
            &encounter,
            index,
            equipage,
            config,
            seed,
            Some(&mut steps),
        )?;
        trace_rows(&mut text, index, &steps, TraceColumns::WithNominal);
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_files_beside_a_csv_take_its_stem() {
        assert_eq!(
            summary_path(Path::new("out/run.csv")),
            Path::new("out/run.summary.json")
        );
        assert_eq!(trace_path(Path::new("run.csv")), Path::new("run.trace.csv"));
    }

    #[test]
    fn an_online_setting_of_a_dimension_not_flown_is_refused() {
        let mut tables: [Option<TableLogic>; 3] = [None, None, None];
        let err = set_online(&mut tables, Dimension::ALL[1], "alert_threshold", "0.02")
            .unwrap_err()
            .to_string();
        assert_eq!(err, "no horizontal logic is flown in this run");
    }

    #[test]
    fn an_online_setting_names_its_text_when_refused() {
        let mut tables: [Option<TableLogic>; 3] = [None, None, None];
        let refused = |text: &str| {
            apply_online_setting(&mut [None, None, None], text)
                .unwrap_err()
                .to_string()
        };
        assert_eq!(
            refused("vertical"),
            "`vertical`: expected DIM.KEY=VALUE, for example horizontal.alert_threshold=0.02"
        );
        assert_eq!(
            refused("sideways.x=1"),
            "`sideways.x=1`: `sideways` is not a dimension (speed, horizontal or vertical)"
        );
        let err = apply_online_setting(&mut tables, " speed . x = 1")
            .unwrap_err()
            .to_string();
        assert_eq!(err, "` speed . x = 1`: no speed logic is flown in this run");
    }

    #[test]
    fn the_flown_trace_columns_are_those_with_the_nominal_path_less_its_three() {
        let with: Vec<&str> = trace_header(TraceColumns::WithNominal)
            .trim_end()
            .split(',')
            .collect();
        let flown: Vec<&str> = trace_header(TraceColumns::Flown)
            .trim_end()
            .split(',')
            .collect();
        let without_nominal: Vec<&str> = with
            .iter()
            .copied()
            .filter(|c| !c.starts_with("own_nominal_"))
            .collect();
        assert_eq!(with.len(), flown.len() + 3);
        assert_eq!(without_nominal, flown);
    }
}
