//! The sharded modes of `casx solve`: one worker, the assembly, the plan, and a whole sharded
//! solve in this process (`--backend local`) or as Slurm job arrays (`--backend slurm`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use casx_logics::LogicConfig;
use casx_mdp::sharded::{self, Shard, ShardObserver};
use indicatif::ProgressBar;

use super::solve::{SolveArgs, gib, proc_kb};
use crate::slurm::{self, SbatchOptions};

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
    let (_, options, _) = casx_logics::sharded::setup(config)?;
    let steps = sharded::step_count(&options);
    let bar = crate::progress::bar(
        (steps * shards) as u64,
        &format!("sharded solve {}", config.name()),
    );
    let started = Instant::now();
    for step in 0..steps {
        for index in 0..shards {
            let shard = Shard {
                index,
                count: shards,
            };
            casx_logics::sharded::solve_shard_cached(
                config,
                work,
                step,
                shard,
                rows_cache,
                &mut casx_mdp::solver::NoObserver,
            )?;
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    casx_logics::sharded::assemble(config, work, out)?;
    crate::outln!(
        "solved {} sharded: {steps} steps x {shards} shards in {:.2} s, {} threads -> {}",
        config.name(),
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

/// The first `error:` line in the job logs (in file-name order: the earliest step first).
fn first_error(logs: &Path) -> Option<(PathBuf, String)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(logs)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    files.sort();
    files.into_iter().find_map(|path| {
        let text = std::fs::read_to_string(&path).ok()?;
        let line = text.lines().find(|l| l.starts_with("error:"))?.to_string();
        Some((path, line))
    })
}

/// The `--logic` argument as the job scripts must give it: a preset name as is, a file by its
/// absolute path.
fn logic_argument(logic: &str) -> anyhow::Result<String> {
    if casx_logics::presets::preset(logic).is_ok() {
        return Ok(logic.to_string());
    }
    let path = std::fs::canonicalize(logic).with_context(|| format!("locating {logic}"))?;
    Ok(path.to_string_lossy().into_owned())
}

fn absolute(path: &Path) -> anyhow::Result<PathBuf> {
    Ok(if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()?.join(path)
    })
}

fn submit(
    args: &SolveArgs,
    config: &LogicConfig,
    work: &Path,
    out: &Path,
    shards: usize,
) -> anyhow::Result<()> {
    let mut options = args.sbatch.options()?;
    let cpus = options.cpus_per_task.unwrap_or(1);
    if options.mem.is_none() {
        let (_, plan) = casx_logics::sharded::plan(config, 2, cpus)?;
        options.mem = Some(format!("{}M", plan.worker_memory_bytes.div_ceil(1 << 20)));
    }
    casx_logics::sharded::prepare(config, work)?;
    let work = std::fs::canonicalize(work)?;
    let out = absolute(out)?;
    let scripts_dir = work.join("slurm");
    let logs = scripts_dir.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let casx = std::env::current_exe().context("locating the casx binary")?;
    let casx = slurm::shell_quote(&casx.to_string_lossy());
    let logic = slurm::shell_quote(&logic_argument(&args.logic)?);
    let work_q = slurm::shell_quote(&work.to_string_lossy());
    let (_, solve_options, _) = casx_logics::sharded::setup(config)?;
    let steps = sharded::step_count(&solve_options);
    // Passed as given: a node-local directory (the same path on every node). Slurm does not
    // keep an array task on one node from step to step, so a task that lands elsewhere finds no
    // file and rebuilds it (one step's row build), never a wrong one.
    let rows_cache = match &args.rows_cache {
        Some(dir) => format!(
            " --rows-cache {}",
            slurm::shell_quote(&absolute(dir)?.to_string_lossy())
        ),
        None => String::new(),
    };
    let mut scripts = Vec::with_capacity(steps + 1);
    for step in 0..steps {
        let command = format!(
            "exec {casx} solve --logic {logic} --shard \"${{SLURM_ARRAY_TASK_ID}}/{shards}\" --layer {step} --work {work_q}{rows_cache} --threads \"${{SLURM_CPUS_PER_TASK:-1}}\""
        );
        scripts.push(slurm::write_script(
            &scripts_dir.join(format!("step-{step:04}.sbatch")),
            &format!("casx-{}-{step}", config.name()),
            Some(shards),
            &logs.join(format!("step-{step:04}-%a.log")),
            &options,
            &command,
        )?);
    }
    let assemble_options = SbatchOptions {
        cpus_per_task: Some(1),
        ..options.clone()
    };
    let command = format!(
        "exec {casx} solve --logic {logic} --assemble --work {work_q} --out {}",
        slurm::shell_quote(&out.to_string_lossy())
    );
    scripts.push(slurm::write_script(
        &scripts_dir.join("assemble.sbatch"),
        &format!("casx-{}-assemble", config.name()),
        None,
        &logs.join("assemble.log"),
        &assemble_options,
        &command,
    )?);
    let chain: Vec<(slurm::JobScript, Vec<usize>)> = scripts
        .iter()
        .enumerate()
        .map(|(i, s)| (s.clone(), i.checked_sub(1).into_iter().collect()))
        .collect();
    let submit_sh = slurm::write_submit_script(&scripts_dir, &chain)?;
    crate::note!(
        "{} job scripts in {} (resubmit with {})",
        scripts.len(),
        scripts_dir.display(),
        submit_sh.display()
    );
    let started = Instant::now();
    let ids = slurm::submit_chain(&scripts, args.wait)?;
    std::fs::write(scripts_dir.join("jobs.txt"), ids.join("\n") + "\n")
        .with_context(|| format!("writing {}", scripts_dir.join("jobs.txt").display()))?;
    if args.wait {
        if !out.is_file() {
            anyhow::bail!(
                "the Slurm chain ended without {} (the assembly job {} was cancelled or failed){}",
                out.display(),
                ids.last().expect("jobs"),
                first_error(&logs).map_or(String::new(), |(log, line)| format!(
                    ": {} says `{line}`",
                    log.display()
                ))
            );
        }
        crate::outln!(
            "solved {} on Slurm: {steps} job arrays x {shards} tasks + assembly in {:.1} s -> {}",
            config.name(),
            started.elapsed().as_secs_f64(),
            out.display()
        )?;
    } else {
        crate::outln!(
            "submitted {} jobs for {}; the table will be {} (assembly job {})",
            ids.len(),
            config.name(),
            out.display(),
            ids.last().expect("jobs")
        )?;
    }
    Ok(())
}
