//! Fuzz target that stays (issue 23): the states CSV of `casx policy` (`StatesFile::read`) on
//! mutated valid files and on rows of hostile numbers, against a solved tiny horizontal table.
//! Each case ends in checked queries the policy answers, or an error naming the input, never a
//! panic.
//!
//! 2,000 cases per target in the normal test run; `scripts/fuzz.sh CASES` runs more.

use casx_logics::{OnlineLogic, StatesFile};
use casx_testutil::fuzz::{apply, config, mutations};
use proptest::prelude::*;

const VALID: &str = "r_ft,theta_rad,psi_rad,v_own_fps,v_int_fps,tau_s,prev_adv\n16000,0.5,3.14159,200,200,0,COC\n4000,0.1,-3.04159,200,200,0,COC\n900,-1,0,150,250,12,COC\n";

/// The tiny horizontal table, solved once per run.
fn logic() -> &'static OnlineLogic {
    static LOGIC: std::sync::OnceLock<(tempfile::TempDir, OnlineLogic)> =
        std::sync::OnceLock::new();
    &LOGIC
        .get_or_init(|| {
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("h.casxq");
            let config = casx_logics::presets::preset_config("horizontal-tiny").unwrap();
            let solution =
                casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver).unwrap();
            solution.table.write(&path).unwrap();
            let logic = OnlineLogic::open(&path).unwrap();
            (dir, logic)
        })
        .1
}

fn check(bytes: &[u8]) {
    let logic = logic();
    match StatesFile::read(logic, bytes, "states.csv") {
        Ok(states) => {
            let mut q = vec![0.0; logic.n_actions()];
            for (_, query) in &states.rows {
                let advisory = logic.policy(query, false, &mut q);
                assert!(advisory < logic.n_actions());
            }
        }
        Err(e) => assert!(e.to_string().contains("states.csv"), "{e}"),
    }
}

fn hostile_number() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        prop::sample::select(vec!["NaN", "inf", "-inf", "1e400", "-0", "", "x", "1e308"])
            .prop_map(str::to_string),
    ]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn damaged_states_files_are_read_or_refused(edits in mutations()) {
        let mut bytes = VALID.as_bytes().to_vec();
        for m in &edits {
            apply(&mut bytes, m);
        }
        check(&bytes);
    }

    #[test]
    fn rows_of_hostile_numbers_are_read_or_refused(
        numbers in prop::collection::vec(hostile_number(), 6),
        prev in prop::sample::select(vec!["COC", "LEFT", "", "coc", "7"]),
    ) {
        let text = format!(
            "r_ft,theta_rad,psi_rad,v_own_fps,v_int_fps,tau_s,prev_adv\n{},{prev}\n",
            numbers.join(",")
        );
        check(text.as_bytes());
    }
}

#[test]
fn an_invalid_row_is_named_by_file_line_and_column() {
    let text = format!("{VALID}1,2,x,4,5,6,COC\n");
    let err = StatesFile::read(logic(), text.as_bytes(), "states.csv").unwrap_err();
    let casx_logics::LogicsError::InvalidStates { file, rows } = &err else {
        panic!("{err}");
    };
    assert_eq!(file, "states.csv");
    assert_eq!((rows[0].line, rows[0].column), (5, Some("psi_rad")));
    assert!(
        err.to_string()
            .contains("states.csv: 1 invalid row(s), nothing written:\n  line 5: column `psi_rad`: `x` is not a number"),
        "{err}"
    );
}
