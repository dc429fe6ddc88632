//! The sharded solve of a logic (`casx solve --shard/--assemble/--plan`): the logic's MDP and
//! options on [`casx_mdp::sharded`], with the table stamped with the configuration's hash and
//! metadata exactly as [`crate::solve`] stamps it, so the assembled file equals the in-memory
//! solve's byte for byte.

use std::path::Path;

use casx_mdp::sharded::{self, BackupSample, Shard, ShardObserver, ShardPlan, ShardReport};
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
