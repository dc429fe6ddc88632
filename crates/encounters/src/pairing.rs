//! The pieces of MIT LL's importance-sampling pairing of uncorrelated tracks (FORMULATION 9.3),
//! which [`crate::UncorrelatedPairs`] assembles:
//!
//! - [`VmdRejection`] (step 1): rejection of the relative altitude at TCA by bin, weight
//!   `max / bin_prob`;
//! - [`sample_flux_heading`] (step 2): the intruder's relative heading, accepted with probability
//!   `|v_rel| / max |v_rel|`;
//! - [`HmdProposal`] (step 3): the piecewise-uniform HMD proposal and its ratio to the uniform
//!   target;
//! - [`relative_speed_heading_integral`] (step 4): the exact integral of `|v_rel|` over uniform
//!   headings, through the complete elliptic integral of the second kind [`elliptic_e`] (not LL's
//!   `sqrt(m)` argument).

use rand::Rng;

use crate::error::{EncounterError, Result};

/// Complete elliptic integral of the second kind E(m) = int_0^{pi/2} sqrt(1 - m sin^2 t) dt for
/// parameter `m` in `[0, 1]` (note: the parameter m = k^2, not the modulus k), by the
/// arithmetic-geometric mean: E(m) = K(m) (1 - sum_n 2^(n-1) c_n^2), K(m) = pi / (2 AGM(1, sqrt(1 - m))).
pub fn elliptic_e(m: f64) -> f64 {
    assert!(
        (0.0..=1.0).contains(&m),
        "elliptic_e: parameter {m} outside [0, 1]"
    );
    if m == 1.0 {
        return 1.0;
    }
    let mut a = 1.0f64;
    let mut b = (1.0 - m).sqrt();
    let mut sum = 0.5 * m; // n = 0 term: 2^(-1) c_0^2 with c_0 = sqrt(m)
    let mut power = 0.5;
    // Quadratic convergence: stop once a and b agree to rounding (later c_n are rounding noise
    // that the growing 2^n would amplify).
    for _ in 0..32 {
        if a - b <= 4.0 * f64::EPSILON * a {
            break;
        }
        let c = 0.5 * (a - b);
        let a_next = 0.5 * (a + b);
        b = (a * b).sqrt();
        a = a_next;
        power *= 2.0;
        sum += power * c * c;
    }
    let k = std::f64::consts::FRAC_PI_2 / a;
    k * (1.0 - sum)
}

/// The integral over intruder headings psi in [0, 2 pi) of the relative speed
/// |v_rel| = sqrt(v1^2 + v2^2 - 2 v1 v2 cos psi + dh^2), where `dh` is the relative vertical rate:
/// 4 sqrt((v1 + v2)^2 + dh^2) E(m), m = 4 v1 v2 / ((v1 + v2)^2 + dh^2). (LL's MATLAB passes
/// sqrt(m) to its elliptic routine; this is the exact value.) Divide by 2 pi for the mean.
pub fn relative_speed_heading_integral(v1: f64, v2: f64, dh: f64) -> f64 {
    let s = (v1 + v2).powi(2) + dh * dh;
    if s == 0.0 {
        return 0.0;
    }
    let m = (4.0 * v1 * v2 / s).clamp(0.0, 1.0);
    4.0 * s.sqrt() * elliptic_e(m)
}

/// The relative speed `|v_rel| = sqrt(v1^2 + v2^2 - 2 v1 v2 cos psi + dh^2)` of two aircraft with
/// horizontal speeds `v1`, `v2`, relative heading `psi` (rad) and relative vertical rate `dh`.
#[inline]
pub fn relative_speed(v1: f64, v2: f64, dh: f64, psi: f64) -> f64 {
    (v1 * v1 + v2 * v2 - 2.0 * v1 * v2 * psi.cos() + dh * dh)
        .max(0.0)
        .sqrt()
}

