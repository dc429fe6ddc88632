//! `casx bench`: measure interpolation and solver throughput (`casx_mdp::bench`); `casx bench
//! step`: fly a set once through the stepping API, `casx simulate`'s flight or the agent's seat
//! (`casx_sim::bench::fly_set`), a command to time as a whole process against another.

use anyhow::Context;
use casx_encounters::SetReader;
use casx_sim::bench::{StepApi, fly_set};
use casx_sim::{DisturbanceModel, Equipage, LogicSelection, LogicSet};
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;

use super::flight::FlightArgs;

/// Arguments of `casx bench`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    /// Instead of the throughput figures: one pass over an encounter set.
    #[command(subcommand)]
    pub mode: Option<BenchMode>,
    /// Print one JSON object (keys `interp_3d_ns`, `interp_5d_ns`, `interp_6d_ns`,
    /// `backup_updates_per_s_per_core`, `streaming_updates_per_s_per_core`,
    /// `streaming_cached_to_in_memory_ratio`, ...) instead of text.
    #[arg(long)]
    pub json: bool,
    /// A fast run (a few seconds): fewer lookups and repeats, a smaller backup grid.
    #[arg(long)]
    pub quick: bool,
    /// Instead of benchmarking: write the successor structure and rewards of `--logic` as `.npy`
    /// CSR arrays per action into DIR (for `scripts/bench_numpy_solve.py`).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["json", "quick"])]
    pub export_mdp: Option<std::path::PathBuf>,
    /// The logic `--export-mdp` exports.
    #[arg(
        long,
        value_name = "NAME|FILE.toml",
        default_value = "hcas-v6",
        requires = "export_mdp"
    )]
    pub logic: String,
}

/// The modes of `casx bench` other than the throughput figures.
#[derive(Debug, Subcommand)]
pub enum BenchMode {
    /// Fly a set's encounters once, on one thread, through the API `--api` names, and print
    /// what was flown (time the command as a whole; pair `--api stepper` with `--api simulate`
    /// or with `casx simulate --threads 1` on the same flags).
    Step(StepArgs),
}

/// Arguments of `casx bench step`.
#[derive(Debug, Args)]
pub struct StepArgs {
    /// The encounter-set file (`.casxe`).
    #[arg(long, value_name = "FILE")]
    pub encounters: PathBuf,
    /// Fly only the first N encounters.
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,
    /// The logics flown and the simulation settings (as for `casx simulate`).
    #[command(flatten)]
    pub flight: FlightArgs,
    /// Directory holding the solved tables (as for `casx simulate`).
    #[arg(long, value_name = "DIR")]
    pub tables: PathBuf,
    /// How each encounter is flown.
    #[arg(long, value_enum)]
    pub api: ApiArg,
    /// `--api stepper`: `perturbed` (the command perturbations of `casx stress`'s default
    /// disturbance model) or `as-given` (the encounter's commands: only surveillance is
    /// disturbed, so the flights take `casx simulate`'s integration work).
    #[arg(long, value_enum, default_value_t = CommandsArg::Perturbed)]
    pub commands: CommandsArg,
    /// Master seed (as `casx simulate --seed`; also the stepper's per-second seeds).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `--api` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ApiArg {
    /// `EncounterStepper`: reset, then a step a second with a seeded disturbance.
    Stepper,
    /// `simulate_encounter`, what `casx simulate` flies per encounter.
    Simulate,
    /// `AgentStepper` (the Gymnasium environment's engine) answering the logic's own choices.
    Agent,
}

/// `--commands` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CommandsArg {
    /// `DisturbanceModel::default()`.
    Perturbed,
    /// `DisturbanceModel::SURVEILLANCE_ONLY`.
    AsGiven,
}

/// Run `casx bench step`.
fn run_step(args: &StepArgs) -> anyhow::Result<()> {
    let logics = args.flight.logics()?;
    if !logics.0.any() {
        anyhow::bail!("--own: give the ownship at least one logic (S, H or V)");
    }
    let config = args.flight.config(None)?;
    let reader = SetReader::open(&args.encounters)
        .with_context(|| format!("opening encounter set {}", args.encounters.display()))?;
    if reader.carries_disturbances() {
        anyhow::bail!(
            "{}: a `casx stress` failure set (its encounters carry their disturbances); bench the set they came from",
            args.encounters.display()
        );
    }
    let tables = args.flight.tables(logics, Some(&args.tables), &[])?;
    let pick = |sel: LogicSelection| {
        LogicSet::new(sel.dimensions().filter_map(|d| tables[d.slot()].as_ref()))
    };
    let (own, intruder) = (pick(logics.0)?, pick(logics.1)?);
    let api = match args.api {
        ApiArg::Stepper => StepApi::Stepper(match args.commands {
            CommandsArg::Perturbed => DisturbanceModel::default(),
            CommandsArg::AsGiven => DisturbanceModel::SURVEILLANCE_ONLY,
        }),
        ApiArg::Simulate => StepApi::Simulate,
        ApiArg::Agent => StepApi::Agent,
    };
    let count = args.count.unwrap_or(u64::MAX) as usize;
    let encounters = reader.take(count).map(|e| e.map_err(anyhow::Error::from));
    let equipage = Equipage {
        own: &own,
        intruder: &intruder,
    };
    let bench = fly_set(encounters, equipage, &config, args.seed, api)
        .with_context(|| format!("flying {}", args.encounters.display()))?;
    if args.json {
        crate::outln!("{}", serde_json::to_string_pretty(&bench)?)?;
        return Ok(());
    }
    crate::outln!(
        "{}: {} encounters, {} s flown, {} NMACs, min hsep sum {:.3} ft, log-likelihood sum {:.3}, {:.3} s wall",
        match bench.api {
            StepApi::Stepper(_) => "stepper",
            StepApi::Simulate => "simulate",
            StepApi::Agent => "agent",
        },
        bench.encounters,
        bench.seconds,
        bench.nmacs,
        bench.min_hsep_sum_ft,
        bench.log_likelihood_sum,
        bench.seconds_wall
    )?;
    Ok(())
}

/// Run `casx bench`.
pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    if let Some(BenchMode::Step(step)) = &args.mode {
        return run_step(step);
    }
    if let Some(dir) = &args.export_mdp {
        let config = casx_logics::presets::load(&args.logic)?;
        let started = std::time::Instant::now();
        let summary = casx_logics::sharded::export_structure(&config, dir)?;
        crate::outln!(
            "exported {}: {} states x {} actions, {} successor entries per action, {} reward layers, {:.2} GB in {:.1} s -> {}",
            config.name(),
            summary.n_states,
            summary.n_actions,
            summary.entries.first().copied().unwrap_or(0),
            summary.reward_layers,
            summary.bytes as f64 * 1e-9,
            started.elapsed().as_secs_f64(),
            dir.display()
        )?;
        return Ok(());
    }
    let figures = casx_logics::bench::throughput(args.quick)?;
    if args.json {
        let value = serde_json::to_value(&figures)?;
        crate::outln!("{}", serde_json::to_string_pretty(&value)?)?;
    } else {
        crate::outln!("{figures}")?;
    }
    Ok(())
}
