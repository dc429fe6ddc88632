//! `casx pilot-response` (being built: see the issue tracker).

use clap::Args;

/// Arguments of `casx pilot-response`.
#[derive(Debug, Args)]
pub struct PilotResponseArgs {}

/// Run `casx pilot-response`.
pub fn run(_args: PilotResponseArgs) -> anyhow::Result<()> {
    anyhow::bail!("`casx pilot-response` is not available in this build yet")
}