/// Step 2 of the pairing: a relative heading `psi` in `[-pi, pi)` drawn uniformly and accepted
/// with probability `|v_rel(psi)| / max_psi |v_rel|` (the head-on value
/// `sqrt((v1 + v2)^2 + dh^2)`), so that its density is `|v_rel(psi)| /`
/// [`relative_speed_heading_integral`]: encounters occur in proportion to the flux through the
/// ownship's neighbourhood. Returns the heading and the number of draws (1 + rejections). When
/// the relative speed is 0 at every heading, the first draw is accepted.
pub fn sample_flux_heading<R: Rng + ?Sized>(rng: &mut R, v1: f64, v2: f64, dh: f64) -> (f64, u32) {
    let max = ((v1 + v2).powi(2) + dh * dh).sqrt();
    let mut draws = 0u32;
    loop {
        draws += 1;
        let psi = (rng.random::<f64>() - 0.5) * std::f64::consts::TAU;
        if max <= 0.0 || rng.random::<f64>() * max <= relative_speed(v1, v2, dh, psi) {
            return (psi, draws);
        }
    }
}

fn invalid(name: &str, value: impl std::fmt::Debug, expected: &str) -> EncounterError {
    EncounterError::InvalidParameter {
        name: name.to_string(),
        value: format!("{value:?}"),
        expected: expected.to_string(),
    }
}

/// Checks that `edges` are finite and strictly increasing, with one more edge than `masses`, and
/// that the masses are finite, `>= 0` and not all 0.
fn check_bins(what: &str, edges: &[f64], masses: &[f64]) -> Result<()> {
    if edges.len() < 2
        || edges.len() != masses.len() + 1
        || edges.iter().any(|e| !e.is_finite())
        || edges.windows(2).any(|w| w[0] >= w[1])
    {
        return Err(invalid(
            &format!("{what} bin edges"),
            edges,
            &format!(
                "finite, strictly increasing edges, one more than the {} bin masses",
                masses.len()
            ),
        ));
    }
    if masses.iter().any(|m| !m.is_finite() || *m < 0.0) || masses.iter().all(|m| *m == 0.0) {
        return Err(invalid(
            &format!("{what} bin masses"),
            masses,
            "finite masses >= 0, not all 0",
        ));
    }
    Ok(())
}

/// Step 1 of the pairing: rejection sampling of the relative altitude `dh` (intruder minus
/// ownship, ft) at TCA by bin. A pair whose `dh` lies in bin `b` (`lo <= dh < hi`) is kept with
/// probability `a_b = mass_b / max_k mass_k`; outside the outer edges it is rejected. The weight
/// of a kept pair is `1 / a_b`, so the weighted `dh` density is the natural one (that of two
/// independent tracks) restricted to the outer edges. (The masses are acceptance
/// probabilities, not the kept pairs' bin frequencies: those are `a_b` times the natural bin
/// masses.)
#[derive(Debug, Clone, PartialEq)]
pub struct VmdRejection {
    edges_ft: Vec<f64>,
    acceptance: Vec<f64>,
}

/// MIT LL's default VMD bin edges (ft).
pub const LL_VMD_EDGES_FT: [f64; 7] = [-1500.0, -500.0, -100.0, 0.0, 100.0, 500.0, 1500.0];
/// MIT LL's default VMD bin masses (`desired_proportions_VMD`).
pub const LL_VMD_MASSES: [f64; 6] = [1.0 / 2.0, 1.0 / 1.5, 1.0, 1.0, 1.0 / 1.5, 1.0 / 2.0];

impl Default for VmdRejection {
    /// LL's bins: edges -1500 -500 -100 0 100 500 1500 ft, masses 1/2, 1/1.5, 1, 1, 1/1.5, 1/2.
    fn default() -> Self {
        Self::new(LL_VMD_EDGES_FT.to_vec(), LL_VMD_MASSES.to_vec())
            .expect("LL's VMD bins are valid")
    }
}

impl VmdRejection {
    /// Bins with `edges_ft` (strictly increasing) and per-bin `masses` (`>= 0`, not all 0).
    pub fn new(edges_ft: Vec<f64>, masses: Vec<f64>) -> Result<Self> {
        check_bins("VMD", &edges_ft, &masses)?;
        let max = masses.iter().copied().fold(0.0, f64::max);
        Ok(Self {
            edges_ft,
            acceptance: masses.iter().map(|m| m / max).collect(),
        })
    }

