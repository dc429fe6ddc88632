//! A small rule-based logic for every dimension: the straight-line closest-approach test that
//! TCAS-like logics start from. It is not an MDP logic; tests and examples use it to exercise the
//! closed loop without a solved table, and it is a transparent baseline.
//!
//! Each second, from the belief's weighted mean relative state it predicts the horizontal and
//! vertical closest approach of straight-line motion. When the time to horizontal CPA is within
//! `alert_time_s`, the predicted horizontal miss is under `horizontal_radius_ft` and the vertical
//! separation at CPA under `vertical_radius_ft`, it issues its advisory in the sense that
//! increases the miss (the first allowed one of its two senses), and keeps it until the threat
//! is over.

use crate::error::SimError;
use crate::logic::{
    ActionMask, AdvisoryInfo, AdvisoryLogic, Dimension, Maneuver, Sense, strength_of,
};
use crate::relative::RelativeState;
use casx_dynamics::{SpeedAdvisory, TurnAdvisory, VerticalAdvisory};

/// The rule-based logic of one dimension (see the module documentation).
#[derive(Debug, Clone)]
pub struct RuleLogic {
    dimension: Dimension,
    advisories: Vec<AdvisoryInfo>,
    /// Alert when the time to horizontal CPA is at most this (s).
    pub alert_time_s: f64,
    /// Predicted horizontal miss below which it alerts (ft).
    pub horizontal_radius_ft: f64,
    /// Predicted vertical separation at CPA below which it alerts (ft).
    pub vertical_radius_ft: f64,
}

fn info(name: &str, sense: Sense, maneuver: Maneuver) -> AdvisoryInfo {
    AdvisoryInfo {
        name: name.to_string(),
        sense,
        strength: strength_of(&maneuver, false),
        maneuver,
    }
}

impl RuleLogic {
    /// The rule logic of `dimension` with a 40 s alerting time, 2000 ft and 600 ft radii.
    /// Advisories: COC and two senses: speed SA/SD at 0.0625 g, horizontal left/right at 3 deg/s,
    /// vertical climb/descend at 1500 ft/min.
    pub fn new(dimension: Dimension) -> Self {
        let coc = info("COC", Sense::None, Maneuver::None);
        let advisories = match dimension {
            Dimension::Speed => vec![
                coc,
                info(
                    "SD",
                    Sense::Decelerate,
                    Maneuver::Speed(SpeedAdvisory::DECELERATE),
                ),
                info(
                    "SA",
                    Sense::Accelerate,
                    Maneuver::Speed(SpeedAdvisory::ACCELERATE),
                ),
            ],
            Dimension::Horizontal => vec![
                coc,
                info(
                    "SL",
                    Sense::Left,
                    Maneuver::Turn(TurnAdvisory::from_deg_per_s(3.0)),
                ),
                info(
                    "SR",
                    Sense::Right,
                    Maneuver::Turn(TurnAdvisory::from_deg_per_s(-3.0)),
                ),
            ],
            Dimension::Vertical => vec![
                coc,
                info(
                    "CL1500",
                    Sense::Up,
                    Maneuver::Vertical(VerticalAdvisory::climb_at_least(25.0)),
                ),
                info(
                    "DES1500",
                    Sense::Down,
                    Maneuver::Vertical(VerticalAdvisory::descend_at_least(25.0)),
                ),
            ],
        };
        Self {
            dimension,
            advisories,
            alert_time_s: 40.0,
            horizontal_radius_ft: 2000.0,
            vertical_radius_ft: 600.0,
        }
    }
}

/// Straight-line horizontal CPA of a relative state: (time to CPA s, miss distance ft); the
/// logics crate's CPA (the one the HorizontalCAS reward uses).
pub fn horizontal_cpa(s: &RelativeState) -> (f64, f64) {
    casx_logics::straight_line_cpa(s.r_ft, s.theta_rad, s.psi_rad, s.v_own_fps, s.v_int_fps)
}

impl AdvisoryLogic for RuleLogic {
    fn dimension(&self) -> Dimension {
        self.dimension
    }

    fn advisories(&self) -> &[AdvisoryInfo] {
        &self.advisories
    }

