//! `casx simulate`: fly an encounter set with logics in the loop and write one CSV row per
//! encounter plus a summary JSON beside it.

use anyhow::{Context, bail};
use casx_encounters::SetReader;
use casx_sim::{
    AltimetryMode, Equipage, LogicSelection, LogicSet, RecordWriter, RunObserver, Shard, SimConfig,
    SummaryAccumulator, TableLogic, load_tables, simulate_stream,
};
use clap::{Args, ValueEnum};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `casx simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The encounter-set file (`.casxe`, from `casx encounters generate`).
    #[arg(long, value_name = "FILE")]
    pub encounters: PathBuf,
    /// The ownship's logics: `none`, or letters S, H, V joined by `+` (for example `S+H`).
    #[arg(long, value_name = "LOGICS")]
    pub own: String,
    /// The intruder: `unequipped`, or its logics (coordinated with the ownship's).
    #[arg(long, value_name = "unequipped|LOGICS", default_value = "unequipped")]
    pub intruder: String,
    /// Directory holding the solved tables; each dimension's table is picked by the logic
    /// recorded in its header (file names do not matter).
    #[arg(long, value_name = "DIR")]
    pub tables: Option<PathBuf>,
    /// Master seed of every random stream.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// The per-encounter CSV to write; the summary goes to `<stem>.summary.json` beside it.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
    /// Fly only shard I of N (0-based, contiguous index ranges); merge the shards' CSV files
    /// with `casx merge`.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Belief samples per QMDP query.
    #[arg(long, value_name = "K", default_value_t = 5)]
    pub belief_samples: usize,
    /// Altimetry error: `analytic` (exact P(NMAC), DEGAS post mode), `sampled` (a bias drawn per
    /// aircraft), `none`.
    #[arg(long, value_enum, default_value_t = AltimetryArg::Analytic)]
    pub altimetry: AltimetryArg,
    /// Do not coordinate senses between two equipped aircraft.
    #[arg(long)]
    pub no_coordination: bool,
    /// Surveillance reports (one a second) before a track is established and the logics are
    /// queried; 1 queries on the first report.
    #[arg(long, value_name = "N", default_value_t = SimConfig::default().track_initiation_reports)]
    pub track_initiation: u32,
    /// The pilot's response delays: `FIRST,SUBSEQUENT` in seconds (fixed; the default is the
    /// classic ACAS X pilot, `5,3`), or `markov` (VerticalCAS's geometric delays, means 5 s and
    /// 3 s). For sensitivity studies: the logics' tables are solved for their own response model.
    #[arg(long, value_name = "FIRST,SUBSEQUENT|markov", default_value = "5,3")]
    pub pilot_delay: String,
    /// Also write the second-by-second flights of these encounters (their `index` column,
    /// comma-separated) to `<stem>.trace.csv`: true states, the ownship's nominal path and the
    /// advisories in force.
    #[arg(long, value_name = "INDEX,...", value_delimiter = ',')]
    pub trace: Vec<u64>,
    /// Change one online setting of a dimension's table for this run: `DIM.KEY=VALUE`, with DIM
    /// `speed`, `horizontal` or `vertical` and KEY a setting of its `[online]` section (for
    /// example `horizontal.alert_threshold=0.02`). Repeat for several. The table is not changed.
    #[arg(long = "online", value_name = "DIM.KEY=VALUE")]
    pub online: Vec<String>,
}

/// Apply the `--online` overrides to the loaded tables.
pub(crate) fn apply_online_overrides(
    tables: [Option<TableLogic>; 3],
    overrides: &[String],
) -> anyhow::Result<[Option<TableLogic>; 3]> {
    let mut tables = tables;
    for text in overrides {
        let parsed = text.split_once('=').and_then(|(path, value)| {
            let (dim, key) = path.split_once('.')?;
            Some((dim.trim(), key.trim(), value.trim()))
        });
        let Some((dim, key, value)) = parsed else {
            bail!(
                "--online `{text}`: expected DIM.KEY=VALUE, for example horizontal.alert_threshold=0.02"
            );
        };
        let Some(dimension) = casx_sim::Dimension::ALL
            .into_iter()
            .find(|d| d.name() == dim)
        else {
            bail!("--online `{text}`: `{dim}` is not a dimension (speed, horizontal or vertical)");
        };
        let Some(logic) = tables[dimension.slot()].take() else {
            bail!("--online `{text}`: no {dim} logic is flown in this run");
        };
        // The one way to set a logic's settings by key (`casx_sweep::apply_settings`, as `casx
        // sweep --vary` does), on the table's configuration with the online settings in use.
        let inner = logic.into_inner();
        let mut config = inner.config().clone();
        *config.online_mut() = inner.online().clone();
        let setting = (
            format!("online.{key}"),
            casx_sweep::SettingValue::parse(value),
        );
        let config = casx_sweep::apply_settings(&config, &[setting])
            .with_context(|| format!("--online `{text}`"))?;
        let inner = inner
            .with_online(config.online().clone())
            .with_context(|| format!("--online `{text}`"))?;
        tables[dimension.slot()] = Some(TableLogic::new(inner));
    }
    Ok(tables)
}

