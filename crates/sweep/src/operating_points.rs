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
        for (i, p) in points.points.iter().enumerate() {
            if !(0.0..=1.0).contains(&p.opsuit_alert_rate) {
                return Err(err(format!(
                    "points[{i}].opsuit_alert_rate = {} (expected a rate in [0, 1])",
                    p.opsuit_alert_rate
                )));
            }
        }
        Ok(points)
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
}
