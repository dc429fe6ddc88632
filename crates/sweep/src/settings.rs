//! Settings of a logic configuration by dotted key path, and the `--vary` specifications.
//!
//! A setting is any scalar of the logic's TOML, named by its dotted path: `reward.alert_cost`,
//! `online.alert_threshold`, `solve.discount`, an array element by index (`actions[1].accel_g`,
//! `grid.r_ft.values[3]`). A setting is applied to the configuration's canonical TOML and the
//! result is parsed and validated by the configuration's own code, so a sweep can vary exactly
//! what a hand-written file can say, and is refused exactly where the file would be.

use serde::{Deserialize, Serialize};

use casx_logics::{LogicConfig, LogicsError};

use crate::error::{Result, SweepError};

/// A setting's value: what a TOML scalar can be.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SettingValue {
    /// `true` or `false`.
    Bool(bool),
    /// An integer.
    Integer(i64),
    /// A floating-point number.
    Float(f64),
    /// A string.
    Text(String),
}

impl SettingValue {
    /// Reads a command-line value: `true`/`false`, an integer, a number, else a string.
    pub fn parse(text: &str) -> Self {
        let text = text.trim();
        match text {
            "true" => return SettingValue::Bool(true),
            "false" => return SettingValue::Bool(false),
            _ => {}
        }
        if let Ok(i) = text.parse::<i64>() {
            return SettingValue::Integer(i);
        }
        if let Ok(f) = text.parse::<f64>() {
            return SettingValue::Float(f);
        }
        SettingValue::Text(text.to_string())
    }

    /// The value as a number, for plotting and sampling (`None` for booleans and strings).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            SettingValue::Integer(i) => Some(*i as f64),
            SettingValue::Float(f) => Some(*f),
            _ => None,
        }
    }

    fn to_toml(&self) -> toml::Value {
        match self {
            SettingValue::Bool(b) => toml::Value::Boolean(*b),
            SettingValue::Integer(i) => toml::Value::Integer(*i),
            SettingValue::Float(f) => toml::Value::Float(*f),
            SettingValue::Text(s) => toml::Value::String(s.clone()),
        }
    }
}

impl std::fmt::Display for SettingValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SettingValue::Bool(b) => write!(f, "{b}"),
            SettingValue::Integer(i) => write!(f, "{i}"),
            // Debug keeps the decimal point of a whole number (2.0, not 2) and is the shortest
            // text that reads back to the same f64.
            SettingValue::Float(x) => write!(f, "{x:?}"),
            SettingValue::Text(s) => write!(f, "{s}"),
        }
    }
}

/// One point's settings, in the order of the `--vary` options.
pub type Settings = Vec<(String, SettingValue)>;

/// Renders settings as `key=value, key=value`.
pub fn describe(settings: &[(String, SettingValue)]) -> String {
    settings
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The top-level keys that name the logic rather than set it.
const IDENTITY_KEYS: [&str; 3] = ["kind", "name", "description"];

/// One segment of a key path: a name and an optional array index (`actions[1]`).
fn segments(key: &str) -> std::result::Result<Vec<(&str, Option<usize>)>, String> {
    if key.is_empty() {
        return Err("empty key (expected a dotted path such as reward.alert_cost)".into());
    }
    key.split('.')
        .map(|segment| {
            let (name, index) = match segment.split_once('[') {
                Some((name, rest)) => {
                    let index = rest
                        .strip_suffix(']')
                        .and_then(|i| i.parse::<usize>().ok())
                        .ok_or_else(|| {
                            format!("`{segment}`: an index is written name[0], name[1], ...")
                        })?;
                    (name, Some(index))
                }
                None => (segment, None),
            };
            if name.is_empty()
                || !name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(format!(
                    "`{segment}` is not a key name (letters, digits, _ and -, separated by dots)"
                ));
            }
            Ok((name, index))
        })
        .collect()
}

fn type_name(value: &toml::Value) -> &'static str {
    match value {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a section",
    }
}

/// Converts `value` to the type of the value it replaces, or says what was expected.
fn coerce(
    existing: &toml::Value,
    value: &SettingValue,
) -> std::result::Result<toml::Value, String> {
    use toml::Value as V;
    match (existing, value) {
        (V::Float(_), SettingValue::Float(f)) => Ok(V::Float(*f)),
        (V::Float(_), SettingValue::Integer(i)) => Ok(V::Float(*i as f64)),
        (V::Integer(_), SettingValue::Integer(i)) => Ok(V::Integer(*i)),
        (V::Integer(_), SettingValue::Float(f)) if f.fract() == 0.0 && f.abs() < 9e15 => {
            Ok(V::Integer(*f as i64))
        }
        (V::Boolean(_), SettingValue::Bool(b)) => Ok(V::Boolean(*b)),
        (V::String(_), SettingValue::Text(s)) => Ok(V::String(s.clone())),
        (V::Array(_), _) | (V::Table(_), _) => Err(format!(
            "the key holds {}; only numbers, booleans and strings can be varied (an element by index: key[0])",
            type_name(existing)
        )),
        _ => Err(format!(
            "expected {} (the logic has {existing})",
            type_name(existing)
        )),
    }
}

