//! Every set by name: the generator of `casx encounters generate --model NAME --param K=V` and of
//! the study, built from the model name and the generator parameters.

use std::path::Path;

use crate::daa::DaidalusGenerator;
use crate::error::{EncounterError, Result};
use crate::generate::EncounterGenerator;
use crate::geometry::{GeometryGenerator, GeometryKind};
use crate::lead::{HOVERING_DEFAULT_TCA_S, LLCEM_DEFAULT_TCA_S, OPSUIT_DEFAULT_TCA_S, parse_tca_s};
use crate::llcem::{CloseProposal, Extension, LLCEM_TCA_S, LlcemGenerator, LlcemLead};
use crate::models::{ModelLocator, ModelSource};
use crate::sets::HoveringGenerator;
use crate::uncorrelated::{PairingConfig, UncorPreset, UncorrelatedPairs};

/// The model names [`generator_for`] knows (`daa:FILE` besides).
pub const MODEL_NAMES: [&str; 9] = [
    "llcem",
    "llcem-close",
    "opsuit",
    "hovering",
    "uncor",
    "uncor-rotorcraft",
    "headon",
    "overtake",
    "crossing",
];

/// Seconds an `uncor` pair's tracks go on after TCA (MIT LL's 180 s tracks with TCA at 150 s).
pub const UNCOR_POST_TCA_S: usize = 30;

/// The generator parameters of a model, with what each means (for help texts and errors).
pub fn model_parameters(model: &str) -> Vec<(&'static str, &'static str)> {
    const LLCEM_TCA: &str = "time from the start to TCA, s (default 250; at least the model's 40)";
    const EXTENSION: &str =
        "how the aircraft fly before the model's 50 s window: straight (default) or dbn";
    match model {
        "llcem" | "llcem-close" => vec![("tca_s", LLCEM_TCA), ("extension", EXTENSION)],
        "opsuit" => vec![
            (
                "tca_s",
                "time from the start to TCA, s (default 300; at least 40, the LLCEM intruder's window)",
            ),
            ("extension", EXTENSION),
        ],
        "hovering" => vec![("tca_s", "time from the start to CPA, s (default 250)")],
        "uncor" | "uncor-rotorcraft" => vec![(
            "tca_s",
            "time from the start to TCA, s (default 150, MIT LL's tCPA); tracks end 30 s after it",
        )],
        "headon" | "overtake" | "crossing" => crate::geometry::GEOMETRY_PARAMETERS.to_vec(),
        _ => Vec::new(),
    }
}

