//! `casx study --operating-point default|paper|FILE.json[,FILE.json...]`: the study's logics at
//! other settings, taken from sweeps (`casx sweep` writes `operating_points.json`).
//!
//! `paper` uses the sweeps shipped in the repository (`crates/sweep/operating-points/`, one file
//! per logic, each with the command that made it) and picks, for each logic, the point whose
//! OpSuit alert rate is nearest the paper's for that logic alone: the report then compares risk
//! ratios with the paper's at (about) equal alert rates. A file names one logic's sweep; a logic
//! without a file keeps its preset's settings.

use crate::error::{Context, bail};
use casx_dynamics::DelayModel;
use casx_metrics::report::{Block, ReportSection, ReportTable};
use casx_sweep::OperatingPoints;
use serde::{Deserialize, Serialize};

use super::results::{ResultRow, find};
use crate::logic::{ConfiguredLogic, StudyLogic};
use std::sync::Arc;

/// Which settings the study's logics take.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum OperatingPointChoice {
    /// The presets as they are.
    Default,
    /// The shipped sweeps' points nearest the paper's alert rates.
    Paper,
    /// These sweeps' files (`operating_points.json`), nearest the paper's alert rates.
    Files(Vec<std::path::PathBuf>),
}

impl OperatingPointChoice {
    /// Parses `default`, `paper` or a comma-separated list of files.
    pub fn parse(text: &str) -> Self {
        match text.trim() {
            "default" => OperatingPointChoice::Default,
            "paper" => OperatingPointChoice::Paper,
            files => OperatingPointChoice::Files(
                files
                    .split(',')
                    .map(str::trim)
                    .filter(|f| !f.is_empty())
                    .map(Into::into)
                    .collect(),
            ),
        }
    }
}

/// The point a logic of the study flies at, recorded in the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChosenPoint {
    /// Logic kind (`speed`, `horizontal`, `vertical`).
    pub kind: String,
    /// Where the sweep came from (`built-in paper` or the file).
    pub source: String,
    /// The logic the sweep varied.
    pub sweep_logic: String,
    /// The command that made the sweep.
    pub command: String,
    /// The point's id in the sweep.
    pub point: String,
    /// Its settings.
    pub settings: casx_sweep::Settings,
    /// Its OpSuit alert rate in the sweep.
    pub sweep_alert_rate: f64,
    /// Its LLCEM risk ratio in the sweep.
    pub sweep_risk_ratio: Option<f64>,
}

