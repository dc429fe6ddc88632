//! `casx merge`: join the per-encounter CSV files of a sharded simulation into exactly the file
//! an unsharded run writes (rows in index order), with its summary.

use crate::cmd::simulate::{report_summary, write_atomically};
use casx_study::shards::{join, merged_summary, read_shards, shards_run};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `casx merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The merged CSV to write (its summary goes to `<stem>.summary.json` beside it).
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
    /// The shards' CSV files, in any order.
    #[arg(value_name = "SHARD.csv", required = true)]
    pub shards: Vec<PathBuf>,
}

/// Run `casx merge`.
pub fn run(args: MergeArgs) -> anyhow::Result<()> {
    crate::cmd::encounters::check_output_path(&args.out, "--out")?;
    let files = read_shards(&args.shards)?;
    let (merged, rows) = join(&files)?;
    // The shards' summaries are checked before the merged file is written.
    let run = shards_run(&files, rows)?;
    write_atomically(&args.out, merged.as_bytes())?;
    let records = casx_sim::read_records(&args.out)?;
    let summary = merged_summary(run, &records)?;
    casx_sweep::simulation::write_summary(&args.out, &summary)?;
    report_summary(&args.out, &summary)
}
