//! Separation monitoring between two piecewise-linear trajectories: the minimum horizontal and
//! vertical separations, the NMAC test and DEGAS's time of closest approach, all evaluated
//! analytically within each step so that a pass between two samples cannot be missed.
//!
//! Between two samples the relative position is taken to move linearly (the simulator's
//! point-mass steps translate along the state's velocity over the step, so this is exact for its
//! positions; see `docs/decisions/sim.md`).

use crate::altimetry::{NMAC_HORIZONTAL_FT, NMAC_VERTICAL_FT};
use std::f64::consts::PI;

/// The relative geometry of the two aircraft at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RelativeSample {
    /// Time (s).
    pub t_s: f64,
    /// Intruder east position minus ownship's (ft).
    pub dx_ft: f64,
    /// Intruder north position minus ownship's (ft).
    pub dy_ft: f64,
    /// Intruder altitude minus ownship's (ft).
    pub dh_ft: f64,
    /// Intruder heading minus ownship heading (rad, wrapped).
    pub rel_heading_rad: f64,
    /// Mean of the two altitudes (ft): selects the altimetry layer at TCA.
    pub mean_altitude_ft: f64,
}

impl RelativeSample {
    fn lerp(&self, other: &Self, s: f64) -> Self {
        let l = |a: f64, b: f64| a + s * (b - a);
        Self {
            t_s: l(self.t_s, other.t_s),
            dx_ft: l(self.dx_ft, other.dx_ft),
            dy_ft: l(self.dy_ft, other.dy_ft),
            dh_ft: l(self.dh_ft, other.dh_ft),
            rel_heading_rad: wrap_pi(
                self.rel_heading_rad + s * wrap_pi(other.rel_heading_rad - self.rel_heading_rad),
            ),
            mean_altitude_ft: l(self.mean_altitude_ft, other.mean_altitude_ft),
        }
    }

    fn hsep(&self) -> f64 {
        self.dx_ft.hypot(self.dy_ft)
    }
}

/// Wrap an angle to `[-pi, pi]`.
pub fn wrap_pi(a: f64) -> f64 {
    if (-PI..=PI).contains(&a) {
        a
    } else {
        (a + PI).rem_euclid(2.0 * PI) - PI
    }
}

/// The open interval of `s` where `lo < a + b s < hi`, or `None` if empty (all of the real line
/// when `b == 0` and `a` is inside).
fn linear_band(a: f64, b: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
    if b == 0.0 {
        return (lo < a && a < hi).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let (s1, s2) = ((lo - a) / b, (hi - a) / b);
    Some((s1.min(s2), s1.max(s2)))
}

/// The open interval of `s` where `|p + s d| < radius` (2-D), or `None`.
fn disc_band(px: f64, py: f64, dx: f64, dy: f64, radius: f64) -> Option<(f64, f64)> {
    let a = dx * dx + dy * dy;
    let b = 2.0 * (px * dx + py * dy);
    let c = px * px + py * py - radius * radius;
    if a == 0.0 {
        return (c < 0.0).then_some((f64::NEG_INFINITY, f64::INFINITY));
    }
    let disc = b * b - 4.0 * a * c;
    if disc <= 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    // Numerically stable roots.
    let q = -0.5 * (b + b.signum() * sq);
    let (r1, r2) = if q == 0.0 {
        (-sq / (2.0 * a), sq / (2.0 * a))
    } else {
        (q / a, c / q)
    };
    Some((r1.min(r2), r1.max(r2)))
}

/// The fraction `s` in `[0, 1]` minimising `|p + s d|`.
fn closest_fraction(px: f64, py: f64, dx: f64, dy: f64) -> f64 {
    let a = dx * dx + dy * dy;
    if a == 0.0 {
        0.0
    } else {
        (-(px * dx + py * dy) / a).clamp(0.0, 1.0)
    }
}

/// What the monitor found over a whole encounter.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SeparationSummary {
    /// Whether horizontal < 500 ft and vertical < 100 ft held at some instant.
    pub nmac: bool,
    /// First instant of NMAC (s), if any.
    pub nmac_time_s: Option<f64>,
    /// Minimum horizontal separation over the encounter (ft).
    pub min_hsep_ft: f64,
    /// Minimum absolute vertical separation over the encounter (ft).
    pub min_vsep_ft: f64,
    /// The relative geometry at the time of minimum horizontal separation (CPA).
    pub at_cpa: RelativeSample,
    /// The relative geometry at DEGAS's TCA: the CPA, or, if the horizontal separation ever fell
    /// under 500 ft, the instant of minimum vertical separation while it was under 500 ft.
    pub at_tca: RelativeSample,
    /// Whether `at_tca` lies in the phase where the horizontal separation was under 500 ft. Its
    /// horizontal separation can then be exactly 500 ft (the instant of entry into, or exit from,
    /// the disc when the vertical separation is smallest there), which is the limit of NMAC
    /// instants and must count as inside.
    pub tca_inside_disc: bool,
}

