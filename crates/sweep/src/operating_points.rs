//! Operating points: a sweep's equipped-unequipped points (`operating_points.json`), and the
//! choice of the point whose OpSuit alert rate is nearest the paper's (`casx study
//! --operating-point paper|FILE.json`).

use serde::{Deserialize, Serialize};

use casx_dynamics::DelayModel;
use casx_logics::{LogicConfig, LogicKind};

use crate::error::{Result, SweepError};
use crate::plan::PlanSet;
use crate::settings::{Settings, apply_settings};

/// The `format` field of an operating-points file.
pub const FORMAT: &str = "casx-operating-points-1";

/// One point of a sweep, equipped against unequipped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPoint {
    /// The point's id in its sweep (`p03`).
    pub id: String,
    /// Its settings.
    pub settings: Settings,
    /// OpSuit alert rate.
    pub opsuit_alert_rate: f64,
    /// LLCEM risk ratio (`None`: no nominal risk in the set).
    pub llcem_risk_ratio: Option<f64>,
    /// Its 95% bootstrap interval.
    pub llcem_ci: Option<(f64, f64)>,
}

/// One point's values beyond the grammar: each setting key once, risk ratios and their
/// intervals finite and non-negative, an interval's low end not above its high end.
fn check_values(i: usize, p: &OperatingPoint) -> std::result::Result<(), String> {
    for (k, (key, _)) in p.settings.iter().enumerate() {
        if p.settings[..k].iter().any(|(other, _)| other == key) {
            return Err(format!(
                "points[{i}].settings sets `{key}` twice (expected each key once)"
            ));
        }
    }
    let ratio = |what: &str, v: f64| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(format!(
                "points[{i}].{what} = {v} (expected a finite risk ratio >= 0)"
            ))
        }
    };
    if let Some(r) = p.llcem_risk_ratio {
        ratio("llcem_risk_ratio", r)?;
    }
    if let Some((lo, hi)) = p.llcem_ci {
        ratio("llcem_ci[0]", lo)?;
        ratio("llcem_ci[1]", hi)?;
        if lo > hi {
            return Err(format!(
                "points[{i}].llcem_ci = [{lo}, {hi}] (expected the low end first)"
            ));
        }
    }
    Ok(())
}

/// A sweep's operating points (`operating_points.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatingPoints {
    /// [`FORMAT`].
    pub format: String,
    /// The logic the sweep varied (a preset name or a file).
    pub logic: String,
    /// Its kind.
    pub kind: String,
    /// The command that made the sweep.
    pub command: String,
    /// The sweep's sets.
    pub sets: Vec<PlanSet>,
    /// The sweep's seed.
    pub seed: u64,
    /// The pilot the sweep flew (absent: the classic pilot). A study flies a file's points only
    /// with the same pilot: an operating point is a trade-off for one response model.
    #[serde(
        default = "crate::plan::classic_pilot",
        skip_serializing_if = "crate::plan::is_classic_pilot"
    )]
    pub pilot_delay: DelayModel,
    /// The points.
    pub points: Vec<OperatingPoint>,
}

/// The kinds a sweep (and so an operating point) can be of: the logic configurations' kinds.
const LOGIC_KINDS: [LogicKind; 3] = [LogicKind::Speed, LogicKind::Horizontal, LogicKind::Vertical];

impl OperatingPoints {
    /// Parses and checks an operating-points file.
    pub fn parse(text: &str, source_name: &str) -> Result<Self> {
        let err = |reason: String| SweepError::OperatingPoints {
            source_name: source_name.to_string(),
            reason,
        };
        let points: OperatingPoints = serde_json::from_str(text).map_err(|e| {
            err(format!(
                "{e} (expected the operating_points.json a casx sweep writes)"
            ))
        })?;
        if points.format != FORMAT {
            return Err(err(format!(
                "format `{}` (expected `{FORMAT}`)",
                points.format
            )));
        }
        if !LOGIC_KINDS.iter().any(|k| k.as_str() == points.kind) {
            return Err(err(format!(
                "kind `{}` (expected speed, horizontal or vertical)",
                points.kind
            )));
        }
        if points.points.is_empty() {
            return Err(err(
                "no equipped-unequipped points (sweep with --equipage eu or both)".into(),
            ));
        }
        // The file's logic, when a preset, must be of the kind it claims (a horizontal sweep
        // relabelled speed would set the speed logic's keys from the horizontal trade-off).
        if let Ok(preset) = casx_logics::presets::preset_config(&points.logic)
            && preset.kind().as_str() != points.kind
        {
            return Err(err(format!(
                "kind `{}`, but its logic `{}` is a {} preset",
                points.kind,
                points.logic,
                preset.kind()
            )));
        }
        for (i, p) in points.points.iter().enumerate() {
            if !(0.0..=1.0).contains(&p.opsuit_alert_rate) {
                return Err(err(format!(
                    "points[{i}].opsuit_alert_rate = {} (expected a rate in [0, 1])",
                    p.opsuit_alert_rate
                )));
            }
            check_values(i, p).map_err(err)?;
            if points.points[..i].iter().any(|q| q.id == p.id) {
                return Err(err(format!(
                    "points[{i}].id `{}` is used twice (expected one id per point)",
                    p.id
                )));
            }
        }
        Ok(points)
    }

