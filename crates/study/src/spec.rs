//! The study spec (`casx study --spec my.toml`): which logics, sets, equipages and combinations
//! a study flies, its seed and its operating points. The paper's study is the built-in spec
//! `paper` (`casx study spec show paper` prints it, comments included); `paper-quick` and
//! `paper-tiny` are its `--quick` and `--tiny` variants, `held` (and its variants) the study of
//! the logics that hold their advisories.
//!
//! A spec is checked before any work: unknown keys, presets and models, a logic TOML file that
//! does not parse, duplicate tags or set names, a combination with two logics of one dimension
//! or an unknown tag, a role its set's model cannot serve, two sets of one role. Each error names
//! the file, the line and the key.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use casx_sim::Dimension;
use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::error::bail;

/// What a set is for in the report (docs/decisions/study.md): each role is served by at most
/// one set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// The risk ratio of the safety-against-alerting figure (the paper's LLCEM set).
    RiskRatio,
    /// The alert rate of that figure (the paper's OpSuit set).
    AlertRate,
    /// The risk-ratio bars and the NMACs by relative heading (the paper's hovering set).
    HeadingHistogram,
    /// The pilot-response model from its equipped-equipped P(NMAC) (the paper's LLCEM set).
    PilotResponse,
}

impl Role {
    /// Every role, in the spec's order.
    pub const ALL: [Role; 4] = [
        Role::RiskRatio,
        Role::AlertRate,
        Role::HeadingHistogram,
        Role::PilotResponse,
    ];

    /// Its name in the spec.
    pub fn name(self) -> &'static str {
        match self {
            Role::RiskRatio => "risk_ratio",
            Role::AlertRate => "alert_rate",
            Role::HeadingHistogram => "heading_histogram",
            Role::PilotResponse => "pilot_response",
        }
    }

    /// Why a model cannot serve the role, if it cannot. A risk ratio (and the heading histogram
    /// of NMACs, and the pilot-response P(NMAC)) needs encounters with a nominal risk: the
    /// operationally suitable OpSuit encounters have none. An alert rate measures nuisance
    /// alerts on representative traffic: the sets built to pass close (`llcem-close`,
    /// `hovering`, the geometric head-ons, overtakes and crossings) alert by construction.
    pub fn refuses(self, model: &str) -> Option<&'static str> {
        match self {
            Role::RiskRatio | Role::HeadingHistogram | Role::PilotResponse if model == "opsuit" => {
                Some("its operationally suitable encounters have no nominal NMAC risk")
            }
            Role::AlertRate
                if matches!(
                    model,
                    "llcem-close" | "hovering" | "headon" | "overtake" | "crossing"
                ) =>
            {
                Some("its encounters are built to pass close, so every logic alerts on them")
            }
            _ => None,
        }
    }
}

/// Where a logic of the spec comes from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogicSource {
    /// A built-in preset (`casx logic list`).
    Preset(String),
    /// A logic TOML file (`casx logic show speed > my.toml`, edited).
    File(PathBuf),
    /// A logic given in code through the library ([`crate::StudyLogic`]); it cannot be named in
    /// a spec file.
    Code(String),
}

/// One logic of the study.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogicEntry {
    /// Its tag in combinations, results and file names (`S`).
    pub tag: String,
    /// Its dimension.
    pub dimension: Dimension,
    /// Its configuration.
    pub source: LogicSource,
}

/// One encounter set of the study.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SetEntry {
    /// Its name (`llcem`): the `set` column of results.csv and `sets/<name>.casxe`.
    pub name: String,
    /// The model, as `casx encounters generate --model` names it.
    pub model: String,
    /// The generator's parameters (`--param K=V`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub params: BTreeMap<String, String>,
    /// Encounters.
    pub count: u64,
    /// What the report uses it for.
    pub roles: Vec<Role>,
}

/// The logics' settings.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OperatingPointsEntry {
    /// `default` (the presets') or `paper` (the shipped sweeps' points nearest the paper).
    Named(String),
    /// `operating_points.json` files of casx sweeps, one per logic kind.
    Files(Vec<PathBuf>),
}

