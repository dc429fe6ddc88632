//! The tracker: one constant-velocity Kalman filter per axis (east, north, altitude) and per
//! tracked aircraft, fed with the surveillance measurements of position and velocity, and the
//! weighted belief samples it hands to QMDP.

use crate::surveillance::{Measurement, Nacp, SurveillanceModel};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Position-velocity Kalman filter along one axis (position and velocity both measured).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisFilter {
    /// Estimated position (ft).
    pub position: f64,
    /// Estimated velocity (ft/s).
    pub velocity: f64,
    /// Covariance `[[p00, p01], [p01, p11]]`.
    pub p00: f64,
    /// Position-velocity covariance.
    pub p01: f64,
    /// Velocity variance.
    pub p11: f64,
}

impl AxisFilter {
    /// Start from a first measurement with its noise variances.
    pub fn from_measurement(position: f64, velocity: f64, var_p: f64, var_v: f64) -> Self {
        Self {
            position,
            velocity,
            p00: var_p,
            p01: 0.0,
            p11: var_v,
        }
    }

    /// Predict `dt` seconds ahead under white acceleration noise of standard deviation `accel_sd`.
    pub fn predict(&mut self, dt: f64, accel_sd: f64) {
        self.position += self.velocity * dt;
        let q = accel_sd * accel_sd;
        let (p00, p01, p11) = (self.p00, self.p01, self.p11);
        self.p00 = p00 + 2.0 * dt * p01 + dt * dt * p11 + q * dt.powi(4) / 4.0;
        self.p01 = p01 + dt * p11 + q * dt.powi(3) / 2.0;
        self.p11 = p11 + q * dt * dt;
    }

    /// Update with measured position and velocity of variances `var_p`, `var_v`.
    pub fn update(&mut self, z_p: f64, z_v: f64, var_p: f64, var_v: f64) {
        // S = P + R; K = P S^-1; x += K (z - x); P = (I - K) P.
        let (s00, s01, s11) = (self.p00 + var_p, self.p01, self.p11 + var_v);
        let det = s00 * s11 - s01 * s01;
        let (i00, i01, i11) = (s11 / det, -s01 / det, s00 / det);
        let (p00, p01, p11) = (self.p00, self.p01, self.p11);
        let k00 = p00 * i00 + p01 * i01;
        let k01 = p00 * i01 + p01 * i11;
        let k10 = p01 * i00 + p11 * i01;
        let k11 = p01 * i01 + p11 * i11;
        let (rp, rv) = (z_p - self.position, z_v - self.velocity);
        self.position += k00 * rp + k01 * rv;
        self.velocity += k10 * rp + k11 * rv;
        self.p00 = (1.0 - k00) * p00 - k01 * p01;
        self.p01 = (1.0 - k00) * p01 - k01 * p11;
        self.p11 = -k10 * p01 + (1.0 - k11) * p11;
    }

    /// A draw `(position, velocity)` from the posterior, given two standard normal values.
    pub fn draw(&self, n0: f64, n1: f64) -> (f64, f64) {
        let l00 = self.p00.max(0.0).sqrt();
        let l10 = if l00 > 0.0 { self.p01 / l00 } else { 0.0 };
        let l11 = (self.p11 - l10 * l10).max(0.0).sqrt();
        (
            self.position + l00 * n0,
            self.velocity + l10 * n0 + l11 * n1,
        )
    }
}

/// A point-mass state in Cartesian form (what the tracker estimates).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    /// East position (ft).
    pub x_ft: f64,
    /// North position (ft).
    pub y_ft: f64,
    /// Altitude (ft).
    pub h_ft: f64,
    /// East velocity (ft/s).
    pub vx_fps: f64,
    /// North velocity (ft/s).
    pub vy_fps: f64,
    /// Vertical rate (ft/s).
    pub vh_fps: f64,
}

/// Tracker tuning.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrackerConfig {
    /// Horizontal acceleration noise sd (ft/s^2); covers a 3 deg/s turn at 200 ft/s (10 ft/s^2).
    pub horizontal_accel_sd_fps2: f64,
    /// Vertical acceleration noise sd (ft/s^2); covers the g/4 and g/3 vertical manoeuvres.
    pub vertical_accel_sd_fps2: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            horizontal_accel_sd_fps2: 8.0,
            vertical_accel_sd_fps2: 8.0,
        }
    }
}

/// The track of one aircraft: three axis filters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AircraftTrack {
    /// East axis.
    pub x: AxisFilter,
    /// North axis.
    pub y: AxisFilter,
    /// Vertical axis.
    pub h: AxisFilter,
    var_hp: f64,
    var_vp: f64,
    var_v: f64,
    var_vh: f64,
}

/// Measurement variances never go below this (ft^2 or ft^2/s^2), so that perfect surveillance
/// keeps the filter well defined.
const MIN_VARIANCE: f64 = 1e-9;