/// Sets `key` in a TOML document; `Ok(true)` when the key existed.
fn set_in(
    table: &mut toml::Table,
    key: &str,
    value: &SettingValue,
) -> std::result::Result<bool, String> {
    let path = segments(key)?;
    if path.len() == 1 && path[0].1.is_none() && IDENTITY_KEYS.contains(&path[0].0) {
        return Err(format!(
            "`{}` names the logic, it is not a setting",
            path[0].0
        ));
    }
    let mut current = table;
    let mut walked = String::new();
    for (depth, (name, index)) in path.iter().enumerate() {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(name);
        let last = depth + 1 == path.len();
        match index {
            None if last => {
                return match current.get(*name) {
                    Some(existing) => {
                        let new = coerce(existing, value)?;
                        current.insert(name.to_string(), new);
                        Ok(true)
                    }
                    None => {
                        // An optional key left at its default (the canonical TOML omits it) or
                        // an unknown one: the configuration's parser decides.
                        // An integer for an absent key is written as a float: every optional
                        // numeric key of the schemas is a float.
                        let new = match value {
                            SettingValue::Integer(i) => toml::Value::Float(*i as f64),
                            other => other.to_toml(),
                        };
                        current.insert(name.to_string(), new);
                        Ok(false)
                    }
                };
            }
            None => {
                let entry = current
                    .entry(name.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                current = match entry {
                    toml::Value::Table(t) => t,
                    other => {
                        return Err(format!("`{walked}` is {}, not a section", type_name(other)));
                    }
                };
            }
            Some(i) => {
                let array = match current.get_mut(*name) {
                    Some(toml::Value::Array(a)) => a,
                    Some(other) => {
                        return Err(format!("`{walked}` is {}, not an array", type_name(other)));
                    }
                    None => return Err(format!("`{walked}` is not an array of this logic")),
                };
                let len = array.len();
                let element = array.get_mut(*i).ok_or_else(|| {
                    format!("`{walked}` has {len} elements (index 0..{len}), not [{i}]")
                })?;
                if last {
                    *element = coerce(element, value)?;
                    return Ok(true);
                }
                current = match element {
                    toml::Value::Table(t) => t,
                    other => {
                        return Err(format!(
                            "`{walked}[{i}]` is {}, not a section",
                            type_name(other)
                        ));
                    }
                };
            }
        }
    }
    unreachable!("a key path has at least one segment")
}

/// The value `key` holds in `base` (`None` when the configuration omits it: an optional key at
/// its default, or not a key of this logic).
pub fn current_value(base: &LogicConfig, key: &str) -> Option<SettingValue> {
    let table: toml::Table = base.canonical_toml().parse().ok()?;
    let path = segments(key).ok()?;
    let mut value: &toml::Value = table.get(path[0].0)?;
    for (depth, (name, index)) in path.iter().enumerate() {
        if depth > 0 {
            value = value.as_table()?.get(*name)?;
        }
        if let Some(i) = index {
            value = value.as_array()?.get(*i)?;
        }
    }
    match value {
        toml::Value::Boolean(b) => Some(SettingValue::Bool(*b)),
        toml::Value::Integer(i) => Some(SettingValue::Integer(*i)),
        toml::Value::Float(f) => Some(SettingValue::Float(*f)),
        toml::Value::String(s) => Some(SettingValue::Text(s.clone())),
        _ => None,
    }
}

/// The configuration `base` with `settings` applied, parsed and validated by the configuration's
/// own code. Errors name the key, the value and what was expected.
pub fn apply_settings(
    base: &LogicConfig,
    settings: &[(String, SettingValue)],
) -> Result<LogicConfig> {
    let mut table: toml::Table = base
        .canonical_toml()
        .parse()
        .expect("a canonical configuration parses as TOML");
    for (key, value) in settings {
        set_in(&mut table, key, value).map_err(|reason| SweepError::Setting {
            key: key.clone(),
            value: value.to_string(),
            reason,
        })?;
    }
    let text = toml::to_string(&table).expect("a TOML table serialises");
    let source = format!("logic `{}`", base.name());
    LogicConfig::from_toml_str(&text, &source).map_err(|e| {
        // Name the setting the error is about when it can be told; otherwise all of them.
        let culprit = match &e {
            LogicsError::Invalid { key, .. } => settings.iter().find(|(k, _)| {
                key == k || key.starts_with(&format!("{k}[")) || k.starts_with(key.as_str())
            }),
            LogicsError::Toml { message, .. } => settings.iter().find(|(k, _)| {
                let leaf = k.rsplit('.').next().unwrap_or(k);
                let leaf = leaf.split('[').next().unwrap_or(leaf);
                message.contains(&format!("`{leaf}`")) || message.contains(&format!("{leaf} ="))
            }),
            _ => None,
        };
        match (culprit, settings.len()) {
            (Some((key, value)), _) => SweepError::Setting {
                key: key.clone(),
                value: value.to_string(),
                reason: e.to_string(),
            },
            (None, 1) => SweepError::Setting {
                key: settings[0].0.clone(),
                value: settings[0].1.to_string(),
                reason: e.to_string(),
            },
            (None, _) => SweepError::Setting {
                key: settings
                    .iter()
                    .map(|(k, _)| k.as_str())
                    .collect::<Vec<_>>()
                    .join(" + "),
                value: describe(settings),
                reason: e.to_string(),
            },
        }
    })
}

/// What one `--vary` option asks for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VaryValues {
    /// `KEY=V1,V2,...`: these values.
    List(Vec<SettingValue>),
    /// `KEY=LO..HI:N` (grid: N values from LO to HI, both included; `:log` for geometric
    /// spacing) or `KEY=LO..HI` (a Latin-hypercube sample draws within the range).
    Range {
        /// Low end.
        lo: f64,
        /// High end.
        hi: f64,
        /// Number of grid values (`None` in a Latin-hypercube sample).
        n: Option<usize>,
        /// Geometric instead of linear spacing.
        log: bool,
    },
}

