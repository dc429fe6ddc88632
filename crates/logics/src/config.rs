//! Logic configurations: one TOML schema per logic kind, parsing with key-path errors,
//! validation, the canonical serialisation, its hash, and the table metadata string.
//!
//! A configuration file starts with `kind = "speed" | "horizontal" | "vertical"` and a `name`;
//! the rest of its schema depends on the kind ([`SpeedConfig`], [`HorizontalConfig`],
//! [`VerticalConfig`]). Unknown keys and wrong types are rejected by serde (with toml's line,
//! column and key), inconsistent values by [`LogicConfig::validate_as`] (with the dotted key path).

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::error::{LogicsError, Result};
use crate::horizontal::HorizontalConfig;
use crate::speed::SpeedConfig;
use crate::vertical::VerticalConfig;

/// The three kinds of logic, one per manoeuvre dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LogicKind {
    /// Speed-change advisories (the paper's ACAS Xr candidate).
    Speed,
    /// Turn advisories (ACAS Xu / HorizontalCAS style).
    Horizontal,
    /// Vertical-rate advisories (ACAS Xa / VerticalCAS style).
    Vertical,
}

impl LogicKind {
    /// The lowercase name used in configuration files.
    pub fn as_str(self) -> &'static str {
        match self {
            LogicKind::Speed => "speed",
            LogicKind::Horizontal => "horizontal",
            LogicKind::Vertical => "vertical",
        }
    }
}

impl std::fmt::Display for LogicKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.as_str())
    }
}

/// The coordination sense of an advisory: which way it moves the ownship.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sense {
    /// No sense (clear of conflict, maintain speed).
    None,
    /// Turn left (positive turn rate).
    Left,
    /// Turn right (negative turn rate).
    Right,
    /// Climb or do not descend.
    Up,
    /// Descend or do not climb.
    Down,
    /// Speed up.
    Accelerate,
    /// Slow down.
    Decelerate,
}

impl Sense {
    /// `true` for every sense except [`Sense::None`].
    pub fn is_directional(self) -> bool {
        self != Sense::None
    }
}

/// Which advisory the ownship flies during a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Response {
    /// The previous advisory (the state's): a one-step response lag, as in HorizontalCAS and
    /// VerticalCAS; the new advisory only becomes the next state's previous advisory.
    PreviousAdvisory,
    /// The advisory chosen in this step takes effect at once.
    NewAdvisory,
}

impl Response {
    /// The advisory flown during a step from a state whose previous advisory is `prev` when
    /// `action` is chosen.
    pub fn flown(self, prev: usize, action: usize) -> usize {
        match self {
            Response::PreviousAdvisory => prev,
            Response::NewAdvisory => action,
        }
    }
}

/// Time step, tau layers, warm start and discount of the backward induction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolveConfig {
    /// Duration of one MDP step and the spacing of the tau layers (s).
    pub time_step_s: f64,
    /// Number of tau layers: tau = 0, step, ..., (layers - 1) * step.
    pub tau_layers: usize,
    /// Iterations of the tau = 0 backup from U = 0 before layer 0 (HorizontalCAS: 99).
    pub warm_start_iterations: usize,
    /// Discount factor in (0, 1].
    pub discount: f64,
}

impl SolveConfig {
    /// The tau value of every layer (s).
    pub fn tau_values(&self) -> Vec<f64> {
        (0..self.tau_layers)
            .map(|i| i as f64 * self.time_step_s)
            .collect()
    }

    pub(crate) fn validate(&self, v: &Validator) -> Result<()> {
        if !(self.time_step_s.is_finite() && self.time_step_s > 0.0) {
            return Err(v.err(
                "solve.time_step_s",
                format!(
                    "must be a positive number of seconds, got {}",
                    self.time_step_s
                ),
            ));
        }
        if self.tau_layers == 0 {
            return Err(v.err(
                "solve.tau_layers",
                "at least one tau layer is required".into(),
            ));
        }
        // Before anything makes the tau values (8 bytes a layer) or runs the warm-up sweeps.
        use casx_mdp::solver::{MAX_TAU_LAYERS, MAX_WARM_START_ITERATIONS};
        if self.tau_layers > MAX_TAU_LAYERS {
            return Err(v.err(
                "solve.tau_layers",
                format!("must be 1 to {MAX_TAU_LAYERS}, got {}", self.tau_layers),
            ));
        }
        if self.warm_start_iterations > MAX_WARM_START_ITERATIONS {
            return Err(v.err(
                "solve.warm_start_iterations",
                format!(
                    "must be 0 to {MAX_WARM_START_ITERATIONS}, got {}",
                    self.warm_start_iterations
                ),
            ));
        }
        if !(self.discount > 0.0 && self.discount <= 1.0) {
            return Err(v.err(
                "solve.discount",
                format!("must be in (0, 1], got {}", self.discount),
            ));
        }
        Ok(())
    }
}

