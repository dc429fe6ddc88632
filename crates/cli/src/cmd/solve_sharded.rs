//! The sharded modes of `casx solve`: one worker, the assembly, the plan, and a whole sharded
//! solve (`casx_cluster::solve`'s graph) in this process (`--backend local`) or as Slurm job
//! arrays (`--backend slurm`).

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use casx_logics::LogicConfig;
use casx_mdp::sharded::{Shard, ShardObserver};
use indicatif::ProgressBar;

use super::solve::{SolveArgs, gib, proc_kb};
use crate::worker::SolveWorker;
use casx_cluster::{Backend, Local};

struct BarShard<'a>(&'a ProgressBar);

impl ShardObserver for BarShard<'_> {
    fn shard_progress(&mut self, done: usize, total: usize) {
        self.0.set_length(total as u64);
        self.0.set_position(done as u64);
    }
}

fn parse_shard(text: &str) -> anyhow::Result<Shard> {
    let parse = || -> Option<Shard> {
        let (i, n) = text.split_once('/')?;
        Some(Shard {
            index: i.trim().parse().ok()?,
            count: n.trim().parse().ok()?,
        })
    };
    let shard = parse().with_context(|| format!("--shard `{text}`: expected I/N, e.g. 0/4"))?;
    anyhow::ensure!(
        shard.count >= 1 && shard.index < shard.count,
        "--shard {text}: shard index {} out of range (expected 0 <= I < N = {})",
        shard.index,
        shard.count
    );
    Ok(shard)
}

fn pool(threads: Option<usize>) -> anyhow::Result<rayon::ThreadPool> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1");
        pool = pool.num_threads(n);
    }
    pool.build().context("building the thread pool")
}

/// Run the sharded modes.
pub fn run(args: &SolveArgs, config: &LogicConfig) -> anyhow::Result<()> {
    let pool = pool(args.threads)?;
    if let Some(text) = &args.shard {
        let shard = parse_shard(text)?;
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
        return pool.install(|| plan(args, config, pool.current_num_threads()));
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
            pool.install(|| local(config, work, out, shards, args.rows_cache.as_deref()))?;
            if args.clean {
                clean(config, work, true)?;
            }
            Ok(())
        }
    }
}

fn clean(config: &LogicConfig, work: &Path, assembled: bool) -> anyhow::Result<()> {
    let report = casx_logics::sharded::clean(config, work, assembled)?;
    crate::outln!(
        "cleaned {}: removed {} {} ({:.2} GiB)",
        work.display(),
        report.removed.len(),
        if assembled {
            "step directories"
        } else {
            "values files of steps the next step has read"
        },
        gib(report.freed_bytes)
    )?;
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
    let report = report?;
    let peak = proc_kb("/proc/self/status", "VmHWM:")
        .map_or("unknown".to_string(), |b| format!("{:.2} GiB", gib(b)));
    crate::outln!(
        "{}",
        casx_logics::sharded::shard_report_text(config.name(), step, shard, &report, &peak)
    )?;
    Ok(())
}

fn local(
    config: &LogicConfig,
    work: &Path,
    out: &Path,
    shards: usize,
    rows_cache: Option<&Path>,
) -> anyhow::Result<()> {
    let graph = casx_cluster::solve::graph(config, shards, out)?;
    let backend = Local {
        executor: casx_cluster::solve::LocalSolve {
            config: config.clone(),
            work: work.to_path_buf(),
            out: out.to_path_buf(),
            rows_cache: rows_cache.map(Path::to_path_buf),
        },
    };
    let observer = crate::progress::StepLines::default();
    let started = Instant::now();
    backend.execute(&graph, &observer)?;
    observer.finish_bar();
    crate::outln!(
        "solved {} sharded: {} steps x {shards} shards in {:.2} s, {} threads -> {}",
        config.name(),
        graph.jobs.len() - 1,
        started.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        out.display()
    )?;
    Ok(())
}

fn plan(args: &SolveArgs, config: &LogicConfig, threads: usize) -> anyhow::Result<()> {
    let shards = args.shards.unwrap_or(1).max(1);
    let started = Instant::now();
    let (sample, plan) = casx_logics::sharded::plan(config, args.sample_chunks, threads)?;
    let (_, options, _) = casx_logics::sharded::setup(config)?;
    let text = casx_logics::sharded::plan_text(
        config.name(),
        &sample,
        &plan,
        options.warm_start_iterations,
        threads,
        shards,
        started.elapsed().as_secs_f64(),
    );
    crate::out!("{text}")?;
    if let Some(work) = &args.work {
        std::fs::create_dir_all(work).with_context(|| format!("creating {}", work.display()))?;
        let path = work.join("plan.txt");
        std::fs::write(&path, &text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn submit(
    args: &SolveArgs,
    config: &LogicConfig,
    work: &Path,
    out: &Path,
    shards: usize,
) -> anyhow::Result<()> {
    let mut sbatch = args.sbatch.options()?;
    if sbatch.mem.is_none() {
        let cpus = sbatch.cpus_per_task.unwrap_or(1);
        sbatch.mem = Some(casx_cluster::solve::worker_memory(config, cpus)?);
    }
    let worker = SolveWorker::new(&args.logic, work, out, args.rows_cache.as_deref())?;
    let backend = casx_cluster::Slurm {
        scripts_dir: worker.work.join("slurm"),
        worker,
        sbatch,
        default_mem: None,
        wait: args.wait,
    };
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
