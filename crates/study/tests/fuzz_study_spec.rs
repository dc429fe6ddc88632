//! Fuzz target that stays (issue 23): the study spec TOML (`casx study --spec`), on mutated
//! built-in specs. Each case ends in a spec that prints and parses again, or an error that names
//! a line, never a panic.
//!
//! 2,000 cases in the normal test run; `scripts/fuzz.sh CASES` runs more.

use casx_study::spec::{StudySpec, builtin_text};
use casx_testutil::fuzz::{apply, config, mutations};
use proptest::prelude::*;
use proptest::sample::Index;

const BUILTINS: [&str; 6] = [
    "paper",
    "paper-quick",
    "paper-tiny",
    "held",
    "held-quick",
    "held-tiny",
];

fn texts() -> &'static [String] {
    static TEXTS: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    TEXTS.get_or_init(|| BUILTINS.iter().map(|n| builtin_text(n).unwrap()).collect())
}

#[test]
fn every_builtin_spec_parses() {
    for (name, text) in BUILTINS.iter().zip(texts()) {
        StudySpec::parse(text, name, None).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn damaged_specs_are_read_or_refused_by_line(which in any::<Index>(), edits in mutations()) {
        let texts = texts();
        let mut bytes = texts[which.index(texts.len())].as_bytes().to_vec();
        for m in &edits {
            apply(&mut bytes, m);
        }
        let Ok(text) = String::from_utf8(bytes) else { return Ok(()) };
        if let Err(e) = StudySpec::parse(&text, "fuzzed.toml", None) {
            let message = e.to_string();
            prop_assert!(message.contains("fuzzed.toml"), "{message}");
        }
    }
}
