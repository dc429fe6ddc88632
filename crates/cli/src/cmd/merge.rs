//! `casx merge` (being built: see the issue tracker).

use clap::Args;

/// Arguments of `casx merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {}

/// Run `casx merge`.
pub fn run(_args: MergeArgs) -> anyhow::Result<()> {
    anyhow::bail!("`casx merge` is not available in this build yet")
}
