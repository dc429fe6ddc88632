//! The pilot-response model's tables as `casx pilot-response` shows them (paper Table 4 and its
//! last figure): the systems compared, their rows as text, and the serialisable forms.
//!
//! The systems are the one with every dimension of the model and, when the speed dimension `S`
//! is among several, the same system without `S` (the paper's comparison).

use serde::Serialize;

use crate::Result;
use crate::pilot_response::{ResponseModel, SweepPoint, SystemResponse};

/// The systems compared: `model`, and `model` without `S` when `S` is one of several dimensions.
pub fn compared_systems(model: &ResponseModel) -> Result<Vec<ResponseModel>> {
    let mut systems = vec![model.clone()];
    if model.dimensions().len() > 1 && model.has_dimension("S") {
        systems.push(model.without("S")?);
    }
    Ok(systems)
}

/// Table 4 at one `p_none`, for JSON.
#[derive(Debug, Serialize)]
pub struct ResponseTable<'a> {
    /// The probability of no response to a dimension's advisory.
    pub p_none: f64,
    /// The model's dimensions.
    pub dimensions: &'a [String],
    /// Each system's response.
    pub systems: &'a [SystemResponse],
}

/// One system's ratio to no response against `p_none`.
#[derive(Debug, Serialize)]
pub struct SweepCurve {
    /// The system (`SVH`).
    pub system: String,
    /// Its dimensions.
    pub dimensions: Vec<String>,
    /// The points.
    pub points: Vec<SweepPoint>,
}

/// The curves of a sweep of `p_none`, for JSON.
#[derive(Debug, Serialize)]
pub struct ResponseSweep<'a> {
    /// Points per curve.
    pub steps: usize,
    /// The curves.
    pub systems: &'a [SweepCurve],
}

/// Each system's curve over `steps` values of `p_none`.
pub fn sweep_curves(systems: &[ResponseModel], steps: usize) -> Result<Vec<SweepCurve>> {
    systems
        .iter()
        .map(|s| {
            Ok(SweepCurve {
                system: s.system_name(),
                dimensions: s.dimensions().to_vec(),
                points: s.sweep(steps)?,
            })
        })
        .collect()
}

fn ratio_text(ratio: Option<f64>) -> String {
    ratio.map_or_else(|| "-".to_string(), |r| format!("{r:.4}"))
}

/// Table 4 as text: a row per response subset with each system's probability, then the totals.
pub fn table_text(p_none: f64, responses: &[SystemResponse]) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let label_width = 24;
    // Writing to a String cannot fail.
    let _ = writeln!(out, "Probabilistic pilot response, P_none = {p_none}");
    let _ = write!(out, "{:<label_width$}{:>12}", "Response", "P(NMAC)");
    for r in responses {
        let _ = write!(out, "{:>16}", format!("P({})", r.system));
    }
    out.push('\n');
    let Some(full) = responses.first() else {
        return out;
    };
    for row in &full.subsets {
        let _ = write!(out, "{:<label_width$}{:>12.3e}", row.subset, row.p_nmac);
        for r in responses {
            let cell = r
                .subsets
                .iter()
                .find(|s| s.subset == row.subset)
                .map_or_else(|| "-".to_string(), |s| format!("{:.4}", s.probability));
            let _ = write!(out, "{cell:>16}");
        }
        out.push('\n');
    }
    let _ = write!(out, "{:<label_width$}{:>12}", "Total system P(NMAC)", "-");
    for r in responses {
        let _ = write!(out, "{:>16}", format!("{:.3e}", r.total_p_nmac));
    }
    out.push('\n');
    let _ = write!(out, "{:<label_width$}{:>12}", "Total / P(NMAC | None)", "-");
    for r in responses {
        let _ = write!(out, "{:>16}", ratio_text(r.ratio_to_none));
    }
    out.push('\n');
    let _ = write!(out, "{:<label_width$}{:>12}", "P(respond to one dim.)", "-");
    for r in responses {
        let _ = write!(out, "{:>16.4}", r.p_response);
    }
    out.push('\n');
    out
}

/// The sweep as text: a row per `p_none` with each system's ratio to no response.
pub fn sweep_text(curves: &[SweepCurve]) -> String {
    use std::fmt::Write as _;
    let mut out = String::from(
        "Total system P(NMAC) / P(NMAC | None) against P_none (no response to any dimension)\n",
    );
    let _ = write!(out, "{:>8}", "P_none");
    for c in curves {
        let _ = write!(out, "{:>12}", c.system);
    }
    out.push('\n');
    let points = curves.first().map_or(0, |c| c.points.len());
    for i in 0..points {
        let _ = write!(out, "{:>8.4}", curves[0].points[i].p_none);
        for c in curves {
            let _ = write!(out, "{:>12}", ratio_text(c.points[i].ratio_to_none));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_among_several_dimensions_is_compared_without_it() {
        let model = ResponseModel::parse(crate::reference::PAPER_TABLE4_PNMAC).unwrap();
        let systems = compared_systems(&model).unwrap();
        assert_eq!(systems.len(), 2);
        assert!(!systems[1].has_dimension("S"));
        let responses: Vec<SystemResponse> =
            systems.iter().map(|s| s.evaluate(0.1).unwrap()).collect();
        let text = table_text(0.1, &responses);
        assert!(
            text.starts_with("Probabilistic pilot response, P_none = 0.1\n"),
            "{text}"
        );
        assert!(text.contains("Total / P(NMAC | None)"), "{text}");
        let curves = sweep_curves(&systems, 5).unwrap();
        let sweep = sweep_text(&curves);
        // The heading, the column names and one row per point.
        assert_eq!(sweep.lines().count(), 2 + curves[0].points.len(), "{sweep}");
    }
}
