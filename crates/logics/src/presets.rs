//! Built-in logic configurations. Each is a commented TOML text (what `casx logic show NAME`
//! prints); the comments explain the choices where the paper or the references are ambiguous.

use crate::config::LogicConfig;
use crate::error::{LogicsError, Result};

/// One built-in preset.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// Preset name (`hcas-v6`, ...).
    pub name: &'static str,
    /// One-line summary for `casx logic list`.
    pub summary: &'static str,
    /// The commented TOML text.
    pub toml: &'static str,
}

/// Every built-in preset, in listing order.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "speed",
        summary: "speed logic (paper Tables 2-3) on a grid that solves in minutes",
        toml: include_str!("presets/speed.toml"),
    },
    Preset {
        name: "speed-paper",
        summary: "speed logic on the paper's Table 2 grid (1.56e9 states per layer)",
        toml: include_str!("presets/speed-paper.toml"),
    },
    Preset {
        name: "speed-quick",
        summary: "speed logic on a coarser grid for `casx study --quick` (seconds)",
        toml: include_str!("presets/speed-quick.toml"),
    },
    Preset {
        name: "speed-tiny",
        summary: "tiny speed logic for tests (seconds)",
        toml: include_str!("presets/speed-tiny.toml"),
    },
    Preset {
        name: "speed-hold",
        summary: "speed logic holding its advisories (minimum duration, COC hysteresis)",
        toml: include_str!("presets/speed-hold.toml"),
    },
    Preset {
        name: "speed-hold-quick",
        summary: "speed-quick holding its advisories",
        toml: include_str!("presets/speed-hold-quick.toml"),
    },
    Preset {
        name: "speed-hold-tiny",
        summary: "speed-tiny holding its advisories (tests)",
        toml: include_str!("presets/speed-hold-tiny.toml"),
    },
    Preset {
        name: "hcas-v6",
        summary: "HorizontalCAS v6 reference MDP, exactly",
        toml: include_str!("presets/hcas-v6.toml"),
    },
    Preset {
        name: "horizontal",
        summary: "general horizontal logic with speed dimensions down to hover",
        toml: include_str!("presets/horizontal.toml"),
    },
    Preset {
        name: "horizontal-quick",
        summary: "horizontal logic on a coarser grid for `casx study --quick` (seconds)",
        toml: include_str!("presets/horizontal-quick.toml"),
    },
    Preset {
        name: "horizontal-tiny",
        summary: "tiny horizontal logic for tests (seconds)",
        toml: include_str!("presets/horizontal-tiny.toml"),
    },
    Preset {
        name: "horizontal-hold",
        summary: "horizontal logic holding its advisories (minimum duration, COC hysteresis)",
        toml: include_str!("presets/horizontal-hold.toml"),
    },
    Preset {
        name: "horizontal-hold-quick",
        summary: "horizontal-quick holding its advisories",
        toml: include_str!("presets/horizontal-hold-quick.toml"),
    },
    Preset {
        name: "horizontal-hold-tiny",
        summary: "horizontal-tiny holding its advisories (tests)",
        toml: include_str!("presets/horizontal-hold-tiny.toml"),
    },
    Preset {
        name: "vcas-dasc",
        summary: "VerticalCAS dasc reference MDP, exactly",
        toml: include_str!("presets/vcas-dasc.toml"),
    },
    Preset {
        name: "vertical",
        summary: "general vertical logic (dasc structure, round cut points)",
        toml: include_str!("presets/vertical.toml"),
    },
    Preset {
        name: "vertical-quick",
        summary: "vertical logic on a coarser grid for `casx study --quick` (seconds)",
        toml: include_str!("presets/vertical-quick.toml"),
    },
    Preset {
        name: "vertical-tiny",
        summary: "tiny vertical logic for tests (seconds)",
        toml: include_str!("presets/vertical-tiny.toml"),
    },
    Preset {
        name: "vertical-hold",
        summary: "vertical logic holding its advisories (minimum duration, COC hysteresis)",
        toml: include_str!("presets/vertical-hold.toml"),
    },
    Preset {
        name: "vertical-hold-quick",
        summary: "vertical-quick holding its advisories",
        toml: include_str!("presets/vertical-hold-quick.toml"),
    },
    Preset {
        name: "vertical-hold-tiny",
        summary: "vertical-tiny holding its advisories (tests)",
        toml: include_str!("presets/vertical-hold-tiny.toml"),
    },
];

/// The preset called `name`.
pub fn preset(name: &str) -> Result<&'static Preset> {
    PRESETS
        .iter()
        .find(|p| p.name == name)
        .ok_or_else(|| LogicsError::UnknownPreset {
            name: name.to_string(),
            known: PRESETS
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// The parsed, validated configuration of the preset called `name`.
pub fn preset_config(name: &str) -> Result<LogicConfig> {
    let p = preset(name)?;
    LogicConfig::from_toml_str(p.toml, &format!("preset {}", p.name))
}

/// A configuration from a preset name or a TOML file path (anything ending in `.toml`,
/// containing a path separator or naming an existing file is a file).
pub fn load(name_or_path: &str) -> Result<LogicConfig> {
    if name_or_path.ends_with(".toml")
        || name_or_path.contains(std::path::MAIN_SEPARATOR)
        || name_or_path.contains('/')
        || std::path::Path::new(name_or_path).is_file()
    {
        LogicConfig::from_file(std::path::Path::new(name_or_path))
    } else {
        preset_config(name_or_path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_parses_validates_and_round_trips() {
        for p in PRESETS {
            let config = preset_config(p.name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(config.name(), p.name);
            // The canonical form parses back to the same configuration and the same hash.
            let canonical = config.canonical_toml();
            let again = LogicConfig::from_toml_str(&canonical, "canonical")
                .unwrap_or_else(|e| panic!("{}: {e}\n{canonical}", p.name));
            assert_eq!(again, config, "{}", p.name);
            assert_eq!(again.config_hash(), config.config_hash());
            let mdp = crate::LogicMdp::new(&config).unwrap();
            assert_eq!(
                &crate::state_grid(&config).unwrap(),
                casx_mdp::model::StateSpace::state_grid(&mdp),
                "{}",
                p.name
            );
            let meta = config.table_metadata();
            assert_eq!(
                LogicConfig::from_table_metadata(&meta, "t").unwrap(),
                config
            );
        }
        let hashes: std::collections::HashSet<u64> = PRESETS
            .iter()
            .map(|p| preset_config(p.name).unwrap().config_hash())
            .collect();
        assert_eq!(
            hashes.len(),
            PRESETS.len(),
            "distinct presets have distinct hashes"
        );
    }

    #[test]
    fn unknown_preset_lists_the_known_ones() {
        let err = preset("hcas-v7").unwrap_err().to_string();
        assert!(
            err.contains("hcas-v7") && err.contains("hcas-v6") && err.contains("speed-tiny"),
            "{err}"
        );
    }
}
