//! `casx merge`: join the per-encounter CSV files of a sharded simulation into exactly the file
//! an unsharded run writes (rows in index order), with its summary.

use crate::cmd::simulate::{
    BehaviourCollector, RunInfo, SummaryFile, report_summary, summary_path, write_atomically,
};
use anyhow::{Context, bail};
use casx_sim::Summary;
use casx_study::shards::{join, read_shards};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `casx merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The merged CSV to write (its summary goes to `<stem>.summary.json` beside it).
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
    /// The shards' CSV files, in any order.
    #[arg(value_name = "SHARD.csv", required = true)]
    pub shards: Vec<PathBuf>,
}

/// Run `casx merge`.
pub fn run(args: MergeArgs) -> anyhow::Result<()> {
    crate::cmd::encounters::check_output_path(&args.out, "--out")?;
    let files = read_shards(&args.shards)?;
    let (merged, next) = join(&files)?;
    // The shards' summaries (when present) say how large the set is and how it was flown.
    let mut run: Option<RunInfo> = None;
    for f in &files {
        let sp = summary_path(&f.path);
        let Ok(text) = std::fs::read_to_string(&sp) else {
            continue;
        };
        let file: SummaryFile =
            serde_json::from_str(&text).with_context(|| format!("reading {}", sp.display()))?;
        let info = RunInfo {
            shard: None,
            ..file.run
        };
        match &run {
            None => run = Some(info),
            Some(r) if *r != info => bail!(
                "{} describes a different run than the other shards",
                sp.display()
            ),
            Some(_) => {}
        }
    }
    if let Some(r) = &run
        && r.set_encounters != next
    {
        bail!(
            "the shards hold {next} encounters but the set has {}: a shard is missing",
            r.set_encounters
        );
    }
    write_atomically(&args.out, merged.as_bytes())?;
    let records = casx_sim::read_records(&args.out)?;
    let run = run.unwrap_or_else(|| RunInfo {
        encounters_file: String::new(),
        set_encounters: next,
        shard: None,
        own: String::new(),
        intruder: String::new(),
        seed: 0,
        belief_samples: 0,
        altimetry: String::new(),
        coordination: false,
        track_initiation_reports: 0,
        pilot_delay: String::new(),
        online_overrides: vec![],
        tables: vec![],
    });
    let mut at_start = casx_metrics::AlertsAtStartCounter::default();
    // The dimensions flown, from the shards' summaries, else those that alerted.
    let flown = run
        .own
        .parse::<casx_sim::LogicSelection>()
        .unwrap_or_else(|_| {
            let alerted: Vec<String> = casx_sim::Dimension::ALL
                .into_iter()
                .filter(|&d| records.iter().any(|r| r.behaviour(d).alerted()))
                .map(|d| d.letter().to_string())
                .collect();
            alerted
                .join("+")
                .parse()
                .unwrap_or(casx_sim::LogicSelection::NONE)
        });
    let mut behaviour = BehaviourCollector::new(flown);
    for r in &records {
        at_start.add(r.first_alert_s, r.weight);
        behaviour.add(r);
    }
    report_summary(
        &args.out,
        &SummaryFile {
            summary: Summary::of(&records),
            alerts_at_start: at_start.finish(),
            advisory_behaviour: behaviour.finish()?,
            run,
        },
    )
}