/// A resolved, checked spec: what the plan records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudySpec {
    /// Its name (`paper`, `paper-quick`, a file's stem).
    pub name: String,
    /// Master seed of sets, simulations and bootstrap.
    pub seed: u64,
    /// The logics' settings.
    pub operating_points: OperatingPointsEntry,
    /// Equipage cases flown (`eu`, `ee`).
    pub equipages: Vec<String>,
    /// Logic combinations flown, in results order (`none`, `S`, `S+V+H`).
    pub combinations: Vec<String>,
    /// Bootstrap resamples of each risk-ratio confidence interval.
    pub bootstrap_resamples: usize,
    /// The alerting profile's logics (tags, at most one per dimension; empty: no profile).
    pub profile: Vec<String>,
    /// Alerting-profile cell size (NM).
    pub profile_cell_nm: f64,
    /// The logics.
    pub logics: Vec<LogicEntry>,
    /// The sets.
    pub sets: Vec<SetEntry>,
}

/// The built-in specs' names.
pub const BUILTIN: [&str; 6] = [
    "paper",
    "paper-quick",
    "paper-tiny",
    "held",
    "held-quick",
    "held-tiny",
];

/// The text of a built-in spec (commented TOML), as `casx study spec show NAME` prints it.
pub fn builtin_text(name: &str) -> crate::Result<String> {
    let (family, variant) = match name.split_once('-') {
        Some((f, v)) => (f, format!("-{v}")),
        None => (name, String::new()),
    };
    if !BUILTIN.contains(&name) {
        bail!(
            "no built-in spec `{name}` (expected one of {}, or a spec file)",
            BUILTIN.join(", ")
        );
    }
    let hold = if family == "held" { "-hold" } else { "" };
    let (n_llcem, n_opsuit, n_hovering, resamples, cell) = match variant.as_str() {
        "-tiny" => (300, 300, 200, 50, 1.0),
        "-quick" => (2_000, 2_000, 1_000, 200, 0.5),
        _ => (10_000, 10_000, 5_000, 1_000, 0.25),
    };
    let what = if family == "held" {
        "the paper's study flown with the logics that hold their advisories (docs/decisions/logics.md)"
    } else {
        "the paper's study (speed-change advisories against horizontal and vertical logics)"
    };
    let size = match variant.as_str() {
        "-tiny" => {
            " in its tiny variant (`--tiny`: a check of the machinery, its numbers mean nothing)"
        }
        "-quick" => " in its quick variant (`--quick`: smaller tables and sets)",
        _ => "",
    };
    Ok(format!(
        r#"# casx study spec `{name}`: {what}{size}.
# Run it with `casx study --spec FILE`; every key is required unless marked optional.

# The spec's name (the report's title line).
name = "{name}"
# Master seed of the sets, the simulations and the bootstrap (`--seed` overrides it).
seed = 1
# The logics' settings: "default" (each logic's own), "paper" (for each logic kind, the point of
# the sweep shipped in the repository whose OpSuit alert rate is nearest the paper's) or a list of
# operating_points.json files of casx sweeps, one per logic kind (`--operating-point` overrides it).
operating_points = "default"
# Equipage cases: "eu" (equipped ownship, unequipped intruder) and "ee" (both equipped, coordinated).
equipages = ["eu", "ee"]
# The logic combinations flown, in the order of results.csv: tags joined by `+`, at most one logic
# per dimension; "none" is the unequipped baseline (flown once, reported under every equipage).
combinations = ["none", "V", "H", "S", "V+H", "S+H", "S+V", "S+V+H"]
# Bootstrap resamples of each risk-ratio confidence interval.
bootstrap_resamples = {resamples}
# The alerting profile (where each logic alerts around an unresponsive ownship; it flies no set):
# the tags of its logics, at most one per dimension ([] for none), and its cell size in NM.
profile = ["S", "H", "V"]
profile_cell_nm = {cell:?}

# Each logic: its tag (letters and digits; results, combinations and file names use it), its
# dimension (speed, horizontal or vertical) and either `preset` (a built-in preset, `casx logic
# list`) or `file` (a logic TOML file, e.g. `casx logic show speed > my.toml`, edited; relative to
# this file).
[[logic]]
tag = "S"
dimension = "speed"
preset = "speed{hold}{variant}"

[[logic]]
tag = "H"
dimension = "horizontal"
preset = "horizontal{hold}{variant}"

[[logic]]
tag = "V"
dimension = "vertical"
preset = "vertical{hold}{variant}"

# Each encounter set: its name (results' `set` column), a model `casx encounters generate` knows
# (llcem, llcem-close, opsuit, hovering, uncor, uncor-rotorcraft, headon, overtake, crossing or
# daa:FILE), optional generator parameters (`params = {{ tca_s = "300" }}`, as `--param`), its
# encounter count (`--n-NAME` overrides it) and its roles in the report, each served by at most
# one set: risk_ratio (the y of the safety-against-alerting figure), alert_rate (its x),
# heading_histogram (risk-ratio bars and NMACs by relative heading) and pilot_response (the
# pilot-response model from the equipped-equipped P(NMAC) of the S, H, V combinations).
[[set]]
name = "llcem"
model = "llcem-close"
count = {n_llcem}
roles = ["risk_ratio", "pilot_response"]

[[set]]
name = "opsuit"
model = "opsuit"
count = {n_opsuit}
roles = ["alert_rate"]

[[set]]
name = "hovering"
model = "hovering"
count = {n_hovering}
roles = ["heading_histogram"]
"#
    ))
}

