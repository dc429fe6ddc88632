//! `casx simulate`: fly an encounter set with logics in the loop and write one CSV row per
//! encounter plus a summary JSON beside it.

use anyhow::{Context, bail};
use casx_encounters::SetReader;
use casx_sim::{RunObserver, Shard};
pub use casx_sweep::simulation::{
    BehaviourCollector, RunInfo, SummaryFile, summary_path, trace_path,
};
use casx_sweep::simulation::{Simulation, simulate_to_files};
use clap::Args;
use std::path::{Path, PathBuf};

pub(crate) use super::flight::parse_pilot_delay;
use super::flight::{FlightArgs, LoopArgs};

/// Arguments of `casx simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The encounter-set file (`.casxe`, from `casx encounters generate`).
    #[arg(long, value_name = "FILE")]
    pub encounters: PathBuf,
    /// The logics flown and the simulation settings.
    #[command(flatten)]
    pub flight: FlightArgs,
    /// Coordination, track initiation and online settings.
    #[command(flatten)]
    pub tuning: LoopArgs,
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
    /// Also write the second-by-second flights of these encounters (their `index` column,
    /// comma-separated) to `<stem>.trace.csv`: true states, the ownship's nominal path and the
    /// advisories in force.
    #[arg(long, value_name = "INDEX,...", value_delimiter = ',')]
    pub trace: Vec<u64>,
}

struct Bar(indicatif::ProgressBar);

impl RunObserver for Bar {
    fn progress(&self, done: u64, _total: u64) {
        self.0.set_position(done);
    }
}

/// Write `bytes` atomically to `path` (temporary file in the same directory, then rename).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    casx_mdp::atomic::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Print the figures of the summary written beside `csv` (by the library's run or merge).
pub fn report_summary(csv: &Path, file: &SummaryFile) -> anyhow::Result<()> {
    let path = summary_path(csv);
    crate::out!("{}", file.text())?;
    crate::outln!("wrote {} and {}", csv.display(), path.display())?;
    Ok(())
}

/// Run `casx simulate`.
pub fn run(args: SimulateArgs) -> anyhow::Result<()> {
    // Everything is checked before any encounter is flown.
    crate::cmd::encounters::check_output_path(&args.out, "--out")?;
    let logics = args.flight.logics()?;
    let shard: Shard = match &args.shard {
        Some(text) => text.parse().context("--shard")?,
        None => Shard::WHOLE,
    };
    if args.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    let config = args.flight.config(Some(&args.tuning))?;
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
    let tables = args
        .flight
        .tables(logics, args.tables.as_deref(), &args.tuning.online)?;
    let out_dir = casx_mdp::atomic::destination_dir(&args.out);
    if !out_dir.is_dir() {
        bail!("output directory {} does not exist", out_dir.display());
    }
    let total = shard.range(set_count).end - shard.range(set_count).start;
    let bar = crate::progress::bar(total, "simulate");
    let run = Simulation {
        encounters: &args.encounters,
        own: logics.0,
        intruder: logics.1,
        tables: &tables,
        shard: args.shard.as_ref().map(|_| shard),
        config: &config,
        seed: args.seed,
        trace: &args.trace,
        out: &args.out,
        pilot_delay: &args.flight.pilot_delay,
        online_overrides: &args.tuning.online,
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
