//! Joining the simulation CSV files of a run flown in shards (Slurm array tasks) into the bytes
//! of the run flown whole: `casx merge` and the study's merge step share it.

use std::path::PathBuf;

use casx_sim::CSV_HEADER;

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
