//! `casx merge`: join the per-encounter CSV files of a sharded simulation into exactly the file
//! an unsharded run writes (rows in index order), with its summary.

use crate::cmd::simulate::{
    BehaviourCollector, RunInfo, SummaryFile, report_summary, summary_path, write_atomically,
};
use anyhow::{Context, bail};
use casx_sim::{CSV_HEADER, Summary};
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

struct ShardFile {
    path: PathBuf,
    first_index: Option<u64>,
    rows: u64,
    body: String,
}

/// Joins simulation CSV files of consecutive index ranges (in any order) into the text of the
/// one file an unsharded run writes; returns it and its number of rows. Refuses a file that is
/// not a simulation CSV, rows out of order, and shards that leave a gap or overlap.
pub fn join_shard_files(paths: &[PathBuf]) -> anyhow::Result<(String, u64)> {
    join(&read_shards(paths)?)
}

fn read_shards(paths: &[PathBuf]) -> anyhow::Result<Vec<ShardFile>> {
    let mut files = Vec::new();
    for path in paths {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let (header, body) = text.split_once('\n').unwrap_or((text.as_str(), ""));
        if header.trim_end_matches('\r') != CSV_HEADER {
            bail!(
                "{}: line 1: not a casx simulation CSV (expected the header `{CSV_HEADER}`)",
                path.display()
            );
        }
        // Check the rows' indices are consecutive within the file.
        let mut first_index = None;
        let mut expected = None;
        let mut rows = 0u64;
        for (i, line) in body.lines().enumerate() {
            let field = line.split(',').next().unwrap_or("");
            let index: u64 = field.parse().with_context(|| {
                format!(
                    "{}: line {}: index `{field}` is not an integer",
                    path.display(),
                    i + 2
                )
            })?;
            if let Some(e) = expected
                && index != e
            {
                bail!(
                    "{}: line {}: index {index} follows {}: rows are not consecutive",
                    path.display(),
                    i + 2,
                    e - 1
                );
            }
            first_index.get_or_insert(index);
            expected = Some(index + 1);
            rows += 1;
        }
        files.push(ShardFile {
            path: path.clone(),
            first_index,
            rows,
            body: body.to_string(),
        });
    }
    Ok(files)
}

fn join(files: &[ShardFile]) -> anyhow::Result<(String, u64)> {
    let mut sorted: Vec<&ShardFile> = files.iter().collect();
    // Order by first index (empty shards anywhere); check the shards tile 0..n with no gap.
    sorted.sort_by_key(|f| f.first_index.unwrap_or(0));
    let mut next = 0u64;
    let mut merged = String::with_capacity(
        sorted.iter().map(|f| f.body.len()).sum::<usize>() + CSV_HEADER.len() + 1,
    );
    merged.push_str(CSV_HEADER);
    merged.push('\n');
    for f in &sorted {
        if let Some(first) = f.first_index {
            if first != next {
                bail!(
                    "{} starts at index {first} but the shards before it end at {next}: a shard is missing or given twice",
                    f.path.display()
                );
            }
            next = first + f.rows;
        }
        merged.push_str(&f.body);
    }
    Ok((merged, next))
}

/// Run `casx merge`.
pub fn run(args: MergeArgs) -> anyhow::Result<()> {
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
