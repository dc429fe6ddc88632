//! ADS-B-like surveillance (FORMULATION section 8): noisy measurements of an aircraft's position,
//! horizontal velocity and vertical rate, with the position accuracy set by its NACp category.

use casx_dynamics::AircraftState;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Feet per metre.
pub const FT_PER_M: f64 = 1.0 / 0.3048;

/// ADS-B navigation accuracy category for position (NACp).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Nacp {
    /// NACp 8 (95% bound 92.6 m).
    Nacp8,
    /// NACp 9 (95% bound 30 m).
    Nacp9,
    /// NACp 10 (95% bound 10 m).
    Nacp10,
}

impl Nacp {
    /// Standard deviation of each horizontal position coordinate (ft): 46.5, 15, 5 m.
    pub fn horizontal_sd_ft(self) -> f64 {
        FT_PER_M
            * match self {
                Nacp::Nacp8 => 46.5,
                Nacp::Nacp9 => 15.0,
                Nacp::Nacp10 => 5.0,
            }
    }

    /// Standard deviation of the altitude (ft): 22.5, 22.5, 7.5 m.
    pub fn vertical_sd_ft(self) -> f64 {
        FT_PER_M
            * match self {
                Nacp::Nacp8 | Nacp::Nacp9 => 22.5,
                Nacp::Nacp10 => 7.5,
            }
    }

    /// The category's number (8, 9 or 10).
    pub fn number(self) -> u8 {
        match self {
            Nacp::Nacp8 => 8,
            Nacp::Nacp9 => 9,
            Nacp::Nacp10 => 10,
        }
    }
}

/// The surveillance noise model.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurveillanceModel {
    /// `false`: perfect measurements (no noise at all), for tests and alerting-profile plots.
    pub noisy: bool,
    /// The ownship's own navigation category.
    pub own_nacp: Nacp,
    /// The intruder's category distribution: (category, probability), summing to 1.
    pub intruder_nacp: [(Nacp, f64); 3],
    /// Standard deviation of each horizontal velocity component (ft/s).
    pub velocity_sd_fps: f64,
    /// Standard deviation of the vertical rate (ft/s).
    pub vertical_rate_sd_fps: f64,
}

impl Default for SurveillanceModel {
    /// The speed-logic prototype's model: ownship NACp 10; intruder NACp 8/9/10 with 0.506,
    /// 0.403, 0.091; velocity sd 0.5 m/s per component; vertical rate sd 2.5 ft/s.
    fn default() -> Self {
        Self {
            noisy: true,
            own_nacp: Nacp::Nacp10,
            intruder_nacp: [
                (Nacp::Nacp8, 0.506),
                (Nacp::Nacp9, 0.403),
                (Nacp::Nacp10, 0.091),
            ],
            velocity_sd_fps: 0.5 * FT_PER_M,
            vertical_rate_sd_fps: 2.5,
        }
    }
}

impl SurveillanceModel {
    /// Perfect surveillance (measurements equal the truth).
    pub fn perfect() -> Self {
        Self {
            noisy: false,
            ..Self::default()
        }
    }

    /// Draw an intruder's NACp category from the model's distribution.
    pub fn draw_intruder_nacp<R: Rng + ?Sized>(&self, rng: &mut R) -> Nacp {
        let u: f64 = rng.random();
        let mut acc = 0.0;
        for (nacp, p) in self.intruder_nacp {
            acc += p;
            if u < acc {
                return nacp;
            }
        }
        self.intruder_nacp[2].0
    }

    /// One noisy measurement of `truth` with position accuracy `nacp`; `altitude_bias_ft` is the
    /// aircraft's altimetry bias (added to the reported altitude).
    pub fn measure<R: Rng + ?Sized>(
        &self,
        truth: &AircraftState,
        nacp: Nacp,
        altitude_bias_ft: f64,
        rng: &mut R,
    ) -> Measurement {
        if !self.noisy {
            return Measurement::exact(truth, altitude_bias_ft);
        }
        self.measure_with(truth, nacp, altitude_bias_ft, &draw_noise(rng))
    }