/// One `--vary` option: a key and its values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Vary {
    /// The option as written (`reward.alert_cost=1e-4..1e-3:4`).
    pub spec: String,
    /// The dotted key path.
    pub key: String,
    /// Its values.
    pub values: VaryValues,
}

impl Vary {
    /// Parses `KEY=V1,V2,...`, `KEY=LO..HI:N[:log]` or `KEY=LO..HI[:log]`.
    pub fn parse(spec: &str) -> Result<Self> {
        let err = |reason: String| SweepError::VarySpec {
            spec: spec.to_string(),
            reason,
        };
        let (key, rhs) = spec.split_once('=').ok_or_else(|| {
            err(
                "expected KEY=V1,V2,... or KEY=LO..HI:N (e.g. reward.alert_cost=1e-4..1e-3:4)"
                    .into(),
            )
        })?;
        let key = key.trim();
        segments(key).map_err(err)?;
        let rhs = rhs.trim();
        if let Some((lo, rest)) = rhs.split_once("..") {
            let mut parts = rest.split(':');
            let hi = parts.next().unwrap_or("");
            let number = |what: &str, text: &str| {
                text.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        err(format!(
                            "the range's {what} `{text}` is not a finite number"
                        ))
                    })
            };
            let (lo, hi) = (number("low end", lo)?, number("high end", hi)?);
            let mut n = None;
            let mut log = false;
            for part in parts {
                match part.trim() {
                    "log" if log => {
                        return Err(err("the range says :log twice".into()));
                    }
                    "log" => log = true,
                    count => {
                        let max = crate::plan::MAX_POINTS;
                        let count = count.parse::<usize>().ok().filter(|c| (2..=max).contains(c)).ok_or_else(|| {
                            err(format!(
                                "`{count}` is not a number of values from 2 to {max} (expected LO..HI:N or LO..HI:N:log)"
                            ))
                        })?;
                        if n.replace(count).is_some() {
                            return Err(err("the range gives its number of values twice".into()));
                        }
                    }
                }
            }
            if lo >= hi {
                return Err(err(format!(
                    "the range's low end {lo} must be below its high end {hi}"
                )));
            }
            if log && lo <= 0.0 {
                return Err(err(format!(
                    "a geometric (:log) range needs a positive low end, got {lo}"
                )));
            }
            return Ok(Vary {
                spec: spec.to_string(),
                key: key.to_string(),
                values: VaryValues::Range { lo, hi, n, log },
            });
        }
        let values: Vec<SettingValue> = rhs
            .split(',')
            .map(str::trim)
            .filter(|v| !v.is_empty())
            .map(SettingValue::parse)
            .collect();
        if values.is_empty() {
            return Err(err("no values (expected KEY=V1,V2,...)".into()));
        }
        Ok(Vary {
            spec: spec.to_string(),
            key: key.to_string(),
            values: VaryValues::List(values),
        })
    }
}

