//! Fuzz target that stays (issue 23): the pilot-delay grammar (`--pilot-delay`) on arbitrary
//! text and on `FIRST,SUBSEQUENT` pairs of hostile numbers. Each case must end in a delay model
//! that is valid and prints back to itself, or an error naming the text, never a panic.
//!
//! 2,000 cases per target in the normal test run; `scripts/fuzz.sh CASES` runs more.

use casx_dynamics::{DelayModel, MAX_DELAY_S, PilotConfig};
use proptest::prelude::*;

fn config() -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_000);
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn check(text: &str) {
    match DelayModel::parse(text) {
        Ok(model) => {
            let pilot = PilotConfig {
                delay: model,
                ..PilotConfig::classic()
            };
            pilot.validate().unwrap();
            if let DelayModel::Fixed {
                first_s,
                subsequent_s,
            } = model
            {
                assert!((0.0..=MAX_DELAY_S).contains(&first_s));
                assert!((0.0..=MAX_DELAY_S).contains(&subsequent_s));
            }
            assert_eq!(DelayModel::parse(&model.to_string()).unwrap(), model);
        }
        Err(e) => assert!(e.to_string().contains(&format!("`{}`", text.trim())), "{e}"),
    }
}

/// Number-like text: hostile values, and floats of every size.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::sample::select(vec![
            "NaN",
            "inf",
            "-inf",
            "1e300",
            "1e400",
            "-0",
            "0",
            "600",
            "600.0000001",
            "-1e-300",
            "5",
            "3",
            "",
            " ",
            "+5",
            "0x10",
            "5e",
            "markov",
        ])
        .prop_map(str::to_string),
        any::<f64>().prop_map(|v| v.to_string()),
        (0.0..700.0f64).prop_map(|v| v.to_string()),
        "[-+0-9.eE]{1,12}",
    ]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_text_is_parsed_or_refused(text in "\\PC{0,24}") {
        check(&text);
    }

    #[test]
    fn number_pairs_are_parsed_or_refused(
        first in number(),
        subsequent in number(),
        sep in prop::sample::select(vec![",", ", ", " ,", ",,", ";"]),
    ) {
        check(&format!("{first}{sep}{subsequent}"));
    }
}
