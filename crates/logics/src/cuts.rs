//! Cut points of one grid axis as written in a configuration: an explicit list, or Julia
//! `LinRange` pieces computed bit-for-bit the way Julia does (the reference configurations'
//! cut points come from `LinRange`, and a few of them are not exact integers).

use serde::{Deserialize, Serialize};

/// One `LinRange(start, stop, count)` piece: `count` evenly spaced values from `start` to `stop`
/// inclusive.
pub type LinRangePiece = (f64, f64, u32);

/// The most cut points one axis may have (the presets' largest has 121): a grid of that many
/// points on two axes is already beyond the solver's 2^32 - 1 states per layer.
pub const MAX_CUT_POINTS: usize = 1_000_000;

/// The cut points of one axis: exactly one of `values` or `linrange` must be given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CutPoints {
    /// Explicit cut points, strictly increasing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub values: Option<Vec<f64>>,
    /// Concatenated `LinRange` pieces `[start, stop, count]`, strictly increasing overall.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub linrange: Option<Vec<LinRangePiece>>,
}

impl CutPoints {
    /// Cut points given explicitly.
    pub fn values(values: Vec<f64>) -> Self {
        CutPoints {
            values: Some(values),
            linrange: None,
        }
    }

    /// Cut points given as `LinRange` pieces.
    pub fn linrange(pieces: Vec<LinRangePiece>) -> Self {
        CutPoints {
            values: None,
            linrange: Some(pieces),
        }
    }

    /// The cut points, checked: finite, strictly increasing, at least one. On error returns the
    /// key suffix (relative to this axis) and the reason.
    pub fn resolve(&self) -> Result<Vec<f64>, (String, String)> {
        let cuts = match (&self.values, &self.linrange) {
            (Some(values), None) => values.clone(),
            (None, Some(pieces)) => {
                // Checked before expanding: a count is 8 bytes a point.
                let total: u64 = pieces.iter().map(|p| u64::from(p.2)).sum();
                if total > MAX_CUT_POINTS as u64 {
                    return Err((
                        "linrange".into(),
                        format!(
                            "at most {MAX_CUT_POINTS} cut points on an axis, the pieces give {total}"
                        ),
                    ));
                }
                let mut cuts = Vec::new();
                for (i, &(start, stop, count)) in pieces.iter().enumerate() {
                    if count == 0 || (count == 1 && start != stop) {
                        return Err((
                            format!("linrange[{i}]"),
                            format!(
                                "a piece [start, stop, count] needs count >= 2 (or count = 1 with start = stop), got {count}"
                            ),
                        ));
                    }
                    cuts.extend(julia_linrange(start, stop, count as usize));
                }
                cuts
            }
            (Some(_), Some(_)) => {
                return Err((
                    String::new(),
                    "give either `values` or `linrange`, not both".into(),
                ));
            }
            (None, None) => {
                return Err((
                    String::new(),
                    "missing cut points: give `values` or `linrange`".into(),
                ));
            }
        };
        let key = if self.values.is_some() {
            "values"
        } else {
            "linrange (expanded)"
        };
        if cuts.is_empty() {
            return Err((key.into(), "at least one cut point is required".into()));
        }
        for (i, c) in cuts.iter().enumerate() {
            if !c.is_finite() {
                return Err((
                    format!("{key}[{i}]"),
                    format!("cut point {c} is not finite"),
                ));
            }
            if i > 0 && cuts[i - 1] >= *c {
                return Err((
                    format!("{key}[{i}]"),
                    format!(
                        "cut points must be strictly increasing, but {} follows {}",
                        c,
                        cuts[i - 1]
                    ),
                ));
            }
        }
        Ok(cuts)
    }
}

/// Julia's `LinRange(start, stop, count)` elements: `(1 - t) * start + t * stop` with
/// `t = j / (count - 1)`, exactly as Julia's `lerpi` evaluates it (so `LinRange(-700, -150, 12)`
/// contains `-599.9999999999999`).
pub fn julia_linrange(start: f64, stop: f64, count: usize) -> Vec<f64> {
    if count == 1 {
        return vec![start];
    }
    let d = (count - 1) as f64;
    (0..count)
        .map(|j| {
            let t = j as f64 / d;
            (1.0 - t) * start + t * stop
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linrange_reproduces_julia_values() {
        // Values printed by Julia for the VerticalCAS dasc cut points (FORMULATION section 5).
        let h = julia_linrange(-700.0, -150.0, 12);
        assert_eq!(h[2], -599.9999999999999);
        assert_eq!(h[9], -249.99999999999997);
        assert_eq!(h[0], -700.0);
        assert_eq!(h[11], -150.0);
        let h = julia_linrange(1250.0, 3000.0, 8);
        assert_eq!(h[6], 2749.9999999999995);
        let v = julia_linrange(-30.0, 30.0, 21);
        assert_eq!(v[11], 3.0000000000000018);
        assert_eq!(v[10], 0.0);
        let t = julia_linrange(-std::f64::consts::PI, std::f64::consts::PI, 41);
        assert_eq!(t[0], -std::f64::consts::PI);
        assert_eq!(t[40], std::f64::consts::PI);
        assert_eq!(t[20], 0.0);
    }

    #[test]
    fn resolve_rejects_unsorted_and_ambiguous() {
        let err = CutPoints::values(vec![0.0, 2.0, 1.0])
            .resolve()
            .unwrap_err();
        assert_eq!(err.0, "values[2]");
        assert!(err.1.contains("strictly increasing"));
        let both = CutPoints {
            values: Some(vec![1.0]),
            linrange: Some(vec![(0.0, 1.0, 2)]),
        };
        assert!(both.resolve().unwrap_err().1.contains("not both"));
        let none = CutPoints {
            values: None,
            linrange: None,
        };
        assert!(none.resolve().unwrap_err().1.contains("missing"));
        // Two pieces sharing an end point are not strictly increasing.
        let err = CutPoints::linrange(vec![(0.0, 1.0, 2), (1.0, 2.0, 2)])
            .resolve()
            .unwrap_err();
        assert_eq!(err.0, "linrange (expanded)[2]");
        assert!(CutPoints::values(vec![f64::NAN]).resolve().is_err());
        assert_eq!(
            CutPoints::values(vec![200.0]).resolve().unwrap(),
            vec![200.0]
        );
    }
}
