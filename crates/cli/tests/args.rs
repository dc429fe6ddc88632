//! The command line's own grammar, tested through the CLI library (no binary run): `casx study
//! --task`'s steps, a Slurm job's `casx study` arguments parsed back into the submitter's plan,
//! and the `casx sweep` command line a sweep's outputs record.

use casx_cli::cmd::study::{StudyArgs, parse_task};
use casx_study::{StudyOptions, StudyPlan};
use clap::Parser;

#[test]
fn a_task_is_parsed_with_its_shard_or_refused_naming_the_forms() {
    use casx_sim::Shard;
    use casx_study::StudyTask;
    assert_eq!(
        parse_task("run:llcem-eu-svh", Some("1/3"), None, None).unwrap(),
        StudyTask::Run {
            stem: "llcem-eu-svh".into(),
            shard: Some(Shard { index: 1, count: 3 })
        }
    );
    assert_eq!(
        parse_task("merge:hovering-ee-s", None, Some(4), None).unwrap(),
        StudyTask::Merge {
            stem: "hovering-ee-s".into(),
            shards: 4
        }
    );
    assert_eq!(
        parse_task("table:speed", None, None, None).unwrap(),
        StudyTask::Table("speed".into())
    );
    for (text, shard, expected) in [
        ("simulate:x", None, "expected table:PRESET"),
        ("table:", None, "the preset is missing"),
        ("set:llcem", Some("0/2"), "--shard goes with --task run:RUN"),
        ("run:llcem-eu-s", Some("2/2"), "--shard"),
    ] {
        let err = format!("{:#}", parse_task(text, shard, None, None).unwrap_err());
        assert!(err.contains(expected), "{text}: {err}");
    }
    assert!(
        parse_task("merge:llcem-eu-s", None, None, None)
            .unwrap_err()
            .to_string()
            .contains("needs --shards N")
    );
}

#[derive(Parser)]
struct Command {
    #[command(flatten)]
    study: StudyArgs,
}

/// The options a Slurm job's command line gives.
fn reparsed(options: &StudyOptions) -> StudyOptions {
    let mut args = casx_cli::worker::study_arguments(options).unwrap();
    // `study` is the subcommand's name; the wrapper parses the arguments after it.
    args[0] = "casx".into();
    Command::try_parse_from(args)
        .unwrap()
        .study
        .options()
        .unwrap()
}

#[test]
fn a_jobs_arguments_give_the_submitters_plan() {
    let dir = tempfile::tempdir().unwrap();
    let base = StudyOptions {
        out: dir.path().join("study"),
        quick: false,
        tiny: true,
        n_llcem: Some(7),
        n_opsuit: None,
        n_hovering: Some(3),
        seed: Some(5),
        threads: None,
        model_dir: Some("models".into()),
        operating_point: casx_study::OperatingPointChoice::Paper,
        pilot_delay: casx_dynamics::DelayModel::CLASSIC,
        logics: casx_study::LogicFamily::Paper,
        spec: None,
    };
    for options in [
        base.clone(),
        StudyOptions {
            logics: casx_study::LogicFamily::Held,
            ..base.clone()
        },
        StudyOptions {
            quick: true,
            tiny: false,
            n_llcem: None,
            operating_point: casx_study::OperatingPointChoice::Default,
            ..base.clone()
        },
        StudyOptions {
            pilot_delay: casx_dynamics::DelayModel::Fixed {
                first_s: 0.0,
                subsequent_s: 1.5,
            },
            operating_point: casx_study::OperatingPointChoice::Default,
            ..base.clone()
        },
    ] {
        let again = reparsed(&options);
        assert_eq!(
            StudyPlan::new(&again).unwrap(),
            StudyPlan::new(&options).unwrap()
        );
        assert_eq!(again.out, options.out);
        // A relative model directory is made absolute: the jobs start elsewhere.
        let model_dir = again.model_dir.unwrap();
        assert!(model_dir.is_absolute() && model_dir.ends_with("models"));
    }
}

use casx_cli::cmd::sweep::command_line;
use casx_dynamics::DelayModel;
use casx_sweep::{EquipageChoice, Sample, SetSizes, SweepOptions, SweepPlan, Vary};

#[test]
fn the_command_line_names_the_varied_keys_and_a_pilot_other_than_the_classic() {
    let mut options = SweepOptions {
        logic_label: "horizontal-tiny".into(),
        base: casx_logics::presets::preset_config("horizontal-tiny").unwrap(),
        vary: vec![Vary::parse("reward.alert_cost=1e-4..1e-2:3:log").unwrap()],
        sample: Sample::Grid,
        sets: SetSizes::default(),
        equipage: EquipageChoice::Eu,
        seed: 1,
        out: "unused".into(),
        model_dir: None,
        bootstrap_resamples: 100,
        pilot_delay: DelayModel::CLASSIC,
        made_by: String::new(),
    };
    let (plan, _) = SweepPlan::new(&options).unwrap();
    let line = command_line(&plan);
    assert!(
        line.starts_with(
            "casx sweep --logic horizontal-tiny --vary reward.alert_cost=1e-4..1e-2:3:log "
        ),
        "{line}"
    );
    assert!(
        !line.contains("--pilot-delay"),
        "the classic pilot is the default"
    );
    options.pilot_delay = DelayModel::Fixed {
        first_s: 0.0,
        subsequent_s: 0.0,
    };
    let (plan, _) = SweepPlan::new(&options).unwrap();
    assert!(command_line(&plan).contains("--pilot-delay 0,0 "));
}
