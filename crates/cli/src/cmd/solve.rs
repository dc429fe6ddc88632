//! `casx solve` (being built: see the issue tracker).

use clap::Args;

/// Arguments of `casx solve`.
#[derive(Debug, Args)]
pub struct SolveArgs {}

/// Run `casx solve`.
pub fn run(_args: SolveArgs) -> anyhow::Result<()> {
    anyhow::bail!("`casx solve` is not available in this build yet")
}