/// Parse `--pilot-delay`.
pub(crate) fn parse_pilot_delay(text: &str) -> anyhow::Result<casx_dynamics::DelayModel> {
    casx_dynamics::DelayModel::parse(text).context("--pilot-delay")
}

/// `--altimetry` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AltimetryArg {
    /// Exact P(NMAC) over the Laplace biases.
    Analytic,
    /// A sampled bias per aircraft.
    Sampled,
    /// No altimetry error.
    None,
}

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

/// The simulation settings of `casx simulate` and `casx trace` from their flags, validated.
pub(crate) fn flight_config(
    belief_samples: usize,
    altimetry: AltimetryArg,
    coordination: bool,
    track_initiation: u32,
    pilot_delay: &str,
) -> anyhow::Result<SimConfig> {
    let config = SimConfig {
        belief_samples,
        altimetry: match altimetry {
            AltimetryArg::Analytic => AltimetryMode::Analytic,
            AltimetryArg::Sampled => AltimetryMode::Sampled,
            AltimetryArg::None => AltimetryMode::None,
        },
        coordination,
        track_initiation_reports: track_initiation,
        pilot: casx_dynamics::PilotConfig {
            delay: parse_pilot_delay(pilot_delay)?,
            ..casx_dynamics::PilotConfig::classic()
        },
        ..SimConfig::default()
    };
    config.validate()?;
    Ok(config)
}

/// Collects the alerted encounters' activity of the dimensions flown, one record at a time.
pub struct BehaviourCollector {
    dimensions: Vec<(casx_sim::Dimension, Vec<casx_metrics::DimensionActivity>)>,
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
            let a = casx_sweep::dimension_activity(r, *d);
            if a.first_alert_s.is_some() {
                alerted.push(a);
            }
        }
    }

    /// The summaries, in dimension order.
    ///
    /// # Errors
    /// A record the metrics refuse (a negative weight, inconsistent counts).
    pub fn finish(&self) -> anyhow::Result<Vec<DimensionBehaviourSummary>> {
        use casx_metrics::{BehaviourWeighting, advisory_behaviour};
        self.dimensions
            .iter()
            .map(|(d, alerted)| {
                let of = |w| {
                    advisory_behaviour(alerted, w)
                        .with_context(|| format!("{} advisory behaviour", d.name()))
                };
                Ok(DimensionBehaviourSummary {
                    dimension: d.name().to_owned(),
                    per_encounter: of(BehaviourWeighting::PerEncounter)?,
                    by_weight: of(BehaviourWeighting::ByWeight)?,
                })
            })
            .collect()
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
    /// The pilot's response delays, as `--pilot-delay` takes them.
    #[serde(default = "classic_pilot_delay")]
    pub pilot_delay: String,
    /// The `--online` overrides.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub online_overrides: Vec<String>,
    /// The tables used, by dimension.
    pub tables: Vec<String>,
}

fn classic_pilot_delay() -> String {
    "5,3".to_owned()
}

struct Bar(indicatif::ProgressBar);

impl RunObserver for Bar {
    fn progress(&self, done: u64, _total: u64) {
        self.0.set_position(done);
    }
}

