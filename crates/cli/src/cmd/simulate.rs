//! `casx simulate` (being built: see the issue tracker).

use clap::Args;

/// Arguments of `casx simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {}

/// Run `casx simulate`.
pub fn run(_args: SimulateArgs) -> anyhow::Result<()> {
    anyhow::bail!("`casx simulate` is not available in this build yet")
}