/// Builds the generator of set `model` with parameters `params` (`name`, `value` text), finding
/// the model files it needs with `locator`. Returns it with where each model file came from.
///
/// # Errors
/// An unknown model, an unknown parameter of the model (the error lists the accepted ones), an
/// out-of-range value (the error names the parameter and the allowed range), or a model file
/// that cannot be found or parsed.
pub fn generator_for(
    model: &str,
    params: &[(String, String)],
    locator: &ModelLocator,
) -> Result<(Box<dyn EncounterGenerator>, Vec<ModelSource>)> {
    let accepted = model_parameters(model);
    if let Some((name, value)) = params
        .iter()
        .find(|(name, _)| !accepted.iter().any(|(a, _)| a == name))
    {
        let expected = if accepted.is_empty() {
            format!("no parameters: model `{model}` takes none")
        } else {
            format!(
                "one of the parameters of `{model}`: {}",
                accepted.iter().map(|p| p.0).collect::<Vec<_>>().join(", ")
            )
        };
        return Err(EncounterError::InvalidParameter {
            name: name.clone(),
            value: value.clone(),
            expected,
        });
    }
    let get = |name: &str| {
        params
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    };
    let tca = |default: usize, min: usize, why: &str| -> Result<usize> {
        get("tca_s").map_or(Ok(default), |text| parse_tca_s(text, min, why))
    };
    let llcem_lead = |default: usize, why: &str| -> Result<LlcemLead> {
        let extension = get("extension").map_or(Ok(Extension::default()), Extension::parse)?;
        LlcemLead::new(tca(default, LLCEM_TCA_S, why)?, extension)
    };
    let geometry = match model {
        "headon" => Some(GeometryKind::HeadOn),
        "overtake" => Some(GeometryKind::Overtake),
        "crossing" => Some(GeometryKind::Crossing),
        _ => None,
    };
    if let Some(kind) = geometry {
        return Ok((Box::new(GeometryGenerator::new(kind, params)?), Vec::new()));
    }
    match model {
        "llcem" | "llcem-close" => {
            let lead = llcem_lead(
                LLCEM_DEFAULT_TCA_S,
                "the model's own window puts TCA 40 s after its start",
            )?;
            let (llcem, source) = crate::load_llcem(locator)?;
            let generator = if model == "llcem" {
                LlcemGenerator::new(llcem)
            } else {
                LlcemGenerator::close(llcem, CloseProposal::default())?
            };
            Ok((Box::new(generator.with_lead(lead)), vec![source]))
        }
        "opsuit" => {
            let lead = llcem_lead(
                OPSUIT_DEFAULT_TCA_S,
                "the LLCEM intruder's own window puts TCA 40 s after its start",
            )?;
            let (generator, sources) = crate::load_opsuit(locator)?;
            Ok((Box::new(generator.with_lead(lead)), sources))
        }
        "hovering" => {
            let tca_s = tca(HOVERING_DEFAULT_TCA_S, 1, "the intruder must approach")?;
            Ok((Box::new(HoveringGenerator::with_tca_s(tca_s)?), Vec::new()))
        }
        "uncor" | "uncor-rotorcraft" => {
            let preset = if model == "uncor" {
                UncorPreset::FixedWing
            } else {
                UncorPreset::Rotorcraft
            };
            let default = PairingConfig::default();
            let tca_s = tca(default.tca_s, 1, "the tracks must meet after the start")?;
            let config = PairingConfig {
                tca_s,
                steps: tca_s + UNCOR_POST_TCA_S,
                ..default
            };
            let (generator, sources) = UncorrelatedPairs::load_with(locator, preset, config)?;
            Ok((Box::new(generator), sources))
        }
        other if other.starts_with("daa:") => Ok((
            Box::new(DaidalusGenerator::from_file(Path::new(&other[4..]))?),
            Vec::new(),
        )),
        other => Err(EncounterError::InvalidParameter {
            name: "model".into(),
            value: other.to_string(),
            expected: format!("one of {}, daa:FILE", MODEL_NAMES.join(", ")),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offline() -> ModelLocator {
        ModelLocator {
            search_dirs: Vec::new(),
            cache_dir: std::env::temp_dir().join("casx-catalog-test-no-cache"),
            base_url: String::new(),
            allow_download: false,
        }
    }

    fn param(name: &str, value: &str) -> Vec<(String, String)> {
        vec![(name.to_string(), value.to_string())]
    }

    fn error_of(model: &str, params: &[(String, String)]) -> String {
        match generator_for(model, params, &offline()) {
            Ok(_) => panic!("{model} {params:?} was accepted"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn every_set_takes_tca_s_and_refuses_it_out_of_range() {
        // Checked before any model file is looked for: these errors need no data.
        for model in ["llcem", "llcem-close", "opsuit"] {
            for bad in ["-1", "0", "39", "601", "100000", "1.5"] {
                let err = error_of(model, &param("tca_s", bad));
                assert!(
                    err.contains("`tca_s`") && err.contains("from 40"),
                    "{model} {bad}: {err}"
                );
                assert!(err.contains("to 600"), "{err}");
            }
        }
        for model in [
            "hovering",
            "uncor",
            "uncor-rotorcraft",
            "headon",
            "overtake",
            "crossing",
        ] {
            for bad in ["-1", "0", "601"] {
                let err = error_of(model, &param("tca_s", bad));
                assert!(
                    err.contains("`tca_s`") && err.contains("600"),
                    "{model} {bad}: {err}"
                );
            }
        }
        let hovering = generator_for("hovering", &param("tca_s", "90"), &offline())
            .unwrap()
            .0;
        assert_eq!(
            hovering.describe().parameters["tca_s"],
            serde_json::json!(90)
        );
        let headon = generator_for("headon", &param("tca_s", "90"), &offline())
            .unwrap()
            .0;
        assert_eq!(
            headon.describe().parameters["duration_s"],
            serde_json::json!(110.0)
        );
    }

    #[test]
    fn unknown_parameters_and_extensions_are_refused_by_name() {
        let err = error_of("hovering", &param("tca", "90"));
        assert!(err.contains("`tca`") && err.contains("tca_s"), "{err}");
        let err = error_of("llcem", &param("extension", "spline"));
        assert!(
            err.contains("`extension`") && err.contains("straight"),
            "{err}"
        );
        let err = error_of("daa:x.daa", &param("tca_s", "90"));
        assert!(err.contains("takes none"), "{err}");
        let err = error_of("llcm", &[]);
        assert!(
            err.contains("`model`") && err.contains("llcem-close"),
            "{err}"
        );
    }
}