/// The spec file's form, with the spans of the keys that are checked after parsing.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    name: Option<String>,
    seed: u64,
    operating_points: Spanned<OperatingPointsEntry>,
    equipages: Vec<Spanned<String>>,
    combinations: Vec<Spanned<String>>,
    bootstrap_resamples: Spanned<usize>,
    profile: Vec<Spanned<String>>,
    profile_cell_nm: Spanned<f64>,
    #[serde(rename = "logic")]
    logics: Vec<RawLogic>,
    #[serde(rename = "set")]
    sets: Vec<RawSet>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLogic {
    tag: Spanned<String>,
    dimension: Spanned<String>,
    preset: Option<Spanned<String>>,
    file: Option<Spanned<PathBuf>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSet {
    name: Spanned<String>,
    model: Spanned<String>,
    #[serde(default)]
    params: BTreeMap<String, Spanned<String>>,
    count: Spanned<u64>,
    roles: Vec<Spanned<String>>,
}

/// Names a place in the spec's text: `FILE line N`.
struct Source<'a> {
    name: &'a str,
    text: &'a str,
}

impl Source<'_> {
    fn at<T>(&self, spanned: &Spanned<T>, key: &str, message: impl std::fmt::Display) -> String {
        let line = self.text[..spanned.span().start.min(self.text.len())]
            .matches('\n')
            .count()
            + 1;
        format!("{} line {line}: {key}: {message}", self.name)
    }
}

/// The dimension by its name.
fn dimension_named(name: &str) -> Option<Dimension> {
    Dimension::ALL.into_iter().find(|d| d.name() == name)
}

impl StudySpec {
    /// A built-in spec by name ([`BUILTIN`]).
    pub fn builtin(name: &str) -> crate::Result<Self> {
        Self::parse(&builtin_text(name)?, &format!("built-in spec {name}"), None)
    }