impl AircraftTrack {
    /// Start a track from a first measurement of an aircraft of category `nacp`.
    pub fn start(m: &Measurement, nacp: Nacp, model: &SurveillanceModel) -> Self {
        let noise = if model.noisy { 1.0 } else { 0.0 };
        let var_hp = (noise * nacp.horizontal_sd_ft()).powi(2).max(MIN_VARIANCE);
        let var_vp = (noise * nacp.vertical_sd_ft()).powi(2).max(MIN_VARIANCE);
        let var_v = (noise * model.velocity_sd_fps).powi(2).max(MIN_VARIANCE);
        let var_vh = (noise * model.vertical_rate_sd_fps)
            .powi(2)
            .max(MIN_VARIANCE);
        Self {
            x: AxisFilter::from_measurement(m.x_ft, m.vx_fps, var_hp, var_v),
            y: AxisFilter::from_measurement(m.y_ft, m.vy_fps, var_hp, var_v),
            h: AxisFilter::from_measurement(m.h_ft, m.vh_fps, var_vp, var_vh),
            var_hp,
            var_vp,
            var_v,
            var_vh,
        }
    }

    /// Predict `dt` seconds and fold in the next measurement.
    pub fn step(&mut self, m: &Measurement, dt: f64, config: &TrackerConfig) {
        self.x.predict(dt, config.horizontal_accel_sd_fps2);
        self.y.predict(dt, config.horizontal_accel_sd_fps2);
        self.h.predict(dt, config.vertical_accel_sd_fps2);
        self.x.update(m.x_ft, m.vx_fps, self.var_hp, self.var_v);
        self.y.update(m.y_ft, m.vy_fps, self.var_hp, self.var_v);
        self.h.update(m.h_ft, m.vh_fps, self.var_vp, self.var_vh);
    }

    /// The posterior mean.
    pub fn mean(&self) -> Kinematics {
        Kinematics {
            x_ft: self.x.position,
            y_ft: self.y.position,
            h_ft: self.h.position,
            vx_fps: self.x.velocity,
            vy_fps: self.y.velocity,
            vh_fps: self.h.velocity,
        }
    }

    /// One random draw from the posterior.
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> Kinematics {
        let mut n = || -> f64 { StandardNormal.sample(rng) };
        let (x, vx) = self.x.draw(n(), n());
        let (y, vy) = self.y.draw(n(), n());
        let (h, vh) = self.h.draw(n(), n());
        Kinematics {
            x_ft: x,
            y_ft: y,
            h_ft: h,
            vx_fps: vx,
            vy_fps: vy,
            vh_fps: vh,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn static_update_halves_variance_for_equal_noise() {
        // Prior variance 4 on position and velocity, no cross terms, measurement variances 4:
        // the posterior is the average of prior and measurement, variance 2.
        let mut f = AxisFilter::from_measurement(0.0, 0.0, 4.0, 4.0);
        f.update(2.0, 4.0, 4.0, 4.0);
        assert!((f.position - 1.0).abs() < 1e-12 && (f.velocity - 2.0).abs() < 1e-12);
        assert!((f.p00 - 2.0).abs() < 1e-12 && f.p01.abs() < 1e-12 && (f.p11 - 2.0).abs() < 1e-12);
    }

    #[test]
    fn predict_propagates_covariance() {
        // P = diag(1, 1), dt = 1, no process noise: F P F^T = [[2, 1], [1, 1]].
        let mut f = AxisFilter::from_measurement(10.0, 3.0, 1.0, 1.0);
        f.predict(1.0, 0.0);
        assert_eq!((f.position, f.p00, f.p01, f.p11), (13.0, 2.0, 1.0, 1.0));
    }

    #[test]
    fn tracker_converges_on_straight_flight_with_smaller_error_than_raw() {
        let model = SurveillanceModel::default();
        let cfg = TrackerConfig::default();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (mut raw_err, mut trk_err) = (0.0, 0.0);
        for run in 0..200 {
            let mut truth = casx_dynamics::AircraftState {
                x_ft: 1000.0 * run as f64,
                ground_speed_fps: 200.0,
                heading_rad: 0.3,
                ..Default::default()
            };
            let m0 = model.measure(&truth, Nacp::Nacp8, 0.0, &mut rng);
            let mut track = AircraftTrack::start(&m0, Nacp::Nacp8, &model);
            for _ in 0..30 {
                truth.x_ft += 200.0 * 0.3f64.cos();
                truth.y_ft += 200.0 * 0.3f64.sin();
                let m = model.measure(&truth, Nacp::Nacp8, 0.0, &mut rng);
                track.step(&m, 1.0, &cfg);
            }
            let m = model.measure(&truth, Nacp::Nacp8, 0.0, &mut rng);
            raw_err += (m.x_ft - truth.x_ft).powi(2);
            trk_err += (track.x.position - truth.x_ft).powi(2);
        }
        assert!(trk_err < 0.6 * raw_err, "tracked {trk_err} raw {raw_err}");
    }
}
