//! `casx trace`: fly one encounter with logics in the loop and draw it: `FIG.svg` (top view,
//! altitude profiles, advisory timelines, CPA and NMAC marked) and `FIG.html` (the figure and
//! the encounter's outcome).

use anyhow::{Context, bail};
use casx_encounters::SetReader;
use casx_metrics::report::encounter_page;
use casx_sim::{Equipage, LogicSelection, LogicSet, SimConfig, TableLogic, load_tables};
use clap::Args;
use std::io::Write as _;
use std::path::PathBuf;

use super::simulate::{
    AltimetryArg, apply_online_overrides, flight_config, parent_dir, parse_intruder,
    write_atomically,
};

/// Arguments of `casx trace`.
#[derive(Debug, Args)]
pub struct TraceArgs {
    /// The encounter-set file (`.casxe`).
    #[arg(long, value_name = "FILE")]
    pub encounters: PathBuf,
    /// The encounter's position in the set (its `index` column in `casx simulate`'s CSV).
    #[arg(long, value_name = "I")]
    pub index: u64,
    /// The ownship's logics: `none`, or letters S, H, V joined by `+`.
    #[arg(long, value_name = "LOGICS")]
    pub own: String,
    /// The intruder: `unequipped`, or its logics (coordinated with the ownship's).
    #[arg(long, value_name = "unequipped|LOGICS", default_value = "unequipped")]
    pub intruder: String,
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
    /// Belief samples per QMDP query.
    #[arg(long, value_name = "K", default_value_t = 5)]
    pub belief_samples: usize,
    /// Altimetry error: `analytic`, `sampled`, `none` (as for `casx simulate`).
    #[arg(long, value_enum, default_value_t = AltimetryArg::Analytic)]
    pub altimetry: AltimetryArg,
    /// Do not coordinate senses between two equipped aircraft.
    #[arg(long)]
    pub no_coordination: bool,
    /// Surveillance reports before a track is established and the logics are queried.
    #[arg(long, value_name = "N", default_value_t = SimConfig::default().track_initiation_reports)]
    pub track_initiation: u32,
    /// The pilot's response delays: `FIRST,SUBSEQUENT` in seconds, or `markov`.
    #[arg(long, value_name = "FIRST,SUBSEQUENT|markov", default_value = "5,3")]
    pub pilot_delay: String,
    /// Change one online setting of a dimension's table: `DIM.KEY=VALUE` (as for `casx simulate`).
    #[arg(long = "online", value_name = "DIM.KEY=VALUE")]
    pub online: Vec<String>,
}

/// The `--window` choices.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Window {
    Auto,
    Full,
    Between(f64, f64),
}

fn parse_window(text: &str) -> anyhow::Result<Window> {
    match text.trim() {
        "auto" => Ok(Window::Auto),
        "full" => Ok(Window::Full),
        other => {
            let parsed = other.split_once(',').and_then(|(a, b)| {
                Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?))
            });
            match parsed {
                Some((a, b)) if a.is_finite() && b.is_finite() && a < b => {
                    Ok(Window::Between(a, b))
                }
                _ => bail!(
                    "--window `{text}`: expected auto, full, or T0,T1 in seconds with T0 < T1"
                ),
            }
        }
    }
}

/// Run `casx trace`.
pub fn run(args: TraceArgs) -> anyhow::Result<()> {
    // Everything is checked before the encounter is flown.
    let own_sel: LogicSelection = args.own.parse().context("--own")?;
    let int_sel = parse_intruder(&args.intruder)?;
    let window = parse_window(&args.window)?;
    if args.out.extension().and_then(|e| e.to_str()) != Some("svg") {
        bail!(
            "--out {}: expected a file name ending in .svg (the page goes beside it as .html)",
            args.out.display()
        );
    }
    let html_path = args.out.with_extension("html");
    crate::cmd::encounters::check_output_path(&args.out, "--out")?;
    crate::cmd::encounters::check_output_path(&html_path, "--out (its page)")?;
    let out_dir = parent_dir(&args.out);
    if !out_dir.is_dir() {
        bail!("output directory {} does not exist", out_dir.display());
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
    let count = reader.header().count;
    if args.index >= count {
        bail!(
            "--index {}: not in {} (it has {count} encounters, indices 0..{count})",
            args.index,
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
        apply_online_overrides(load_tables(dir, wanted)?, &args.online)?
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

    let mut reader = reader;
    let encounter = reader.nth(args.index as usize).with_context(|| {
        format!(
            "the encounter set {} ended before index {}",
            args.encounters.display(),
            args.index
        )
    })??;
    let mut steps = Vec::new();
    let run = casx_sim::simulate_encounter_traced(
        &encounter,
        args.index,
        Equipage {
            own: &own_set,
            intruder: &int_set,
        },
        &config,
        args.seed,
        Some(&mut steps),
    )?;
    let record = &run.record;
    let set_name = args.encounters.file_name().map_or_else(
        || args.encounters.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut trace = casx_study::encounter_trace(
        &casx_study::FlownEncounter {
            encounter: &encounter,
            index: args.index,
            set: &set_name,
            own: (own_sel, &own_set),
            intruder: (int_sel, &int_set),
            config: &config,
            seed: args.seed,
        },
        &steps,
        &run,
    );
    trace.window_s = match window {
        Window::Auto => Some(trace.auto_window()),
        Window::Full => None,
        Window::Between(a, b) => Some((a, b)),
    };
    let (svg, html) = encounter_page(&trace).context("drawing the encounter")?;
    write_atomically(&args.out, svg.markup.as_bytes())?;
    write_atomically(&html_path, html.as_bytes())?;
    // Written, not printed: a closed stdout is an error `main` recognises, not a panic.
    let mut stdout = std::io::stdout().lock();
    writeln!(
        stdout,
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
    writeln!(
        stdout,
        "wrote {} and {}",
        args.out.display(),
        html_path.display()
    )?;
    Ok(())
}
