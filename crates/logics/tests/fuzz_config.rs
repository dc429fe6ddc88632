//! Fuzz target that stays (issue 23): the logic configuration parser (TOML) on mutated presets
//! (bits flipped, bytes set, truncated, deleted, inserted, spliced; numbers swapped for hostile
//! ones). Each case must end in a configuration that round-trips through its canonical TOML, or
//! an error, never a panic or an abort.
//!
//! 2,000 cases per target in the normal test run; `scripts/fuzz.sh CASES` runs more.

use casx_logics::LogicConfig;
use casx_logics::presets::PRESETS;
use proptest::prelude::*;
use proptest::sample::Index;

use casx_testutil::fuzz::{apply, config, mutations};

/// Values a hostile file might carry in place of a number.
const HOSTILE_NUMBERS: [&str; 16] = [
    "nan",
    "inf",
    "-inf",
    "1e400",
    "-1",
    "0",
    "1e308",
    "-0.0",
    "1e-320",
    "4294967295",
    "9223372036854775807",
    "18446744073709551615",
    "100000",
    "1e9",
    "0.5",
    "\"x\"",
];

/// Replaces the `which`-th run of digits (with its sign, point and exponent) by `value`.
fn replace_number(text: &str, which: Index, value: &str) -> String {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut k = 0;
    while k < bytes.len() {
        if bytes[k].is_ascii_digit() {
            let mut s = k;
            while s > 0 && matches!(bytes[s - 1], b'-' | b'+' | b'.') {
                s -= 1;
            }
            let mut e = k;
            while e < bytes.len()
                && matches!(
                    bytes[e],
                    b'.' | b'e' | b'E' | b'-' | b'+' | b'_' | b'0'..=b'9'
                )
            {
                e += 1;
            }
            spans.push((s, e));
            k = e;
        } else {
            k += 1;
        }
    }
    if spans.is_empty() {
        return text.to_string();
    }
    let (s, e) = spans[which.index(spans.len())];
    format!("{}{value}{}", &text[..s], &text[e..])
}

/// An accepted configuration is a valid one: its canonical TOML parses back to the same
/// canonical TOML, and its state grid can be built.
fn check(text: &str) {
    let Ok(config) = LogicConfig::from_toml_str(text, "fuzz.toml") else {
        return;
    };
    let canonical = config.canonical_toml();
    let back = LogicConfig::from_toml_str(&canonical, "canonical.toml").unwrap_or_else(|e| {
        panic!("the canonical form of an accepted file is refused: {e}\n{canonical}")
    });
    assert_eq!(back.canonical_toml(), canonical);
    let _ = casx_logics::state_grid(&config);
}

/// The tiny and quick presets (the others share their schema; the big grids cost more to check).
fn seeds() -> Vec<&'static str> {
    PRESETS
        .iter()
        .filter(|p| p.name.ends_with("-tiny") || p.name.ends_with("-quick") || p.name == "hcas-v6")
        .map(|p| p.toml)
        .collect()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn damaged_logic_files_are_read_or_refused(which in any::<Index>(), edits in mutations()) {
        let all = seeds();
        let mut bytes = all[which.index(all.len())].as_bytes().to_vec();
        for m in &edits {
            apply(&mut bytes, m);
        }
        check(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn hostile_numbers_in_logic_files_are_read_or_refused(
        which in any::<Index>(),
        fields in prop::collection::vec((any::<Index>(), any::<Index>()), 1..4),
    ) {
        let all = seeds();
        let mut text = all[which.index(all.len())].to_string();
        for (field, value) in &fields {
            text = replace_number(&text, *field, HOSTILE_NUMBERS[value.index(HOSTILE_NUMBERS.len())]);
        }
        check(&text);
    }
}

#[test]
fn the_seeds_parse_and_huge_sizes_are_refused_by_key() {
    for text in seeds() {
        check(text);
        LogicConfig::from_toml_str(text, "seed.toml").unwrap();
    }
    let tiny = casx_logics::presets::preset("horizontal-tiny")
        .unwrap()
        .toml;
    for (from, to, key) in [
        (
            "tau_layers = 21",
            "tau_layers = 9223372036854775807",
            "solve.tau_layers",
        ),
        ("tau_layers = 21", "tau_layers = 10001", "solve.tau_layers"),
        (
            "warm_start_iterations = 10",
            "warm_start_iterations = 1000000000",
            "solve.warm_start_iterations",
        ),
        (
            "3.141592653589793, 13]",
            "3.141592653589793, 4294967295]",
            "linrange",
        ),
    ] {
        assert!(tiny.contains(from), "{from}");
        let err = LogicConfig::from_toml_str(&tiny.replacen(from, to, 1), "big.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("big.toml") && err.contains(key),
            "{to}: {err}"
        );
    }
}
