//! `casx pilot-response`: the probabilistic pilot-response system model (paper Table 4 and its
//! last figure).
//!
//! The systems evaluated are the one with every dimension named in `--pnmac` and, when a dimension
//! `S` (speed) is among several, the same system without `S` (the paper's comparison).

use std::io::Write as _;

use anyhow::Context as _;
use casx_metrics::ResponseModel;
use casx_metrics::reference::PAPER_TABLE4_PNMAC;
use casx_metrics::response_tables::{
    ResponseSweep, ResponseTable, compared_systems, sweep_curves, sweep_text, table_text,
};
use clap::Args;

/// Arguments of `casx pilot-response`.
#[derive(Debug, Args)]
pub struct PilotResponseArgs {
    /// Probability that the pilot responds to no advisory dimension.
    #[arg(long, default_value_t = 0.1, value_name = "P")]
    p_none: f64,
    /// P(NMAC) given each responded subset of dimensions, comma separated: `None=..` for no
    /// response, then names joined with `+` in any order (S+H = H+S). Every subset of the
    /// dimensions named needs a value. The default is the paper's Table 4.
    #[arg(long, value_name = "LIST", default_value = PAPER_TABLE4_PNMAC)]
    pnmac: String,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Sweep P_none from 0 to 1 and print total system P(NMAC) over P(NMAC | None) (the paper's
    /// last figure) instead of the table at --p-none.
    #[arg(long)]
    sweep: bool,
    /// Number of sweep intervals (steps + 1 points).
    #[arg(long, default_value_t = 200, requires = "sweep", value_name = "N")]
    steps: usize,
}

/// Run `casx pilot-response`.
pub fn run(args: PilotResponseArgs) -> anyhow::Result<()> {
    let model = ResponseModel::parse(&args.pnmac).context("reading --pnmac")?;
    let systems = compared_systems(&model)?;
    let mut out = std::io::stdout().lock();
    // Written as text so a closed pipe surfaces as an io::Error (not an error).
    if args.sweep {
        let curves = sweep_curves(&systems, args.steps).context("--steps")?;
        if args.json {
            let text = serde_json::to_string_pretty(&ResponseSweep {
                steps: args.steps,
                systems: &curves,
            })?;
            writeln!(out, "{text}")?;
        } else {
            write!(out, "{}", sweep_text(&curves))?;
        }
    } else {
        let responses = systems
            .iter()
            .map(|s| s.evaluate(args.p_none))
            .collect::<Result<Vec<_>, _>>()
            .context("--p-none")?;
        if args.json {
            let text = serde_json::to_string_pretty(&ResponseTable {
                p_none: args.p_none,
                dimensions: model.dimensions(),
                systems: &responses,
            })?;
            writeln!(out, "{text}")?;
        } else {
            write!(out, "{}", table_text(args.p_none, &responses))?;
        }
    }
    out.flush()?;
    Ok(())
}