/// How the online logic turns a belief into an alert, beyond the table (optional `[online]`
/// section; the defaults add nothing and are omitted from the canonical TOML). All are ACAS
/// X-style online settings: they change how the logic reads the table, not the table, and do not
/// enter [`LogicConfig::config_hash`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnlineConfig {
    /// A belief sample is a threat only when the straight-line horizontal miss distance of its
    /// relative motion is at most this (ft), a horizontal miss-distance filter like TCAS II's.
    /// Without it the vertical logic's tau (time to horizontal closest approach) treats a pass
    /// miles abeam like a head-on collision course. Speed and horizontal logics take it too (a
    /// filter of first alerts on passes that stay wide; docs/decisions/study.md measures it on
    /// the horizontal logic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hmd_gate_ft: Option<f64>,
    /// A first alert (previous advisory COC) is issued only when the best advisory's Q value
    /// exceeds COC's by more than this; 0 (the default) is the plain argmax. It is the online
    /// cost of initiating an alert; continuing or changing an advisory is unaffected.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub alert_threshold: f64,
    /// Speed and horizontal logics: interpolate in intruder speed between geometrically similar
    /// encounters. A speed between two positive cut points `lo < v < hi` is looked up as the
    /// blend (weights of linear interpolation) of the encounter scaled to `v = lo` and to
    /// `v = hi`, each with the range and the ownship speed divided by the same factor `v / node`
    /// (times and angles unchanged), instead of blending two different encounters at the same
    /// range and ownship speed. With the speed logic's 79 ft/s spacing the plain blend mixes
    /// encounters whose closest approaches are twice as far apart in time.
    #[serde(default, skip_serializing_if = "is_false")]
    pub similar_intruder_speeds: bool,
    /// Alerting goes on (previous advisory not COC) while any belief sample is a threat: the
    /// advisory is the QMDP argmax over the threat samples, which may still continue, change,
    /// reverse or end it. Without this, as for a first alert, the threat samples must carry
    /// half of the weight or the advisory is COC. Near the edge of the threat definition (a vertical separation a little over
    /// 100 ft with almost no vertical closure, where the samples' noisy rates make half of them
    /// diverge) the plain rule alternates between an advisory and COC every second or two, and
    /// the pilot, whose response starts 5 s after a first advisory, never flies it.
    #[serde(default, skip_serializing_if = "is_false")]
    pub keep_advisory_while_threat: bool,
    /// Speed and horizontal logics: a belief sample whose straight-line time to horizontal
    /// closest approach is longer than the table looks ahead,
    /// `tau + (warm_start_iterations + 1) time_step_s`, is no threat. The backups never see such
    /// an encounter reach its CPA, so whatever value the table holds there is interpolation
    /// diffusing the NMAC cost outward one cell per backup, not risk (docs/decisions/logics.md
    /// has the measurement).
    #[serde(default, skip_serializing_if = "is_false")]
    pub look_ahead_gate: bool,
    /// A first alert (previous advisory COC) is decided on the belief projected this many
    /// seconds ahead along straight lines (s; 0, the default, decides on the belief as it is).
    /// The tables' one-step response lag has the ownship fly an advisory one step after it is
    /// issued, but a pilot starts a first advisory only after a delay (5 s for the classic
    /// pilot). Deciding at the state the aircraft will be in when the table's lag ends (the
    /// delay less one time step ahead) compares alerting now with waiting as the response will
    /// really unfold (docs/decisions/logics.md has the measurement).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub first_alert_lead_s: f64,
    /// Speed and horizontal logics: the reported vertical separation below which the aircraft
    /// are taken as co-altitude (tau 0), and toward which tau counts (ft; unset: the NMAC's
    /// 100 ft, FORMULATION section 6). The logic sees reported altitudes, and the true
    /// separation differs by the two altimeters' errors (Laplace, lambda 35-101 ft): a pass at a
    /// reported 150-300 ft still has a fair chance of being an NMAC, which at 100 ft the logic
    /// takes as no threat (docs/decisions/study.md measures where the horizontal logic's risk
    /// comes from).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coaltitude_ft: Option<f64>,
    /// An advisory other than COC, once issued, is held at least this long before the logic is
    /// asked again (s; 0, the default, keeps the table's time step: 1 s, 10 s for the speed
    /// logic). The tables' one-step response has the ownship answer an advisory at once, while
    /// the pilot starts a first advisory 5 s after it: re-decided every second, the logic
    /// strengthens or reverses an advisory the pilot has not begun to fly
    /// (docs/decisions/logics.md, "Advisories that hold").
    #[serde(default, skip_serializing_if = "is_zero")]
    pub min_advisory_s: f64,
    /// Clear-of-conflict hysteresis: an alert ends (COC) only once the logic has chosen COC at
    /// every decision for at least this long (s; 0, the default, ends it at the first COC).
    /// Near the edge of the alerting region the logic otherwise alternates between an advisory
    /// and COC every second or two, and every new advisory is a first alert for the pilot.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub clear_hold_s: f64,
    /// The online cost of changing an advisory in force: a change to another advisory (not
    /// COC) is made only when that advisory's Q value exceeds the current one's by more than
    /// this; 0, the default, is the plain argmax. The counterpart of `alert_threshold` for
    /// strengthenings, weakenings and reversals.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub change_threshold: f64,
}

