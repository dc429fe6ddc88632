//! The sharded modes of `casx solve`: one worker, the assembly, the plan, and a whole sharded
//! solve (`casx_cluster::solve`'s graph) in this process (`--backend local`) or as Slurm job
//! arrays (`--backend slurm`).

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use casx_logics::LogicConfig;
use casx_mdp::sharded::{self, Shard, ShardObserver};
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

fn hms(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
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
    let rows = match report.rows_cache {
        sharded::RowsCacheUse::Off => String::new(),
        sharded::RowsCacheUse::Written {
            path,
            bytes,
            stale_files_removed,
            stale_bytes_removed,
        } => {
            let stale = if stale_files_removed > 0 {
                format!(
                    "; removed {stale_files_removed} temporary file(s) of killed writers of it ({:.3} GiB)",
                    gib(stale_bytes_removed)
                )
            } else {
                String::new()
            };
            format!(
                "; rows cache written to {} ({:.3} GiB){stale}",
                path.display(),
                gib(bytes)
            )
        }
        sharded::RowsCacheUse::Read { path, bytes } => {
            format!(
                "; rows read from the rows cache {} ({:.3} GiB)",
                path.display(),
                gib(bytes)
            )
        }
    };
    let peak = proc_kb("/proc/self/status", "VmHWM:")
        .map_or("unknown".to_string(), |b| format!("{:.2} GiB", gib(b)));
    crate::outln!(
        "{} step {step} shard {}/{}: states {}..{}, {} in {:.2} s ({:.3e} successor-corner updates/s; previous step checked in {:.2} s), peak memory {peak}{rows}",
        config.name(),
        shard.index,
        shard.count,
        report.states.start,
        report.states.end,
        if report.verified_existing {
            "already solved: recomputed, the same bytes as its marker and its files"
        } else {
            "solved"
        },
        report.elapsed.as_secs_f64(),
        report.updates as f64 / report.elapsed.as_secs_f64().max(1e-9),
        report.input_elapsed.as_secs_f64(),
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
    let per_state = sample.streaming_seconds_per_state();
    let core_seconds = plan.core_hours * 3600.0;
    let wall = core_seconds / (shards * threads) as f64;
    let warm = options.warm_start_iterations;
    let mut text = String::new();
    text.push_str(&format!(
        "plan for {}: {} states x {} actions, {} steps ({} warm-up iterations: --layer 0..{}; {} tau layers: --layer {}..{})\n",
        config.name(),
        sample.n_states,
        sample.n_actions,
        plan.steps,
        warm,
        warm.saturating_sub(1),
        plan.layers,
        warm,
        plan.steps - 1
    ));
    text.push_str(&format!(
        "measured: {} chunks ({} states) on one thread in {:.2} s: build {:.3e} s/state, backup with rewards {:.3e} s/state (in-memory backup, rewards cached: {:.3e}) ({:.1} successor-corner updates per state, {:.1} entries per row)\n",
        sample.chunks,
        sample.states,
        started.elapsed().as_secs_f64(),
        sample.build_seconds_per_state,
        sample.streaming_backup_seconds_per_state,
        sample.backup_seconds_per_state,
        sample.updates_per_state,
        sample.entries_per_row
    ));
    text.push_str(&format!(
        "memory per worker ({threads} threads): {:.2} GiB (previous layer's values {:.2} GiB memory-mapped, shared by the workers of one node); in-memory solve instead: {:.2} GiB\n",
        gib(plan.worker_memory_bytes),
        gib(8 * sample.n_states as u64),
        gib(plan.in_memory_bytes)
    ));
    text.push_str(&format!(
        "disk: work directory {:.2} GiB (every step's values and the layers' Q rows), table {:.2} GiB\n",
        gib(plan.work_disk_bytes),
        gib(plan.table_bytes)
    ));
    text.push_str(&format!(
        "rows cache (--rows-cache, node-local scratch): {:.2} GiB per worker at {shards} shards, {:.2} GiB in all ({:.0} bytes per state, measured); with it {:.3e} core-seconds per state and step over the whole solve, {:.2} core-hours in all (the first step builds and writes, the others read); writing adds {:.2} GiB to a worker's memory\n",
        gib(plan.rows_cache_bytes_per_worker(shards)),
        gib(plan.rows_cache_bytes),
        sample.rows_cache_bytes_per_state,
        sample.amortised_cached_seconds_per_state,
        plan.core_hours_with_rows_cache,
        gib(plan.rows_cache_write_memory_bytes)
    ));
    text.push_str(&format!(
        "compute: {:.3e} core-seconds per state and step, {:.2} core-hours in all; wall time with {shards} workers x {threads} threads: {} (compute only; add the check of each previous layer, one sequential read of {:.2} GiB per worker and step)\n",
        per_state,
        plan.core_hours,
        hms(wall),
        gib(8 * sample.n_states as u64)
    ));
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
