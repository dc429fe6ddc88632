//! Fuzz target that stays (issue 23): `study.json`, the plan a study directory holds and a
//! rerun reads back before it resumes, on mutated valid plans (the tiny, quick and default
//! plans). Each case ends in a plan that writes and reads again, or an error, never a panic.
//!
//! 2,000 cases in the normal test run; `scripts/fuzz.sh CASES` runs more.

use casx_study::{LogicFamily, OperatingPointChoice, StudyOptions, StudyPlan};
use casx_testutil::fuzz::{apply, config, mutations};
use proptest::prelude::*;
use proptest::sample::Index;

fn plans() -> &'static [String] {
    static PLANS: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    PLANS.get_or_init(|| {
        [(false, true), (true, false), (false, false)]
            .into_iter()
            .map(|(quick, tiny)| {
                let options = StudyOptions {
                    out: "unused".into(),
                    quick,
                    tiny,
                    n_llcem: None,
                    n_opsuit: None,
                    n_hovering: None,
                    seed: Some(1),
                    threads: None,
                    model_dir: None,
                    operating_point: OperatingPointChoice::Default,
                    pilot_delay: casx_dynamics::DelayModel::CLASSIC,
                    logics: LogicFamily::Paper,
                    spec: None,
                };
                serde_json::to_string_pretty(&StudyPlan::new(&options).unwrap()).unwrap()
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn damaged_study_plans_are_read_or_refused(which in any::<Index>(), edits in mutations()) {
        let plans = plans();
        let mut bytes = plans[which.index(plans.len())].as_bytes().to_vec();
        for m in &edits {
            apply(&mut bytes, m);
        }
        if let Ok(plan) = serde_json::from_slice::<StudyPlan>(&bytes) {
            let again = serde_json::to_string(&plan).unwrap();
            // What it reads as is a plan it can write and read again (the rerun's manifest).
            serde_json::from_str::<StudyPlan>(&again).unwrap();
        }
    }
}