/// Rounds a generated number to 12 significant digits, so that a grid value reads as written
/// (0.4, not 0.39999999999999997) and prints the same everywhere.
pub(crate) fn round_significant(x: f64, digits: usize) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{x:.*e}", digits.saturating_sub(1))
        .parse()
        .unwrap_or(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> LogicConfig {
        casx_logics::presets::preset_config("horizontal-tiny").unwrap()
    }

    #[test]
    fn parses_values_and_specs() {
        assert_eq!(SettingValue::parse("true"), SettingValue::Bool(true));
        assert_eq!(SettingValue::parse("3"), SettingValue::Integer(3));
        assert_eq!(SettingValue::parse("1e-3"), SettingValue::Float(1e-3));
        assert_eq!(SettingValue::parse("abc"), SettingValue::Text("abc".into()));
        assert_eq!(SettingValue::Float(2.0).to_string(), "2.0");
        let v = Vary::parse("reward.alert_cost=1e-4..1e-2:3:log").unwrap();
        assert_eq!(
            v.values,
            VaryValues::Range {
                lo: 1e-4,
                hi: 1e-2,
                n: Some(3),
                log: true
            }
        );
        let v = Vary::parse("online.alert_threshold=0,0.01, 0.02").unwrap();
        assert_eq!(
            v.values,
            VaryValues::List(vec![
                SettingValue::Integer(0),
                SettingValue::Float(0.01),
                SettingValue::Float(0.02)
            ])
        );
        for (spec, expected) in [
            ("reward.alert_cost", "expected KEY=V1"),
            ("reward.alert_cost=", "no values"),
            ("reward.alert_cost=2..1:3", "must be below"),
            ("reward.alert_cost=0..1:3:log", "positive low end"),
            ("reward.alert_cost=0..1:1", "from 2 to 10000"),
            ("reward.alert_cost=0..x:3", "high end `x`"),
            ("reward..alert_cost=1", "is not a key name"),
        ] {
            let err = Vary::parse(spec).unwrap_err().to_string();
            assert!(err.contains(expected), "{spec}: {err}");
        }
    }

    #[test]
    fn applies_settings_and_refuses_bad_ones() {
        let base = base();
        let edited = apply_settings(
            &base,
            &[
                ("reward.alert_cost".into(), SettingValue::Float(1e-3)),
                ("online.alert_threshold".into(), SettingValue::Float(0.02)),
                ("solve.tau_layers".into(), SettingValue::Float(5.0)),
            ],
        )
        .unwrap();
        assert_eq!(
            current_value(&edited, "reward.alert_cost"),
            Some(SettingValue::Float(1e-3))
        );
        assert_eq!(edited.online().alert_threshold, 0.02);
        assert_eq!(edited.solve().tau_layers, 5);
        assert_ne!(edited.config_hash(), base.config_hash());
        // An online setting alone keeps the table.
        let online = apply_settings(
            &base,
            &[("online.alert_threshold".into(), SettingValue::Float(0.02))],
        )
        .unwrap();
        assert_eq!(online.config_hash(), base.config_hash());
        assert_ne!(online.full_hash(), base.full_hash());
        // An element by index.
        let indexed = apply_settings(
            &base,
            &[(
                "actions[1].turn_rate_deg_s".into(),
                SettingValue::Float(1.0),
            )],
        )
        .unwrap();
        assert_eq!(
            current_value(&indexed, "actions[1].turn_rate_deg_s"),
            Some(SettingValue::Float(1.0))
        );
        for (key, value, expected) in [
            (
                "reward.alert_cots",
                SettingValue::Float(1.0),
                "unknown field `alert_cots`",
            ),
            (
                "reward.alert_cost",
                SettingValue::Text("abc".into()),
                "expected a number",
            ),
            (
                "reward.alert_cost",
                SettingValue::Float(-1.0),
                "must be a finite number >= 0",
            ),
            (
                "solve.tau_layers",
                SettingValue::Float(2.5),
                "expected an integer",
            ),
            (
                "online.hmd_gate_ft",
                SettingValue::Float(-1000.0),
                "must be a finite number > 0",
            ),
            (
                "online.coaltitude_ft",
                SettingValue::Float(50.0),
                "must be a finite number >= 100",
            ),
            (
                "online.look_ahead_gate",
                SettingValue::Text("yes".into()),
                "invalid type",
            ),
            ("grid", SettingValue::Float(1.0), "holds a section"),
            (
                "reward.alert_cost.x",
                SettingValue::Float(1.0),
                "is a number, not a section",
            ),
            ("actions[9].accel_g", SettingValue::Float(1.0), "not [9]"),
            ("name", SettingValue::Text("x".into()), "names the logic"),
        ] {
            let err = apply_settings(&base, &[(key.into(), value)])
                .unwrap_err()
                .to_string();
            assert!(err.starts_with(&format!("setting `{key}`")), "{key}: {err}");
            assert!(err.contains(expected), "{key}: {err}");
        }
    }

    #[test]
    fn rounds_generated_values() {
        assert_eq!(round_significant(0.1 + 0.9 / 3.0, 12), 0.4);
        assert_eq!(round_significant(0.0, 12), 0.0);
    }
}
