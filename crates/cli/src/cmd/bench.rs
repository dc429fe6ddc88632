//! `casx bench` (being built: see the issue tracker).

use clap::Args;

/// Arguments of `casx bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {}

/// Run `casx bench`.
pub fn run(_args: BenchArgs) -> anyhow::Result<()> {
    anyhow::bail!("`casx bench` is not available in this build yet")
}
