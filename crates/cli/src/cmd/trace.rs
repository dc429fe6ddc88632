//! `casx trace`: fly one encounter with logics in the loop and draw it: `FIG.svg` (top view,
//! altitude profiles, advisory timelines, CPA and NMAC marked) and `FIG.html` (the figure and
//! the encounter's outcome).

use anyhow::{Context, bail};
use casx_encounters::SetReader;
use casx_study::{FlownEncounter, TraceWindow, trace_encounter};
use casx_sweep::simulation::logic_set;
use clap::Args;
use std::path::PathBuf;

use super::flight::{FlightArgs, LoopArgs, TRACE_HELP, help_from};
use super::simulate::write_atomically;

/// Arguments of `casx trace`.
#[derive(Debug, Args)]
#[command(mut_args(help_from(TRACE_HELP)))]
pub struct TraceArgs {
    /// The encounter-set file (`.casxe`).
    #[arg(long, value_name = "FILE")]
    pub encounters: PathBuf,
    /// The encounter's position in the set (its `index` column in `casx simulate`'s CSV).
    #[arg(long, value_name = "I")]
    pub index: u64,
    /// The logics flown and the simulation settings.
    #[command(flatten)]
    pub flight: FlightArgs,
    /// Coordination, track initiation and online settings.
    #[command(flatten)]
    pub tuning: LoopArgs,
    /// Directory holding the solved tables (as for `casx simulate`).
    #[arg(long, value_name = "DIR")]
    pub tables: Option<PathBuf>,
    /// The figure to write (`.svg`); the page goes to the same name with `.html`.
    #[arg(long, value_name = "FIG.svg")]
    pub out: PathBuf,
    /// Master seed of every random stream (the same flight as `casx simulate --seed S`).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// The time drawn: `auto` (from 20 s before the first advisory or 60 s before the CPA to
    /// 30 s after the last event), `full`, or `T0,T1` in seconds.
    #[arg(long, value_name = "auto|full|T0,T1", default_value = "auto")]
    pub window: String,
}

/// Run `casx trace`.
pub fn run(args: TraceArgs) -> anyhow::Result<()> {
    // Everything is checked before the encounter is flown.
    let (own_sel, int_sel) = args.flight.logics()?;
    let window: TraceWindow = args
        .window
        .parse()
        .map_err(|e| anyhow::anyhow!("--window {e}"))?;
    if args.out.extension().and_then(|e| e.to_str()) != Some("svg") {
        bail!(
            "--out {}: expected a file name ending in .svg (the page goes beside it as .html)",
            args.out.display()
        );
    }
    let html_path = args.out.with_extension("html");
    crate::cmd::encounters::check_output_path(&args.out, "--out")?;
    crate::cmd::encounters::check_output_path(&html_path, "--out (its page)")?;
    let out_dir = casx_mdp::atomic::destination_dir(&args.out);
    if !out_dir.is_dir() {
        bail!("output directory {} does not exist", out_dir.display());
    }
    let config = args.flight.config(Some(&args.tuning))?;
    let mut reader = SetReader::open(&args.encounters)
        .with_context(|| format!("opening encounter set {}", args.encounters.display()))?;
    let count = reader.header().count;
    if args.index >= count {
        bail!(
            "--index {}: not in {} (it has {count} encounters, indices 0..{count})",
            args.index,
            args.encounters.display()
        );
    }
    let tables = args.flight.tables(
        (own_sel, int_sel),
        args.tables.as_deref(),
        &args.tuning.online,
    )?;
    let own_set = logic_set(&tables, own_sel)?;
    let int_set = logic_set(&tables, int_sel)?;
    let encounter = reader.nth(args.index as usize).with_context(|| {
        format!(
            "the encounter set {} ended before index {}",
            args.encounters.display(),
            args.index
        )
    })??;
    let set_name = args.encounters.file_name().map_or_else(
        || args.encounters.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let flown = FlownEncounter {
        encounter: &encounter,
        index: args.index,
        set: &set_name,
        own: (own_sel, &own_set),
        intruder: (int_sel, &int_set),
        config: &config,
        seed: args.seed,
    };
    let (run, drawing) =
        trace_encounter(&flown, window).context("flying and drawing the encounter")?;
    write_atomically(&args.out, drawing.svg.as_bytes())?;
    write_atomically(&html_path, drawing.html.as_bytes())?;
    let record = &run.record;
    crate::outln!(
        "encounter {} (id {}): NMAC {}, HMD {:.1} ft, VMD {:.1} ft, first alert {}",
        args.index,
        encounter.id,
        if record.nmac { "yes" } else { "no" },
        record.hmd_ft,
        record.vmd_ft,
        record
            .first_alert_s
            .map_or("none".into(), |t| format!("{t} s"))
    )?;
    crate::outln!("wrote {} and {}", args.out.display(), html_path.display())?;
    Ok(())
}
