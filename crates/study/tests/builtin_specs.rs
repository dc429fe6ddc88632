//! Every built-in spec, printed (`casx study spec show NAME`) and read back as a spec file, gives
//! the plan its name gives: so `casx study --spec my.toml` with the printed `paper` spec is the
//! plain `casx study` (and `paper-quick` is `--quick`, `held` is `--logics held`, ...). The
//! tiny study's result bytes are compared through the binary in crates/cli/tests/study_spec.rs;
//! the plan is what decides every other step's bytes, and this compares it for all six.

use casx_study::{StudyOptions, StudyPlan, spec::BUILTIN};

fn options(out: &std::path::Path) -> StudyOptions {
    StudyOptions::new(out)
}

#[test]
fn each_printed_builtin_spec_gives_the_plan_of_its_name() {
    let dir = tempfile::tempdir().unwrap();
    for name in BUILTIN {
        let mut by_name = options(dir.path());
        by_name.choose_spec(name).unwrap();
        assert!(by_name.spec.is_none(), "{name} is a built-in spec");
        let file = dir.path().join(format!("{name}.toml"));
        std::fs::write(&file, casx_study::spec::builtin_text(name).unwrap()).unwrap();
        let mut by_file = options(dir.path());
        by_file.choose_spec(file.to_str().unwrap()).unwrap();
        assert!(by_file.spec.is_some(), "{} is a file", file.display());
        let plan = StudyPlan::new(&by_name).unwrap();
        assert_eq!(StudyPlan::new(&by_file).unwrap(), plan, "{name}");
        assert_eq!(plan.spec.name, name);
        // The flags' spellings of the same study (`--quick`, `--tiny`, `--logics held`).
        let (family, variant) = name.split_once('-').unwrap_or((name, ""));
        let by_flags = StudyOptions {
            quick: variant == "quick",
            tiny: variant == "tiny",
            logics: casx_study::LogicFamily::parse(family).unwrap(),
            ..options(dir.path())
        };
        assert_eq!(StudyPlan::new(&by_flags).unwrap(), plan, "{name}");
    }
}

#[test]
fn a_spec_name_that_is_neither_built_in_nor_a_file_is_refused_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    let mut o = options(dir.path());
    let missing = dir.path().join("nope.toml");
    let err = o
        .choose_spec(missing.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("nope.toml") && err.contains("no such file"),
        "{err}"
    );
    assert!(err.contains("paper-quick"), "{err}");
    assert!(o.spec.is_none());
}
