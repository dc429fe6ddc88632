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
    /// What produced them.
    pub run: RunInfo,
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
    /// The tables used, by dimension.
    pub tables: Vec<String>,
}

struct Bar(indicatif::ProgressBar);

impl RunObserver for Bar {
    fn progress(&self, done: u64, _total: u64) {
        self.0.set_position(done);
    }
}

fn parse_intruder(text: &str) -> anyhow::Result<LogicSelection> {
    if text.trim().eq_ignore_ascii_case("unequipped") {
        return Ok(LogicSelection::NONE);
    }
    text.parse::<LogicSelection>().context("--intruder")
}

/// The summary path beside a CSV: `dir/stem.summary.json`.
pub fn summary_path(csv: &Path) -> PathBuf {
    let stem = csv
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "simulation".into());
    csv.with_file_name(format!("{stem}.summary.json"))
}

/// Write `bytes` atomically to `path` (temporary file in the same directory, then rename).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = parent_dir(path);
    let mut tmp = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("creating a file in {}", dir.display()))?;
    tmp.write_all(bytes)
        .with_context(|| format!("writing {}", path.display()))?;
    tmp.persist(path)
        .with_context(|| format!("renaming into {}", path.display()))?;
    Ok(())
}

/// The directory a file is written in (`.` for a bare file name).
pub fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Print the summary figures and write the summary JSON beside `csv`.
pub fn report_summary(csv: &Path, file: &SummaryFile) -> anyhow::Result<()> {
    let s = &file.summary;
    let json = serde_json::to_string_pretty(file)?;
    let path = summary_path(csv);
    write_atomically(&path, format!("{json}\n").as_bytes())?;
    println!("encounters       {}", s.encounters);
    println!(
        "P(NMAC) weighted {:.6e} (no CAS {:.6e})",
        s.p_nmac_weighted, s.p_nmac_nominal_weighted
    );
    match s.risk_ratio {
        Some(r) => println!("risk ratio       {r:.4}"),
        None => println!("risk ratio       n/a (no nominal risk)"),
    }
    println!("alert rate       {:.4}", s.alert_rate);
    match &file.alerts_at_start {
        Some(a) => {
            let over = a.exceeds(casx_metrics::ALERTS_AT_START_LIMIT);
            println!(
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
            );
        }
        None => println!("alerts at start  n/a (no alerts)"),
    }
    println!(
        "NMACs            {} (no CAS {})",
        s.nmac_count, s.nmac_nominal_count
    );
    println!("wrote {} and {}", csv.display(), path.display());
    Ok(())
}

/// Run `casx simulate`.
pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    // Everything is checked before any encounter is flown.
    let own_sel: LogicSelection = args.own.parse().context("--own")?;
    let int_sel = parse_intruder(&args.intruder)?;
    let shard: Shard = match &args.shard {
        Some(text) => text.parse().context("--shard")?,
        None => Shard::WHOLE,
    };
    if args.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    let config = SimConfig {
        belief_samples: args.belief_samples,
        altimetry: match args.altimetry {
            AltimetryArg::Analytic => AltimetryMode::Analytic,
            AltimetryArg::Sampled => AltimetryMode::Sampled,
            AltimetryArg::None => AltimetryMode::None,
        },
        coordination: !args.no_coordination,
        track_initiation_reports: args.track_initiation,
        ..SimConfig::default()
    };
    config.validate()?;
    let reader = SetReader::open(&args.encounters)
        .with_context(|| format!("opening encounter set {}", args.encounters.display()))?;
    let set_count = reader.header().count;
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
        load_tables(dir, wanted)?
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
            tables: dims_used,
        },
    };
    report_summary(&args.out, &file)
}