/// Resolves the choice into one point per logic kind it sets; `presets` are the presets the
/// study flies, whose own shipped sweeps `paper` takes (another preset of a kind takes the
/// default preset's sweep). Every sweep must have been flown with the study's `pilot`: an
/// operating point trades safety against alerting for one response model.
pub fn choose(
    choice: &OperatingPointChoice,
    presets: &[&str],
    pilot: DelayModel,
) -> crate::Result<Vec<ChosenPoint>> {
    let sources: Vec<(String, String)> = match choice {
        OperatingPointChoice::Default => return Ok(Vec::new()),
        OperatingPointChoice::Paper => {
            // The shipped sweeps flown with this pilot (the classic pilot's, or the automated
            // response's `automated-*` files).
            let shipped: Vec<(&str, &str)> = casx_sweep::operating_points::PAPER
                .into_iter()
                .filter(|(name, text)| {
                    OperatingPoints::parse(text, name).is_ok_and(|p| p.pilot_delay == pilot)
                })
                .collect();
            casx_sim::Dimension::ALL
                .iter()
                .map(|d| d.name())
                .filter(|kind| presets.is_empty() || presets.iter().any(|p| p.starts_with(kind)))
                .map(|kind| {
                    let own = presets.iter().find(|p| p.starts_with(kind)).and_then(|p| {
                        shipped.iter().find(|(name, text)| {
                            OperatingPoints::parse(text, name).is_ok_and(|s| s.logic == *p)
                        })
                    });
                    // Else the sweep of the preset's full-size variant (`speed-hold` for
                    // `speed-hold-quick`), else the kind's default preset's.
                    let full = presets.iter().find(|p| p.starts_with(kind)).map(|p| {
                        p.trim_end_matches("-quick").trim_end_matches("-tiny")
                    });
                    let default = || {
                        [full, Some(kind)].into_iter().flatten().find_map(|want| {
                            shipped.iter().find(|(name, text)| {
                                OperatingPoints::parse(text, name).is_ok_and(|s| s.logic == want)
                            })
                        })
                    };
                    let Some((name, text)) = own.or_else(default) else {
                        bail!(
                            "operating points `paper`: no sweep of the {kind} logic flown with pilot delay {pilot} is shipped (they are for 5,3 and 0,0); sweep it with that pilot delay and give its operating_points.json"
                        );
                    };
                    Ok((format!("built-in paper ({name})"), text.to_string()))
                })
                .collect::<crate::Result<_>>()?
        }
        OperatingPointChoice::Files(files) => {
            if files.is_empty() {
                bail!(
                    "operating points: expected default, paper or one or more operating_points.json files"
                );
            }
            files
                .iter()
                .map(|f| {
                    let text = std::fs::read_to_string(f).with_context(|| {
                        format!(
                            "operating points: reading {} (expected default, paper or the operating_points.json of a casx sweep)",
                            f.display()
                        )
                    })?;
                    Ok((f.display().to_string(), text))
                })
                .collect::<crate::Result<_>>()?
        }
    };
    let from_files = matches!(choice, OperatingPointChoice::Files(_));
    let mut chosen: Vec<ChosenPoint> = Vec::new();
    for (source, text) in sources {
        let points = OperatingPoints::parse(&text, &source)?;
        // A user's file must be a sweep of the preset the study flies for its kind.
        if from_files
            && let Some(preset) = presets.iter().find(|p| p.starts_with(points.kind.as_str()))
        {
            points.check_applies_to(preset, &source)?;
        }
        if points.pilot_delay != pilot {
            bail!(
                "operating points: {source} was swept with pilot delay {}, and the study flies {pilot}: sweep with pilot delay {pilot}, or study with pilot delay {}",
                points.pilot_delay,
                points.pilot_delay
            );
        }
        if chosen.iter().any(|c| c.kind == points.kind) {
            bail!(
                "operating points: two files set the {} logic ({source} and an earlier one)",
                points.kind
            );
        }
        let point = points.nearest_to_paper();
        chosen.push(ChosenPoint {
            kind: points.kind.clone(),
            source,
            sweep_logic: points.logic.clone(),
            command: points.command.clone(),
            point: point.id.clone(),
            settings: point.settings.clone(),
            sweep_alert_rate: point.opsuit_alert_rate,
            sweep_risk_ratio: point.llcem_risk_ratio,
        });
    }
    // Dimension order: speed, horizontal, vertical.
    chosen.sort_by_key(|c| {
        casx_sim::Dimension::ALL
            .iter()
            .position(|d| d.name() == c.kind)
    });
    Ok(chosen)
}

/// A configured logic with the chosen point of its kind applied (if any), through its settings
/// by key.
pub fn configured(
    logic: ConfiguredLogic,
    chosen: &[ChosenPoint],
) -> crate::Result<Arc<dyn StudyLogic>> {
    match chosen
        .iter()
        .find(|c| c.kind == logic.config.kind().as_str())
    {
        Some(c) => Ok(Arc::from(logic.with_settings(&c.settings).with_context(
            || {
                format!(
                    "applying the operating point {} of {} to logic {} ({})",
                    c.point, c.source, logic.tag, logic.label
                )
            },
        )?)),
        None => Ok(Arc::new(logic)),
    }
}

