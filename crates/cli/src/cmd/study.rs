//! `casx study` (being built: see the issue tracker).

use clap::Args;

/// Arguments of `casx study`.
#[derive(Debug, Args)]
pub struct StudyArgs {}

/// Run `casx study`.
pub fn run(_args: StudyArgs) -> anyhow::Result<()> {
    anyhow::bail!("`casx study` is not available in this build yet")
}
