//! `casx table` (being built: see the issue tracker).

use clap::Subcommand;

/// Subcommands of `casx table`.
#[derive(Debug, Subcommand)]
pub enum TableCommand {
    /// Placeholder until the subcommands land.
    Help,
}

/// Run `casx table`.
pub fn run(_cmd: TableCommand) -> anyhow::Result<()> {
    anyhow::bail!("`casx table` is not available in this build yet")
}
