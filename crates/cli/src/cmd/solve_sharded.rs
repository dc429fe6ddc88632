//! The sharded modes of `casx solve`: one worker, the assembly, the plan, and a whole sharded
//! solve (`casx_cluster::solve`'s graph) in this process (`--backend local`) or as Slurm job
//! arrays (`--backend slurm`).

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use casx_logics::LogicConfig;
use casx_logics::sharded::{clean_text, shard_report_text};
use casx_mdp::memory::peak_resident_text;
use casx_mdp::sharded::{Shard, ShardObserver};
use indicatif::ProgressBar;

use super::solve::{SolveArgs, pool};
use crate::worker::SolveWorker;

struct BarShard<'a>(&'a ProgressBar);

impl ShardObserver for BarShard<'_> {
    fn shard_progress(&mut self, done: usize, total: usize) {
        self.0.set_length(total as u64);
        self.0.set_position(done as u64);
    }
}

/// Run the sharded modes.
pub fn run(args: &SolveArgs, config: &LogicConfig) -> anyhow::Result<()> {
    let pool = pool(args.threads)?;
    if let Some(text) = &args.shard {
        // The grammar and checks of a simulation shard: I/N with 0 <= I < N.
        let shard: casx_sim::Shard = text.parse().context("--shard")?;
        let shard = Shard {
            index: usize::try_from(shard.index).context("--shard")?,
            count: usize::try_from(shard.count).context("--shard")?,
        };
        let work = args.work.as_deref().expect("clap requires --work");
        let step = args.layer.expect("clap requires --layer");
        let rows_cache = args.rows_cache.as_deref();
        return pool.install(|| worker(config, work, step, shard, rows_cache));
    }
    if args.assemble {
        let work = args.work.as_deref().expect("clap requires --work");
        let out = args.out.as_deref().expect("clap requires --out");
        let started = Instant::now();
        casx_logics::sharded::assemble(config, work, out)?;
        crate::outln!(
            "assembled {} from {} in {:.2} s -> {}",
            config.name(),
            work.display(),
            started.elapsed().as_secs_f64(),
            out.display()
        )?;
        if args.clean {
            clean(config, work, true)?;
        }
        return Ok(());
    }
    if args.clean && args.out.is_none() {
        let work = args.work.as_deref().expect("clap requires --work");
        return clean(config, work, false);
    }
    if args.plan {
        let shards = args.shards.unwrap_or(1).max(1);
        let threads = pool.current_num_threads();
        let text = pool.install(|| {
            casx_cluster::solve::plan_report(
                config,
                args.sample_chunks,
                threads,
                shards,
                args.work.as_deref(),
            )
        })?;
        crate::out!("{text}")?;
        return Ok(());
    }
    let work = args.work.as_deref().expect("checked by the caller");
    let out = args
        .out
        .as_deref()
        .context("a sharded solve needs --out FILE")?;
    let shards = args.shards.unwrap_or(1);
    anyhow::ensure!(shards >= 1, "--shards must be at least 1");
    match args.backend.as_str() {
        "slurm" => {
            anyhow::ensure!(
                !args.clean,
                "--clean with --backend slurm: the solve runs in the queue; after its assembly job, run `casx solve --logic {} --work {} --clean` (values no longer needed) or add `--clean` to an `--assemble` run",
                config.name(),
                work.display()
            );
            submit(args, config, work, out, shards)
        }
        _ => {
            let observer = crate::progress::StepLines::default();
            let rows_cache = args.rows_cache.as_deref();
            let steps = pool.install(|| {
                casx_cluster::solve::run_local(config, work, out, shards, rows_cache, &observer)
            })?;
            observer.finish_bar();
            crate::outln!(
                "solved {} sharded: {steps} steps x {shards} shards in {:.2} s, {} threads -> {}",
                config.name(),
                observer.start.elapsed().as_secs_f64(),
                pool.current_num_threads(),
                out.display()
            )?;
            if args.clean {
                clean(config, work, true)?;
            }
            Ok(())
        }
    }
}

fn clean(config: &LogicConfig, work: &Path, assembled: bool) -> anyhow::Result<()> {
    let report = casx_logics::sharded::clean(config, work, assembled)?;
    crate::outln!("{}", clean_text(work, &report, assembled))?;
    Ok(())
}

fn worker(
    config: &LogicConfig,
    work: &Path,
    step: usize,
    shard: Shard,
    rows_cache: Option<&Path>,
) -> anyhow::Result<()> {
    let bar = crate::progress::bar(
        1,
        &format!("step {step} shard {}/{}", shard.index, shard.count),
    );
    let report = casx_logics::sharded::solve_shard_cached(
        config,
        work,
        step,
        shard,
        rows_cache,
        &mut BarShard(&bar),
    );
    bar.finish_and_clear();
    let text = shard_report_text(config.name(), step, shard, &report?, &peak_resident_text());
    crate::outln!("{text}")?;
    Ok(())
}

fn submit(
    args: &SolveArgs,
    config: &LogicConfig,
    work: &Path,
    out: &Path,
    shards: usize,
) -> anyhow::Result<()> {
    let worker = SolveWorker::new(&args.logic, work, out, args.rows_cache.as_deref())?;
    let scripts_work = worker.work.clone();
    let sbatch = args.sbatch.options()?;
    let backend =
        casx_cluster::solve::slurm_backend(config, worker, &scripts_work, sbatch, args.wait)?;
    let observer = crate::progress::StepLines::default();
    let submission = casx_cluster::solve::submit(config, work, shards, out, &backend, &observer)?;
    let steps = submission.jobs.len() - 1;
    if args.wait {
        crate::outln!(
            "solved {} on Slurm: {steps} job arrays x {shards} tasks + assembly in {:.1} s -> {}",
            config.name(),
            observer.start.elapsed().as_secs_f64(),
            out.display()
        )?;
    } else {
        crate::outln!(
            "submitted {} jobs for {}; the table will be {} (assembly job {}, ids in {})",
            submission.jobs.len(),
            config.name(),
            out.display(),
            submission.last().id,
            submission.jobs_txt().display()
        )?;
    }
    Ok(())
}