    /// Refuses the file for the study's `preset` unless the sweep varied that very preset: a
    /// point is a trade-off of one grid and one set of settings (a full-grid sweep's point does
    /// not hold for the tiny preset).
    pub fn check_applies_to(&self, preset: &str, source_name: &str) -> Result<()> {
        if self.logic != preset {
            return Err(SweepError::OperatingPoints {
                source_name: source_name.to_string(),
                reason: format!(
                    "is a sweep of `{}`, and the study flies `{preset}`: sweep `{preset}` (`casx sweep --logic {preset} ...`) and pass its operating_points.json",
                    self.logic
                ),
            });
        }
        Ok(())
    }

    /// The logic kind.
    pub fn logic_kind(&self) -> LogicKind {
        LOGIC_KINDS
            .into_iter()
            .find(|k| k.as_str() == self.kind)
            .unwrap_or(LogicKind::Vertical)
    }

    /// The point whose OpSuit alert rate is nearest the paper's for this logic alone,
    /// equipped against unequipped (the first of equally near points).
    pub fn nearest_to_paper(&self) -> &OperatingPoint {
        let paper = crate::paper_point(self.logic_kind(), "eu")
            .expect("the paper has a point for every logic alone");
        self.points
            .iter()
            .min_by(|a, b| {
                (a.opsuit_alert_rate - paper.alert_rate)
                    .abs()
                    .total_cmp(&(b.opsuit_alert_rate - paper.alert_rate).abs())
            })
            .expect("a parsed file has points")
    }

    /// `config` with a point's settings applied; the configuration must be of this file's kind.
    pub fn apply(&self, point: &OperatingPoint, config: &LogicConfig) -> Result<LogicConfig> {
        if config.kind() != self.logic_kind() {
            return Err(SweepError::OperatingPoints {
                source_name: self.logic.clone(),
                reason: format!(
                    "points of a {} logic cannot set the {} logic `{}`",
                    self.kind,
                    config.kind(),
                    config.name()
                ),
            });
        }
        apply_settings(config, &point.settings)
    }
}

