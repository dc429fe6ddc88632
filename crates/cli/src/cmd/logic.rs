//! `casx logic` (being built: see the issue tracker).

use clap::Subcommand;

/// Subcommands of `casx logic`.
#[derive(Debug, Subcommand)]
pub enum LogicCommand {
    /// Placeholder until the subcommands land.
    Help,
}

/// Run `casx logic`.
pub fn run(_cmd: LogicCommand) -> anyhow::Result<()> {
    anyhow::bail!("`casx logic` is not available in this build yet")
}
