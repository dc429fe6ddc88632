//! A run's encounters and their results on disk: the selection of indices, the run's
//! fingerprint, and each encounter's results written as it finishes (`encounters/<index>.json`)
//! so that a rerun reuses those that parse and match, and redoes the others.

use crate::{EncounterResult, Method, SearchSettings, StressError};
use casx_encounters::SetHeader;
use casx_sim::{LogicSelection, SimConfig};
use std::path::{Path, PathBuf};

/// The indices a selection names: a comma list of `I` and `I..J` (from I to J - 1), sorted and
/// without repeats, each below `count`.
pub fn select_indices(text: &str, count: u64) -> Result<Vec<u64>, StressError> {
    let bad = || StressError::BadSelection {
        text: text.to_string(),
    };
    let mut out = Vec::new();
    for part in text.split(',') {
        let (start, end) = match part.split_once("..") {
            Some((a, b)) => (
                a.trim().parse::<u64>().map_err(|_| bad())?,
                b.trim().parse::<u64>().map_err(|_| bad())?,
            ),
            None => {
                let i = part.trim().parse::<u64>().map_err(|_| bad())?;
                (i, i.saturating_add(1))
            }
        };
        if start >= end {
            return Err(bad());
        }
        if end > count {
            return Err(StressError::IndexOutOfRange {
                text: text.to_string(),
                index: end - 1,
                count,
            });
        }
        out.extend(start..end);
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// What a run's results are computed from, as one string: a reused result must match it.
#[allow(clippy::too_many_arguments)]
pub fn run_fingerprint(
    header: &SetHeader,
    own: LogicSelection,
    intruder: LogicSelection,
    table_names: &[String],
    config: &SimConfig,
    settings: &SearchSettings,
    methods: &[Method],
) -> Result<String, StressError> {
    serde_json::to_string(&(
        header,
        own.to_string(),
        intruder.to_string(),
        table_names,
        format!("{config:?}"),
        settings,
        methods.iter().map(|m| m.name()).collect::<Vec<_>>(),
        env!("CARGO_PKG_VERSION"),
    ))
    .map_err(|source| StressError::Json {
        what: "the run's fingerprint",
        source,
    })
}

/// One encounter's results on disk, with what they were computed from.
#[derive(serde::Serialize, serde::Deserialize)]
struct EncounterFile {
    fingerprint: String,
    result: EncounterResult,
}

/// Where encounter `index`'s results are kept under the output directory `dir`.
pub fn encounter_path(dir: &Path, index: u64) -> PathBuf {
    dir.join("encounters").join(format!("{index}.json"))
}

/// Every float of `value` as its bit pattern (`"f64:<hex>"`): serde_json's parser does not
/// round-trip every float exactly, and a reused result must be the bits that were computed.
fn floats_to_bits(value: &mut serde_json::Value) {
    use serde_json::Value;
    match value {
        Value::Number(n) if n.is_f64() => {
            let bits = n.as_f64().expect("an f64").to_bits();
            *value = Value::String(format!("f64:{bits:016x}"));
        }
        Value::Array(items) => items.iter_mut().for_each(floats_to_bits),
        Value::Object(map) => map.values_mut().for_each(floats_to_bits),
        _ => {}
    }
}

/// The inverse of [`floats_to_bits`] (`None` for a malformed pattern).
fn bits_to_floats(value: &mut serde_json::Value) -> Option<()> {
    use serde_json::Value;
    match value {
        Value::String(s) if s.starts_with("f64:") => {
            let bits = u64::from_str_radix(&s[4..], 16).ok()?;
            *value = Value::Number(serde_json::Number::from_f64(f64::from_bits(bits))?);
        }
        Value::Array(items) => items.iter_mut().try_for_each(bits_to_floats)?,
        Value::Object(map) => map.values_mut().try_for_each(bits_to_floats)?,
        _ => {}
    }
    Some(())
}

/// Writes a finished encounter's results (atomically) under `dir`, with the run's fingerprint.
pub fn write_encounter(
    dir: &Path,
    fingerprint: &str,
    result: &EncounterResult,
) -> Result<(), StressError> {
    let file = EncounterFile {
        fingerprint: fingerprint.to_string(),
        result: result.clone(),
    };
    let json = serde_json::to_value(&file)
        .and_then(|mut value| {
            floats_to_bits(&mut value);
            serde_json::to_vec(&value)
        })
        .map_err(|source| StressError::Json {
            what: "an encounter's results",
            source,
        })?;
    let path = encounter_path(dir, result.index);
    casx_mdp::atomic::write(&path, &json).map_err(|source| StressError::Write { path, source })
}

/// A finished encounter's results under `dir`, if they parse and were computed for this run
/// (the same fingerprint, index and methods); `None` sends the encounter back to the search.
pub fn reuse(
    dir: &Path,
    index: u64,
    fingerprint: &str,
    methods: &[Method],
) -> Option<EncounterResult> {
    let bytes = std::fs::read(encounter_path(dir, index)).ok()?;
    let mut value: serde_json::Value = serde_json::from_slice(&bytes).ok()?;
    bits_to_floats(&mut value)?;
    let file: EncounterFile = serde_json::from_value(value).ok()?;
    let ok = file.fingerprint == fingerprint
        && file.result.index == index
        && file
            .result
            .methods
            .iter()
            .map(|m| m.method)
            .eq(methods.iter().copied());
    ok.then_some(file.result)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selections_are_sorted_deduplicated_and_bounded() {
        assert_eq!(select_indices("4,0..3,2", 10).unwrap(), vec![0, 1, 2, 4]);
        assert_eq!(select_indices(" 7 ", 8).unwrap(), vec![7]);
        for bad in ["x", "3..3", "5..2", "", "1,,2", "-1"] {
            assert!(
                matches!(
                    select_indices(bad, 10),
                    Err(StressError::BadSelection { .. })
                ),
                "{bad}"
            );
        }
        assert!(matches!(
            select_indices("3..9", 8),
            Err(StressError::IndexOutOfRange {
                index: 8,
                count: 8,
                ..
            })
        ));
    }

    #[test]
    fn float_bit_patterns_round_trip_exactly() {
        let floats = [0.1, -1.0e-300, f64::MAX, 1.0 / 3.0, 5e-324];
        let mut value = serde_json::json!({ "a": floats, "b": { "c": 0.7 }, "n": 3 });
        let original = value.clone();
        floats_to_bits(&mut value);
        assert!(value["a"][0].is_string());
        bits_to_floats(&mut value).unwrap();
        assert_eq!(value, original);
        let mut broken = serde_json::json!({ "a": "f64:zz" });
        assert!(bits_to_floats(&mut broken).is_none());
    }
}