    /// The measurement [`measure`](Self::measure) makes when its six standard-normal draws are
    /// `z` (x, y, h, vx, vy, vh): the exact values plus `sd * z`. Without noise, the exact values.
    pub fn measure_with(
        &self,
        truth: &AircraftState,
        nacp: Nacp,
        altitude_bias_ft: f64,
        z: &[f64; 6],
    ) -> Measurement {
        let exact = Measurement::exact(truth, altitude_bias_ft);
        if !self.noisy {
            return exact;
        }
        let (hs, vs) = (nacp.horizontal_sd_ft(), nacp.vertical_sd_ft());
        Measurement {
            x_ft: exact.x_ft + hs * z[0],
            y_ft: exact.y_ft + hs * z[1],
            h_ft: exact.h_ft + vs * z[2],
            vx_fps: exact.vx_fps + self.velocity_sd_fps * z[3],
            vy_fps: exact.vy_fps + self.velocity_sd_fps * z[4],
            vh_fps: exact.vh_fps + self.vertical_rate_sd_fps * z[5],
        }
    }
}

/// Six standard-normal draws (x, y, h, vx, vy, vh), in the order [`SurveillanceModel::measure`]
/// takes them.
pub fn draw_noise<R: Rng + ?Sized>(rng: &mut R) -> [f64; 6] {
    let mut z = [0.0; 6];
    for v in &mut z {
        *v = StandardNormal.sample(rng);
    }
    z
}

/// One surveillance report of an aircraft (global frame, Cartesian velocity).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// East position (ft).
    pub x_ft: f64,
    /// North position (ft).
    pub y_ft: f64,
    /// Reported (barometric) altitude (ft).
    pub h_ft: f64,
    /// East velocity (ft/s).
    pub vx_fps: f64,
    /// North velocity (ft/s).
    pub vy_fps: f64,
    /// Vertical rate (ft/s).
    pub vh_fps: f64,
}

impl Measurement {
    /// The noiseless report of `truth` (altitude shifted by the altimetry bias).
    pub fn exact(truth: &AircraftState, altitude_bias_ft: f64) -> Self {
        let (s, c) = truth.heading_rad.sin_cos();
        Self {
            x_ft: truth.x_ft,
            y_ft: truth.y_ft,
            h_ft: truth.h_ft + altitude_bias_ft,
            vx_fps: truth.ground_speed_fps * c,
            vy_fps: truth.ground_speed_fps * s,
            vh_fps: truth.vertical_rate_fps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn noise_has_the_configured_spread() {
        let model = SurveillanceModel::default();
        let truth = AircraftState {
            ground_speed_fps: 100.0,
            ..Default::default()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let n = 50_000;
        let (mut sx, mut sh, mut svx, mut svh) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            let m = model.measure(&truth, Nacp::Nacp9, 0.0, &mut rng);
            sx += m.x_ft * m.x_ft;
            sh += m.h_ft * m.h_ft;
            svx += (m.vx_fps - 100.0).powi(2);
            svh += m.vh_fps * m.vh_fps;
        }
        let sd = |s: f64| (s / n as f64).sqrt();
        // 15 m = 49.21 ft; 22.5 m = 73.82 ft; 0.5 m/s = 1.640 ft/s; 2.5 ft/s.
        assert!((sd(sx) - 49.21).abs() < 0.7, "{}", sd(sx));
        assert!((sd(sh) - 73.82).abs() < 1.0, "{}", sd(sh));
        assert!((sd(svx) - 1.640).abs() < 0.03, "{}", sd(svx));
        assert!((sd(svh) - 2.5).abs() < 0.04, "{}", sd(svh));
    }

    #[test]
    fn intruder_nacp_frequencies() {
        let model = SurveillanceModel::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut counts = [0usize; 3];
        let n = 100_000;
        for _ in 0..n {
            counts[(model.draw_intruder_nacp(&mut rng).number() - 8) as usize] += 1;
        }
        let f = counts.map(|c| c as f64 / n as f64);
        assert!(
            (f[0] - 0.506).abs() < 0.005 && (f[1] - 0.403).abs() < 0.005,
            "{f:?}"
        );
    }
}
