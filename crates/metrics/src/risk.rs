//! Weighted P(NMAC), the P(NMAC) risk ratio (paper eq. 2) with a percentile-bootstrap confidence
//! interval, and the induced risk.

use rand::Rng;
use rand_distr::{Binomial, Distribution};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};
use crate::outcome::{EncounterOutcome, check_probabilities, check_weights};
use crate::seed::{BOOTSTRAP_STREAM, stream_rng};
use crate::summary::quantile_sorted;

/// Weighted P(NMAC) with CAS: `sum w p_nmac / sum w`.
pub fn weighted_p_nmac(outcomes: &[EncounterOutcome]) -> Result<f64> {
    let total = check_weights(outcomes, "weighted P(NMAC)")?;
    check_probabilities(outcomes)?;
    Ok(outcomes.iter().map(|o| o.weight * o.p_nmac).sum::<f64>() / total)
}

/// Weighted P(NMAC) without CAS: `sum w p_nmac_nominal / sum w`.
pub fn weighted_p_nmac_nominal(outcomes: &[EncounterOutcome]) -> Result<f64> {
    let total = check_weights(outcomes, "weighted nominal P(NMAC)")?;
    check_probabilities(outcomes)?;
    Ok(outcomes
        .iter()
        .map(|o| o.weight * o.p_nmac_nominal)
        .sum::<f64>()
        / total)
}

/// Weighted fraction of encounters whose flown trajectory had an NMAC (the sampled indicator
/// `nmac`, not the analytic probability).
pub fn weighted_nmac_rate(outcomes: &[EncounterOutcome]) -> Result<f64> {
    let total = check_weights(outcomes, "weighted NMAC rate")?;
    // Folded from +0.0 (an empty f64 sum is -0.0).
    Ok(outcomes
        .iter()
        .filter(|o| o.nmac)
        .fold(0.0, |sum, o| sum + o.weight)
        / total)
}

/// The P(NMAC) risk ratio of paper eq. 2: `sum w p_nmac / sum w p_nmac_nominal` over the same
/// encounters.
///
/// # Errors
/// Invalid weights or probabilities, an empty set, or a zero nominal risk.
pub fn risk_ratio(outcomes: &[EncounterOutcome]) -> Result<f64> {
    check_weights(outcomes, "risk ratio")?;
    check_probabilities(outcomes)?;
    let (with_cas, nominal) = weighted_sums(outcomes);
    if nominal <= 0.0 {
        return Err(MetricsError::ZeroNominalRisk {
            what: "risk ratio",
            encounters: outcomes.len(),
        });
    }
    Ok(with_cas / nominal)
}

/// The induced risk (MIT LL DEGAS): `sum w max(p_nmac - p_nmac_nominal, 0) / sum w`, divided by the
/// nominal P(NMAC). It is the part of the risk ratio due to encounters the CAS made worse; with 0/1
/// probabilities it is the weight of NMACs with CAS in encounters that had none without, relative to
/// the nominal NMAC weight.
pub fn induced_risk(outcomes: &[EncounterOutcome]) -> Result<f64> {
    check_weights(outcomes, "induced risk")?;
    check_probabilities(outcomes)?;
    let nominal: f64 = outcomes.iter().map(|o| o.weight * o.p_nmac_nominal).sum();
    if nominal <= 0.0 {
        return Err(MetricsError::ZeroNominalRisk {
            what: "induced risk",
            encounters: outcomes.len(),
        });
    }
    let induced: f64 = outcomes
        .iter()
        .map(|o| o.weight * (o.p_nmac - o.p_nmac_nominal).max(0.0))
        .sum();
    // The total weight cancels between the numerator's and the nominal risk's normalisation.
    Ok(induced / nominal)
}

fn weighted_sums(outcomes: &[EncounterOutcome]) -> (f64, f64) {
    outcomes.iter().fold((0.0, 0.0), |(a, b), o| {
        (a + o.weight * o.p_nmac, b + o.weight * o.p_nmac_nominal)
    })
}

