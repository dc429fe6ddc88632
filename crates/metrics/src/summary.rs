//! Distribution summaries: quantiles and weighted summaries (mean, median, p95, ...).

use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};

/// The `q` quantile of ascending `sorted` values by linear interpolation between order statistics
/// (Hyndman and Fan type 7, numpy's default): position `q (n - 1)`.
///
/// # Panics
/// When `sorted` is empty (callers check).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    assert!(!sorted.is_empty(), "quantile of an empty slice");
    let position = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let below = position.floor() as usize;
    let above = position.ceil() as usize;
    let fraction = position - below as f64;
    sorted[below] + fraction * (sorted[above] - sorted[below])
}

/// Summary of a weighted sample.
///
/// Quantiles are those of the weighted empirical distribution: the `q` quantile is the smallest
/// value whose cumulative weight reaches `q` times the total (with unit weights, the lower median of
/// an even count).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WeightedSummary {
    /// Number of values with positive weight.
    pub count: usize,
    /// Total weight.
    pub total_weight: f64,
    /// Weighted mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// 5th percentile.
    pub p05: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

/// Summarises `(value, weight)` pairs; pairs with zero weight are ignored.
///
/// # Errors
/// A non-finite value or weight, a negative weight, or no pair with positive weight.
pub fn weighted_summary(
    what: &'static str,
    pairs: impl IntoIterator<Item = (f64, f64)>,
) -> Result<WeightedSummary> {
    let mut kept: Vec<(f64, f64)> = Vec::new();
    for (index, (value, weight)) in pairs.into_iter().enumerate() {
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(MetricsError::InvalidParameter {
                parameter: what,
                value: format!("weight {weight} of value {index}"),
                expected: "finite weights >= 0",
            });
        }
        if !value.is_finite() {
            return Err(MetricsError::InvalidParameter {
                parameter: what,
                value: format!("value {index} = {value}"),
                expected: "finite values",
            });
        }
        if weight > 0.0 {
            kept.push((value, weight));
        }
    }
    if kept.is_empty() {
        return Err(MetricsError::NoEncounters { what });
    }
    kept.sort_by(|a, b| a.0.total_cmp(&b.0));
    let total_weight: f64 = kept.iter().map(|&(_, w)| w).sum();
    let mean = kept.iter().map(|&(v, w)| v * w).sum::<f64>() / total_weight;
    let quantile = |q: f64| {
        let target = q * total_weight;
        let mut cumulative = 0.0;
        for &(v, w) in &kept {
            cumulative += w;
            // Relative slack so that sums like 0.1 + 0.2 still reach 0.3 * total.
            if cumulative >= target * (1.0 - 1e-12) {
                return v;
            }
        }
        kept[kept.len() - 1].0
    };
    Ok(WeightedSummary {
        count: kept.len(),
        total_weight,
        mean,
        min: kept[0].0,
        p05: quantile(0.05),
        median: quantile(0.5),
        p95: quantile(0.95),
        max: kept[kept.len() - 1].0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type7_quantiles_known_answers() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        // Position q (n - 1) = q * 4: 0.5 -> index 2 = 3; 0.1 -> 0.4 -> 1 + 0.4 = 1.4.
        assert_eq!(quantile_sorted(&v, 0.5), 3.0);
        assert!((quantile_sorted(&v, 0.1) - 1.4).abs() < 1e-15);
        assert_eq!(quantile_sorted(&v, 0.0), 1.0);
        assert_eq!(quantile_sorted(&v, 1.0), 5.0);
        assert_eq!(quantile_sorted(&[7.0], 0.3), 7.0);
    }

    #[test]
    fn weighted_summary_known_answers() {
        // Values 10, 20, 30, 40 with weights 1, 1, 1, 1: mean 25; cumulative 1, 2, 3, 4 of 4.
        // median needs 2 -> 20; p95 needs 3.8 -> 40; p05 needs 0.2 -> 10.
        let s =
            weighted_summary("t", [(40.0, 1.0), (10.0, 1.0), (30.0, 1.0), (20.0, 1.0)]).unwrap();
        assert_eq!(
            (s.count, s.mean, s.median, s.p05, s.p95),
            (4, 25.0, 20.0, 10.0, 40.0)
        );
        assert_eq!((s.min, s.max, s.total_weight), (10.0, 40.0, 4.0));
        // Weight 3 on 10 and 1 on 50: mean (30 + 50) / 4 = 20; median needs 2 -> 10; p95 needs 3.8 -> 50.
        let s = weighted_summary("t", [(10.0, 3.0), (50.0, 1.0), (99.0, 0.0)]).unwrap();
        assert_eq!(
            (s.count, s.mean, s.median, s.p95, s.max),
            (2, 20.0, 10.0, 50.0, 50.0)
        );
    }

    #[test]
    fn weighted_summary_rejects_bad_input() {
        assert!(matches!(
            weighted_summary("t", [(1.0, 0.0)]),
            Err(MetricsError::NoEncounters { what: "t" })
        ));
        assert!(weighted_summary("t", [(f64::NAN, 1.0)]).is_err());
        assert!(weighted_summary("t", [(1.0, -1.0)]).is_err());
    }
}