/// The largest hold or hysteresis (s) an online setting accepts: longer than any alert.
pub const MAX_HOLD_S: f64 = 120.0;

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl OnlineConfig {
    /// `true` when the section adds nothing (the table's argmax, no filter).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    pub(crate) fn validate(&self, v: &Validator, vertical: bool) -> Result<()> {
        if let Some(gate) = self.hmd_gate_ft
            && !(gate.is_finite() && gate > 0.0)
        {
            return Err(v.err(
                "online.hmd_gate_ft",
                format!("must be a finite number > 0 (ft), got {gate}"),
            ));
        }
        if self.look_ahead_gate && vertical {
            return Err(v.err(
                "online.look_ahead_gate",
                "vertical logics look ahead in time to horizontal CPA already (their tau)".into(),
            ));
        }
        if self.similar_intruder_speeds && vertical {
            return Err(v.err(
                "online.similar_intruder_speeds",
                "vertical logics have no intruder-speed axis".into(),
            ));
        }
        if !(self.first_alert_lead_s.is_finite() && (0.0..=60.0).contains(&self.first_alert_lead_s))
        {
            return Err(v.err(
                "online.first_alert_lead_s",
                format!(
                    "must be a number of seconds in 0..=60, got {}",
                    self.first_alert_lead_s
                ),
            ));
        }
        if let Some(c) = self.coaltitude_ft {
            if vertical {
                return Err(v.err(
                    "online.coaltitude_ft",
                    "vertical logics' tau is the time to horizontal CPA, not to co-altitude".into(),
                ));
            }
            if !(c.is_finite() && c >= 100.0) {
                return Err(v.err(
                    "online.coaltitude_ft",
                    format!("must be a finite number >= 100 (ft, the NMAC's), got {c}"),
                ));
            }
        }
        for (key, value) in [
            ("online.min_advisory_s", self.min_advisory_s),
            ("online.clear_hold_s", self.clear_hold_s),
        ] {
            if !(value.is_finite() && (0.0..=MAX_HOLD_S).contains(&value)) {
                return Err(v.err(
                    key,
                    format!("must be a number of seconds in 0..={MAX_HOLD_S}, got {value}"),
                ));
            }
        }
        if !(self.change_threshold.is_finite() && self.change_threshold >= 0.0) {
            return Err(v.err(
                "online.change_threshold",
                format!(
                    "must be a finite number >= 0, got {}",
                    self.change_threshold
                ),
            ));
        }
        if !(self.alert_threshold.is_finite() && self.alert_threshold >= 0.0) {
            return Err(v.err(
                "online.alert_threshold",
                format!("must be a finite number >= 0, got {}", self.alert_threshold),
            ));
        }
        Ok(())
    }
}

