//! `casx policy` (being built: see the issue tracker).

use clap::Args;

/// Arguments of `casx policy`.
#[derive(Debug, Args)]
pub struct PolicyArgs {}

/// Run `casx policy`.
pub fn run(_args: PolicyArgs) -> anyhow::Result<()> {
    anyhow::bail!("`casx policy` is not available in this build yet")
}