/// Accumulates the separation figures of a trajectory pair, one sample at a time.
#[derive(Debug, Clone, Default)]
pub struct SeparationMonitor {
    prev: Option<RelativeSample>,
    nmac_time_s: Option<f64>,
    min_hsep: Option<(f64, RelativeSample)>,
    min_vsep_ft: f64,
    /// Minimum |dh| while the horizontal separation is under the NMAC radius.
    cylinder: Option<(f64, RelativeSample)>,
    /// Smallest `max(hsep / 500, |dh| / 100)` over the instants examined (the stepping
    /// simulator's miss distance).
    min_cylinder_ratio: f64,
}

impl SeparationMonitor {
    /// An empty monitor.
    pub fn new() -> Self {
        Self {
            min_vsep_ft: f64::INFINITY,
            min_cylinder_ratio: f64::INFINITY,
            ..Self::default()
        }
    }

    /// Add the next sample (times must increase); the segment from the previous sample is
    /// examined analytically.
    pub fn push(&mut self, sample: RelativeSample) {
        let Some(prev) = self.prev.replace(sample) else {
            self.consider_point(&sample);
            return;
        };
        let (px, py) = (prev.dx_ft, prev.dy_ft);
        let (dx, dy) = (sample.dx_ft - px, sample.dy_ft - py);
        let dh = sample.dh_ft - prev.dh_ft;

        // Minimum horizontal separation within the segment.
        let s = closest_fraction(px, py, dx, dy);
        self.consider_hsep(&prev.lerp(&sample, s));
        self.consider_point(&sample);

        // Minimum vertical separation: endpoints (done) or the zero crossing.
        if dh != 0.0 {
            let s0 = -prev.dh_ft / dh;
            if (0.0..=1.0).contains(&s0) {
                self.min_vsep_ft = 0.0;
            }
        }

        if let Some((h1, h2)) = disc_band(px, py, dx, dy, NMAC_HORIZONTAL_FT) {
            let (c1, c2) = (h1.max(0.0), h2.min(1.0));
            if c1 <= c2 {
                // DEGAS TCA candidate: min |dh| on [c1, c2] (endpoints or the zero crossing).
                let mut candidates = [c1, c2, c1];
                if dh != 0.0 {
                    let s0 = -prev.dh_ft / dh;
                    if (c1..=c2).contains(&s0) {
                        candidates[2] = s0;
                    }
                }
                for s in candidates {
                    let at = prev.lerp(&sample, s);
                    if at.hsep() < NMAC_HORIZONTAL_FT || c1 < c2 {
                        self.consider_cylinder(&at);
                    }
                }
                // NMAC: the horizontal and vertical open bands overlap inside [0, 1].
                if self.nmac_time_s.is_none()
                    && let Some((v1, v2)) =
                        linear_band(prev.dh_ft, dh, -NMAC_VERTICAL_FT, NMAC_VERTICAL_FT)
                {
                    let lo = h1.max(v1);
                    let hi = h2.min(v2);
                    if lo < hi && lo < 1.0 && hi > 0.0 {
                        self.nmac_time_s = Some(prev.t_s + lo.max(0.0) * (sample.t_s - prev.t_s));
                    }
                }
            }
        }
    }

    fn consider_point(&mut self, at: &RelativeSample) {
        self.consider_hsep(at);
        self.min_vsep_ft = self.min_vsep_ft.min(at.dh_ft.abs());
        if at.hsep() < NMAC_HORIZONTAL_FT {
            self.consider_cylinder(at);
            if at.dh_ft.abs() < NMAC_VERTICAL_FT && self.nmac_time_s.is_none() {
                self.nmac_time_s = Some(at.t_s);
            }
        }
    }

    fn consider_hsep(&mut self, at: &RelativeSample) {
        let d = at.hsep();
        let ratio = (d / NMAC_HORIZONTAL_FT).max(at.dh_ft.abs() / NMAC_VERTICAL_FT);
        self.min_cylinder_ratio = self.min_cylinder_ratio.min(ratio);
        if self.min_hsep.is_none_or(|(best, _)| d < best) {
            self.min_hsep = Some((d, *at));
        }
    }

    fn consider_cylinder(&mut self, at: &RelativeSample) {
        let v = at.dh_ft.abs();
        if self.cylinder.is_none_or(|(best, _)| v < best) {
            self.cylinder = Some((v, *at));
        }
    }

    /// The smallest `max(hsep / 500 ft, |dh| / 100 ft)` over the sampled instants and each
    /// segment's closest horizontal approach (infinite before any sample). Below 1 only inside
    /// the NMAC cylinder; an NMAC between those instants can leave it above 1.
    pub fn min_cylinder_ratio(&self) -> f64 {
        self.min_cylinder_ratio
    }

