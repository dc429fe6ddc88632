//! A sweep of one reward weight: the tiny horizontal logic's alert cost over three values, each
//! solved into its own table and flown on the same small LLCEM and OpSuit sets, then the
//! non-dominated points of risk ratio against alert rate.
//!
//! Run it with `cargo run --release --example sweep_reward_weight` (about half a minute on 2
//! cores). It needs the MIT LL encounter-model files (`../shared` or `--model-dir` of `casx`);
//! without them it prints why it skips. The outputs go to a temporary directory, or to the
//! directory given as the first argument.
#![forbid(unsafe_code)]

use casx::sweep::{
    EquipageChoice, Quiet, Sample, SetSizes, SweepOptions, Vary, run_sweep, settings::describe,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model_dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/encounter-models/mitll-em-model-manned-bayes");
    if !model_dir.is_dir() {
        println!(
            "skipping: the MIT LL encounter models are not at {} (this example flies LLCEM and OpSuit encounters)",
            model_dir.display()
        );
        return Ok(());
    }
    let temp = tempfile::tempdir()?;
    let out = std::env::args_os()
        .nth(1)
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| temp.path().to_path_buf());
    let options = SweepOptions {
        logic_label: "horizontal-tiny".into(),
        base: casx::logics::presets::preset_config("horizontal-tiny")?,
        // The cost of any advisory but COC, from a tenth of the HorizontalCAS value to ten times it.
        vary: vec![Vary::parse("reward.alert_cost=5e-5..5e-3:3:log")?],
        sample: Sample::Grid,
        sets: SetSizes {
            llcem: 300,
            opsuit: 300,
        },
        equipage: EquipageChoice::Eu,
        seed: 1,
        out: out.clone(),
        model_dir: Some(model_dir),
        bootstrap_resamples: 200,
        pilot_delay: casx::dynamics::DelayModel::CLASSIC,
        made_by: "examples/sweep_reward_weight.rs".into(),
    };
    let outcome = run_sweep(&options, &Quiet)?;
    println!(
        "{} points, {} tables solved; {}",
        outcome.results.len(),
        outcome.tables_solved,
        outcome.files.html.display()
    );
    for r in &outcome.results {
        println!(
            "{} {:<28} risk ratio {}  alert rate {:.3}{}",
            r.point.id,
            describe(&r.point.settings),
            r.llcem
                .risk_ratio
                .map_or("-".to_string(), |v| format!("{v:.3}")),
            r.opsuit.alert_rate,
            if r.non_dominated {
                "  (non-dominated)"
            } else {
                ""
            }
        );
    }
    Ok(())
}
