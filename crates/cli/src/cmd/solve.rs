//! `casx solve`: solve a logic's MDP (a built-in preset or a TOML file) into a Q table file.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use casx_mdp::memory::gib;
use casx_mdp::solver::{LayerProgress, MemoryEstimate, SolveObserver, StructureInfo};
use clap::Args;
use indicatif::ProgressBar;

/// Arguments of `casx solve`.
///
/// Modes: the in-memory solve (`--out FILE`, the default and fastest path); one sharded worker
/// (`--shard I/N --layer K --work DIR`); the assembly of a sharded solve (`--assemble --work DIR
/// --out FILE`); a resource plan (`--plan`); a whole sharded solve (`--work DIR --shards N --out
/// FILE`, in this process with `--backend local`, or as Slurm job arrays with `--backend slurm`).
#[derive(Debug, Args)]
pub struct SolveArgs {
    /// A built-in preset (`casx logic list`) or a logic configuration file (`*.toml`).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub logic: String,
    /// The Q table file to write (written to a temporary name, renamed when complete).
    #[arg(long, value_name = "FILE", required_unless_present_any = ["shard", "plan", "clean"])]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Refuse to solve when the memory estimate exceeds this many GiB (default: the memory
    /// available on this machine, from /proc/meminfo).
    #[arg(long, value_name = "GIB")]
    pub max_memory: Option<f64>,
    /// The work directory of a sharded solve (step files, markers, job scripts).
    #[arg(long, value_name = "DIR")]
    pub work: Option<PathBuf>,
    /// Sharded workers: keep each shard's successor rows (and the rewards the in-memory solve
    /// caches) in DIR/shard-IIII-of-NNNN-HASH.rows (HASH: 16 hex digits of the solve, shard,
    /// chunk size and casx version), built by the first step a worker runs and read by its
    /// later steps instead of rebuilding them (same table, bitwise). Meant for node-local
    /// scratch disk, shareable by several solves: a missing file is rebuilt, other solves'
    /// files are left alone; a corrupt file is refused. `--plan` reports its size. Default:
    /// off (rows built every step).
    #[arg(long, value_name = "DIR", requires = "work", conflicts_with_all = ["assemble", "plan"])]
    pub rows_cache: Option<PathBuf>,
    /// Run one sharded worker: shard I of N (0-based) of step `--layer`.
    #[arg(long, value_name = "I/N", requires_all = ["layer", "work"], conflicts_with_all = ["assemble", "plan", "out"])]
    pub shard: Option<String>,
    /// The step a worker computes: 0 .. W-1 are the W warm-up iterations, W .. W+T-1 the T tau
    /// layers (`--plan` lists them).
    #[arg(long, value_name = "K", requires = "shard")]
    pub layer: Option<usize>,
    /// Join the finished layers of `--work` into the table `--out`.
    #[arg(long, requires_all = ["work", "out"], conflicts_with = "plan")]
    pub assemble: bool,
    /// Remove the step files of `--work` that nothing needs any more. With `--assemble` (or a
    /// whole sharded solve with `--out`): every step directory once the table is written. Alone
    /// (`--work DIR --clean`, also while a solve runs): the values of each complete step whose
    /// next step is complete, leaving a `values.removed` note (the assembly needs only the
    /// layers' Q rows).
    #[arg(long, requires = "work", conflicts_with_all = ["shard", "plan"])]
    pub clean: bool,
    /// Print what a sharded solve needs (memory per worker, disk, core-hours, wall time for
    /// `--shards` workers of `--threads` threads), from real backups of a sample of chunks.
    #[arg(long)]
    pub plan: bool,
    /// Chunks timed by `--plan` (spread evenly over the grid).
    #[arg(long, value_name = "N", default_value_t = 16)]
    pub sample_chunks: usize,
    /// Shards (workers) per step of a sharded solve.
    #[arg(long, value_name = "N")]
    pub shards: Option<usize>,
    /// Where a whole sharded solve runs: `local` (in this process) or `slurm` (job arrays).
    #[arg(long, value_name = "local|slurm", default_value = "local")]
    pub backend: String,
    /// Slurm: the sbatch options (`--mem` default: the plan's worker memory).
    #[command(flatten)]
    pub sbatch: crate::worker::SbatchFlags,
    /// Slurm: wait until the assembly job has finished (`sbatch --wait`).
    #[arg(long)]
    pub wait: bool,
}

