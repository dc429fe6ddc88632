//! The ACAS Xu / HorizontalCAS reward (FORMULATION section 4), shared by the horizontal and the
//! speed logics. Terms are evaluated in the order of the HorizontalCAS source so that a
//! reproduction is bitwise faithful.

use crate::config::{Sense, XuRewardConfig};

/// Per-action facts the reward needs, and the state-only terms precomputed on the grid.
#[derive(Debug, Clone)]
pub(crate) struct XuReward {
    pub(crate) config: XuRewardConfig,
    pub(crate) senses: Vec<Sense>,
    pub(crate) strengths: Vec<u32>,
    pub(crate) strong: Vec<bool>,
    /// The MDP's time step (s): the interval of the NMAC term when `nmac_over_step` is set.
    pub(crate) time_step_s: f64,
    pub(crate) cache: Option<StateTerms>,
}

/// Largest continuous sub-grid whose state-only reward terms are precomputed (16 bytes each).
const MAX_CACHED_POINTS: usize = 1 << 24;

/// The state-only reward terms (NMAC term, COC term before the factor) at every point of the
/// continuous sub-grid (r, theta, psi, v_own, v_int), r fastest. The solver evaluates the reward
/// at grid points in every sweep; the cosines, square roots and exponentials of these two terms
/// would otherwise dominate a HorizontalCAS-sized solve. Values are computed by the same
/// expressions, so cached and direct rewards are bitwise equal.
#[derive(Debug, Clone)]
pub(crate) struct StateTerms {
    cuts: [Vec<f64>; 5],
    strides: [usize; 5],
    nmac: Vec<f64>,
    coc: Vec<f64>,
}

impl StateTerms {
    fn index(&self, x: [f64; 5]) -> Option<usize> {
        let mut index = 0;
        for d in 0..5 {
            let cuts = &self.cuts[d];
            let i = cuts.partition_point(|&c| c < x[d]);
            if i >= cuts.len() || cuts[i] != x[d] {
                return None;
            }
            index += i * self.strides[d];
        }
        Some(index)
    }
}

/// Closest point of approach of straight-line relative motion: (tCPA, dCPA). When the aircraft
/// are diverging (tCPA <= 0) or have no relative motion, tCPA = 0 and dCPA = r.
pub fn straight_line_cpa(r: f64, theta: f64, psi: f64, v_own: f64, v_int: f64) -> (f64, f64) {
    let relx = r * theta.cos();
    let rely = r * theta.sin();
    let dx = v_int * psi.cos() - v_own;
    let dy = v_int * psi.sin();
    let dv2 = dx * dx + dy * dy;
    let mut dcpa = r;
    let mut tcpa = 0.0;
    if dv2 > 0.0 {
        tcpa = (-relx * dx - rely * dy) / dv2;
        let xt = relx + dx * tcpa;
        let yt = rely + dy * tcpa;
        if tcpa > 0.0 {
            dcpa = (xt * xt + yt * yt).sqrt();
        } else {
            tcpa = 0.0;
        }
    }
    (tcpa, dcpa)
}

/// The smallest range of straight-line relative motion from the state `[r, theta, psi, v_own,
/// v_int]` over the next `dt` seconds (ft).
pub fn min_range_over([r, theta, psi, v_own, v_int]: [f64; 5], dt: f64) -> f64 {
    let (tcpa, dcpa) = straight_line_cpa(r, theta, psi, v_own, v_int);
    if tcpa <= dt {
        return dcpa;
    }
    let (px, py) = (r * theta.cos(), r * theta.sin());
    let (vx, vy) = (v_int * psi.cos() - v_own, v_int * psi.sin());
    (px + vx * dt).hypot(py + vy * dt)
}

impl XuReward {
    pub(crate) fn new(
        config: XuRewardConfig,
        senses: Vec<Sense>,
        strengths: Vec<u32>,
        strong: Vec<bool>,
        time_step_s: f64,
    ) -> Self {
        Self {
            config,
            senses,
            strengths,
            strong,
            time_step_s,
            cache: None,
        }
    }