/// The report's section on the operating points: each logic's settings, the study's alert rate
/// and risk ratio next to the paper's, equipped against unequipped.
pub fn report_section(
    chosen: &[ChosenPoint],
    plan: &crate::StudyPlan,
    rows: &[ResultRow],
) -> Option<ReportSection> {
    if chosen.is_empty() {
        return None;
    }
    let mut table = ReportTable {
        caption: "Each logic alone at its operating point, equipped against unequipped".into(),
        header: [
            "logic",
            "settings (sweep point)",
            "sweep's alert rate",
            "alert rate",
            "paper's alert rate",
            "risk ratio",
            "paper's risk ratio",
            "risk ratio / paper's",
        ]
        .map(String::from)
        .to_vec(),
        rows: Vec::new(),
    };
    let mut notes = Vec::new();
    let risk_set = plan
        .spec
        .set_for(crate::Role::RiskRatio)
        .map(|s| s.name.as_str());
    let alert_set = plan
        .spec
        .set_for(crate::Role::AlertRate)
        .map(|s| s.name.as_str());
    // Each configured logic of a kind with a point: its row is the logic flown alone.
    let points = plan.spec.logics.iter().filter_map(|l| {
        let c = chosen.iter().find(|c| c.kind == l.dimension.name())?;
        match l.source {
            crate::LogicSource::Code(_) => None,
            _ => Some((l, c)),
        }
    });
    for (logic, c) in points {
        let logics = logic.tag.as_str();
        let kind = match c.kind.as_str() {
            "speed" => casx_logics::LogicKind::Speed,
            "horizontal" => casx_logics::LogicKind::Horizontal,
            _ => casx_logics::LogicKind::Vertical,
        };
        let paper = casx_sweep::paper_point(kind, "eu")?;
        let llcem = risk_set.and_then(|s| find(rows, s, "eu", logics));
        let opsuit = alert_set.and_then(|s| find(rows, s, "eu", logics));
        let rr = llcem.and_then(|r| r.risk_ratio);
        table.rows.push(vec![
            logics.into(),
            format!(
                "{} ({} of {})",
                casx_sweep::settings::describe(&c.settings),
                c.point,
                c.sweep_logic
            ),
            format!("{:.4}", c.sweep_alert_rate),
            opsuit.map_or("-".into(), |r| format!("{:.4}", r.alert_rate)),
            format!("{:.4}", paper.alert_rate),
            rr.map_or("-".into(), |v| format!("{v:.4}")),
            format!("{:.4}", paper.risk_ratio),
            rr.map_or("-".into(), |v| format!("{:.2}", v / paper.risk_ratio)),
        ]);
        if let crate::LogicSource::Preset(preset) = &logic.source
            && *preset != c.sweep_logic
        {
            notes.push(format!(
                "The {} point was chosen on a sweep of {} and is applied to {preset}: its alert rate here may differ from the sweep's.",
                c.kind, c.sweep_logic
            ));
        }
    }
    let mut blocks = vec![Block::Paragraph(
        "This study flies each logic below at the point of a settings sweep (casx sweep) whose OpSuit alert rate is \
         nearest the paper's for that logic alone, so that its risk ratios are compared with the paper's at (about) \
         equal alert rates rather than at the presets' operating points. Logics not listed keep their presets' settings."
            .into(),
    )];
    blocks.push(Block::Table(table));
    blocks.extend(notes.into_iter().map(Block::Paragraph));
    blocks.extend(
        chosen
            .iter()
            .map(|c| Block::Paragraph(format!("{} sweep ({}): {}", c.kind, c.source, c.command))),
    );
    Some(ReportSection {
        heading: "At the paper's operating points".into(),
        blocks,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const CLASSIC: DelayModel = DelayModel::CLASSIC;

    #[test]
    fn paper_chooses_one_point_per_logic_nearest_the_papers_alert_rate() {
        for suffix in ["", "-quick"] {
            let presets: Vec<String> = ["speed", "horizontal", "vertical"]
                .iter()
                .map(|k| format!("{k}{suffix}"))
                .collect();
            let presets: Vec<&str> = presets.iter().map(String::as_str).collect();
            let chosen = choose(&OperatingPointChoice::parse("paper"), &presets, CLASSIC).unwrap();
            let kinds: Vec<&str> = chosen.iter().map(|c| c.kind.as_str()).collect();
            assert_eq!(kinds, ["speed", "horizontal", "vertical"]);
            for (c, preset) in chosen.iter().zip(&presets) {
                // Each logic takes the sweep of the preset it flies.
                assert_eq!(c.sweep_logic, *preset);
                assert!(
                    c.command
                        .starts_with(&format!("casx sweep --logic {preset} ")),
                    "{c:?}"
                );
                let logic =
                    ConfiguredLogic::new("X", crate::LogicSource::Preset(preset.to_string()))
                        .unwrap();
                let config = configured(logic, &chosen)
                    .unwrap()
                    .config()
                    .unwrap()
                    .clone();
                for (key, value) in &c.settings {
                    // An online number at its default (0) is left out of the configuration's TOML.
                    let got = casx_sweep::settings::current_value(&config, key)
                        .and_then(|v| v.as_f64())
                        .unwrap_or(0.0);
                    assert_eq!(Some(got), value.as_f64(), "{preset} {key}");
                }
            }
        }
        // A preset without a shipped sweep of its own takes its kind's default sweep.
        let tiny = choose(
            &OperatingPointChoice::parse("paper"),
            &["speed-tiny", "horizontal-tiny", "vertical-tiny"],
            CLASSIC,
        )
        .unwrap();
        assert_eq!(tiny[1].sweep_logic, "horizontal");
        assert!(
            choose(&OperatingPointChoice::parse("default"), &[], CLASSIC)
                .unwrap()
                .is_empty()
        );
    }

    /// `paper` takes the sweeps flown with the study's pilot; a pilot without shipped sweeps,
    /// and a file swept with another pilot, are refused naming both pilots.
    #[test]
    fn operating_points_come_from_sweeps_with_the_studys_pilot() {
        let automated = DelayModel::Fixed {
            first_s: 0.0,
            subsequent_s: 0.0,
        };
        let presets = ["speed", "horizontal", "vertical"];
        let chosen = choose(&OperatingPointChoice::parse("paper"), &presets, automated).unwrap();
        assert_eq!(chosen.len(), 3);
        for (c, preset) in chosen.iter().zip(presets) {
            assert_eq!(c.source, format!("built-in paper (automated-{preset})"));
            assert!(c.command.contains("--pilot-delay 0,0"), "{c:?}");
        }
        let classic = choose(&OperatingPointChoice::parse("paper"), &presets, CLASSIC).unwrap();
        assert_ne!(chosen, classic);
        let one_second = DelayModel::Fixed {
            first_s: 1.0,
            subsequent_s: 1.0,
        };
        let err = choose(&OperatingPointChoice::parse("paper"), &presets, one_second)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("no sweep of the speed logic flown with pilot delay 1,1"),
            "{err}"
        );
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("h.json");
        std::fs::write(&file, casx_sweep::operating_points::PAPER[1].1).unwrap();
        let err = choose(
            &OperatingPointChoice::parse(&file.display().to_string()),
            &presets,
            automated,
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains("h.json was swept with pilot delay 5,3, and the study flies 0,0"),
            "{err}"
        );
    }

    #[test]
    fn bad_files_are_refused() {
        let err = choose(&OperatingPointChoice::parse("no-such.json"), &[], CLASSIC)
            .unwrap_err()
            .to_string();
        assert!(err.contains("reading no-such.json"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("v.json");
        std::fs::write(&file, casx_sweep::operating_points::PAPER[2].1).unwrap();
        let both = format!("{0},{0}", file.display());
        let err = choose(&OperatingPointChoice::parse(&both), &[], CLASSIC)
            .unwrap_err()
            .to_string();
        assert!(err.contains("two files set the vertical logic"), "{err}");
        let one = choose(
            &OperatingPointChoice::parse(&file.display().to_string()),
            &[],
            CLASSIC,
        )
        .unwrap();
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].kind, "vertical");
    }
}