/// The ACAS Xu / HorizontalCAS reward structure (FORMULATION section 4), used by the horizontal
/// and speed logics. Higher is better; every cost is subtracted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct XuRewardConfig {
    /// NMAC cost at tau = 0 when r <= `nmac_range_ft` (HorizontalCAS: 1).
    pub nmac_cost: f64,
    /// NMAC horizontal radius (ft).
    pub nmac_range_ft: f64,
    /// Beyond the radius the NMAC cost decays as exp(-(r - radius) / decay) (ft).
    pub nmac_decay_ft: f64,
    /// Factor on alert costs (and divisor of the COC cost) when the previous advisory is not COC.
    pub alerting_factor: f64,
    /// Cost of any advisory other than COC, times the factor.
    pub alert_cost: f64,
    /// Extra cost of a strong advisory, times the factor.
    pub strong_alert_cost: f64,
    /// Cost of reversing the sense of an active advisory.
    pub reversal_cost: f64,
    /// Cost of strengthening (including every first alert from COC).
    pub strengthening_cost: f64,
    /// Cost of weakening.
    pub weakening_cost: f64,
    /// Cost of COC near a close approach: cost * exp(-dCPA / dcpa_scale) * exp(-tCPA / tcpa_scale) / factor.
    pub coc_cost: f64,
    /// dCPA scale of the COC cost (ft).
    pub coc_dcpa_scale_ft: f64,
    /// tCPA scale of the COC cost (s).
    pub coc_tcpa_scale_s: f64,
    /// Evaluate the NMAC term at the smallest range of straight-line relative motion over the
    /// coming time step instead of at the state's own range. With a long step (the speed logic's
    /// 10 s) a pass through the NMAC disc between two steps is otherwise almost unpenalised, and
    /// the logic can "avoid" a collision by timing the pass between samples. HorizontalCAS
    /// evaluates it at the state (`false`, the default, omitted from the canonical TOML).
    #[serde(default, skip_serializing_if = "is_false")]
    pub nmac_over_step: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

impl XuRewardConfig {
    pub(crate) fn validate(&self, v: &Validator) -> Result<()> {
        let fields = [
            ("nmac_cost", self.nmac_cost),
            ("nmac_range_ft", self.nmac_range_ft),
            ("alerting_factor", self.alerting_factor),
            ("alert_cost", self.alert_cost),
            ("strong_alert_cost", self.strong_alert_cost),
            ("reversal_cost", self.reversal_cost),
            ("strengthening_cost", self.strengthening_cost),
            ("weakening_cost", self.weakening_cost),
            ("coc_cost", self.coc_cost),
        ];
        for (key, value) in fields {
            if !(value.is_finite() && value >= 0.0) {
                return Err(v.err(
                    &format!("reward.{key}"),
                    format!("must be a finite number >= 0, got {value}"),
                ));
            }
        }
        for (key, value) in [
            ("nmac_decay_ft", self.nmac_decay_ft),
            ("coc_dcpa_scale_ft", self.coc_dcpa_scale_ft),
            ("coc_tcpa_scale_s", self.coc_tcpa_scale_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(v.err(
                    &format!("reward.{key}"),
                    format!("must be a positive number, got {value}"),
                ));
            }
        }
        if self.alerting_factor == 0.0 {
            return Err(v.err(
                "reward.alerting_factor",
                "must be positive (the COC cost is divided by it)".into(),
            ));
        }
        Ok(())
    }
}

/// Builds validation errors for one configuration source.
pub(crate) struct Validator {
    pub(crate) source_name: String,
}

impl Validator {
    pub(crate) fn err(&self, key: &str, reason: String) -> LogicsError {
        LogicsError::Invalid {
            source_name: self.source_name.clone(),
            key: key.to_string(),
            reason,
        }
    }

