//! Histograms of NMACs by relative heading at CPA.

use serde::{Deserialize, Serialize};

use crate::error::{MetricsError, Result};
use crate::outcome::{EncounterOutcome, check_probabilities, check_weights};

/// The paper's bin count: 50 bins of 7.2 deg over [0, 360).
pub const PAPER_HEADING_BINS: usize = 50;

/// NMACs by relative heading at CPA over equal bins covering [0, 360) deg.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadingHistogram {
    /// Width of each bin (deg); bin `i` covers `[i w, (i + 1) w)`.
    pub bin_width_deg: f64,
    /// Number of encounters whose flown trajectory had an NMAC (`nmac`), per bin.
    pub nmac_counts: Vec<u64>,
    /// Sum of `weight * p_nmac` per bin (unnormalised, so bins add up to the set's weighted risk
    /// times its total weight).
    pub weighted_p_nmac: Vec<f64>,
}

impl HeadingHistogram {
    /// Number of bins.
    pub fn bins(&self) -> usize {
        self.nmac_counts.len()
    }

    /// Lower edge of bin `i` (deg).
    pub fn bin_start_deg(&self, i: usize) -> f64 {
        i as f64 * self.bin_width_deg
    }

    /// Total NMAC count over all bins.
    pub fn total_nmacs(&self) -> u64 {
        self.nmac_counts.iter().sum()
    }
}

/// The bin of a relative heading (deg, any range, wrapped into [0, 360)).
pub fn heading_bin(rel_heading_deg: f64, bins: usize) -> usize {
    let wrapped = rel_heading_deg.rem_euclid(360.0);
    // rem_euclid can round a tiny negative angle up to exactly 360.
    ((wrapped * bins as f64 / 360.0).floor() as usize).min(bins - 1)
}

/// Histogram of the outcomes' NMACs by relative heading at CPA with `bins` equal bins.
///
/// # Errors
/// Zero bins, invalid weights or probabilities, or a non-finite heading on a record that counts.
pub fn heading_histogram(outcomes: &[EncounterOutcome], bins: usize) -> Result<HeadingHistogram> {
    if bins == 0 {
        return Err(MetricsError::InvalidParameter {
            parameter: "heading histogram bins",
            value: "0".into(),
            expected: "at least 1 bin",
        });
    }
    check_weights(outcomes, "heading histogram")?;
    check_probabilities(outcomes)?;
    let mut histogram = HeadingHistogram {
        bin_width_deg: 360.0 / bins as f64,
        nmac_counts: vec![0; bins],
        weighted_p_nmac: vec![0.0; bins],
    };
    for (index, o) in outcomes.iter().enumerate() {
        if !o.nmac && o.p_nmac == 0.0 {
            continue;
        }
        if !o.rel_heading_deg.is_finite() {
            return Err(MetricsError::NonFiniteValue {
                index,
                id: o.id,
                field: "rel_heading_deg",
                value: o.rel_heading_deg,
            });
        }
        let bin = heading_bin(o.rel_heading_deg, bins);
        histogram.nmac_counts[bin] += u64::from(o.nmac);
        histogram.weighted_p_nmac[bin] += o.weight * o.p_nmac;
    }
    Ok(histogram)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn nmac_at(id: u64, heading: f64, weight: f64, p: f64) -> EncounterOutcome {
        EncounterOutcome {
            id,
            weight,
            p_nmac: p,
            nmac: true,
            rel_heading_deg: heading,
            ..EncounterOutcome::default()
        }
    }

    #[test]
    fn paper_bins_known_answer() {
        // 7.2 deg bins: 0 -> bin 0; 7.19 -> 0; 7.2 -> 1; 180 -> 25; 359.9 -> 49; -3.6 = 356.4 -> 49;
        // 720 + 15 -> 15 -> bin 2.
        let set = [
            nmac_at(0, 0.0, 1.0, 1.0),
            nmac_at(1, 7.19, 2.0, 0.5),
            nmac_at(2, 7.2, 1.0, 1.0),
            nmac_at(3, 180.0, 1.0, 1.0),
            nmac_at(4, 359.9, 1.0, 1.0),
            nmac_at(5, -3.6, 1.0, 0.25),
            nmac_at(6, 735.0, 1.0, 1.0),
            // No NMAC and zero probability: not counted, even with a NaN heading.
            EncounterOutcome {
                rel_heading_deg: f64::NAN,
                ..EncounterOutcome::with_risk(7, 1.0, 0.0, 0.5)
            },
        ];
        let h = heading_histogram(&set, PAPER_HEADING_BINS).unwrap();
        assert!((h.bin_width_deg - 7.2).abs() < 1e-12);
        assert_eq!(h.bins(), 50);
        assert_eq!(h.nmac_counts[0], 2);
        assert_eq!(h.weighted_p_nmac[0], 1.0 + 2.0 * 0.5);
        assert_eq!(
            (h.nmac_counts[1], h.nmac_counts[2], h.nmac_counts[25]),
            (1, 1, 1)
        );
        assert_eq!(h.nmac_counts[49], 2);
        assert_eq!(h.weighted_p_nmac[49], 1.25);
        assert_eq!(h.total_nmacs(), 7);
        assert_eq!(heading_bin(-1e-300, 50), 49);
    }

    proptest! {
        #[test]
        fn every_nmac_lands_in_exactly_one_bin(
            headings in proptest::collection::vec(-1000.0f64..1000.0, 1..50),
            bins in 1usize..100,
        ) {
            let set: Vec<_> = headings
                .iter()
                .enumerate()
                .map(|(i, &h)| nmac_at(i as u64, h, 1.0, 1.0))
                .collect();
            let h = heading_histogram(&set, bins).unwrap();
            prop_assert_eq!(h.total_nmacs(), headings.len() as u64);
            for &heading in &headings {
                let bin = heading_bin(heading, bins);
                let start = h.bin_start_deg(bin);
                let wrapped = heading.rem_euclid(360.0);
                prop_assert!(wrapped >= start - 1e-9 && wrapped < start + h.bin_width_deg + 1e-9);
            }
        }
    }
}