/// The sweeps shipped in the repository (`crates/sweep/operating-points/*.json`, each the
/// `operating_points.json` of the `casx sweep` command it records), one per logic preset (the
/// default and the quick presets) with the classic pilot, and one per default preset with an
/// automated response (`automated-*`, `--pilot-delay 0,0`), for `casx study --operating-point
/// paper`, which takes for each logic the sweep of the preset it flies with the study's pilot,
/// and one per held preset (`*-hold`, docs/decisions/logics.md, "Advisories that hold").
/// docs/decisions/study.md says how they were chosen.
pub const PAPER: [(&str, &str); 12] = [
    ("speed", include_str!("../operating-points/speed.json")),
    (
        "horizontal",
        include_str!("../operating-points/horizontal.json"),
    ),
    (
        "vertical",
        include_str!("../operating-points/vertical.json"),
    ),
    (
        "speed-quick",
        include_str!("../operating-points/speed-quick.json"),
    ),
    (
        "horizontal-quick",
        include_str!("../operating-points/horizontal-quick.json"),
    ),
    (
        "vertical-quick",
        include_str!("../operating-points/vertical-quick.json"),
    ),
    (
        "automated-speed",
        include_str!("../operating-points/automated-speed.json"),
    ),
    (
        "automated-horizontal",
        include_str!("../operating-points/automated-horizontal.json"),
    ),
    (
        "automated-vertical",
        include_str!("../operating-points/automated-vertical.json"),
    ),
    (
        "speed-hold",
        include_str!("../operating-points/speed-hold.json"),
    ),
    (
        "horizontal-hold",
        include_str!("../operating-points/horizontal-hold.json"),
    ),
    (
        "vertical-hold",
        include_str!("../operating-points/vertical-hold.json"),
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_files_parse_and_name_their_logic() {
        for (name, text) in PAPER {
            let points = OperatingPoints::parse(text, name).unwrap();
            // Each file is the sweep of the preset it is named after, with the pilot its name
            // says, and its command says so.
            let (preset, automated) = match name.strip_prefix("automated-") {
                Some(preset) => (preset, true),
                None => (name, false),
            };
            assert_eq!(points.logic, preset);
            assert!(preset.starts_with(points.kind.as_str()), "{preset}");
            let automated_pilot = DelayModel::Fixed {
                first_s: 0.0,
                subsequent_s: 0.0,
            };
            assert_eq!(
                points.pilot_delay,
                if automated {
                    automated_pilot
                } else {
                    DelayModel::CLASSIC
                },
                "{name}"
            );
            assert_eq!(
                points.command.contains("--pilot-delay 0,0 "),
                automated,
                "{name}"
            );
            let kind = preset;
            assert!(points.command.starts_with("casx sweep --logic "), "{kind}");
            let paper = crate::paper_point(points.logic_kind(), "eu").unwrap();
            let nearest = points.nearest_to_paper();
            for p in &points.points {
                assert!(
                    (nearest.opsuit_alert_rate - paper.alert_rate).abs()
                        <= (p.opsuit_alert_rate - paper.alert_rate).abs()
                );
            }
            let base = casx_logics::presets::preset_config(&points.logic).unwrap();
            points.apply(nearest, &base).unwrap();
        }
    }

    #[test]
    fn malformed_files_are_refused() {
        let (_, text) = PAPER[2];
        let mut value: serde_json::Value = serde_json::from_str(text).unwrap();
        value["format"] = "other".into();
        let err = OperatingPoints::parse(&value.to_string(), "x.json")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("operating points x.json: format `other`"),
            "{err}"
        );
        value["format"] = FORMAT.into();
        value["points"][0]["opsuit_alert_rate"] = 2.0.into();
        let err = OperatingPoints::parse(&value.to_string(), "x.json")
            .unwrap_err()
            .to_string();
        assert!(err.contains("points[0].opsuit_alert_rate = 2"), "{err}");
        let err = OperatingPoints::parse("{}", "x.json")
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing field"), "{err}");
        // A vertical point does not set a horizontal logic.
        let points = OperatingPoints::parse(text, "v").unwrap();
        let horizontal = casx_logics::presets::preset_config("horizontal-tiny").unwrap();
        let err = points
            .apply(&points.points[0], &horizontal)
            .unwrap_err()
            .to_string();
        assert!(err.contains("cannot set the horizontal logic"), "{err}");
    }

    /// Issue 23: values, not only grammar. Each case is refused naming the file and the field.
    #[test]
    fn relabelled_duplicated_and_negative_values_are_refused() {
        let (_, text) = PAPER
            .into_iter()
            .find(|(name, _)| *name == "horizontal")
            .unwrap();
        let refused = |value: &serde_json::Value, expected: &str| {
            let err = OperatingPoints::parse(&value.to_string(), "h.json")
                .unwrap_err()
                .to_string();
            assert!(err.contains("operating points h.json"), "{err}");
            assert!(err.contains(expected), "{expected}: {err}");
        };
        let clean: serde_json::Value = serde_json::from_str(text).unwrap();
        let mut v = clean.clone();
        v["kind"] = "speed".into();
        refused(
            &v,
            "kind `speed`, but its logic `horizontal` is a horizontal preset",
        );
        let mut v = clean.clone();
        v["points"][0]["llcem_risk_ratio"] = (-0.5).into();
        refused(&v, "points[0].llcem_risk_ratio = -0.5");
        let mut v = clean.clone();
        v["points"][1]["llcem_ci"] = serde_json::json!([0.3, 0.1]);
        refused(&v, "points[1].llcem_ci = [0.3, 0.1]");
        let mut v = clean.clone();
        let first = v["points"][0]["settings"][0].clone();
        v["points"][0]["settings"]
            .as_array_mut()
            .unwrap()
            .push(first);
        refused(&v, "sets `online.alert_threshold` twice");
        let mut v = clean.clone();
        v["points"][1]["id"] = v["points"][0]["id"].clone();
        refused(&v, "points[1].id `p00` is used twice");
        // A key written twice in the JSON itself.
        let twice = text.replacen(
            "\"kind\": \"horizontal\",",
            "\"kind\": \"horizontal\", \"kind\": \"speed\",",
            1,
        );
        assert_ne!(twice, text);
        let err = OperatingPoints::parse(&twice, "h.json")
            .unwrap_err()
            .to_string();
        assert!(err.contains("duplicate field `kind`"), "{err}");
        // A sweep of one preset is not applied to another (the full grid to the tiny one).
        let points = OperatingPoints::parse(text, "h.json").unwrap();
        points.check_applies_to("horizontal", "h.json").unwrap();
        let err = points
            .check_applies_to("horizontal-tiny", "h.json")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(
                "h.json: is a sweep of `horizontal`, and the study flies `horizontal-tiny`"
            ),
            "{err}"
        );
    }
}