    /// Resolve and check the cut points of `grid.<axis>`.
    pub(crate) fn cuts(&self, axis: &str, cuts: &crate::cuts::CutPoints) -> Result<Vec<f64>> {
        cuts.resolve().map_err(|(suffix, reason)| {
            let key = if suffix.is_empty() {
                format!("grid.{axis}")
            } else {
                format!("grid.{axis}.{suffix}")
            };
            self.err(&key, reason)
        })
    }

    /// Check a sigma-point distribution: same length as its values, non-negative, summing to 1.
    pub(crate) fn probabilities(
        &self,
        key: &str,
        values_len: usize,
        probabilities: &[f64],
    ) -> Result<()> {
        if probabilities.is_empty() {
            return Err(self.err(key, "at least one sigma point is required".into()));
        }
        if probabilities.len() != values_len {
            return Err(self.err(
                key,
                format!(
                    "{} probabilities for {} sigma points; they must pair up",
                    probabilities.len(),
                    values_len
                ),
            ));
        }
        if let Some(i) = probabilities
            .iter()
            .position(|p| !(p.is_finite() && *p >= 0.0))
        {
            return Err(self.err(
                &format!("{key}[{i}]"),
                format!("a probability must be >= 0, got {}", probabilities[i]),
            ));
        }
        let sum: f64 = probabilities.iter().sum();
        if (sum - 1.0).abs() > 1e-9 {
            return Err(self.err(
                key,
                format!("probabilities must sum to 1, they sum to {sum}"),
            ));
        }
        Ok(())
    }

    /// Check action names, the COC-first rule and the allowed senses.
    pub(crate) fn actions<'a>(
        &self,
        names: impl Iterator<Item = (&'a str, Sense, u32)>,
        allowed: &[Sense],
    ) -> Result<()> {
        let mut seen: Vec<&str> = Vec::new();
        for (i, (name, sense, strength)) in names.enumerate() {
            let key = format!("actions[{i}]");
            if name.is_empty()
                || name.contains(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '-'))
            {
                return Err(self.err(
                    &format!("{key}.name"),
                    format!("`{name}` is not a valid action name (letters, digits, _ and -)"),
                ));
            }
            if seen.contains(&name) {
                return Err(self.err(
                    &format!("{key}.name"),
                    format!("duplicate action name `{name}`"),
                ));
            }
            seen.push(name);
            if i == 0 && (sense != Sense::None || strength != 0) {
                return Err(self.err(
                    &key,
                    "the first action must be clear of conflict (sense \"none\", strength 0)"
                        .into(),
                ));
            }
            if !allowed.contains(&sense) {
                return Err(self.err(
                    &format!("{key}.sense"),
                    format!("sense {sense:?} is not one of {allowed:?} for this kind of logic"),
                ));
            }
        }
        if seen.len() < 2 {
            return Err(self.err(
                "actions",
                "at least two actions (COC and one advisory) are required".into(),
            ));
        }
        if seen.len() > 64 {
            return Err(self.err(
                "actions",
                format!("at most 64 actions are supported, got {}", seen.len()),
            ));
        }
        Ok(())
    }
}

/// A validated logic configuration of any kind.
#[derive(Debug, Clone, PartialEq)]
pub enum LogicConfig {
    /// A speed logic.
    Speed(SpeedConfig),
    /// A horizontal logic.
    Horizontal(HorizontalConfig),
    /// A vertical logic.
    Vertical(VerticalConfig),
}

#[derive(Deserialize)]
struct KindProbe {
    kind: Option<toml::Value>,
}

/// Prefix of the metadata string a casx logic writes into its Q table.
pub const METADATA_HEADER: &str = "casx-logic-config v1\n";

/// Revision of the MDP model code of each logic kind (transitions, rewards). It enters
/// [`LogicConfig::config_hash`], so that a change of the model code that changes the solved
/// values (not only a configuration edit) names a new table: a cached table solved by an earlier
/// revision is solved again rather than reused. Bump the kind's revision with every such change
/// and say why here.
///
/// - Every kind, 1: the models up to 2026-12-13 (before, hashes covered the canonical TOML alone).
/// - Speed, 2: a changed speed advisory flies the previous advisory's acceleration during the
///   subsequent delay, as the simulator's pilot does.
pub const fn model_revision(kind: LogicKind) -> u32 {
    match kind {
        LogicKind::Speed => 2,
        LogicKind::Horizontal | LogicKind::Vertical => 1,
    }
}