/// Settings of the percentile bootstrap over encounters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BootstrapConfig {
    /// Master seed; resample `b` draws from the stream (seed, b, [`BOOTSTRAP_STREAM`]).
    pub seed: u64,
    /// Number of resamples (DEGAS uses 100; the default is 1000).
    pub resamples: usize,
    /// Two-sided confidence level in (0, 1), 0.95 by default.
    pub confidence: f64,
}

impl Default for BootstrapConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            resamples: 1000,
            confidence: 0.95,
        }
    }
}

impl BootstrapConfig {
    /// The default configuration with the given seed.
    pub fn with_seed(seed: u64) -> Self {
        Self {
            seed,
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<()> {
        if self.resamples < 2 {
            return Err(MetricsError::InvalidParameter {
                parameter: "bootstrap resamples",
                value: self.resamples.to_string(),
                expected: "at least 2",
            });
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(MetricsError::InvalidParameter {
                parameter: "bootstrap confidence",
                value: self.confidence.to_string(),
                expected: "a level strictly between 0 and 1",
            });
        }
        Ok(())
    }
}

/// A risk ratio with its percentile-bootstrap confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RiskRatioEstimate {
    /// The risk ratio of the full set (paper eq. 2).
    pub risk_ratio: f64,
    /// Lower bound: the `(1 - confidence) / 2` quantile of the resampled ratios.
    pub ci_low: f64,
    /// Upper bound: the `(1 + confidence) / 2` quantile of the resampled ratios.
    pub ci_high: f64,
    /// The confidence level of `[ci_low, ci_high]`.
    pub confidence: f64,
    /// Standard deviation of the resampled ratios (bootstrap standard error).
    pub standard_error: f64,
    /// Resamples drawn.
    pub resamples: usize,
    /// Resamples dropped because their nominal risk was zero (their ratio is undefined).
    pub degenerate_resamples: usize,
}

/// The risk ratio with a seeded percentile-bootstrap confidence interval over encounters.
///
/// Each resample draws `n` encounters with replacement (`n` = the set's size) and computes the ratio
/// of its weighted sums. Resample `b` uses its own ChaCha8 stream derived from
/// (`config.seed`, `b`, [`BOOTSTRAP_STREAM`]), so the result is identical at any thread count.
/// Encounters with zero risk both with and without CAS contribute nothing to either sum, so only the
/// number of draws that land on them matters: it is drawn from its binomial distribution and only the
/// remaining draws pick individual encounters (exactly the same resampling distribution, and much
/// faster on large sets where most encounters are harmless).
///
/// # Errors
/// Those of [`risk_ratio`], an invalid configuration, or every resample being degenerate.
pub fn bootstrap_risk_ratio(
    outcomes: &[EncounterOutcome],
    config: &BootstrapConfig,
) -> Result<RiskRatioEstimate> {
    config.validate()?;
    let point = risk_ratio(outcomes)?;
    let n = outcomes.len();
    // The encounters that contribute to a sum, as (w p_nmac, w p_nmac_nominal).
    let contributing: Vec<(f64, f64)> = outcomes
        .iter()
        .map(|o| (o.weight * o.p_nmac, o.weight * o.p_nmac_nominal))
        .filter(|&(a, b)| a > 0.0 || b > 0.0)
        .collect();
    let hit_probability = contributing.len() as f64 / n as f64;
    let ratios: Vec<Option<f64>> = (0..config.resamples)
        .into_par_iter()
        .map(|b| {
            let mut rng = stream_rng(config.seed, b as u64, BOOTSTRAP_STREAM);
            let draws = if contributing.len() == n {
                n as u64
            } else {
                Binomial::new(n as u64, hit_probability)
                    .expect("a fraction in [0, 1] is a valid binomial probability")
                    .sample(&mut rng)
            };
            let (mut with_cas, mut nominal) = (0.0, 0.0);
            for _ in 0..draws {
                let (a, b) = contributing[rng.random_range(0..contributing.len())];
                with_cas += a;
                nominal += b;
            }
            (nominal > 0.0).then(|| with_cas / nominal)
        })
        .collect();
    let mut valid: Vec<f64> = ratios.iter().flatten().copied().collect();
    if valid.is_empty() {
        return Err(MetricsError::DegenerateBootstrap {
            resamples: config.resamples,
        });
    }
    valid.sort_by(f64::total_cmp);
    let alpha = 1.0 - config.confidence;
    let mean = valid.iter().sum::<f64>() / valid.len() as f64;
    let variance = if valid.len() > 1 {
        valid.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (valid.len() - 1) as f64
    } else {
        0.0
    };
    Ok(RiskRatioEstimate {
        risk_ratio: point,
        ci_low: quantile_sorted(&valid, alpha / 2.0),
        ci_high: quantile_sorted(&valid, 1.0 - alpha / 2.0),
        confidence: config.confidence,
        standard_error: variance.sqrt(),
        resamples: config.resamples,
        degenerate_resamples: config.resamples - valid.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> Vec<EncounterOutcome> {
        // Hand-computed set: weights 1, 2, 1, 4; p with CAS 0.1, 0, 0.5, 0; nominal 0.5, 0.25, 0, 0.
        vec![
            EncounterOutcome::with_risk(0, 1.0, 0.1, 0.5),
            EncounterOutcome::with_risk(1, 2.0, 0.0, 0.25),
            EncounterOutcome::with_risk(2, 1.0, 0.5, 0.0),
            EncounterOutcome::with_risk(3, 4.0, 0.0, 0.0),
        ]
    }

    #[test]
    fn weighted_p_nmac_known_answer() {
        // sum w p = 1*0.1 + 2*0 + 1*0.5 + 4*0 = 0.6; sum w = 8 -> 0.075.
        assert!((weighted_p_nmac(&set()).unwrap() - 0.075).abs() < 1e-15);
        // sum w p_nom = 0.5 + 0.5 + 0 + 0 = 1.0 -> 0.125.
        assert!((weighted_p_nmac_nominal(&set()).unwrap() - 0.125).abs() < 1e-15);
    }

    #[test]
    fn risk_ratio_known_answer() {
        // 0.6 / 1.0 = 0.6.
        assert!((risk_ratio(&set()).unwrap() - 0.6).abs() < 1e-15);
    }

    #[test]
    fn induced_risk_known_answer() {
        // max(p - p_nom, 0) = 0, 0, 0.5, 0; weighted 0.5; divided by the nominal sum 1.0 -> 0.5.
        assert!((induced_risk(&set()).unwrap() - 0.5).abs() < 1e-15);
    }

    #[test]
    fn zero_nominal_risk_is_an_error() {
        let outcomes = [EncounterOutcome::with_risk(7, 1.0, 0.2, 0.0)];
        assert_eq!(
            risk_ratio(&outcomes),
            Err(MetricsError::ZeroNominalRisk {
                what: "risk ratio",
                encounters: 1
            })
        );
    }

    #[test]
    fn invalid_records_are_named() {
        let mut outcomes = set();
        outcomes[2].weight = -1.0;
        assert_eq!(
            risk_ratio(&outcomes),
            Err(MetricsError::InvalidWeight {
                index: 2,
                id: 2,
                value: -1.0
            })
        );
        let mut outcomes = set();
        outcomes[1].p_nmac_nominal = 1.5;
        let err = risk_ratio(&outcomes).unwrap_err();
        assert_eq!(
            err.to_string(),
            "encounter 1 (record 1): p_nmac_nominal = 1.5 is invalid (expected a probability in [0, 1])"
        );
        assert!(matches!(
            risk_ratio(&[]),
            Err(MetricsError::NoEncounters { .. })
        ));
    }
}
