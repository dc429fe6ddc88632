//! `casx table`: inspect a Q table file or export it to `.npy`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use casx_mdp::QTable;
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
    let file_bytes = std::fs::metadata(&args.file)
        .with_context(|| format!("reading the size of {}", args.file.display()))?
        .len();
    let stats = table.stats();
    let grid = table.state_grid();
    if args.json {
        let axes: Vec<serde_json::Value> = grid
            .axes()
            .iter()
            .map(|axis| match axis.cuts() {
                Some(cuts) => serde_json::json!({
                    "name": axis.name(), "kind": "continuous", "points": axis.len(), "cuts": cuts,
                }),
                None => serde_json::json!({ "name": axis.name(), "kind": "discrete", "points": axis.len() }),
            })
            .collect();
        let out = serde_json::json!({
            "file": args.file.display().to_string(),
            "file_bytes": file_bytes,
            "format_version": casx_mdp::table::FORMAT_VERSION,
            "value_type": "f32",
            "axes": axes,
            "states_per_layer": table.n_states(),
            "actions": table.action_names(),
            "tau": table.tau_values(),
            "values": {
                "count": stats.count,
                "min": finite_or_null(stats.min),
                "max": finite_or_null(stats.max),
                "mean": finite_or_null(stats.mean),
                "nan_count": stats.nan_count,
            },
            "logic_hash": format!("{:#018x}", table.logic_hash()),
            "metadata": table.metadata(),
        });
        crate::outln!("{}", serde_json::to_string_pretty(&out)?)?;
        return Ok(());
    }
    crate::outln!(
        "file:       {} ({} bytes, casx Q table v{}, f32)",
        args.file.display(),
        file_bytes,
        casx_mdp::table::FORMAT_VERSION
    )?;
    crate::outln!("axes:       {} (first varies fastest)", grid.dims())?;
    for axis in grid.axes() {
        match axis.cuts() {
            Some(cuts) => crate::outln!(
                "  {:<12} continuous {:>5} points  [{} .. {}]",
                axis.name(),
                axis.len(),
                cuts[0],
                cuts[cuts.len() - 1]
            )?,
            None => crate::outln!("  {:<12} discrete   {:>5} values", axis.name(), axis.len())?,
        }
    }
    crate::outln!("states:     {} per layer", table.n_states())?;
    crate::outln!(
        "actions:    {} ({})",
        table.n_actions(),
        table.action_names().join(", ")
    )?;
    let tau = table.tau_values();
    crate::outln!(
        "tau:        {} layers [{} .. {}]",
        tau.len(),
        tau[0],
        tau[tau.len() - 1]
    )?;
    crate::outln!(
        "values:     {} (min {}, max {}, mean {}, NaN {})",
        stats.count,
        stats.min,
        stats.max,
        stats.mean,
        stats.nan_count
    )?;
    crate::outln!("logic hash: {:#018x}", table.logic_hash())?;
    let metadata = table.metadata();
    if metadata.is_empty() {
        crate::outln!("metadata:   (none)")?;
    } else {
        crate::outln!(
            "metadata:   {} bytes, {} lines",
            metadata.len(),
            metadata.lines().count()
        )?;
        for line in metadata.lines().take(8) {
            crate::outln!("  | {line}")?;
        }
        if metadata.lines().count() > 8 {
            crate::outln!("  | ... (`casx table info --json` prints all of it)")?;
        }
    }
    Ok(())
}

fn finite_or_null(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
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