/// Progress bar over warm-up iterations and layers; a layer message with states per second.
struct BarObserver(ProgressBar);

impl SolveObserver for BarObserver {
    fn memory_estimated(&mut self, estimate: &MemoryEstimate) {
        self.0
            .set_message(format!("{:.2} GiB est.", gib(estimate.total_bytes())));
    }
    fn structure_built(&mut self, info: &StructureInfo) {
        self.0
            .set_message(format!("structure {:.1}s", info.elapsed.as_secs_f64()));
    }
    fn warm_start_done(&mut self, p: &LayerProgress) {
        self.0.inc(1);
        let rate = p.states_per_second();
        self.0
            .set_message(format!("warm {}/{} {rate:.2e} st/s", p.index + 1, p.total));
    }
    fn layer_done(&mut self, p: &LayerProgress) {
        self.0.inc(1);
        let rate = p.states_per_second();
        self.0
            .set_message(format!("layer {}/{} {rate:.2e} st/s", p.index + 1, p.total));
    }
}

/// The worker threads of `--threads` (default: all cores).
pub(crate) fn pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1");
        pool = pool.num_threads(n);
    }
    pool.build().context("building the thread pool")
}

/// Run `casx solve`.
pub fn run(args: SolveArgs) -> anyhow::Result<()> {
    let config = casx_logics::presets::load(&args.logic)?;
    anyhow::ensure!(
        matches!(args.backend.as_str(), "local" | "slurm"),
        "--backend must be `local` or `slurm`, got `{}`",
        args.backend
    );
    if args.shard.is_some() || args.assemble || args.plan || args.work.is_some() {
        return crate::cmd::solve_sharded::run(&args, &config);
    }
    anyhow::ensure!(
        args.backend == "local",
        "--backend slurm runs a sharded solve: give --work DIR and --shards N"
    );
    let out = args.out.clone().expect("clap requires --out");
    crate::cmd::encounters::check_output_path(&out, "--out")?;
    let max_memory_bytes = match args.max_memory {
        Some(g) if g.is_finite() && g > 0.0 => (g * (1u64 << 30) as f64) as u64,
        Some(g) => anyhow::bail!("--max-memory must be a positive number of GiB, got {g}"),
        None => casx_mdp::memory::available_bytes()
            .unwrap_or(casx_mdp::solver::SolveOptions::DEFAULT_MAX_MEMORY_BYTES),
    };
    let pool = pool(args.threads)?;
    let solve = config.solve();
    let steps = (solve.warm_start_iterations + solve.tau_layers) as u64;
    let estimate = pool.install(|| casx_logics::estimate_memory(&config))?;
    let limit = estimate.against_limit(max_memory_bytes);
    crate::note!("{}: {limit}", config.name());
    let mut observer = BarObserver(crate::progress::bar(steps, "solving"));
    let start = Instant::now();
    let result = pool.install(|| casx_logics::solve(&config, max_memory_bytes, &mut observer));
    observer.0.finish_and_clear();
    let solution = result.with_context(|| {
        format!(
            "logic `{}` needs about {:.2} GiB in memory; run it on a machine with that much memory (or pass --max-memory), or solve it sharded with bounded memory: `casx solve --logic {} --plan` for what it needs, then `casx solve --logic {} --work DIR --shards N --out FILE` (add `--backend slurm` for a cluster)",
            config.name(),
            gib(estimate.total_bytes()),
            args.logic,
            args.logic
        )
    })?;
    solution
        .table
        .write(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    let wall = start.elapsed().as_secs_f64();
    crate::outln!(
        "{}",
        casx_logics::solved_text(&config, &solution, wall, &out)
    )?;
    Ok(())
}
