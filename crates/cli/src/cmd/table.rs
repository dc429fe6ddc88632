//! `casx table`: inspect a Q table file or export it to `.npy`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use casx_mdp::QTable;
use casx_mdp::table::TableInfo;
use clap::{Args, Subcommand};

/// Subcommands of `casx table`.
#[derive(Debug, Subcommand)]
pub enum TableCommand {
    /// Print a table's axes, sizes, actions, tau values, logic hash, metadata and value range.
    Info(InfoArgs),
    /// Export a table's values (for NumPy / Julia users).
    Export(ExportArgs),
}

/// Arguments of `casx table info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The table file (`.casxq`).
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Fail unless the table was solved for this logic-configuration hash (hex, e.g. 0x1f2e...).
    #[arg(long, value_parser = parse_hash)]
    pub expect_hash: Option<u64>,
}

/// Arguments of `casx table export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The table file (`.casxq`).
    pub file: PathBuf,
    /// Write a NumPy `.npy` file of shape (n_tau, n_last_axis, ..., n_first_axis, n_actions).
    #[arg(long)]
    pub npy: PathBuf,
}

fn parse_hash(text: &str) -> Result<u64, String> {
    let digits = text.strip_prefix("0x").unwrap_or(text);
    u64::from_str_radix(digits, 16).map_err(|e| format!("`{text}` is not a hex u64: {e}"))
}

/// Run `casx table`.
pub fn run(cmd: TableCommand) -> anyhow::Result<()> {
    match cmd {
        TableCommand::Info(args) => info(args),
        TableCommand::Export(args) => export(args),
    }
}

fn open(file: &Path, expect_hash: Option<u64>) -> anyhow::Result<QTable> {
    QTable::open(file, expect_hash)
        .with_context(|| format!("opening the Q table {}", file.display()))
}

fn info(args: InfoArgs) -> anyhow::Result<()> {
    let table = open(&args.file, args.expect_hash)?;
    let info = TableInfo::of(&table, &args.file)?;
    if args.json {
        crate::outln!("{}", serde_json::to_string_pretty(&info)?)?;
    } else {
        crate::out!("{info}")?;
    }
    Ok(())
}

fn export(args: ExportArgs) -> anyhow::Result<()> {
    crate::cmd::encounters::check_output_path(&args.npy, "--npy")?;
    let table = open(&args.file, None)?;
    table.export_npy(&args.npy).with_context(|| {
        format!(
            "exporting {} to {}",
            args.file.display(),
            args.npy.display()
        )
    })?;
    crate::note!(
        "wrote {} ({} values)",
        args.npy.display(),
        table.values().len()
    );
    Ok(())
}
