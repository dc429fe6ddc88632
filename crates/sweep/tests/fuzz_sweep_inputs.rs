//! Fuzz targets that stay (issue 23): the `--vary`, `--sets` and `--sample` grammar on arbitrary
//! text and on ranges of hostile numbers, and the operating-points JSON reader on mutated shipped
//! files. Each case ends in a value that keeps the documented bounds, or an error, never a panic.
//!
//! 2,000 cases per target in the normal test run; `scripts/fuzz.sh CASES` runs more.

use casx_sweep::{MAX_POINTS, OperatingPoints, Sample, SetSizes, Vary, VaryValues};
use casx_testutil::fuzz::{apply, config, mutations};
use proptest::prelude::*;
use proptest::sample::Index;

fn hostile_number() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| v.to_string()),
        prop::sample::select(vec![
            "NaN",
            "inf",
            "-inf",
            "1e400",
            "-0",
            "0",
            "1e-400",
            "",
            " ",
            "18446744073709551616",
            "9223372036854775807",
            "0x10",
            "1_000",
        ])
        .prop_map(str::to_string),
    ]
}

fn check_vary(spec: &str) {
    if let Ok(vary) = Vary::parse(spec) {
        match vary.values {
            VaryValues::List(values) => assert!(!values.is_empty(), "{spec}"),
            VaryValues::Range { lo, hi, n, log } => {
                assert!(lo.is_finite() && hi.is_finite() && lo < hi, "{spec}");
                assert!(!log || lo > 0.0, "{spec}");
                assert!(n.is_none_or(|n| (2..=MAX_POINTS).contains(&n)), "{spec}");
            }
        }
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn vary_text_is_parsed_or_refused(text in "\\PC{0,40}") {
        check_vary(&text);
        check_vary(&format!("reward.alert_cost={text}"));
    }

    #[test]
    fn vary_ranges_of_hostile_numbers_keep_their_bounds(
        lo in hostile_number(),
        hi in hostile_number(),
        n in hostile_number(),
        tail in prop::sample::select(vec!["", ":log", ":log:log", "::", ":"]),
    ) {
        check_vary(&format!("reward.alert_cost={lo}..{hi}:{n}{tail}"));
        check_vary(&format!("reward.alert_cost={lo}..{hi}{tail}"));
    }

    #[test]
    fn sets_and_sample_are_parsed_or_refused(
        a in hostile_number(),
        b in hostile_number(),
        text in "\\PC{0,24}",
    ) {
        for spec in [format!("llcem:{a},opsuit:{b}"), format!("opsuit:{a}"), text.clone()] {
            if let Ok(sizes) = SetSizes::parse(&spec) {
                let max = casx_encounters::MAX_SET_ENCOUNTERS;
                assert!((1..=max).contains(&sizes.llcem) && (1..=max).contains(&sizes.opsuit));
            }
        }
        for spec in [format!("lhs:{a}"), text] {
            if let Ok(Sample::Lhs(n)) = Sample::parse(&spec) {
                assert!((1..=MAX_POINTS).contains(&n), "{spec}");
            }
        }
    }

    #[test]
    fn damaged_operating_points_are_read_or_refused(which in any::<Index>(), edits in mutations()) {
        let shipped = casx_sweep::operating_points::PAPER;
        let (name, text) = shipped[which.index(shipped.len())];
        let mut bytes = text.as_bytes().to_vec();
        for m in &edits {
            apply(&mut bytes, m);
        }
        let Ok(text) = std::str::from_utf8(&bytes) else {
            return Ok(());
        };
        if let Ok(points) = OperatingPoints::parse(text, name) {
            assert!(!points.points.is_empty());
            for p in &points.points {
                assert!((0.0..=1.0).contains(&p.opsuit_alert_rate));
                assert!(p.llcem_risk_ratio.is_none_or(|r| r.is_finite() && r >= 0.0));
            }
            let _ = points.nearest_to_paper();
        }
    }
}