    /// The summary of everything pushed so far.
    pub fn summary(&self) -> SeparationSummary {
        let (min_hsep_ft, at_cpa) = self
            .min_hsep
            .unwrap_or((f64::INFINITY, RelativeSample::default()));
        let at_tca = self.cylinder.map_or(at_cpa, |(_, at)| at);
        SeparationSummary {
            nmac: self.nmac_time_s.is_some(),
            nmac_time_s: self.nmac_time_s,
            min_hsep_ft,
            min_vsep_ft: self.min_vsep_ft,
            at_cpa,
            at_tca,
            tca_inside_disc: self.cylinder.is_some(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn sample(t: f64, dx: f64, dy: f64, dh: f64) -> RelativeSample {
        RelativeSample {
            t_s: t,
            dx_ft: dx,
            dy_ft: dy,
            dh_ft: dh,
            ..Default::default()
        }
    }

    #[test]
    fn pass_between_samples_is_an_nmac() {
        // Head-on at 400 ft/s closure: dx goes 200 -> -200 in one step, dy = 300 (hsep 300 at
        // mid-step), dh = 50 constant. Both samples are at hsep sqrt(200^2+300^2) = 360 < 500,
        // so also try a faster pass where neither sample is inside: dx 800 -> -800, dy 300.
        let mut m = SeparationMonitor::new();
        m.push(sample(0.0, 800.0, 300.0, 50.0));
        m.push(sample(1.0, -800.0, 300.0, 50.0));
        let s = m.summary();
        assert!(s.nmac);
        assert!((s.min_hsep_ft - 300.0).abs() < 1e-9);
        // Inside the disc for |dx| < 400 (sqrt(500^2 - 300^2)): entry at s = 400/1600 = 0.25.
        assert!((s.nmac_time_s.unwrap() - 0.25).abs() < 1e-12);
        assert!((s.at_cpa.t_s - 0.5).abs() < 1e-12);
    }

    #[test]
    fn vertical_pass_outside_horizontal_window_is_not_an_nmac() {
        // Horizontal window: dx from 800 to -800 with dy = 300: inside for s in (0.25, 0.75).
        // Vertical: dh from 1000 to -1000: |dh| < 100 for s in (0.45, 0.55): overlap, NMAC.
        let mut m = SeparationMonitor::new();
        m.push(sample(0.0, 800.0, 300.0, 1000.0));
        m.push(sample(1.0, -800.0, 300.0, -1000.0));
        assert!(m.summary().nmac);
        assert_eq!(m.summary().at_tca.dh_ft.abs(), 0.0);
        // Vertical band (0.0, 0.1) only (dh 100 -> ... crossing 0 at s = 0.05 with slope -2000):
        // dh from 100 to -1900: |dh| < 100 for s in (0, 0.1): no overlap with (0.25, 0.75).
        let mut m = SeparationMonitor::new();
        m.push(sample(0.0, 800.0, 300.0, 100.0));
        m.push(sample(1.0, -800.0, 300.0, -1900.0));
        let s = m.summary();
        assert!(!s.nmac);
        assert_eq!(s.min_vsep_ft, 0.0);
        // DEGAS TCA: min |dh| while hsep < 500, at s = 0.25: dh = 100 - 500 = -400.
        assert!((s.at_tca.dh_ft + 400.0).abs() < 1e-9);
        // That instant is the entry into the disc (hsep exactly 500 ft), and it counts as inside.
        assert!((s.at_tca.hsep() - 500.0).abs() < 1e-9);
        assert!(s.tca_inside_disc);
    }

    #[test]
    fn a_miss_outside_the_disc_has_its_tca_at_cpa() {
        let mut m = SeparationMonitor::new();
        m.push(sample(0.0, 800.0, 600.0, 0.0));
        m.push(sample(1.0, -800.0, 600.0, 0.0));
        let s = m.summary();
        assert!(!s.tca_inside_disc && !s.nmac);
        assert!((s.at_tca.hsep() - 600.0).abs() < 1e-9);
    }

    proptest! {
        /// The analytic segment test agrees with a fine sub-sampling of the segment (away from
        /// the boundary, where the sub-sampling itself is unreliable).
        #[test]
        fn agrees_with_fine_sampling(
            x0 in -2000.0f64..2000.0, y0 in -2000.0f64..2000.0, h0 in -400.0f64..400.0,
            x1 in -2000.0f64..2000.0, y1 in -2000.0f64..2000.0, h1 in -400.0f64..400.0,
        ) {
            let mut m = SeparationMonitor::new();
            m.push(sample(0.0, x0, y0, h0));
            m.push(sample(1.0, x1, y1, h1));
            let s = m.summary();
            let n = 20_000;
            let mut fine_nmac = false;
            let mut fine_min = f64::INFINITY;
            let mut margin = f64::INFINITY;
            for i in 0..=n {
                let f = i as f64 / n as f64;
                let (x, y, h) = (x0 + f * (x1 - x0), y0 + f * (y1 - y0), h0 + f * (h1 - h0));
                let d = x.hypot(y);
                fine_min = fine_min.min(d);
                fine_nmac |= d < 500.0 && h.abs() < 100.0;
                margin = margin.min((d - 500.0).abs().max((h.abs() - 100.0).abs()));
            }
            prop_assert!(s.min_hsep_ft <= fine_min + 1e-9);
            prop_assert!(fine_min - s.min_hsep_ft < 1.0);
            if fine_nmac {
                prop_assert!(s.nmac);
            }
            if s.nmac && !fine_nmac {
                // Only a sliver too thin for the sampling.
                prop_assert!(margin < 1.0);
            }
        }
    }
}