    /// The bin edges (ft).
    pub fn edges_ft(&self) -> &[f64] {
        &self.edges_ft
    }

    /// The acceptance probability of each bin (`mass / max mass`).
    pub fn bin_acceptance(&self) -> &[f64] {
        &self.acceptance
    }

    /// The bin holding `dh` (`lo <= dh < hi`), `None` outside the outer edges.
    pub fn bin(&self, dh_ft: f64) -> Option<usize> {
        // NaN and values below the first edge hold no bin.
        if dh_ft.is_nan() || dh_ft < self.edges_ft[0] {
            return None;
        }
        let b = self.edges_ft.partition_point(|&e| e <= dh_ft);
        (b < self.edges_ft.len()).then(|| b - 1)
    }

    /// The probability that a pair with relative altitude `dh_ft` is kept.
    pub fn acceptance(&self, dh_ft: f64) -> f64 {
        self.bin(dh_ft).map_or(0.0, |b| self.acceptance[b])
    }

    /// One rejection step: `Some(weight = 1 / acceptance)` when the pair is kept (one uniform
    /// draw from `rng`, even outside the edges, so the stream does not depend on the outcome).
    pub fn accept<R: Rng + ?Sized>(&self, dh_ft: f64, rng: &mut R) -> Option<f64> {
        let u = rng.random::<f64>();
        let a = self.acceptance(dh_ft);
        (a > 0.0 && u < a).then(|| 1.0 / a)
    }
}

/// Step 3 of the pairing: the signed HMD (ft, positive = intruder on the left of the relative
/// velocity) from a symmetric piecewise-uniform proposal `q` (bin `b` on each side holds mass
/// proportional to `proportions[b]`, uniform within), against a target uniform on
/// `[-max_hmd, max_hmd]`; the weight is `target / q`. The target's support must lie within the
/// proposal's (an importance-sampling proposal must cover its target); a `max_hmd` inside the
/// proposal's outer edge truncates the proposal there.
#[derive(Debug, Clone, PartialEq)]
pub struct HmdProposal {
    /// One side's edges (from 0), truncated at `max_hmd_ft`.
    edges_ft: Vec<f64>,
    /// One side's bin masses, summing to 1/2.
    masses: Vec<f64>,
    /// Running sums of `masses` (ends at 1/2).
    cumulative: Vec<f64>,
    max_hmd_ft: f64,
}

/// MIT LL's default HMD proposal edges on one side (ft; the proposal is symmetric).
pub const LL_HMD_EDGES_FT: [f64; 4] = [0.0, 500.0, 1500.0, 18240.0];
/// MIT LL's default HMD proposal proportions, from the centre out (`desired_proportions_HMD`).
pub const LL_HMD_PROPORTIONS: [f64; 3] = [1.0, 1.0 / 1.25, 1.0 / 1.5];

impl Default for HmdProposal {
    /// LL's proposal (edges +-[0 500 1500 18240] ft, proportions 1, 1/1.25, 1/1.5) against a
    /// target uniform on +-18240 ft (the proposal's support; see `docs/decisions/encounters.md`).
    fn default() -> Self {
        Self::new(
            LL_HMD_EDGES_FT.to_vec(),
            LL_HMD_PROPORTIONS.to_vec(),
            LL_HMD_EDGES_FT[LL_HMD_EDGES_FT.len() - 1],
        )
        .expect("LL's HMD proposal is valid")
    }
}

