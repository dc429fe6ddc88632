//! `casx simulate`: fly an encounter set with logics in the loop and write one CSV row per
//! encounter plus a summary JSON beside it.

use anyhow::{Context, bail};
use casx_encounters::SetReader;
use casx_sim::{
    AltimetryMode, LogicSelection, RunObserver, Shard, SimConfig, TableLogic, load_tables,
};
pub use casx_sweep::simulation::{
    BehaviourCollector, RunInfo, SummaryFile, summary_path, trace_path,
};
use casx_sweep::simulation::{Simulation, set_online, simulate_to_files, write_summary};
use clap::{Args, ValueEnum};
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
        set_online(&mut tables, dimension, key, value)
            .with_context(|| format!("--online `{text}`"))?;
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
    let path = write_summary(csv, file)?;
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
    if reader.carries_disturbances() && !args.trace.is_empty() {
        bail!(
            "--trace: {} carries disturbance sequences (a `casx stress` failure set); trace its encounters with `casx stress`'s own trace files",
            args.encounters.display()
        );
    }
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
    let out_dir = parent_dir(&args.out);
    if !out_dir.is_dir() {
        bail!("output directory {} does not exist", out_dir.display());
    }
    let total = shard.range(set_count).end - shard.range(set_count).start;
    let bar = crate::progress::bar(total, "simulate");
    let run = Simulation {
        encounters: &args.encounters,
        own: own_sel,
        intruder: int_sel,
        tables: &tables,
        shard: args.shard.as_ref().map(|_| shard),
        config: &config,
        seed: args.seed,
        trace: &args.trace,
        out: &args.out,
        pilot_delay: &args.pilot_delay,
        online_overrides: &args.online,
    };
    let work = || simulate_to_files(&run, &Bar(bar.clone()));
    let file = match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(work)?,
        None => work()?,
    };
    bar.finish_and_clear();
    if !args.trace.is_empty() {
        crate::outln!(
            "wrote the trace of {} encounters to {}",
            args.trace.len(),
            trace_path(&args.out).display()
        )?;
    }
    report_summary(&args.out, &file)
}
