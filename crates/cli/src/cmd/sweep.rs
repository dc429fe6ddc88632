//! `casx sweep`: a logic's safety-versus-alerting trade-off over a grid or Latin hypercube of
//! its settings (the library function is `casx_sweep::run_sweep`; this is its command line).

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;

use casx_dynamics::DelayModel;
use casx_sweep::{EquipageChoice, Sample, SetSizes, SweepOptions, SweepPlan, Vary};

/// Arguments of `casx sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The logic: a built-in preset name or a TOML file.
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub logic: String,
    /// A setting to vary, by its dotted key in the logic's TOML: KEY=V1,V2,... or KEY=LO..HI:N
    /// (N values, both ends included; add :log for geometric spacing; KEY=LO..HI with
    /// --sample lhs:N). Repeat for several keys.
    #[arg(long, value_name = "KEY=VALUES", required = true)]
    pub vary: Vec<String>,
    /// grid (every combination) or lhs:N (a Latin-hypercube sample of N points).
    #[arg(long, default_value = "grid")]
    pub sample: String,
    /// Encounters per set: llcem:N,opsuit:N (LLCEM is the importance-sampled llcem-close set).
    #[arg(long, default_value = "llcem:2000,opsuit:2000")]
    pub sets: String,
    /// Equipage cases: eu (against unequipped intruders), ee (both equipped) or both.
    #[arg(long, default_value = "eu")]
    pub equipage: String,
    /// Master seed of the sets, the flights, the bootstrap and the Latin hypercube.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory (created; rerunning with the same options resumes it).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Bootstrap resamples of each risk ratio's confidence interval.
    #[arg(long, value_name = "N", default_value_t = 1000)]
    pub bootstrap_resamples: usize,
    /// Directory holding the MIT LL model files (else $CASX_MODEL_DIR, ../shared, the user cache,
    /// then a download).
    #[arg(long, value_name = "DIR")]
    pub model_dir: Option<PathBuf>,
    /// The pilot's response delays: `FIRST,SUBSEQUENT` in seconds, or `markov` (the study's
    /// pilot is the classic 5,3; `0,0` is an automated response).
    #[arg(long, value_name = "FIRST,SUBSEQUENT|markov", default_value = "5,3")]
    pub pilot_delay: String,
}

/// The `casx sweep` command line that makes this plan (with `--out DIR`), recorded in the
/// sweep's report and `operating_points.json`.
pub fn command_line(plan: &SweepPlan) -> String {
    let mut parts = vec![format!("casx sweep --logic {}", plan.logic)];
    for vary in &plan.vary {
        parts.push(format!("--vary {}", vary.spec));
    }
    parts.push(format!("--sample {}", plan.sample));
    parts.push(format!(
        "--sets {}",
        plan.sets
            .iter()
            .map(|s| format!("{}:{}", s.name, s.encounters))
            .collect::<Vec<_>>()
            .join(",")
    ));
    parts.push(format!(
        "--equipage {}",
        if plan.equipages.len() == 2 {
            "both".to_string()
        } else {
            plan.equipages.join(",")
        }
    ));
    if plan.pilot_delay != DelayModel::CLASSIC {
        parts.push(format!("--pilot-delay {}", plan.pilot_delay));
    }
    parts.push(format!("--seed {} --out DIR", plan.seed));
    parts.join(" ")
}

/// Run `casx sweep`.
pub fn run(args: SweepArgs) -> anyhow::Result<()> {
    // Everything is parsed and checked before any work starts.
    let mut options = SweepOptions {
        logic_label: args.logic.clone(),
        base: casx_logics::presets::load(&args.logic)?,
        vary: args
            .vary
            .iter()
            .map(|v| Vary::parse(v))
            .collect::<Result<_, _>>()
            .context("--vary")?,
        sample: Sample::parse(&args.sample).context("--sample")?,
        sets: SetSizes::parse(&args.sets).context("--sets")?,
        equipage: EquipageChoice::parse(&args.equipage).context("--equipage")?,
        seed: args.seed,
        out: args.out,
        model_dir: args.model_dir,
        bootstrap_resamples: args.bootstrap_resamples,
        pilot_delay: super::simulate::parse_pilot_delay(&args.pilot_delay)?,
        made_by: String::new(),
    };
    let (plan, _) = SweepPlan::new(&options)?;
    options.made_by = command_line(&plan);
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = args.threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1");
        pool = pool.num_threads(n);
    }
    let pool = pool.build()?;
    let observer = crate::progress::StepLines::default();
    let outcome = pool.install(|| casx_sweep::run_sweep(&options, &observer))?;
    observer.finish_bar();
    crate::outln!(
        "sweep done in {:.0} s ({} tables solved, {} flights made, the rest reused): {}",
        observer.start.elapsed().as_secs_f64(),
        outcome.tables_solved,
        outcome.flights_made,
        outcome.files.html.display()
    )?;
    for r in &outcome.results {
        crate::outln!("  {r}")?;
    }
    Ok(())
}