impl LogicConfig {
    /// Parse and validate a configuration from TOML text; `source_name` (a file name or
    /// `preset NAME`) prefixes every error message.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self> {
        let toml_err = |e: toml::de::Error| LogicsError::Toml {
            source_name: source_name.to_string(),
            message: e.to_string(),
        };
        let probe: KindProbe = toml::from_str(text).map_err(toml_err)?;
        let v = Validator {
            source_name: source_name.to_string(),
        };
        let kind = match probe.kind {
            Some(toml::Value::String(s)) => s,
            Some(other) => {
                return Err(v.err(
                    "kind",
                    format!(
                        "must be a string (\"speed\", \"horizontal\" or \"vertical\"), got {other}"
                    ),
                ));
            }
            None => return Err(v.err(
                "kind",
                "missing: the first line must say kind = \"speed\", \"horizontal\" or \"vertical\""
                    .into(),
            )),
        };
        let config = match kind.as_str() {
            "speed" => LogicConfig::Speed(toml::from_str(text).map_err(toml_err)?),
            "horizontal" => LogicConfig::Horizontal(toml::from_str(text).map_err(toml_err)?),
            "vertical" => LogicConfig::Vertical(toml::from_str(text).map_err(toml_err)?),
            other => return Err(v.err("kind", format!("unknown logic kind `{other}`; expected \"speed\", \"horizontal\" or \"vertical\""))),
        };
        config.validate_as(source_name)?;
        Ok(config)
    }

    /// Read, parse and validate a configuration file.
    pub fn from_file(path: &std::path::Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| LogicsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Validate every value; errors name `source_name` and the key path.
    pub fn validate_as(&self, source_name: &str) -> Result<()> {
        let v = Validator {
            source_name: source_name.to_string(),
        };
        if self.name().is_empty() {
            return Err(v.err("name", "must not be empty".into()));
        }
        match self {
            LogicConfig::Speed(c) => c.validate(&v),
            LogicConfig::Horizontal(c) => c.validate(&v),
            LogicConfig::Vertical(c) => c.validate(&v),
        }?;
        self.online()
            .validate(&v, self.kind() == LogicKind::Vertical)
    }

    /// The online settings.
    pub fn online(&self) -> &OnlineConfig {
        match self {
            LogicConfig::Speed(c) => &c.online,
            LogicConfig::Horizontal(c) => &c.online,
            LogicConfig::Vertical(c) => &c.online,
        }
    }

    /// The online settings, to edit.
    pub fn online_mut(&mut self) -> &mut OnlineConfig {
        match self {
            LogicConfig::Speed(c) => &mut c.online,
            LogicConfig::Horizontal(c) => &mut c.online,
            LogicConfig::Vertical(c) => &mut c.online,
        }
    }

    /// The kind of logic.
    pub fn kind(&self) -> LogicKind {
        match self {
            LogicConfig::Speed(_) => LogicKind::Speed,
            LogicConfig::Horizontal(_) => LogicKind::Horizontal,
            LogicConfig::Vertical(_) => LogicKind::Vertical,
        }
    }

    /// The configuration's name (e.g. `hcas-v6`).
    pub fn name(&self) -> &str {
        match self {
            LogicConfig::Speed(c) => &c.name,
            LogicConfig::Horizontal(c) => &c.name,
            LogicConfig::Vertical(c) => &c.name,
        }
    }

    /// The solve section (time step, layers, warm start, discount).
    pub fn solve(&self) -> &SolveConfig {
        match self {
            LogicConfig::Speed(c) => &c.solve,
            LogicConfig::Horizontal(c) => &c.solve,
            LogicConfig::Vertical(c) => &c.solve,
        }
    }

    /// Action names in action-index order.
    pub fn action_names(&self) -> Vec<String> {
        match self {
            LogicConfig::Speed(c) => c.actions.iter().map(|a| a.name.clone()).collect(),
            LogicConfig::Horizontal(c) => c.actions.iter().map(|a| a.name.clone()).collect(),
            LogicConfig::Vertical(c) => c.actions.iter().map(|a| a.name.clone()).collect(),
        }
    }

    /// The canonical serialisation: the configuration re-serialised by toml without comments, in
    /// the schema's field order. Equal configurations have equal canonical texts.
    pub fn canonical_toml(&self) -> String {
        let result = match self {
            LogicConfig::Speed(c) => toml::to_string(c),
            LogicConfig::Horizontal(c) => toml::to_string(c),
            LogicConfig::Vertical(c) => toml::to_string(c),
        };
        // The schemas are plain structs of numbers, strings and arrays: serialisation cannot fail.
        result.expect("logic configurations always serialise to TOML")
    }

    /// The configuration hash recorded in a table header, which names the table a configuration
    /// solves to: the first 8 bytes (little endian) of the SHA-256 of the [`model_revision`] and
    /// the canonical serialisation without the `[online]` section. Online settings do not change the solve, so changing one
    /// reuses the table (the table's metadata still records the settings it was solved with).
    pub fn config_hash(&self) -> u64 {
        let mut solve_only = self.clone();
        *solve_only.online_mut() = OnlineConfig::default();
        hash_text(&format!(
            "model revision {}\n{}",
            model_revision(self.kind()),
            solve_only.canonical_toml()
        ))
    }

    /// The hash of the whole configuration, `[online]` settings included, and of the
    /// [`model_revision`]: what a simulation with this logic depends on (the study records it to
    /// refuse resuming with other settings).
    pub fn full_hash(&self) -> u64 {
        hash_text(&format!(
            "model revision {}\n{}",
            model_revision(self.kind()),
            self.canonical_toml()
        ))
    }

    /// The metadata string stored in a table: [`METADATA_HEADER`] then the canonical TOML (which
    /// holds the kind and the name).
    pub fn table_metadata(&self) -> String {
        format!("{METADATA_HEADER}{}", self.canonical_toml())
    }

    /// Recover the configuration from a table's metadata string.
    pub fn from_table_metadata(metadata: &str, table_name: &str) -> Result<Self> {
        let body =
            metadata
                .strip_prefix(METADATA_HEADER)
                .ok_or_else(|| LogicsError::NotALogicTable {
                    table: table_name.to_string(),
                    reason: "its metadata does not start with a casx logic configuration".into(),
                })?;
        Self::from_toml_str(body, &format!("{table_name} (metadata)"))
    }
}