    /// Reads and checks a spec file; its logic files are relative to it.
    pub fn from_file(path: &Path) -> crate::Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            crate::StudyError::Options(format!("reading the spec {}: {e}", path.display()))
        })?;
        let mut spec = Self::parse(&text, &path.display().to_string(), path.parent())?;
        if spec.name.is_empty() {
            spec.name = path
                .file_stem()
                .map_or("spec".into(), |s| s.to_string_lossy().into_owned());
        }
        Ok(spec)
    }

    /// Parses and checks a spec's text; `source_name` names it in errors, `dir` is where its
    /// relative logic files are.
    pub fn parse(text: &str, source_name: &str, dir: Option<&Path>) -> crate::Result<Self> {
        let raw: RawSpec = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            crate::StudyError::Options(match line {
                Some(line) => format!("{source_name} line {line}: {}", e.message()),
                None => format!("{source_name}: {}", e.message()),
            })
        })?;
        let src = Source {
            name: source_name,
            text,
        };
        let fail = |message: String| crate::StudyError::Options(message);

        let mut logics: Vec<LogicEntry> = Vec::new();
        for (i, l) in raw.logics.iter().enumerate() {
            let key = |k: &str| format!("logic[{i}].{k}");
            let tag = l.tag.get_ref();
            if tag.is_empty() || tag == "none" || !tag.chars().all(|c| c.is_ascii_alphanumeric()) {
                return Err(fail(src.at(
                    &l.tag,
                    &key("tag"),
                    format!("`{tag}` (expected letters and digits, not `none`)"),
                )));
            }
            if let Some(other) = logics.iter().position(|o| o.tag.eq_ignore_ascii_case(tag)) {
                return Err(fail(src.at(
                    &l.tag,
                    &key("tag"),
                    format!("duplicate tag `{tag}` (logic[{other}] has it; tags name run files, so case does not tell them apart)"),
                )));
            }
            let Some(dimension) = dimension_named(l.dimension.get_ref()) else {
                return Err(fail(src.at(
                    &l.dimension,
                    &key("dimension"),
                    format!(
                        "`{}` (expected speed, horizontal or vertical)",
                        l.dimension.get_ref()
                    ),
                )));
            };
            let (source, config) = match (&l.preset, &l.file) {
                (Some(p), None) => {
                    let config = casx_logics::presets::preset_config(p.get_ref())
                        .map_err(|e| fail(src.at(p, &key("preset"), e)))?;
                    (LogicSource::Preset(p.get_ref().clone()), (config, p.span()))
                }
                (None, Some(f)) => {
                    let path = match dir {
                        Some(dir) if f.get_ref().is_relative() => dir.join(f.get_ref()),
                        _ => f.get_ref().clone(),
                    };
                    let config = casx_logics::LogicConfig::from_file(&path)
                        .map_err(|e| fail(src.at(f, &key("file"), e)))?;
                    (LogicSource::File(path), (config, f.span()))
                }
                _ => {
                    return Err(fail(src.at(
                        &l.tag,
                        &format!("logic[{i}]"),
                        "expected exactly one of `preset` and `file`",
                    )));
                }
            };
            let kind = config.0.kind().as_str();
            if kind != dimension.name() {
                let line = text[..config.1.start].matches('\n').count() + 1;
                return Err(fail(format!(
                    "{source_name} line {line}: {}: a {kind} logic, but dimension = \"{}\"",
                    key(if l.preset.is_some() { "preset" } else { "file" }),
                    dimension.name()
                )));
            }
            logics.push(LogicEntry {
                tag: tag.clone(),
                dimension,
                source,
            });
        }

        let mut equipages = Vec::new();
        for (i, e) in raw.equipages.iter().enumerate() {
            if !["eu", "ee"].contains(&e.get_ref().as_str()) {
                return Err(fail(src.at(
                    e,
                    &format!("equipages[{i}]"),
                    format!("`{}` (expected eu or ee)", e.get_ref()),
                )));
            }
            if equipages.contains(e.get_ref()) {
                return Err(fail(src.at(
                    e,
                    &format!("equipages[{i}]"),
                    format!("`{}` twice", e.get_ref()),
                )));
            }
            equipages.push(e.get_ref().clone());
        }
        if equipages.is_empty() {
            bail!("{source_name}: equipages: expected at least one of eu and ee");
        }

        let mut combinations: Vec<String> = Vec::new();
        for (i, c) in raw.combinations.iter().enumerate() {
            let key = format!("combinations[{i}]");
            let text_c = c.get_ref();
            if text_c != "none" {
                let mut seen: Vec<(&str, Dimension)> = Vec::new();
                for tag in text_c.split('+') {
                    let Some(logic) = logics.iter().find(|l| l.tag == tag) else {
                        return Err(fail(src.at(
                            c,
                            &key,
                            format!(
                                "`{text_c}`: no logic has tag `{tag}` (the logics: {})",
                                logics
                                    .iter()
                                    .map(|l| l.tag.as_str())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )));
                    };
                    if let Some((other, _)) = seen.iter().find(|(_, d)| *d == logic.dimension) {
                        return Err(fail(src.at(
                            c,
                            &key,
                            format!(
                                "`{text_c}` has two {} logics, {other} and {tag} (an aircraft flies at most one logic per dimension)",
                                logic.dimension.name()
                            ),
                        )));
                    }
                    seen.push((tag, logic.dimension));
                }
            }
            if combinations.contains(text_c) {
                return Err(fail(src.at(c, &key, format!("`{text_c}` twice"))));
            }
            combinations.push(text_c.clone());
        }
        let stems: Vec<String> = combinations.iter().map(|c| crate::run_tag(c)).collect();
        for (i, stem) in stems.iter().enumerate() {
            if let Some(j) = stems[..i].iter().position(|s| s == stem) {
                return Err(fail(src.at(
                    &raw.combinations[i],
                    &format!("combinations[{i}]"),
                    format!(
                        "`{}` and `{}` give one run file name `{stem}`: choose other tags",
                        combinations[j], combinations[i]
                    ),
                )));
            }
        }

        let mut profile = Vec::new();
        let mut profile_dims = Vec::new();
        for (i, p) in raw.profile.iter().enumerate() {
            let Some(logic) = logics.iter().find(|l| l.tag == *p.get_ref()) else {
                return Err(fail(src.at(
                    p,
                    &format!("profile[{i}]"),
                    format!("no logic has tag `{}`", p.get_ref()),
                )));
            };
            if profile_dims.contains(&logic.dimension) {
                return Err(fail(src.at(
                    p,
                    &format!("profile[{i}]"),
                    format!(
                        "a second {} logic (the profile shows one logic per dimension)",
                        logic.dimension.name()
                    ),
                )));
            }
            profile_dims.push(logic.dimension);
            profile.push(p.get_ref().clone());
        }
        let cell = *raw.profile_cell_nm.get_ref();
        if !(cell.is_finite() && (0.01..=8.0).contains(&cell)) {
            return Err(fail(src.at(
                &raw.profile_cell_nm,
                "profile_cell_nm",
                format!("{cell} (expected a cell size from 0.01 to 8 NM)"),
            )));
        }
        if *raw.bootstrap_resamples.get_ref() == 0 {
            return Err(fail(src.at(
                &raw.bootstrap_resamples,
                "bootstrap_resamples",
                "0 (expected at least 1)",
            )));
        }
        match raw.operating_points.get_ref() {
            OperatingPointsEntry::Named(n) if n != "default" && n != "paper" => {
                return Err(fail(src.at(
                    &raw.operating_points,
                    "operating_points",
                    format!("`{n}` (expected \"default\", \"paper\" or a list of files)"),
                )));
            }
            _ => {}
        }
        let operating_points = match raw.operating_points.into_inner() {
            OperatingPointsEntry::Files(files) => OperatingPointsEntry::Files(
                files
                    .into_iter()
                    .map(|f| match dir {
                        Some(dir) if f.is_relative() => dir.join(f),
                        _ => f,
                    })
                    .collect(),
            ),
            named => named,
        };

        let mut sets: Vec<SetEntry> = Vec::new();
        let mut role_sets: Vec<(Role, String)> = Vec::new();
        for (i, s) in raw.sets.iter().enumerate() {
            let key = |k: &str| format!("set[{i}].{k}");
            let name = s.name.get_ref();
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(fail(src.at(
                    &s.name,
                    &key("name"),
                    format!("`{name}` (expected letters, digits and `_`)"),
                )));
            }
            if sets.iter().any(|o| o.name == *name) {
                return Err(fail(src.at(
                    &s.name,
                    &key("name"),
                    format!("duplicate set name `{name}`"),
                )));
            }
            let model = s.model.get_ref();
            if !casx_encounters::MODEL_NAMES.contains(&model.as_str()) && !model.starts_with("daa:")
            {
                return Err(fail(src.at(
                    &s.model,
                    &key("model"),
                    format!(
                        "unknown model `{model}` (expected one of {}, daa:FILE)",
                        casx_encounters::MODEL_NAMES.join(", ")
                    ),
                )));
            }
            let accepted = casx_encounters::model_parameters(model);
            for (param, value) in &s.params {
                if !accepted.iter().any(|(a, _)| a == param) {
                    return Err(fail(src.at(
                        value,
                        &key(&format!("params.{param}")),
                        format!(
                            "model `{model}` takes {}",
                            if accepted.is_empty() {
                                "no parameters".to_string()
                            } else {
                                accepted.iter().map(|a| a.0).collect::<Vec<_>>().join(", ")
                            }
                        ),
                    )));
                }
            }
            let max = casx_encounters::MAX_SET_ENCOUNTERS;
            let count = *s.count.get_ref();
            if count == 0 || count > max {
                return Err(fail(src.at(
                    &s.count,
                    &key("count"),
                    format!("{count} (expected 1 to {max} encounters)"),
                )));
            }
            let mut roles = Vec::new();
            for (j, r) in s.roles.iter().enumerate() {
                let rkey = key(&format!("roles[{j}]"));
                let Some(role) = Role::ALL.into_iter().find(|x| x.name() == r.get_ref()) else {
                    return Err(fail(src.at(
                        r,
                        &rkey,
                        format!(
                            "`{}` (expected one of {})",
                            r.get_ref(),
                            Role::ALL.map(Role::name).join(", ")
                        ),
                    )));
                };
                if let Some(why) = role.refuses(model) {
                    return Err(fail(src.at(
                        r,
                        &rkey,
                        format!("model `{model}` cannot serve {}: {why}", role.name()),
                    )));
                }
                if let Some((_, other)) = role_sets.iter().find(|(x, _)| *x == role) {
                    return Err(fail(src.at(
                        r,
                        &rkey,
                        format!("set `{other}` already has role {}", role.name()),
                    )));
                }
                role_sets.push((role, name.clone()));
                roles.push(role);
            }
            sets.push(SetEntry {
                name: name.clone(),
                model: model.clone(),
                params: s
                    .params
                    .iter()
                    .map(|(k, v)| (k.clone(), v.get_ref().clone()))
                    .collect(),
                count: *s.count.get_ref(),
                roles,
            });
        }
        if sets.is_empty() {
            bail!("{source_name}: expected at least one [[set]]");
        }
        Ok(Self {
            name: raw.name.unwrap_or_default(),
            seed: raw.seed,
            operating_points,
            equipages,
            combinations,
            bootstrap_resamples: *raw.bootstrap_resamples.get_ref(),
            profile,
            profile_cell_nm: cell,
            logics,
            sets,
        })
    }

    /// The set serving a role.
    pub fn set_for(&self, role: Role) -> Option<&SetEntry> {
        self.sets.iter().find(|s| s.roles.contains(&role))
    }

    /// The logic of a tag.
    pub fn logic(&self, tag: &str) -> Option<&LogicEntry> {
        self.logics.iter().find(|l| l.tag == tag)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_parses_and_the_paper_has_the_papers_plan() {
        for name in BUILTIN {
            StudySpec::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        let paper = StudySpec::builtin("paper").unwrap();
        assert_eq!(paper.combinations, crate::LOGIC_SETS);
        assert_eq!(
            paper
                .sets
                .iter()
                .map(|s| (s.name.as_str(), s.model.as_str(), s.count))
                .collect::<Vec<_>>(),
            [
                ("llcem", "llcem-close", 10_000),
                ("opsuit", "opsuit", 10_000),
                ("hovering", "hovering", 5_000)
            ]
        );
        let held = StudySpec::builtin("held-quick").unwrap();
        assert_eq!(
            held.logics[2].source,
            LogicSource::Preset("vertical-hold-quick".into())
        );
        assert!(StudySpec::builtin("papers").is_err());
    }

    fn error(edit: impl Fn(String) -> String) -> String {
        let text = edit(builtin_text("paper-tiny").unwrap());
        StudySpec::parse(&text, "my.toml", None)
            .unwrap_err()
            .to_string()
    }

    /// The line of the first occurrence of `needle` in the tiny spec's text after `edit`.
    fn line_of(edit: impl Fn(String) -> String, needle: &str) -> usize {
        let text = edit(builtin_text("paper-tiny").unwrap());
        text[..text.find(needle).unwrap()].matches('\n').count() + 1
    }

    #[test]
    fn bad_specs_are_refused_naming_the_key_and_its_line() {
        type Edit = Box<dyn Fn(String) -> String>;
        let cases: Vec<(Edit, &str, &str)> = vec![
            (
                Box::new(|t| t.replace("preset = \"speed-tiny\"", "preset = \"sped\"")),
                "preset = \"sped\"",
                "logic[0].preset: unknown logic preset `sped`",
            ),
            (
                Box::new(|t| t.replace("model = \"opsuit\"", "model = \"opsuitx\"")),
                "model = \"opsuitx\"",
                "set[1].model: unknown model `opsuitx`",
            ),
            (
                Box::new(|t| t.replace("\"S+V+H\"]", "\"S+V+H\", \"V+H+V\"]")),
                "\"V+H+V\"",
                "has two vertical logics",
            ),
            (
                Box::new(|t| t.replace("roles = [\"alert_rate\"]", "roles = [\"risk_ratio\"]")),
                "roles = [\"risk_ratio\"]\n\n[[set]]\nname = \"hovering\"",
                "set[1].roles[0]: model `opsuit` cannot serve risk_ratio",
            ),
            (
                Box::new(|t| t.replace("tag = \"H\"", "tag = \"S\"")),
                "tag = \"S\"\ndimension = \"horizontal\"",
                "logic[1].tag: duplicate tag `S`",
            ),
            (
                Box::new(|t| t.replace("count = 300\nroles", "count = 300\ncolour = 1\nroles")),
                "colour",
                "unknown field `colour`",
            ),
            (
                Box::new(|t| t.replace("dimension = \"vertical\"", "dimension = \"speed\"")),
                "preset = \"vertical-tiny\"",
                "a vertical logic, but dimension = \"speed\"",
            ),
        ];
        for (edit, needle, expected) in cases {
            let line = line_of(&edit, needle);
            let err = error(&edit);
            assert!(
                err.contains(&format!("my.toml line {line}: ")) && err.contains(expected),
                "expected line {line} and `{expected}`: {err}"
            );
        }
    }
}
