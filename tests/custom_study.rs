//! The reuse example `examples/custom_study.rs` (the sXu-like vertical logic of
//! `examples/custom_variant.rs` in a tiny study beside the built-in V, alone and with H), included
//! as a module: its rows are in results.csv and its figures in report.html, and a second run
//! reuses every file.

#[allow(dead_code)]
#[path = "../examples/custom_study.rs"]
mod custom_study;

use casx::study::StudyObserver;
use std::sync::Mutex;

/// Records the reused steps.
#[derive(Default)]
struct Steps {
    reused: Mutex<Vec<String>>,
    made: Mutex<Vec<String>>,
}

impl StudyObserver for Steps {
    fn step(&self, what: &str) {
        self.made.lock().unwrap().push(what.to_string());
    }
    fn reused(&self, what: &str) {
        self.reused.lock().unwrap().push(what.to_string());
    }
}

#[test]
fn the_custom_logic_is_flown_alone_and_blended_and_reported() {
    if casx_testutil::encounter_model_dir().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let steps = Steps::default();
    let outcome = custom_study::run(&out, &steps).expect("the example runs");
    assert!(
        steps
            .made
            .lock()
            .unwrap()
            .iter()
            .any(|s| s.starts_with("solving table sxu")),
        "the sXu table was not solved"
    );
    // 3 sets x 2 equipages x 6 combinations, in the spec's order.
    assert_eq!(outcome.rows.len(), 36);
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    for key in [
        "llcem,eu,X,",
        "llcem,ee,X+H,",
        "opsuit,eu,X,",
        "hovering,ee,X+H,",
    ] {
        assert!(
            results.contains(&format!("\n{key}")),
            "results.csv lacks {key}"
        );
    }
    // The custom logic alerts on the close LLCEM encounters and lowers their risk.
    let x = outcome
        .rows
        .iter()
        .find(|r| r.set == "llcem" && r.equipage == "eu" && r.logics == "X")
        .unwrap();
    assert!(x.alert_rate > 0.05, "{x:?}");
    assert!(x.risk_ratio.unwrap() < 1.0, "{x:?}");
    // Its vertical behaviour columns are filled (it is the row's vertical dimension).
    assert!(
        x.behaviour(casx::sim::Dimension::Vertical).is_some(),
        "{x:?}"
    );
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(report.contains("X (vertical, sxu-vertical (examples/custom_study.rs), from code)"));
    assert!(report.contains("X+H"), "the report has no X+H row");
    // The paper's markers: its logics V and H only (the paper has no X).
    assert!(out.join("figures/risk-alert-eu.svg").is_file());
    assert!(out.join("alerting_profile.csv").is_file());
    // Not every S/H/V subset is flown: no pilot-response model.
    assert!(!out.join("pilot_response.csv").exists());

    // A second run reuses the tables (the custom one included), sets and runs.
    let again = Steps::default();
    let second = custom_study::run(&out, &again).unwrap();
    assert_eq!(second.rows, outcome.rows);
    let reused = again.reused.lock().unwrap();
    assert!(
        reused.iter().any(|s| s.starts_with("table sxu")),
        "{reused:?}"
    );
    assert!(
        again
            .made
            .lock()
            .unwrap()
            .iter()
            .all(|s| !s.starts_with("simulating")),
        "a run was flown again"
    );
}