impl HmdProposal {
    /// A proposal with one side's `edges_ft` (starting at 0, strictly increasing) and bin
    /// `proportions`, against a target uniform on `[-max_hmd_ft, max_hmd_ft]`, where
    /// `0 < max_hmd_ft <=` the outer edge.
    pub fn new(edges_ft: Vec<f64>, proportions: Vec<f64>, max_hmd_ft: f64) -> Result<Self> {
        check_bins("HMD", &edges_ft, &proportions)?;
        // The proposal must cover its uniform target: a bin of proportion 0 below max_hmd_ft
        // would give that part of the target zero weight and bias every weighted statistic.
        if let Some(i) =
            (0..proportions.len()).find(|&i| proportions[i] <= 0.0 && edges_ft[i] < max_hmd_ft)
        {
            return Err(invalid(
                "HMD bin proportions",
                &proportions,
                &format!(
                    "proportions > 0 for every bin inside the target (bin {i}, from {} ft, has 0)",
                    edges_ft[i]
                ),
            ));
        }
        let outer = edges_ft[edges_ft.len() - 1];
        if edges_ft[0] != 0.0 {
            return Err(invalid(
                "HMD bin edges",
                &edges_ft,
                "one side's edges, starting at 0",
            ));
        }
        if !(max_hmd_ft > 0.0 && max_hmd_ft <= outer) {
            return Err(invalid(
                "max HMD (ft)",
                max_hmd_ft,
                &format!(
                    "in (0, {outer}]: the target's support must lie within the proposal's (outer edge {outer} ft)"
                ),
            ));
        }
        // Truncate at max_hmd: bins beyond it are dropped, the straddling one is cut (its density
        // is unchanged, so its mass shrinks in proportion).
        let mut edges = vec![0.0];
        let mut raw = Vec::new();
        for (w, &p) in edges_ft.windows(2).zip(&proportions) {
            if w[0] >= max_hmd_ft {
                break;
            }
            let hi = w[1].min(max_hmd_ft);
            raw.push(p * (hi - w[0]) / (w[1] - w[0]));
            edges.push(hi);
        }
        let total: f64 = raw.iter().sum();
        if total <= 0.0 {
            return Err(invalid(
                "HMD bin masses",
                &proportions,
                "positive mass within the target's support",
            ));
        }
        let masses: Vec<f64> = raw.iter().map(|m| 0.5 * m / total).collect();
        let cumulative = masses
            .iter()
            .scan(0.0, |acc, m| {
                *acc += m;
                Some(*acc)
            })
            .collect();
        Ok(Self {
            edges_ft: edges,
            masses,
            cumulative,
            max_hmd_ft,
        })
    }

    /// Half-width of the target's support (ft).
    pub fn max_hmd_ft(&self) -> f64 {
        self.max_hmd_ft
    }

    /// One side's edges (ft, truncated at the target's support).
    pub fn edges_ft(&self) -> &[f64] {
        &self.edges_ft
    }

