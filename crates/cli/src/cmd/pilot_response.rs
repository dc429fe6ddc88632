//! `casx pilot-response`: the probabilistic pilot-response system model (paper Table 4 and its
//! last figure).
//!
//! The systems evaluated are the one with every dimension named in `--pnmac` and, when a dimension
//! `S` (speed) is among several, the same system without `S` (the paper's comparison).

use std::io::Write as _;

use anyhow::Context as _;
use casx_metrics::reference::PAPER_TABLE4_PNMAC;
use casx_metrics::{ResponseModel, SweepPoint, SystemResponse};
use clap::Args;
use serde::Serialize;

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

/// The table output in JSON.
#[derive(Serialize)]
struct TableOutput<'a> {
    p_none: f64,
    dimensions: &'a [String],
    systems: &'a [SystemResponse],
}

/// One system's curve in JSON.
#[derive(Serialize)]
struct SweepCurve {
    system: String,
    dimensions: Vec<String>,
    points: Vec<SweepPoint>,
}

/// The sweep output in JSON.
#[derive(Serialize)]
struct SweepOutput<'a> {
    steps: usize,
    systems: &'a [SweepCurve],
}

/// The full system and, when it has a dimension `S` among others, the system without `S`.
fn systems(model: &ResponseModel) -> anyhow::Result<Vec<ResponseModel>> {
    let mut systems = vec![model.clone()];
    if model.dimensions().len() > 1 && model.has_dimension("S") {
        systems.push(model.without("S")?);
    }
    Ok(systems)
}

/// Run `casx pilot-response`.
pub fn run(args: PilotResponseArgs) -> anyhow::Result<()> {
    let model = ResponseModel::parse(&args.pnmac).context("reading --pnmac")?;
    let systems = systems(&model)?;
    let mut out = std::io::stdout().lock();
    if args.sweep {
        let curves = systems
            .iter()
            .map(|s| {
                Ok(SweepCurve {
                    system: s.system_name(),
                    dimensions: s.dimensions().to_vec(),
                    points: s.sweep(args.steps)?,
                })
            })
            .collect::<anyhow::Result<Vec<_>>>()
            .context("--steps")?;
        if args.json {
            let text = serde_json::to_string_pretty(&SweepOutput {
                steps: args.steps,
                systems: &curves,
            })?;
            // Written as text so a closed pipe surfaces as an io::Error (not an error).
            writeln!(out, "{text}")?;
        } else {
            write_sweep(&mut out, &curves)?;
        }
    } else {
        let responses = systems
            .iter()
            .map(|s| s.evaluate(args.p_none))
            .collect::<Result<Vec<_>, _>>()
            .context("--p-none")?;
        if args.json {
            let text = serde_json::to_string_pretty(&TableOutput {
                p_none: args.p_none,
                dimensions: model.dimensions(),
                systems: &responses,
            })?;
            writeln!(out, "{text}")?;
        } else {
            write_table(&mut out, args.p_none, &responses)?;
        }
    }
    out.flush()?;
    Ok(())
}

fn ratio_text(ratio: Option<f64>) -> String {
    ratio.map_or_else(|| "-".to_string(), |r| format!("{r:.4}"))
}

/// The paper's Table 4 layout: one row per subset of the full system, one probability column per
/// system.
fn write_table(
    out: &mut impl std::io::Write,
    p_none: f64,
    responses: &[SystemResponse],
) -> std::io::Result<()> {
    writeln!(out, "Probabilistic pilot response, P_none = {p_none}")?;
    let label_width = 24;
    write!(out, "{:<label_width$}{:>12}", "Response", "P(NMAC)")?;
    for r in responses {
        write!(out, "{:>16}", format!("P({})", r.system))?;
    }
    writeln!(out)?;
    let Some(full) = responses.first() else {
        return Ok(());
    };
    for row in &full.subsets {
        write!(out, "{:<label_width$}{:>12.3e}", row.subset, row.p_nmac)?;
        for r in responses {
            let cell = r
                .subsets
                .iter()
                .find(|s| s.subset == row.subset)
                .map_or_else(|| "-".to_string(), |s| format!("{:.4}", s.probability));
            write!(out, "{cell:>16}")?;
        }
        writeln!(out)?;
    }
    write!(out, "{:<label_width$}{:>12}", "Total system P(NMAC)", "-")?;
    for r in responses {
        write!(out, "{:>16}", format!("{:.3e}", r.total_p_nmac))?;
    }
    writeln!(out)?;
    write!(out, "{:<label_width$}{:>12}", "Total / P(NMAC | None)", "-")?;
    for r in responses {
        write!(out, "{:>16}", ratio_text(r.ratio_to_none))?;
    }
    writeln!(out)?;
    write!(out, "{:<label_width$}{:>12}", "P(respond to one dim.)", "-")?;
    for r in responses {
        write!(out, "{:>16.4}", r.p_response)?;
    }
    writeln!(out)
}

/// Columns: P_none, then total / P(NMAC | None) of each system.
fn write_sweep(out: &mut impl std::io::Write, curves: &[SweepCurve]) -> std::io::Result<()> {
    writeln!(
        out,
        "Total system P(NMAC) / P(NMAC | None) against P_none (no response to any dimension)"
    )?;
    write!(out, "{:>8}", "P_none")?;
    for c in curves {
        write!(out, "{:>12}", c.system)?;
    }
    writeln!(out)?;
    let points = curves.first().map_or(0, |c| c.points.len());
    for i in 0..points {
        write!(out, "{:>8.4}", curves[0].points[i].p_none)?;
        for c in curves {
            write!(out, "{:>12}", ratio_text(c.points[i].ratio_to_none))?;
        }
        writeln!(out)?;
    }
    Ok(())
}