pub(crate) fn parse_intruder(text: &str) -> anyhow::Result<LogicSelection> {
    if text.trim().eq_ignore_ascii_case("unequipped") {
        return Ok(LogicSelection::NONE);
    }
    text.parse::<LogicSelection>().context("--intruder")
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

/// Fly the `--trace` encounters again, recording every second (the same run bit for bit as in
/// the CSV), and write `<stem>.trace.csv`.
fn write_trace(
    args: &SimulateArgs,
    equipage: Equipage<'_, &TableLogic>,
    config: &SimConfig,
) -> anyhow::Result<()> {
    let reader = SetReader::open(&args.encounters)
        .with_context(|| format!("opening encounter set {}", args.encounters.display()))?;
    let mut text = String::from(
        "index,t_s,own_x_ft,own_y_ft,own_h_ft,own_speed_fps,own_heading_deg,own_vertical_rate_fps,\
int_x_ft,int_y_ft,int_h_ft,int_speed_fps,int_heading_deg,int_vertical_rate_fps,\
own_nominal_x_ft,own_nominal_y_ft,own_nominal_h_ft,hsep_ft,vsep_ft,\
own_speed_adv,own_horizontal_adv,own_vertical_adv,int_speed_adv,int_horizontal_adv,int_vertical_adv\n",
    );
    let last = args.trace.iter().copied().max().unwrap_or(0);
    for (index, encounter) in reader.enumerate().take(last as usize + 1) {
        let index = index as u64;
        let encounter = encounter?;
        if !args.trace.contains(&index) {
            continue;
        }
        let mut steps = Vec::new();
        casx_sim::simulate_encounter_traced(
            &encounter,
            index,
            equipage,
            config,
            args.seed,
            Some(&mut steps),
        )?;
        let adv = |a: &Option<String>| a.clone().unwrap_or_default();
        for s in &steps {
            let (o, i, n) = (&s.own, &s.intruder, &s.own_nominal);
            text.push_str(&format!(
                "{index},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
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
                n.x_ft,
                n.y_ft,
                n.h_ft,
                (i.x_ft - o.x_ft).hypot(i.y_ft - o.y_ft),
                (i.h_ft - o.h_ft).abs(),
                adv(&s.own_advisories[0]),
                adv(&s.own_advisories[1]),
                adv(&s.own_advisories[2]),
                adv(&s.intruder_advisories[0]),
                adv(&s.intruder_advisories[1]),
                adv(&s.intruder_advisories[2]),
            ));
        }
    }
    let path = trace_path(&args.out);
    write_atomically(&path, text.as_bytes())?;
    crate::outln!(
        "wrote the trace of {} encounters to {}",
        args.trace.len(),
        path.display()
    )?;
    Ok(())
}

/// Write `bytes` atomically to `path` (temporary file in the same directory, then rename).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    casx_mdp::atomic::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// The directory a file is written in (`.` for a bare file name).
pub fn parent_dir(path: &Path) -> &Path {
    casx_mdp::atomic::destination_dir(path)
}

/// Print the summary figures and write the summary JSON beside `csv`.
pub fn report_summary(csv: &Path, file: &SummaryFile) -> anyhow::Result<()> {
    let s = &file.summary;
    let json = serde_json::to_string_pretty(file)?;
    let path = summary_path(csv);
    write_atomically(&path, format!("{json}\n").as_bytes())?;
    crate::outln!("encounters       {}", s.encounters)?;
    crate::outln!(
        "P(NMAC) weighted {:.6e} (no CAS {:.6e})",
        s.p_nmac_weighted,
        s.p_nmac_nominal_weighted
    )?;
    match s.risk_ratio {
        Some(r) => crate::outln!("risk ratio       {r:.4}")?,
        None => crate::outln!("risk ratio       n/a (no nominal risk)")?,
    }
    crate::outln!("alert rate       {:.4}", s.alert_rate)?;
    match &file.alerts_at_start {
        Some(a) => {
            let over = a.exceeds(casx_metrics::ALERTS_AT_START_LIMIT);
            crate::outln!(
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
            )?;
        }
        None => crate::outln!("alerts at start  n/a (no alerts)")?,
    }
    crate::outln!(
        "NMACs            {} (no CAS {})",
        s.nmac_count,
        s.nmac_nominal_count
    )?;
    for d in &file.advisory_behaviour {
        let name = format!("{} advisories", d.dimension);
        match &d.per_encounter {
            Some(b) => crate::outln!(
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
            )?,
            None => crate::outln!("{name:<16} n/a (no alerts)")?,
        }
    }
    crate::outln!("wrote {} and {}", csv.display(), path.display())?;
    Ok(())
}

/// Run `casx simulate`.
pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    // Everything is checked before any encounter is flown.
    crate::cmd::encounters::check_output_path(&args.out, "--out")?;
    let own_sel: LogicSelection = args.own.parse().context("--own")?;
    let int_sel = parse_intruder(&args.intruder)?;
    let shard: Shard = match &args.shard {
        Some(text) => text.parse().context("--shard")?,
        None => Shard::WHOLE,
    };
    if args.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    let config = flight_config(
        args.belief_samples,
        args.altimetry,
        !args.no_coordination,
        args.track_initiation,
        &args.pilot_delay,
    )?;
    let reader = SetReader::open(&args.encounters)
        .with_context(|| format!("opening encounter set {}", args.encounters.display()))?;
    let set_count = reader.header().count;
    if let Some(&bad) = args.trace.iter().find(|&&i| i >= set_count) {
        bail!(
            "--trace: encounter index {bad} is not in {} (it has {set_count} encounters, indices 0..{set_count})",
            args.encounters.display()
        );
    }
    let mut wanted = own_sel;
    for d in int_sel.dimensions() {
        wanted.active[d.slot()] = true;
    }
    let tables: [Option<TableLogic>; 3] = if wanted.any() {
        let Some(dir) = &args.tables else {
            bail!(
                "--tables DIR is needed for logics {} (own) / {} (intruder)",
                own_sel,
                args.intruder
            );
        };
        let tables = load_tables(dir, wanted)
            .context("--tables (solve a missing table with `casx solve`)")?;
        apply_online_overrides(tables, &args.online)?
    } else if let Some(text) = args.online.first() {
        bail!("--online `{text}`: no logic is flown in this run");
    } else {
        [None, None, None]
    };
    let pick = |sel: LogicSelection| {
        LogicSet::new(sel.dimensions().filter_map(|d| tables[d.slot()].as_ref()))
    };
    let own_set = pick(own_sel)?;
    let int_set = pick(int_sel)?;
    let out_dir = parent_dir(&args.out);
    if !out_dir.is_dir() {
        bail!("output directory {} does not exist", out_dir.display());
    }

    let range = shard.range(set_count);
    let total = range.end - range.start;
    let tmp = tempfile::NamedTempFile::new_in(out_dir)
        .with_context(|| format!("creating a file in {}", out_dir.display()))?;
    let mut writer = RecordWriter::new(std::io::BufWriter::new(tmp.as_file().try_clone()?))?;
    let mut acc = SummaryAccumulator::default();
    let mut at_start = casx_metrics::AlertsAtStartCounter::default();
    let mut behaviour = BehaviourCollector::new(own_sel);
    let bar = crate::progress::bar(total, "simulate");
    let observer = Bar(bar.clone());
    let encounters = reader
        .skip(range.start as usize)
        .take(total as usize)
        .map(|r| r.map_err(anyhow::Error::from));
    let equipage = Equipage {
        own: &own_set,
        intruder: &int_set,
    };
    let work = || {
        simulate_stream(
            encounters,
            range.start,
            total,
            equipage,
            &config,
            args.seed,
            4096,
            &observer,
            |record| {
                acc.add(record);
                at_start.add(record.first_alert_s, record.weight);
                behaviour.add(record);
                writer
                    .write(record)
                    .with_context(|| format!("writing {}", args.out.display()))
            },
        )
    };
    let flown = match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(work)?,
        None => work()?,
    };
    bar.finish_and_clear();
    if flown != total {
        bail!(
            "the encounter set {} ended after {flown} of the {total} encounters of the shard",
            args.encounters.display()
        );
    }
    writer.finish()?.flush()?;
    tmp.persist(&args.out)
        .with_context(|| format!("renaming into {}", args.out.display()))?;

    if !args.trace.is_empty() {
        write_trace(&args, equipage, &config)?;
    }

    let dims_used: Vec<String> = casx_sim::Dimension::ALL
        .iter()
        .filter_map(|d| {
            tables[d.slot()]
                .as_ref()
                .map(|t| format!("{}: {}", d.name(), t.inner().config().name()))
        })
        .collect();
    let file = SummaryFile {
        summary: acc.finish(),
        alerts_at_start: at_start.finish(),
        advisory_behaviour: behaviour.finish()?,
        run: RunInfo {
            encounters_file: args.encounters.display().to_string(),
            set_encounters: set_count,
            shard: args.shard.as_ref().map(|_| shard.to_string()),
            own: own_sel.to_string(),
            intruder: if int_sel.any() {
                int_sel.to_string()
            } else {
                "unequipped".into()
            },
            seed: args.seed,
            belief_samples: config.belief_samples,
            altimetry: format!("{:?}", config.altimetry).to_lowercase(),
            coordination: config.coordination,
            track_initiation_reports: config.track_initiation_reports,
            pilot_delay: args.pilot_delay.trim().to_owned(),
            online_overrides: args.online.clone(),
            tables: dims_used,
        },
    };
    report_summary(&args.out, &file)
}
