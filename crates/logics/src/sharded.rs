//! The sharded solve of a logic (`casx solve --shard/--assemble/--plan`): the logic's MDP and
//! options on [`casx_mdp::sharded`], with the table stamped with the configuration's hash and
//! metadata exactly as [`crate::solve`] stamps it, so the assembled file equals the in-memory
//! solve's byte for byte.

use std::path::Path;

use casx_mdp::memory::gib;
use casx_mdp::sharded::{
    self, BackupSample, RowsCacheUse, Shard, ShardObserver, ShardPlan, ShardReport,
};
use casx_mdp::solver::SolveOptions;
use casx_mdp::table::TableHeader;

use crate::config::LogicConfig;
use crate::error::{LogicsError, Result};
use crate::{LogicMdp, solve_options};

fn mdp_err(config: &LogicConfig, doing: &str) -> impl Fn(casx_mdp::MdpError) -> LogicsError {
    let context = format!("{doing} logic `{}`", config.name());
    move |e| LogicsError::Mdp {
        context: context.clone(),
        message: e.to_string(),
    }
}

/// The MDP, the solver options and the header of the table a sharded solve of `config` makes.
pub fn setup(config: &LogicConfig) -> Result<(LogicMdp, SolveOptions, TableHeader)> {
    let mdp = LogicMdp::new(config)?;
    let options = solve_options(config, u64::MAX);
    let header = sharded::table_header(
        &mdp,
        &options,
        config.config_hash(),
        &config.table_metadata(),
    );
    Ok((mdp, options, header))
}

/// Create the work directory of a sharded solve of `config`, or check that it is this solve's.
pub fn prepare(config: &LogicConfig, work: &Path) -> Result<()> {
    let (_, options, header) = setup(config)?;
    sharded::prepare_work_dir(&header, &options, work)
        .map_err(mdp_err(config, "preparing the work directory of"))
}

/// Run one worker: `shard` of step `step` in the work directory `work`.
pub fn solve_shard<O: ShardObserver>(
    config: &LogicConfig,
    work: &Path,
    step: usize,
    shard: Shard,
    observer: &mut O,
) -> Result<ShardReport> {
    let (mdp, options, header) = setup(config)?;
    sharded::solve_shard(&mdp, &options, &header, work, step, shard, observer)
        .map_err(mdp_err(config, "solving a shard of"))
}

/// [`solve_shard`] with the rows cache directory `rows_cache` (see
/// [`casx_mdp::sharded::solve_shard_cached`]): rows read from it when this shard's file exists,
/// built and written to it when not.
pub fn solve_shard_cached<O: ShardObserver>(
    config: &LogicConfig,
    work: &Path,
    step: usize,
    shard: Shard,
    rows_cache: Option<&Path>,
    observer: &mut O,
) -> Result<ShardReport> {
    let (mdp, options, header) = setup(config)?;
    sharded::solve_shard_cached(
        &mdp, &options, &header, work, step, shard, rows_cache, observer,
    )
    .map_err(mdp_err(config, "solving a shard of"))
}

/// Join the finished layers in `work` into the table file `out`.
pub fn assemble(config: &LogicConfig, work: &Path, out: &Path) -> Result<()> {
    let (_, options, header) = setup(config)?;
    sharded::assemble(&header, &options, work, out).map_err(mdp_err(config, "assembling"))
}

/// Time real backups of `sample_chunks` chunks of `config` and plan a sharded solve with
/// workers of `threads_per_worker` threads.
pub fn plan(
    config: &LogicConfig,
    sample_chunks: usize,
    threads_per_worker: usize,
) -> Result<(BackupSample, ShardPlan)> {
    let (mdp, options, _) = setup(config)?;
    let err = mdp_err(config, "planning");
    let sample = sharded::measure_backups(&mdp, &options, sample_chunks).map_err(&err)?;
    let plan = sharded::plan(&mdp, &options, &sample, threads_per_worker).map_err(&err)?;
    Ok((sample, plan))
}