    /// A signed HMD from the proposal (three uniform draws: side, bin, position in the bin).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let side = if rng.random::<f64>() < 0.5 { -1.0 } else { 1.0 };
        let u = rng.random::<f64>() * 0.5;
        let b = self
            .cumulative
            .iter()
            .position(|&c| u < c)
            .unwrap_or(self.masses.len() - 1);
        let (lo, hi) = (self.edges_ft[b], self.edges_ft[b + 1]);
        side * (lo + (hi - lo) * rng.random::<f64>())
    }

    /// The proposal density `q` at signed `hmd_ft` (0 outside the support).
    pub fn density(&self, hmd_ft: f64) -> f64 {
        let x = hmd_ft.abs();
        if x > self.max_hmd_ft {
            return 0.0;
        }
        let b = self
            .edges_ft
            .partition_point(|&e| e <= x)
            .clamp(1, self.masses.len());
        self.masses[b - 1] / (self.edges_ft[b] - self.edges_ft[b - 1])
    }

    /// The target density (uniform on `[-max_hmd, max_hmd]`).
    pub fn target_density(&self) -> f64 {
        0.5 / self.max_hmd_ft
    }

    /// The importance weight `target / q` at signed `hmd_ft` (0 outside the support).
    pub fn weight(&self, hmd_ft: f64) -> f64 {
        let q = self.density(hmd_ft);
        if q > 0.0 {
            self.target_density() / q
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn elliptic_e_known_values() {
        // E(0) = pi/2; E(1) = 1; E(0.5) = 1.350643881047675 (Abramowitz & Stegun 17.3, table
        // 17.6 at alpha = 45 deg); E(0.9) = 1.104774732704073; E(0.1) = 1.530757636897763;
        // E(0.999999) = 1.00000389702617 (mpmath.ellipe).
        assert!((elliptic_e(0.0) - PI / 2.0).abs() < 1e-15);
        assert_eq!(elliptic_e(1.0), 1.0);
        assert!((elliptic_e(0.5) - 1.350_643_881_047_675_5).abs() < 1e-14);
        assert!((elliptic_e(0.9) - 1.104_774_732_704_073).abs() < 1e-14);
        assert!((elliptic_e(0.1) - 1.530_757_636_897_763).abs() < 1e-14);
        assert!((elliptic_e(0.999_999) - 1.000_003_897_026_17).abs() < 1e-12);
    }

    #[test]
    fn vmd_and_hmd_known_values() {
        let vmd = VmdRejection::default();
        assert_eq!(vmd.acceptance(-1200.0), 0.5);
        assert_eq!(vmd.acceptance(300.0), 1.0 / 1.5);
        assert_eq!(vmd.acceptance(99.9), 1.0);
        assert_eq!(vmd.acceptance(1500.0), 0.0);
        let mut rng = crate::rng::stream_rng(0, 0, 0);
        let kept: Vec<f64> = (0..1000)
            .filter_map(|_| vmd.accept(-1000.0, &mut rng))
            .collect();
        assert!(kept.iter().all(|&w| w == 2.0) && (400..600).contains(&kept.len()));
        // LL's proposal: |hmd| < 500 ft holds 1 / (1 + 0.8 + 2/3) of the mass.
        let hmd = HmdProposal::default();
        let total = 1.0 + 0.8 + 1.0 / 1.5;
        assert!((hmd.density(-100.0) - 0.5 / total / 500.0).abs() < 1e-18);
        assert!((hmd.density(1000.0) - 0.5 * 0.8 / total / 1000.0).abs() < 1e-18);
        assert!((hmd.density(18_240.0) - 0.5 / 1.5 / total / 16_740.0).abs() < 1e-18);
        assert_eq!(hmd.density(18_240.5), 0.0);
        assert!((hmd.weight(100.0) - (0.5 / 18_240.0) / (0.5 / total / 500.0)).abs() < 1e-15);
        // Truncated at 1000 ft: bins 0-500 (mass 1) and 500-1000 (0.8 x half the bin).
        let cut = HmdProposal::new(
            LL_HMD_EDGES_FT.to_vec(),
            LL_HMD_PROPORTIONS.to_vec(),
            1000.0,
        )
        .unwrap();
        assert_eq!(cut.edges_ft(), &[0.0, 500.0, 1000.0]);
        assert!((cut.density(700.0) - 0.5 * 0.4 / 1.4 / 500.0).abs() < 1e-18);
        assert!(
            HmdProposal::new(LL_HMD_EDGES_FT.to_vec(), vec![1.0, 0.0, 0.5], 18_240.0).is_err(),
            "a zero-mass bin inside the target is refused"
        );
        assert!(
            HmdProposal::new(
                LL_HMD_EDGES_FT.to_vec(),
                LL_HMD_PROPORTIONS.to_vec(),
                20_000.0
            )
            .is_err()
        );
    }

    #[test]
    fn relative_speed_integral_matches_quadrature() {
        for (v1, v2, dh) in [
            (200.0, 150.0, 0.0),
            (300.0, 50.0, 20.0),
            (100.0, 100.0, 0.0),
            (250.0, 0.0, 10.0),
        ] {
            let n = 200_000;
            let q: f64 = (0..n)
                .map(|i| {
                    let psi = 2.0 * PI * (i as f64 + 0.5) / n as f64;
                    (v1 * v1 + v2 * v2 - 2.0 * v1 * v2 * psi.cos() + dh * dh).sqrt()
                })
                .sum::<f64>()
                * 2.0
                * PI
                / n as f64;
            let exact = relative_speed_heading_integral(v1, v2, dh);
            assert!(
                (exact - q).abs() < 1e-6 * q,
                "{v1} {v2} {dh}: {exact} vs {q}"
            );
        }
        // Equal speeds, level: mean |v_rel| = 4 v / pi (chord average), integral 8 v.
        assert!((relative_speed_heading_integral(100.0, 100.0, 0.0) - 800.0).abs() < 1e-9);
    }
}