    /// Precompute the state-only terms over the continuous grid `cuts` (skipped when too large).
    pub(crate) fn with_cache(mut self, cuts: &[Vec<f64>; 5]) -> Self {
        let len: usize = cuts.iter().map(Vec::len).product();
        if len > MAX_CACHED_POINTS {
            return self;
        }
        let mut strides = [1usize; 5];
        for d in 1..5 {
            strides[d] = strides[d - 1] * cuts[d - 1].len();
        }
        let (mut nmac, mut coc) = (Vec::with_capacity(len), Vec::with_capacity(len));
        for i in 0..len {
            let x: [f64; 5] = std::array::from_fn(|d| cuts[d][(i / strides[d]) % cuts[d].len()]);
            nmac.push(self.nmac_term(x));
            coc.push(self.coc_term(x));
        }
        self.cache = Some(StateTerms {
            cuts: cuts.clone(),
            strides,
            nmac,
            coc,
        });
        self
    }

    fn nmac_term(&self, x: [f64; 5]) -> f64 {
        let c = &self.config;
        let r = if c.nmac_over_step {
            min_range_over(x, self.time_step_s)
        } else {
            x[0]
        };
        if r <= c.nmac_range_ft {
            c.nmac_cost
        } else {
            c.nmac_cost * (-(r - c.nmac_range_ft) / c.nmac_decay_ft).exp()
        }
    }

    fn coc_term(&self, [r, theta, psi, v_own, v_int]: [f64; 5]) -> f64 {
        let c = &self.config;
        let (tcpa, dcpa) = straight_line_cpa(r, theta, psi, v_own, v_int);
        c.coc_cost * (-dcpa / c.coc_dcpa_scale_ft).exp() * (-tcpa / c.coc_tcpa_scale_s).exp()
    }

    /// `true` when going from `prev` to `action` reverses the sense of an active advisory.
    pub(crate) fn is_reversal(&self, prev: usize, action: usize) -> bool {
        prev != 0
            && self.senses[prev].is_directional()
            && self.senses[action].is_directional()
            && self.senses[prev] != self.senses[action]
    }