    fn advise(
        &self,
        belief: &[(f64, RelativeState)],
        previous: usize,
        mask: ActionMask,
    ) -> Result<usize, SimError> {
        // Weighted mean of the belief (angles through their unit vectors).
        let mut m = RelativeState::default();
        let (mut tc, mut ts, mut pc, mut ps, mut total) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (w, s) in belief {
            total += w;
            m.r_ft += w * s.r_ft;
            m.v_own_fps += w * s.v_own_fps;
            m.v_int_fps += w * s.v_int_fps;
            m.h_ft += w * s.h_ft;
            m.own_vertical_rate_fps += w * s.own_vertical_rate_fps;
            m.int_vertical_rate_fps += w * s.int_vertical_rate_fps;
            tc += w * s.theta_rad.cos();
            ts += w * s.theta_rad.sin();
            pc += w * s.psi_rad.cos();
            ps += w * s.psi_rad.sin();
        }
        if total <= 0.0 {
            return Ok(0);
        }
        for v in [&mut m.r_ft, &mut m.v_own_fps, &mut m.v_int_fps, &mut m.h_ft] {
            *v /= total;
        }
        m.own_vertical_rate_fps /= total;
        m.int_vertical_rate_fps /= total;
        m.theta_rad = ts.atan2(tc);
        m.psi_rad = ps.atan2(pc);

        let (t_cpa, miss) = horizontal_cpa(&m);
        let h_cpa = m.h_ft + (m.int_vertical_rate_fps - m.own_vertical_rate_fps) * t_cpa;
        let threat = t_cpa <= self.alert_time_s
            && miss < self.horizontal_radius_ft
            && h_cpa.abs() < self.vertical_radius_ft
            && m.r_ft > 0.0;
        if !threat {
            return Ok(0);
        }
        let allowed = |a: usize| mask & (1 << a) != 0;
        if previous != 0 && allowed(previous) {
            return Ok(previous);
        }
        // Preferred sense: away from the intruder's predicted position.
        let first = match self.dimension {
            // Intruder above at CPA: descend.
            Dimension::Vertical => {
                if h_cpa > 0.0 {
                    2
                } else {
                    1
                }
            }
            // Intruder on the left: turn right.
            Dimension::Horizontal => {
                if m.theta_rad > 0.0 {
                    2
                } else {
                    1
                }
            }
            // Intruder ahead (closing from the front): slow down; behind: speed up.
            Dimension::Speed => {
                if m.theta_rad.cos() > 0.0 {
                    1
                } else {
                    2
                }
            }
        };
        let second = 3 - first;
        Ok(if allowed(first) {
            first
        } else if allowed(second) {
            second
        } else {
            0
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn head_on(r: f64, lateral: f64, h: f64) -> RelativeState {
        RelativeState {
            r_ft: r.hypot(lateral),
            theta_rad: lateral.atan2(r),
            psi_rad: PI,
            v_own_fps: 200.0,
            v_int_fps: 200.0,
            h_ft: h,
            ..Default::default()
        }
    }

    #[test]
    fn cpa_by_hand() {
        // Head-on, 8000 ft ahead, 300 ft to the left, closing at 400 ft/s: CPA after 20 s with
        // the lateral offset as miss distance.
        let (t, miss) = horizontal_cpa(&head_on(8000.0, 300.0, 0.0));
        assert!(
            (t - 20.0).abs() < 1e-9 && (miss - 300.0).abs() < 1e-9,
            "{t} {miss}"
        );
    }

    #[test]
    fn alerts_away_from_the_threat_and_respects_the_mask() {
        let h = RuleLogic::new(Dimension::Horizontal);
        // Intruder slightly left: turn right (index 2, SR).
        let belief = [(1.0, head_on(8000.0, 300.0, 0.0))];
        assert_eq!(h.advise(&belief, 0, u64::MAX).unwrap(), 2);
        // Right masked out: left.
        assert_eq!(h.advise(&belief, 0, 0b011).unwrap(), 1);
        // Too far (60 s to CPA) or too high (1000 ft): no alert.
        assert_eq!(
            h.advise(&[(1.0, head_on(24_000.0, 300.0, 0.0))], 0, u64::MAX)
                .unwrap(),
            0
        );
        assert_eq!(
            h.advise(&[(1.0, head_on(8000.0, 300.0, 1000.0))], 0, u64::MAX)
                .unwrap(),
            0
        );
        // Vertical: intruder 200 ft above: descend (index 2).
        let v = RuleLogic::new(Dimension::Vertical);
        assert_eq!(
            v.advise(&[(1.0, head_on(8000.0, 0.0, 200.0))], 0, u64::MAX)
                .unwrap(),
            2
        );
    }
}
