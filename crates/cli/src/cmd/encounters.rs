//! `casx encounters` (being built: see the issue tracker).

use clap::Subcommand;

/// Subcommands of `casx encounters`.
#[derive(Debug, Subcommand)]
pub enum EncountersCommand {
    /// Placeholder until the subcommands land.
    Help,
}

/// Run `casx encounters`.
pub fn run(_cmd: EncountersCommand) -> anyhow::Result<()> {
    anyhow::bail!("`casx encounters` is not available in this build yet")
}
