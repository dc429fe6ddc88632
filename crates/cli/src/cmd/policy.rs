//! `casx policy`: advisories and Q values of a solved table for many states at once.
//!
//! Input columns (any order, extra columns are kept): speed and horizontal tables
//! `r_ft,theta_rad,psi_rad,v_own_fps,v_int_fps,tau_s,prev_adv`; vertical tables
//! `h_ft,v_own_fps,v_int_fps,tau_s,prev_adv` (vertical rates). Output: the input rows in order
//! plus `advisory` and one `q_<ACTION>` column per action. Continuous values, tau included, are
//! interpolated (clamped at the grid edges; speeds above the grid maximum are scaled into it as
//! online). Each row is looked up as the online logic looks up one belief sample, with the
//! table's `[online]` settings: the similar-speed blend, and the alert threshold on a first
//! alert (`prev_adv` COC). A `tau_s` beyond the last layer, or a speed or horizontal range beyond
//! the last range cut, is no threat: the advisory is COC and the Q columns are the plain lookup
//! (the last layer for tau). The vertical miss-distance gate needs the horizontal motion, which a
//! vertical row does not have, so it does not apply. `--raw` gives the plain lookup and argmax
//! of the table alone.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use casx_logics::{OnlineLogic, PolicyQuery, policy_columns};
use clap::Args;

/// Arguments of `casx policy`.
#[derive(Debug, Args)]
pub struct PolicyArgs {
    /// A Q table written by `casx solve`.
    #[arg(long, value_name = "FILE")]
    pub table: PathBuf,
    /// Input CSV of states (see `casx policy --help` for the columns).
    #[arg(long, value_name = "IN.csv")]
    pub states: PathBuf,
    /// Output CSV (written only when every row is valid).
    #[arg(long, value_name = "OUT.csv")]
    pub out: PathBuf,
    /// The table alone: plain interpolation and argmax, without the `[online]` settings
    /// (similar-speed blend, alert threshold); COC beyond the last tau layer.
    #[arg(long)]
    pub raw: bool,
}

const MAX_REPORTED: usize = 20;

/// Parse one row into a checked query or say what is wrong (the checks are the library's,
/// shared with the Python package).
fn parse_row(
    logic: &OnlineLogic,
    idx: &[usize],
    record: &csv::StringRecord,
) -> Result<PolicyQuery, String> {
    let cols = policy_columns(logic.dimension());
    let mut numbers = [0.0f64; 6];
    for (k, (&name, &i)) in cols.iter().zip(idx).enumerate().take(cols.len() - 1) {
        let text = record.get(i).unwrap_or("").trim();
        numbers[k] = text
            .parse()
            .map_err(|_| format!("column `{name}`: `{text}` is not a number"))?;
    }
    let prev_text = record.get(idx[cols.len() - 1]).unwrap_or("").trim();
    let prev = logic.advisory_index(prev_text).ok_or_else(|| {
        let names: Vec<&str> = logic.advisories().iter().map(|a| a.name.as_str()).collect();
        format!(
            "column `prev_adv`: `{prev_text}` is not an action of this table ({})",
            names.join(", ")
        )
    })?;
    PolicyQuery::new(logic.dimension(), &numbers[..cols.len() - 1], prev)
}

/// Reads a states CSV for `logic` (`name` names it in errors): its header and every row as a
/// checked query; a missing column or any invalid row is an error listing the rows (up to
/// 20) with their line numbers, and nothing is returned.
pub fn read_states(
    logic: &OnlineLogic,
    input: impl std::io::Read,
    name: &str,
) -> anyhow::Result<(csv::StringRecord, Vec<(csv::StringRecord, PolicyQuery)>)> {
    let cols = policy_columns(logic.dimension());
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::Headers)
        .from_reader(input);
    let headers = reader
        .headers()
        .with_context(|| format!("reading the header of {name}"))?
        .clone();
    let mut idx = Vec::with_capacity(cols.len());
    for column in cols {
        let i = headers.iter().position(|h| h == *column).with_context(|| {
            format!(
                "{name}: missing column `{column}`; a {:?} table needs the columns {}",
                logic.dimension(),
                cols.join(",")
            )
        })?;
        idx.push(i);
    }
    let mut errors = Vec::new();
    let mut rows = Vec::new();
    for result in reader.records() {
        match result {
            Ok(record) => {
                let line = record.position().map_or(0, |p| p.line());
                match parse_row(logic, &idx, &record) {
                    Ok(parsed) => rows.push((record, parsed)),
                    Err(e) => errors.push(format!("line {line}: {e}")),
                }
            }
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line());
                errors.push(format!("line {line}: malformed CSV row: {e}"));
            }
        }
    }
    if !errors.is_empty() {
        let shown = errors
            .iter()
            .take(MAX_REPORTED)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n  ");
        let more = errors.len().saturating_sub(MAX_REPORTED);
        anyhow::bail!(
            "{name}: {} invalid row(s), nothing written:\n  {shown}{}",
            errors.len(),
            if more > 0 {
                format!("\n  ... and {more} more")
            } else {
                String::new()
            }
        );
    }
    Ok((headers, rows))
}

/// Run `casx policy`.
pub fn run(args: PolicyArgs) -> anyhow::Result<()> {
    crate::cmd::encounters::check_output_path(&args.out, "--out")?;
    let logic = OnlineLogic::open(&args.table)?;
    let file = std::fs::File::open(&args.states)
        .with_context(|| format!("reading {}", args.states.display()))?;
    let (headers, rows) = read_states(&logic, file, &args.states.display().to_string())?;
    let n_actions = logic.n_actions();
    let mut out_header = headers.clone();
    out_header.push_field("advisory");
    for a in logic.advisories() {
        out_header.push_field(&format!("q_{}", a.name));
    }
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(&out_header)?;
    let mut q = vec![0.0; n_actions];
    for (record, query) in &rows {
        let advisory = logic.policy(query, args.raw, &mut q);
        let mut out = record.clone();
        out.push_field(&logic.advisories()[advisory].name);
        for v in &q {
            out.push_field(&format!("{v}"));
        }
        writer.write_record(&out)?;
    }
    let bytes = writer.into_inner().context("finishing the CSV")?;
    let dir = match args.out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(&dir)
        .with_context(|| format!("creating a file in {}", dir.display()))?;
    tmp.write_all(&bytes)?;
    tmp.persist(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    crate::note!("{} rows -> {}", rows.len(), args.out.display());
    Ok(())
}