/// The first 8 bytes (little endian) of the SHA-256 of `text`.
fn hash_text(text: &str) -> u64 {
    let digest = Sha256::digest(text.as_bytes());
    let mut bytes = [0u8; 8];
    bytes.copy_from_slice(&digest[..8]);
    u64::from_le_bytes(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn online_settings_change_the_full_hash_only() {
        let base = crate::presets::preset_config("horizontal-tiny").unwrap();
        assert!(base.online().is_default());
        assert_eq!(base.config_hash(), base.full_hash());
        // The model revision is part of both.
        assert_ne!(base.config_hash(), hash_text(&base.canonical_toml()));
        let mut edited = base.clone();
        edited.online_mut().alert_threshold = 0.02;
        assert_eq!(edited.config_hash(), base.config_hash());
        assert_ne!(edited.full_hash(), base.full_hash());
        // A solve setting changes both.
        let mut solve = base.clone();
        let LogicConfig::Horizontal(c) = &mut solve else {
            panic!("horizontal-tiny is horizontal")
        };
        c.solve.discount = 0.99;
        assert_ne!(solve.config_hash(), base.config_hash());
        assert_ne!(solve.full_hash(), base.full_hash());
    }

    #[test]
    fn kind_errors_name_the_key() {
        let err = LogicConfig::from_toml_str("name = \"x\"\n", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("a.toml") && err.contains("`kind`"), "{err}");
        let err = LogicConfig::from_toml_str("kind = \"lateral\"\n", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown logic kind `lateral`"), "{err}");
        let err = LogicConfig::from_toml_str("kind = 3\n", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("must be a string"), "{err}");
        let err = LogicConfig::from_toml_str("kind = \"speed\"\nname = [\n", "a.toml")
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("a.toml: "), "{err}");
    }
}
