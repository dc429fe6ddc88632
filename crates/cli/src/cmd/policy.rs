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

use std::path::PathBuf;

use anyhow::Context;
use casx_logics::{OnlineLogic, StatesFile};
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

/// Run `casx policy`.
pub fn run(args: PolicyArgs) -> anyhow::Result<()> {
    crate::cmd::encounters::check_output_path(&args.out, "--out")?;
    let logic = OnlineLogic::open(&args.table)?;
    let name = args.states.display().to_string();
    let file = std::fs::File::open(&args.states).with_context(|| format!("reading {name}"))?;
    let states = StatesFile::read(&logic, file, &name)?;
    let bytes = states.answers(&logic, args.raw, &name)?;
    casx_mdp::atomic::write(&args.out, &bytes)
        .with_context(|| format!("writing {}", args.out.display()))?;
    crate::note!("{} rows -> {}", states.rows.len(), args.out.display());
    Ok(())
}
