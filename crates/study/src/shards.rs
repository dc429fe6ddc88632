//! Joining the simulation CSV files of a run flown in shards (Slurm array tasks) into the bytes
//! of the run flown whole: `casx merge` and the study's merge step share it; and the merged
//! run's summary from the shards' summaries (`casx merge`).

use std::path::PathBuf;

use casx_sim::{CSV_HEADER, Dimension, EncounterRecord, LogicSelection, Summary};
use casx_sweep::simulation::{BehaviourCollector, RunInfo, SummaryFile, summary_path};

use crate::error::{Context, Result, bail};

/// One shard's simulation CSV, read and checked.
pub struct ShardFile {
    /// The file.
    pub path: PathBuf,
    /// Its first row's encounter index (`None`: no rows).
    pub first_index: Option<u64>,
    /// Its number of rows.
    pub rows: u64,
    body: String,
}

/// Joins simulation CSV files of consecutive index ranges (in any order) into the text of the
/// one file an unsharded run writes; returns it and its number of rows. Refuses a file that is
/// not a simulation CSV, rows out of order, and shards that leave a gap or overlap.
pub fn join_shard_files(paths: &[PathBuf]) -> Result<(String, u64)> {
    join(&read_shards(paths)?)
}

/// Reads and checks shard files: each a simulation CSV with consecutive row indices.
pub fn read_shards(paths: &[PathBuf]) -> Result<Vec<ShardFile>> {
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
            let index: u64 = field.parse().ok().with_context(|| {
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

/// Joins shard files into the text of the unsharded run; returns it and its number of rows.
pub fn join(files: &[ShardFile]) -> Result<(String, u64)> {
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

/// What the run joined from `files` (`rows` encounters) was. The shards' summaries beside
/// their CSVs, when present, say how large the set is and how it was flown: they must describe
/// one run (all but the shard) and their set must have `rows` encounters. Without them the run
/// is only its size.
///
/// # Errors
/// An unreadable summary, summaries of different runs, or a shard missing.
pub fn shards_run(files: &[ShardFile], rows: u64) -> Result<RunInfo> {
    let mut run: Option<RunInfo> = None;
    for f in files {
        let path = summary_path(&f.path);
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let file: SummaryFile =
            serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?;
        let info = RunInfo {
            shard: None,
            ..file.run
        };
        match &run {
            None => run = Some(info),
            Some(r) if *r != info => bail!(
                "{} describes a different run than the other shards",
                path.display()
            ),
            Some(_) => {}
        }
    }
    if let Some(r) = &run
        && r.set_encounters != rows
    {
        bail!(
            "the shards hold {rows} encounters but the set has {}: a shard is missing",
            r.set_encounters
        );
    }
    Ok(run.unwrap_or_else(|| RunInfo {
        encounters_file: String::new(),
        set_encounters: rows,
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
    }))
}

/// The summary of the joined run `run` ([`shards_run`]) over its records: the dimensions
/// flown are the run's, or (without the shards' summaries) those that alerted.
///
/// # Errors
/// Records the metrics refuse.
pub fn merged_summary(run: RunInfo, records: &[EncounterRecord]) -> Result<SummaryFile> {
    // The dimensions flown, from the shards' summaries, else those that alerted.
    let flown = run.own.parse::<LogicSelection>().unwrap_or_else(|_| {
        let alerted: Vec<String> = Dimension::ALL
            .into_iter()
            .filter(|&d| records.iter().any(|r| r.behaviour(d).alerted()))
            .map(|d| d.letter().to_string())
            .collect();
        alerted.join("+").parse().unwrap_or(LogicSelection::NONE)
    });
    let mut at_start = casx_metrics::AlertsAtStartCounter::default();
    let mut behaviour = BehaviourCollector::new(flown);
    for r in records {
        at_start.add(r.first_alert_s, r.weight);
        behaviour.add(r);
    }
    Ok(SummaryFile {
        summary: Summary::of(records),
        alerts_at_start: at_start.finish(),
        advisory_behaviour: behaviour.finish()?,
        run,
    })
}