    /// Reward of `action` in the state (r, theta, psi, v_own, v_int, prev); the NMAC term only
    /// applies in the tau = 0 layer.
    pub(crate) fn reward(&self, x: [f64; 5], prev: usize, action: usize, tau_is_zero: bool) -> f64 {
        let c = &self.config;
        let cached = self
            .cache
            .as_ref()
            .and_then(|cache| cache.index(x).map(|i| (cache, i)));
        let mut rew = 0.0;
        if tau_is_zero {
            rew -= match cached {
                Some((cache, i)) => cache.nmac[i],
                None => self.nmac_term(x),
            };
        }
        let factor = if prev != 0 { c.alerting_factor } else { 1.0 };
        if action != 0 {
            rew -= c.alert_cost * factor;
            if self.strong[action] {
                rew -= c.strong_alert_cost * factor;
            }
            if self.is_reversal(prev, action) {
                rew -= c.reversal_cost;
            } else if self.strengths[action] > self.strengths[prev] {
                rew -= c.strengthening_cost;
            } else if self.strengths[action] < self.strengths[prev] {
                rew -= c.weakening_cost;
            }
        } else {
            let coc = match cached {
                Some((cache, i)) => cache.coc[i],
                None => self.coc_term(x),
            };
            rew -= coc / factor;
        }
        rew
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cached_terms_equal_direct_ones_bitwise() {
        let config = crate::presets::preset_config("horizontal-tiny").unwrap();
        let crate::LogicConfig::Horizontal(h) = config else {
            unreachable!()
        };
        let v = crate::config::Validator {
            source_name: "t".into(),
        };
        let cuts = h.grid.resolve(&v).unwrap();
        let direct = XuReward::new(
            h.reward.clone(),
            h.actions.iter().map(|a| a.sense).collect(),
            h.actions.iter().map(|a| a.strength).collect(),
            h.actions.iter().map(|a| a.strong).collect(),
            10.0,
        );
        let mut over_step = direct.clone();
        over_step.config.nmac_over_step = true;
        let cached = direct.clone().with_cache(&cuts);
        let cached_over_step = over_step.clone().with_cache(&cuts);
        for (i, &r) in cuts[0].iter().enumerate() {
            for &theta in &cuts[1] {
                for &psi in cuts[2].iter().skip(i % 3).step_by(3) {
                    let x = [r, theta, psi, 200.0, 200.0];
                    for (prev, action, tau0) in
                        [(0, 0, true), (1, 0, false), (2, 3, true), (0, 4, false)]
                    {
                        let a = direct.reward(x, prev, action, tau0);
                        let b = cached.reward(x, prev, action, tau0);
                        assert_eq!(a.to_bits(), b.to_bits(), "{x:?} {prev} {action}");
                        let a = over_step.reward(x, prev, action, tau0);
                        let b = cached_over_step.reward(x, prev, action, tau0);
                        assert_eq!(a.to_bits(), b.to_bits(), "{x:?} {prev} {action}");
                    }
                }
            }
        }
        // Off-grid coordinates fall back to the direct computation.
        let x = [1234.5, 0.1, 3.0, 200.0, 200.0];
        assert_eq!(direct.reward(x, 0, 0, true), cached.reward(x, 0, 0, true));
    }

    #[test]
    fn cpa_head_on_and_diverging() {
        // Head-on at 1000 ft, both 100 ft/s: closing 200 ft/s, tCPA = 5 s, dCPA = 0.
        let (t, d) = straight_line_cpa(1000.0, 0.0, std::f64::consts::PI, 100.0, 100.0);
        assert!((t - 5.0).abs() < 1e-12 && d.abs() < 1e-9, "{t} {d}");
        // Intruder behind and slower: diverging, tCPA = 0 and dCPA = r.
        let (t, d) = straight_line_cpa(1000.0, std::f64::consts::PI, 0.0, 100.0, 50.0);
        assert_eq!((t, d), (0.0, 1000.0));
        // Same velocity: no relative motion.
        assert_eq!(straight_line_cpa(700.0, 1.0, 0.0, 80.0, 80.0), (0.0, 700.0));
    }

    #[test]
    fn min_range_over_a_step() {
        use std::f64::consts::PI;
        // Head-on at 3000 ft closing 400 ft/s: the pass (range 0) is at 7.5 s, inside a 10 s
        // step but after a 5 s one (range 1000 ft then).
        let x = [3000.0, 0.0, PI, 200.0, 200.0];
        assert!(min_range_over(x, 10.0).abs() < 1e-9);
        assert!((min_range_over(x, 5.0) - 1000.0).abs() < 1e-9);
        // Offset by 600 ft abeam: the minimum is the 600 ft miss distance.
        let r = 3000.0f64.hypot(600.0);
        let x = [r, (600.0f64).atan2(3000.0), PI, 200.0, 200.0];
        assert!((min_range_over(x, 10.0) - 600.0).abs() < 1e-9);
        // Diverging: the current range.
        assert_eq!(min_range_over([900.0, PI, 0.0, 100.0, 50.0], 10.0), 900.0);
        // The reward sees the pass only with `nmac_over_step`.
        let config = crate::presets::preset_config("speed-tiny").unwrap();
        let crate::LogicConfig::Speed(s) = config else {
            unreachable!()
        };
        let mut reward = XuReward::new(
            s.reward.clone(),
            vec![Sense::None],
            vec![0],
            vec![false],
            10.0,
        );
        reward.config.nmac_over_step = false;
        let at_state = reward.reward([3000.0, 0.0, PI, 200.0, 200.0], 0, 0, true);
        reward.config.nmac_over_step = true;
        let over_step = reward.reward([3000.0, 0.0, PI, 200.0, 200.0], 0, 0, true);
        assert!(
            at_state > -0.02 && over_step <= -1.0,
            "{at_state} {over_step}"
        );
    }
}