/// Write the successor structure and rewards of `config`'s MDP as `.npy` CSR arrays into `dir`
/// (see [`casx_mdp::export`]), for comparisons with outside solvers.
pub fn export_structure(
    config: &LogicConfig,
    dir: &Path,
) -> Result<casx_mdp::export::ExportSummary> {
    let (mdp, options, _) = setup(config)?;
    casx_mdp::export::export_structure(&mdp, &options, dir)
        .map_err(mdp_err(config, "exporting the structure of"))
}

/// Remove the step files of `work` that nothing needs any more (every step directory when
/// `assembled`: the caller has just written the table); see [`casx_mdp::sharded::clean`].
pub fn clean(
    config: &LogicConfig,
    work: &Path,
    assembled: bool,
) -> Result<casx_mdp::sharded::CleanReport> {
    let (_, options, header) = setup(config)?;
    sharded::clean(&header, &options, work, assembled)
        .map_err(mdp_err(config, "cleaning the work directory of"))
}

/// What [`clean`] did, as one line: the directories (`assembled`) or values files removed from
/// `work` and the space freed.
pub fn clean_text(work: &Path, report: &casx_mdp::sharded::CleanReport, assembled: bool) -> String {
    format!(
        "cleaned {}: removed {} {} ({:.2} GiB)",
        work.display(),
        report.removed.len(),
        if assembled {
            "step directories"
        } else {
            "values files of steps the next step has read"
        },
        gib(report.freed_bytes)
    )
}

/// `casx solve --plan`'s report: the measured backups, and the memory, disk and time of a sharded
/// solve of `config_name` on `shards` workers of `threads` threads each.
pub fn plan_text(
    config_name: &str,
    sample: &BackupSample,
    plan: &ShardPlan,
    warm_start_iterations: usize,
    threads: usize,
    shards: usize,
    measured_seconds: f64,
) -> String {
    let per_state = sample.streaming_seconds_per_state();
    let core_seconds = plan.core_hours * 3600.0;
    let wall = core_seconds / (shards * threads) as f64;
    let warm = warm_start_iterations;
    let mut text = String::new();
    text.push_str(&format!(
        "plan for {}: {} states x {} actions, {} steps ({} warm-up iterations: --layer 0..{}; {} tau layers: --layer {}..{})\n",
        config_name,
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
        measured_seconds,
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
    text
}

/// One shard worker's report line: what it solved, how fast, its peak memory (`peak`, as the
/// caller measured it) and its use of the rows cache.
pub fn shard_report_text(
    config_name: &str,
    step: usize,
    shard: Shard,
    report: &ShardReport,
    peak: &str,
) -> String {
    let rows = match &report.rows_cache {
        RowsCacheUse::Off => String::new(),
        RowsCacheUse::Written {
            path,
            bytes,
            stale_files_removed,
            stale_bytes_removed,
        } => {
            let stale = if *stale_files_removed > 0 {
                format!(
                    "; removed {stale_files_removed} temporary file(s) of killed writers of it ({:.3} GiB)",
                    gib(*stale_bytes_removed)
                )
            } else {
                String::new()
            };
            format!(
                "; rows cache written to {} ({:.3} GiB){stale}",
                path.display(),
                gib(*bytes)
            )
        }
        RowsCacheUse::Read { path, bytes } => {
            format!(
                "; rows read from the rows cache {} ({:.3} GiB)",
                path.display(),
                gib(*bytes)
            )
        }
    };
    format!(
        "{} step {step} shard {}/{}: states {}..{}, {} in {:.2} s ({:.3e} successor-corner updates/s; previous step checked in {:.2} s), peak memory {peak}{rows}",
        config_name,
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
    )
}

/// Seconds as `H:MM:SS`.
fn hms(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
}

#[cfg(test)]
mod report_tests {
    use super::hms;

    #[test]
    fn hms_rounds_and_clamps() {
        assert_eq!(hms(0.0), "0:00:00");
        assert_eq!(hms(-5.0), "0:00:00");
        assert_eq!(hms(59.6), "0:01:00");
        assert_eq!(hms(3.0 * 3600.0 + 61.0), "3:01:01");
    }
}
