//! The sharded, memory-bounded solve: the same backward induction as [`crate::solver`], one
//! backup *step* at a time, split over workers that may run in different processes or on
//! different machines and share only a work directory.
//!
//! # Steps
//! Step `k` of `W + T` steps (`W` = [`SolveOptions::warm_start_iterations`], `T` tau layers) is
//! warm-up iteration `k` for `k < W` and tau layer `k - W` otherwise. Step `k` reads the values
//! `U` of step `k - 1` (zeros for step 0) and writes its own `U`, plus the Q rows when it is a
//! tau layer.
//!
//! # Memory
//! A worker computes the successors of its states chunk by chunk, as each chunk is backed up
//! (no successor structure is kept), and reads the previous step's values through a read-only
//! memory map, so its memory is one layer of f64 values (shared page cache, 8 bytes a state)
//! plus a batch of output and one chunk's rows per thread.
//!
//! # Work directory
//! ```text
//! DIR/manifest.txt                       what the directory solves (grid, actions, tau, options,
//!                                        logic hash): every worker and the assembly check it
//! DIR/step-KKKK/values.f64               U of step K, n_states little-endian f64
//! DIR/step-KKKK/q.f32                    Q of a tau layer, n_states x n_actions little-endian f32
//! DIR/step-KKKK/shard-IIII-of-NNNN.done  marker: shard I's state range and the CRC-32 of its bytes
//! ```
//! A worker writes its range of the step's files in place (each shard's range is a disjoint,
//! chunk-aligned byte range), syncs them, and then writes its marker to a temporary name and
//! renames it. A step is complete when the markers of one shard count cover every state; it is
//! read only then, after checking every marker's CRC. A killed worker leaves no marker, and its
//! shard is simply run again. A worker whose marker exists recomputes its shard and compares the
//! CRCs instead of writing (a step solved twice with different bytes is an error naming the
//! marker), then checks its range of the step's files against them (a corrupted file is an
//! error naming it).
//!
//! # Rows cache
//! With [`solve_shard_cached`] and a cache directory (`casx solve --rows-cache DIR`, meant for
//! node-local scratch disk), the first step a worker runs for its shard also writes the shard's
//! rows and the rewards the in-memory solver caches (layer 0, steady) to
//! `DIR/shard-IIII-of-NNNN-HHHHHHHHHHHHHHHH.rows` (`H` a hash of the whole key: solve, shard,
//! chunk size, casx-mdp and format versions); its later steps read them chunk by chunk (one
//! reusable chunk per thread, nothing held beyond it) instead of building them, and compute
//! only the rewards that vary by layer. A missing file is built (and the temporaries of killed
//! writers of that file are removed first); the files of other solves, shard counts or
//! versions have other names and are left alone. A file at the keyed name that records another
//! key, or that fails its length or a CRC-32, is an error naming it (see `crate::rows_cache`).
//!
//! # Determinism
//! Shards are unions of the solver's chunks, the rows of a chunk are built by the same code
//! (or read back byte for byte from a rows cache), and every state is backed up by the same
//! function, from the same previous values, as in the in-memory solve. Without a rows cache,
//! rewards are computed, never cached (the cache of the in-memory solve returns the same numbers
//! by the [`Reward`](crate::model::Reward) contract); with one, the cached rewards are the
//! in-memory solver's. So the assembled table is bitwise the in-memory solve's, for any number
//! of shards.

use std::fs::{File, OpenOptions};
use std::ops::Range;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::bench::Stopwatch;
use crate::error::MdpError;
use crate::model::LayeredMdp;
use crate::rows_cache::{self, RowsCacheKey, RowsCacheReader, RowsCacheWriter};
use crate::solver::{
    Chunk, RewardCache, RewardSource, SolveOptions, backup_chunk, build_chunk, check_mdp,
    estimate_memory,
};
use crate::table::mapped::MappedValues;
use crate::table::{TableHeader, encode_body, fnv1a64, write_parts};

/// This host's name as the rows cache's temporary file names carry it
/// (`.NAME.tmp.PID.HOST.XXXXXX`; see `--rows-cache`), or `None` when it cannot be read. For tools
/// and tests that need to recognise a writer's temporary.
pub fn rows_cache_host_tag() -> Option<String> {
    crate::rows_cache::host_tag()
}

/// The manifest's file name in a work directory.
pub const MANIFEST: &str = "manifest.txt";
/// Left in a step directory by [`clean`] in place of the values it removed.
const VALUES_REMOVED: &str = "values.removed";
const MARKER_MAGIC: &str = "casx shard marker v1";

/// One worker's share of a step: shard `index` of `count` (`I/N` on the command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// 0-based shard index, less than `count`.
    pub index: usize,
    /// Number of shards the step is split into (at least 1).
    pub count: usize,
}

impl Shard {
    /// The states of this shard: whole chunks of `chunk_states`, the chunks split evenly.
    pub fn states(self, n_states: usize, chunk_states: usize) -> Range<usize> {
        let n_chunks = n_states.div_ceil(chunk_states);
        let first = self.index * n_chunks / self.count;
        let end = (self.index + 1) * n_chunks / self.count;
        (first * chunk_states).min(n_states)..(end * chunk_states).min(n_states)
    }

    fn check(self) -> Result<(), MdpError> {
        if self.count == 0 || self.index >= self.count {
            return Err(MdpError::InvalidOption {
                option: "shard",
                reason: format!(
                    "{}/{} (expected I/N with 0 <= I < N)",
                    self.index, self.count
                ),
            });
        }
        Ok(())
    }
}

/// Number of backup steps of a solve: warm-up iterations, then tau layers.
pub fn step_count(options: &SolveOptions) -> usize {
    options.warm_start_iterations + options.tau_values.len()
}

/// The tau-layer index of step `step`, or `None` for a warm-up iteration.
pub fn step_layer(options: &SolveOptions, step: usize) -> Option<usize> {
    step.checked_sub(options.warm_start_iterations)
}

/// The header the assembled table will have, from which the manifest is derived: the state
/// grid, the actions and the tau values of `mdp` and `options`, with the caller's logic hash
/// and metadata.
pub fn table_header<M: LayeredMdp>(
    mdp: &M,
    options: &SolveOptions,
    logic_hash: u64,
    metadata: &str,
) -> TableHeader {
    TableHeader {
        state_grid: mdp.state_grid().clone(),
        action_names: mdp.action_names().to_vec(),
        tau_values: options.tau_values.clone(),
        logic_hash,
        metadata: metadata.to_string(),
    }
}

/// The manifest text of a solve (one `key = value` per line).
fn manifest_text(header: &TableHeader, options: &SolveOptions) -> String {
    let dims: Vec<String> = header
        .state_grid
        .axes()
        .iter()
        .map(|a| format!("{}:{}", a.name(), a.len()))
        .collect();
    format!(
        "casx sharded solve v1\nlogic_hash = {:#018x}\nheader_fnv1a64 = {:#018x}\nstate_axes = {}\nn_states = {}\nn_actions = {}\nn_tau = {}\nwarm_start_iterations = {}\ndiscount_bits = {:#018x}\nchunk_states = {}\n",
        header.logic_hash,
        fnv1a64(&encode_body(header)),
        dims.join(" "),
        header.n_states(),
        header.n_actions(),
        header.n_tau(),
        options.warm_start_iterations,
        options.discount.to_bits(),
        options.chunk_states,
    )
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> MdpError + '_ {
    move |error| MdpError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn work_err(path: &Path, reason: impl Into<String>) -> MdpError {
    MdpError::WorkFile {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// Write `text` to `path` atomically ([`crate::atomic`]); with `no_clobber`, an existing file is
/// kept and `false` returned.
fn write_atomic(path: &Path, text: &str, no_clobber: bool) -> Result<bool, MdpError> {
    let io = io_err(path);
    if no_clobber {
        crate::atomic::write_new(path, text.as_bytes()).map_err(io)
    } else {
        crate::atomic::write(path, text.as_bytes()).map_err(io)?;
        Ok(true)
    }
}

/// Create the work directory `work` and its manifest, or check that an existing manifest
/// describes this solve (an error names the manifest and the first line that differs). Every
/// worker does this; a submitter calls it first so that a wrong directory fails before any job.
pub fn prepare_work_dir(
    header: &TableHeader,
    options: &SolveOptions,
    work: &Path,
) -> Result<(), MdpError> {
    options.validate()?;
    ensure_manifest(work, header, options)
}

/// Create the work directory's manifest, or check that the existing one describes this solve.
fn ensure_manifest(
    work: &Path,
    header: &TableHeader,
    options: &SolveOptions,
) -> Result<(), MdpError> {
    std::fs::create_dir_all(work).map_err(io_err(work))?;
    let path = work.join(MANIFEST);
    let text = manifest_text(header, options);
    if !path.exists() && write_atomic(&path, &text, true)? {
        return Ok(());
    }
    check_manifest(&path, &text)
}

fn check_manifest(path: &Path, expected: &str) -> Result<(), MdpError> {
    let found = std::fs::read_to_string(path).map_err(io_err(path))?;
    if found == expected {
        return Ok(());
    }
    let mut found_lines = found.lines();
    for want in expected.lines() {
        let got = found_lines.next().unwrap_or("(missing)");
        if got != want {
            return Err(work_err(
                path,
                format!(
                    "the work directory belongs to another solve: it has `{got}`, this solve has `{want}` (use a fresh work directory for another logic, configuration or chunk size)"
                ),
            ));
        }
    }
    Err(work_err(
        path,
        "unexpected extra lines: not this solve's manifest",
    ))
}

fn step_dir(work: &Path, step: usize) -> PathBuf {
    work.join(format!("step-{step:04}"))
}

fn marker_name(shard: Shard) -> String {
    format!("shard-{:04}-of-{:04}.done", shard.index, shard.count)
}

/// What a shard marker records.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Marker {
    step: usize,
    shard: Shard,
    first_state: usize,
    states: usize,
    values_crc: u32,
    q_crc: Option<u32>,
}

impl Marker {
    fn text(&self) -> String {
        format!(
            "{MARKER_MAGIC}\nstep = {}\nshard = {}\nshards = {}\nfirst_state = {}\nstates = {}\nvalues_crc32 = {:#010x}\nq_crc32 = {}\n",
            self.step,
            self.shard.index,
            self.shard.count,
            self.first_state,
            self.states,
            self.values_crc,
            self.q_crc
                .map_or("none".to_string(), |c| format!("{c:#010x}")),
        )
    }

    fn parse(path: &Path) -> Result<Self, MdpError> {
        let text = std::fs::read_to_string(path).map_err(io_err(path))?;
        let mut lines = text.lines();
        if lines.next() != Some(MARKER_MAGIC) {
            return Err(work_err(
                path,
                format!("not a shard marker (expected a first line `{MARKER_MAGIC}`)"),
            ));
        }
        let mut field = |key: &str| -> Result<String, MdpError> {
            let line = lines
                .next()
                .ok_or_else(|| work_err(path, format!("truncated: field `{key}` missing")))?;
            line.strip_prefix(key)
                .and_then(|r| r.strip_prefix(" = "))
                .map(str::to_string)
                .ok_or_else(|| work_err(path, format!("line `{line}`: expected `{key} = ...`")))
        };
        let int = |key: &str, v: String| {
            v.parse::<usize>()
                .map_err(|e| work_err(path, format!("field `{key}` = `{v}`: {e}")))
        };
        let hex = |key: &str, v: &str| {
            u32::from_str_radix(v.trim_start_matches("0x"), 16)
                .map_err(|e| work_err(path, format!("field `{key}` = `{v}`: {e}")))
        };
        let step = int("step", field("step")?)?;
        let index = int("shard", field("shard")?)?;
        let count = int("shards", field("shards")?)?;
        let first_state = int("first_state", field("first_state")?)?;
        let states = int("states", field("states")?)?;
        let values_crc = hex("values_crc32", &field("values_crc32")?)?;
        let q = field("q_crc32")?;
        let q_crc = if q == "none" {
            None
        } else {
            Some(hex("q_crc32", &q)?)
        };
        Ok(Self {
            step,
            shard: Shard { index, count },
            first_state,
            states,
            values_crc,
            q_crc,
        })
    }
}

/// The markers found in a step directory, with their paths.
fn read_markers(dir: &Path) -> Result<Vec<(PathBuf, Marker)>, MdpError> {
    let mut out = Vec::new();
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(out),
        Err(e) => return Err(io_err(dir)(e)),
    };
    for entry in entries {
        let entry = entry.map_err(io_err(dir))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with("shard-") && name.ends_with(".done") {
            let path = entry.path();
            let marker = Marker::parse(&path)?;
            out.push((path, marker));
        }
    }
    out.sort_by_key(|(_, m)| m.shard.index);
    Ok(out)
}

/// The shard count already used in a step (from its markers), refusing a mix.
fn step_shard_count(markers: &[(PathBuf, Marker)]) -> Result<Option<usize>, MdpError> {
    let Some((first_path, first)) = markers.first() else {
        return Ok(None);
    };
    if let Some((path, m)) = markers
        .iter()
        .find(|(_, m)| m.shard.count != first.shard.count)
    {
        return Err(work_err(
            path,
            format!(
                "this step was split into {} shards here and into {} shards in {}; a step uses one shard count (remove the step directory to start it again)",
                m.shard.count,
                first.shard.count,
                first_path.display()
            ),
        ));
    }
    Ok(Some(first.shard.count))
}

/// Map a step file read-only, checking that it has exactly `len` bytes.
fn map_exact(path: &Path, len: u64) -> Result<memmap2::Mmap, MdpError> {
    let file = File::open(path).map_err(io_err(path))?;
    let actual = file.metadata().map_err(io_err(path))?.len();
    if actual != len {
        return Err(work_err(
            path,
            format!("{actual} bytes, expected {len} (a truncated or foreign file)"),
        ));
    }
    if len == 0 {
        return Err(work_err(path, "empty file"));
    }
    MappedValues::map_file(&file).map_err(io_err(path))
}

fn crc(bytes: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(bytes);
    h.finalize()
}

/// A complete step's files, mapped and checked.
struct CompleteStep {
    /// `None` only for a tau layer opened for the assembly after [`clean`] removed its values.
    values: Option<memmap2::Mmap>,
    q: Option<memmap2::Mmap>,
}

/// Check that step `step` is complete (markers of one shard count covering every state, every
/// CRC right) and map its files. `want_q`: also map and check the Q rows.
fn open_complete_step(
    work: &Path,
    step: usize,
    n_states: usize,
    n_actions: usize,
    chunk_states: usize,
    want_q: bool,
) -> Result<CompleteStep, MdpError> {
    let dir = step_dir(work, step);
    let markers = read_markers(&dir)?;
    let Some(count) = step_shard_count(&markers)? else {
        return Err(work_err(
            &dir,
            format!(
                "step {step} has no finished shard (no shard-*-of-*.done marker): run its workers first"
            ),
        ));
    };
    for index in 0..count {
        let shard = Shard { index, count };
        let path = dir.join(marker_name(shard));
        let Some((_, m)) = markers.iter().find(|(_, m)| m.shard == shard) else {
            return Err(work_err(
                &path,
                format!(
                    "missing: step {step} is not complete (shard {index}/{count} has not finished; run it again)"
                ),
            ));
        };
        let range = shard.states(n_states, chunk_states);
        if m.step != step || m.first_state != range.start || m.states != range.len() {
            return Err(work_err(
                &path,
                format!(
                    "records step {} states {}..{}, expected step {step} states {}..{}",
                    m.step,
                    m.first_state,
                    m.first_state + m.states,
                    range.start,
                    range.end
                ),
            ));
        }
        if want_q && m.q_crc.is_none() {
            return Err(work_err(
                &path,
                "records no Q rows, but this step is a tau layer",
            ));
        }
    }
    let values_path = dir.join("values.f64");
    // The assembly reads only Q rows: a layer whose values `clean` removed is still complete.
    let values_removed = dir.join(VALUES_REMOVED);
    let values = if want_q && !values_path.exists() && values_removed.exists() {
        None
    } else if !values_path.exists() && values_removed.exists() {
        return Err(work_err(
            &values_removed,
            format!(
                "the values of step {step} were removed by a clean-up ({}), but a worker of step {} needs them: run step {step} again (remove its directory first)",
                values_path.display(),
                step + 1
            ),
        ));
    } else {
        Some(map_exact(&values_path, 8 * n_states as u64)?)
    };
    let q_path = dir.join("q.f32");
    let q = if want_q {
        Some(map_exact(&q_path, 4 * (n_states * n_actions) as u64)?)
    } else {
        None
    };
    let checks: Vec<(&PathBuf, &Marker)> = markers.iter().map(|(p, m)| (p, m)).collect();
    checks.par_iter().try_for_each(|(marker_path, m)| {
        let r = m.first_state..m.first_state + m.states;
        let got = values.as_ref().map_or(m.values_crc, |v| crc(&v[8 * r.start..8 * r.end]));
        if got != m.values_crc {
            return Err(work_err(
                &values_path,
                format!(
                    "states {}..{}: CRC-32 {got:#010x}, the marker {} says {:#010x}: the file is corrupted (remove the step directory and run the step again)",
                    r.start,
                    r.end,
                    marker_path.display(),
                    m.values_crc
                ),
            ));
        }
        if let (Some(q), Some(want)) = (&q, m.q_crc) {
            let got = crc(&q[4 * n_actions * r.start..4 * n_actions * r.end]);
            if got != want {
                return Err(work_err(
                    &q_path,
                    format!(
                        "states {}..{}: CRC-32 {got:#010x}, the marker {} says {want:#010x}: the file is corrupted (remove the step directory and run the step again)",
                        r.start,
                        r.end,
                        marker_path.display()
                    ),
                ));
            }
        }
        Ok(())
    })?;
    Ok(CompleteStep { values, q })
}

/// Check that the step files of a finished shard still hold the bytes its marker records (the
/// values unless a clean-up removed them, and the Q rows of a tau layer).
fn verify_shard_on_disk(
    dir: &Path,
    marker_path: &Path,
    marker: &Marker,
    range: &Range<usize>,
    n_states: usize,
    n_actions: usize,
) -> Result<(), MdpError> {
    if marker.first_state != range.start || marker.states != range.len() {
        return Err(work_err(
            marker_path,
            format!(
                "records states {}..{}, expected {}..{}",
                marker.first_state,
                marker.first_state + marker.states,
                range.start,
                range.end
            ),
        ));
    }
    let corrupted = |path: &Path, got: u32, want: u32| {
        work_err(
            path,
            format!(
                "states {}..{}: CRC-32 {got:#010x}, the marker {} says {want:#010x}: the file is corrupted (remove the step directory and run the step again)",
                range.start,
                range.end,
                marker_path.display()
            ),
        )
    };
    let values_path = dir.join("values.f64");
    if values_path.exists() || !dir.join(VALUES_REMOVED).exists() {
        let values = map_exact(&values_path, 8 * n_states as u64)?;
        let got = crc(&values[8 * range.start..8 * range.end]);
        if got != marker.values_crc {
            return Err(corrupted(&values_path, got, marker.values_crc));
        }
    }
    if let Some(want) = marker.q_crc {
        let q_path = dir.join("q.f32");
        let q = map_exact(&q_path, 4 * (n_states * n_actions) as u64)?;
        let got = crc(&q[4 * n_actions * range.start..4 * n_actions * range.end]);
        if got != want {
            return Err(corrupted(&q_path, got, want));
        }
    }
    Ok(())
}

/// Open (creating if needed) a step output file of `len` bytes for in-place writing.
fn open_output(path: &Path, len: u64) -> Result<File, MdpError> {
    let file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .map_err(io_err(path))?;
    let actual = file.metadata().map_err(io_err(path))?.len();
    if actual > len {
        return Err(work_err(
            path,
            format!("{actual} bytes, more than the {len} of this step (a foreign file)"),
        ));
    }
    if actual < len {
        file.set_len(len).map_err(io_err(path))?;
    }
    Ok(file)
}

/// Observer of a shard worker (called on the calling thread).
pub trait ShardObserver {
    /// `done` of `total` states of the shard are backed up.
    fn shard_progress(&mut self, _done: usize, _total: usize) {}
}

impl ShardObserver for crate::solver::NoObserver {}

/// What a worker did.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardReport {
    /// The step's states this worker backed up.
    pub states: Range<usize>,
    /// `true` when the shard had been finished before and this run only checked that its files
    /// still hold the marker's bytes and that recomputing it gives them again.
    pub verified_existing: bool,
    /// Successor-corner multiply-adds.
    pub updates: u64,
    /// Wall time of the backups (excluding the check of the previous step).
    pub elapsed: Duration,
    /// Wall time spent checking and mapping the previous step.
    pub input_elapsed: Duration,
    /// What the worker did with its rows cache.
    pub rows_cache: RowsCacheUse,
}

/// What a worker did with its rows cache ([`solve_shard_cached`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RowsCacheUse {
    /// No rows cache: every chunk's rows were built.
    Off,
    /// No cache existed: the rows were built and written to `path` (a file of `bytes`), after
    /// removing the temporaries of killed writers of the same file.
    Written {
        /// The cache file (named by its key: `shard-IIII-of-NNNN-HHHHHHHHHHHHHHHH.rows`).
        path: PathBuf,
        /// Bytes of the cache file.
        bytes: u64,
        /// Temporaries of killed writers of this file removed before writing.
        stale_files_removed: usize,
        /// Their bytes.
        stale_bytes_removed: u64,
    },
    /// The rows were read from the cache `path` (a file of `bytes`).
    Read {
        /// The cache file.
        path: PathBuf,
        /// Bytes of the cache file.
        bytes: u64,
    },
}

/// The rows cache of a running worker.
enum RowsCache {
    Off,
    Read(RowsCacheReader, PathBuf),
    Write(RowsCacheWriter, PathBuf),
}

fn chunk_updates(chunk: &Chunk, shared: bool, n_actions: usize) -> u64 {
    let entries = chunk.corners.len() as u64;
    if shared {
        entries * n_actions as u64
    } else {
        entries
    }
}

/// Run one worker: back up `shard`'s states of step `step` from the previous step's values in
/// `work`, and write them (see the module docs). `header` is [`table_header`]'s. Builds every
/// chunk's rows; [`solve_shard_cached`] can read them from a rows cache instead.
pub fn solve_shard<M: LayeredMdp, O: ShardObserver>(
    mdp: &M,
    options: &SolveOptions,
    header: &TableHeader,
    work: &Path,
    step: usize,
    shard: Shard,
    observer: &mut O,
) -> Result<ShardReport, MdpError> {
    solve_shard_cached(mdp, options, header, work, step, shard, None, observer)
}

/// [`solve_shard`] with an on-disk rows cache in the directory `rows_cache` (when given): the
/// shard's rows and the rewards the in-memory solver caches are read from
/// `rows_cache/shard-IIII-of-NNNN-HHHHHHHHHHHHHHHH.rows` (named by a hash of the cache's key)
/// when it exists, and built and written there when it does not (see the module docs, "Rows
/// cache"). The values are bitwise the same either way. A file at that name that records
/// another key, or a corrupted one, is an error naming the file.
#[allow(clippy::too_many_arguments)]
pub fn solve_shard_cached<M: LayeredMdp, O: ShardObserver>(
    mdp: &M,
    options: &SolveOptions,
    header: &TableHeader,
    work: &Path,
    step: usize,
    shard: Shard,
    rows_cache: Option<&Path>,
    observer: &mut O,
) -> Result<ShardReport, MdpError> {
    options.validate()?;
    check_mdp(mdp)?;
    shard.check()?;
    let steps = step_count(options);
    if step >= steps {
        return Err(MdpError::InvalidOption {
            option: "layer",
            reason: format!(
                "step {step}, but this solve has {steps} steps (0..{} warm-up iterations, then {} tau layers)",
                options.warm_start_iterations,
                options.tau_values.len()
            ),
        });
    }
    ensure_manifest(work, header, options)?;
    let grid = mdp.state_grid();
    let n_states = grid.len();
    let n_actions = mdp.action_names().len();
    let shared = mdp.action_changes_only_discrete_axes();
    let chunk_states = options.chunk_states;
    let layer = step_layer(options, step);
    let tau_index = layer.unwrap_or(0);

    let started = Instant::now();
    let prev_map;
    let zeros;
    let u_prev: &[f64] = if step == 0 {
        // Lazily zeroed pages: only the pages a backup reads become resident.
        zeros = vec![0.0f64; n_states];
        &zeros
    } else {
        prev_map = open_complete_step(work, step - 1, n_states, n_actions, chunk_states, false)?;
        let values = prev_map.values.as_ref().expect("opened for its values");
        bytemuck::try_cast_slice(&values[..]).map_err(|e| {
            work_err(
                &step_dir(work, step - 1).join("values.f64"),
                format!("cannot view as f64: {e}"),
            )
        })?
    };
    let input_elapsed = started.elapsed();

    let dir = step_dir(work, step);
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let markers = read_markers(&dir)?;
    if let Some(count) = step_shard_count(&markers)?
        && count != shard.count
    {
        return Err(work_err(
            &markers[0].0,
            format!(
                "step {step} is being solved in {count} shards; this worker is shard {}/{} (use the same shard count, or remove {} to start the step again)",
                shard.index,
                shard.count,
                dir.display()
            ),
        ));
    }
    let marker_path = dir.join(marker_name(shard));
    let existing = markers
        .iter()
        .find(|(_, m)| m.shard == shard)
        .map(|(_, m)| m.clone());

    let range = shard.states(n_states, chunk_states);
    let values_path = dir.join("values.f64");
    let q_path = dir.join("q.f32");
    let (values_file, q_file) = if existing.is_some() {
        (None, None)
    } else {
        let v = open_output(&values_path, 8 * n_states as u64)?;
        let q = match layer {
            Some(_) => Some(open_output(&q_path, 4 * (n_states * n_actions) as u64)?),
            None => None,
        };
        (Some(v), q)
    };

    let first_chunk = range.start / chunk_states;
    let end_chunk = range.end.div_ceil(chunk_states);
    // Without a rows cache every reward is computed (nothing outlives the step); with one, the
    // rewards the in-memory solver caches are built once, stored beside the rows and read back.
    let cache = RewardCache::plan(
        mdp,
        &SolveOptions {
            cache_rewards: options.cache_rewards && rows_cache.is_some(),
            ..options.clone()
        },
    );
    let reward_source = cache.source(tau_index);
    let mut rows = match rows_cache {
        None => RowsCache::Off,
        Some(dir) => {
            let key = RowsCacheKey {
                crate_version: rows_cache::CRATE_VERSION,
                solve_hash: fnv1a64(manifest_text(header, options).as_bytes()),
                logic_hash: header.logic_hash,
                shard_index: shard.index as u64,
                shard_count: shard.count as u64,
                chunk_states: chunk_states as u64,
                n_states: n_states as u64,
                n_actions: n_actions as u64,
                first_chunk: first_chunk as u64,
                n_chunks: (end_chunk - first_chunk) as u64,
                shared,
                layer0: cache.layer0,
                steady_from: cache.steady_from,
            };
            let path = rows_cache::cache_path(dir, &key);
            if path.exists() {
                RowsCache::Read(RowsCacheReader::open(&path, &key)?, path)
            } else {
                RowsCache::Write(RowsCacheWriter::create(&path, key)?, path)
            }
        }
    };
    let batch_chunks = (4 * rayon::current_num_threads()).max(8);
    // A rows-cache reader's chunk buffers, one per thread, kept for the whole shard (fresh
    // buffers per chunk would cost an allocation and its page faults, a good part of a read).
    let read_buffers: Vec<std::sync::Mutex<Chunk>> = match rows {
        RowsCache::Read(..) => (0..rayon::current_num_threads())
            .map(|_| std::sync::Mutex::new(Chunk::empty()))
            .collect(),
        _ => Vec::new(),
    };
    let mut values_crc = crc32fast::Hasher::new();
    let mut q_crc = crc32fast::Hasher::new();
    let mut updates = 0u64;
    let backups_started = Instant::now();
    let mut u_buf = Vec::new();
    let mut q_buf = Vec::new();
    for batch_start in (first_chunk..end_chunk).step_by(batch_chunks) {
        let batch_end = (batch_start + batch_chunks).min(end_chunk);
        let batch_first = batch_start * chunk_states;
        let batch_states = (batch_end * chunk_states).min(n_states) - batch_first;
        u_buf.clear();
        u_buf.resize(batch_states, 0.0f64);
        q_buf.clear();
        q_buf.resize(
            if layer.is_some() {
                batch_states * n_actions
            } else {
                0
            },
            0.0f32,
        );
        let q_chunks: Vec<Option<&mut [f32]>> = if layer.is_some() {
            q_buf
                .chunks_mut(chunk_states * n_actions)
                .map(Some)
                .collect()
        } else {
            (batch_start..batch_end).map(|_| None).collect()
        };
        let chunks = (batch_start..batch_end)
            .into_par_iter()
            .zip(u_buf.par_chunks_mut(chunk_states))
            .zip(q_chunks);
        let backup = |chunk: &Chunk, u_out: &mut [f64], q_out: Option<&mut [f32]>| {
            backup_chunk(
                mdp,
                reward_source,
                chunk,
                n_actions,
                tau_index,
                options.discount,
                u_prev,
                u_out,
                q_out,
            );
            chunk_updates(chunk, shared, n_actions)
        };
        let batch_updates: u64 = match &mut rows {
            RowsCache::Read(reader, _) => {
                let reader = &*reader;
                chunks
                    .map(|((c, u_out), q_out)| -> Result<u64, MdpError> {
                        let first = c * chunk_states;
                        let states = chunk_states.min(n_states - first);
                        // Each thread locks only its own slot: no contention.
                        let slot = rayon::current_thread_index().unwrap_or(0) % read_buffers.len();
                        let mut chunk =
                            read_buffers[slot].lock().unwrap_or_else(|e| e.into_inner());
                        reader.read_chunk(
                            c - first_chunk,
                            first,
                            states,
                            reward_source,
                            &mut chunk,
                        )?;
                        Ok(backup(&chunk, u_out, q_out))
                    })
                    .try_reduce(|| 0, |a, b| Ok(a + b))?
            }
            RowsCache::Off => chunks
                .map(|((c, u_out), q_out)| -> Result<u64, MdpError> {
                    let first = c * chunk_states;
                    let states = chunk_states.min(n_states - first);
                    let chunk = build_chunk(mdp, first, states, shared, n_actions, cache)?;
                    Ok(backup(&chunk, u_out, q_out))
                })
                .try_reduce(|| 0, |a, b| Ok(a + b))?,
            RowsCache::Write(writer, _) => {
                // The batch's chunks are kept until they are written in order (4 per thread).
                let built: Vec<(u64, Chunk)> = chunks
                    .map(|((c, u_out), q_out)| -> Result<(u64, Chunk), MdpError> {
                        let first = c * chunk_states;
                        let states = chunk_states.min(n_states - first);
                        let chunk = build_chunk(mdp, first, states, shared, n_actions, cache)?;
                        Ok((backup(&chunk, u_out, q_out), chunk))
                    })
                    .collect::<Result<_, _>>()?;
                let mut sum = 0;
                for (u, chunk) in &built {
                    writer.append(chunk)?;
                    sum += u;
                }
                sum
            }
        };
        updates += batch_updates;
        let u_bytes: &[u8] = bytemuck::cast_slice(&u_buf);
        let q_bytes: &[u8] = bytemuck::cast_slice(&q_buf);
        values_crc.update(u_bytes);
        q_crc.update(q_bytes);
        if let Some(f) = &values_file {
            f.write_all_at(u_bytes, 8 * batch_first as u64)
                .map_err(io_err(&values_path))?;
        }
        if let Some(f) = &q_file {
            f.write_all_at(q_bytes, 4 * (batch_first * n_actions) as u64)
                .map_err(io_err(&q_path))?;
        }
        observer.shard_progress(batch_first + batch_states - range.start, range.len());
    }
    let rows_cache = match rows {
        RowsCache::Off => RowsCacheUse::Off,
        RowsCache::Read(reader, path) => RowsCacheUse::Read {
            bytes: reader.file_bytes(),
            path,
        },
        RowsCache::Write(writer, path) => {
            let stale = writer.stale_removed();
            RowsCacheUse::Written {
                bytes: writer.finish()?,
                path,
                stale_files_removed: stale.files,
                stale_bytes_removed: stale.bytes,
            }
        }
    };
    let marker = Marker {
        step,
        shard,
        first_state: range.start,
        states: range.len(),
        values_crc: values_crc.finalize(),
        q_crc: layer.map(|_| q_crc.finalize()),
    };
    let verified_existing = existing.is_some();
    match existing {
        Some(found) if found != marker => {
            return Err(work_err(
                &marker_path,
                format!(
                    "shard {}/{} of step {step} was solved before with different bytes (marker: values CRC-32 {:#010x}, Q {}; this run: {:#010x}, Q {}); a different build or configuration wrote this directory: remove it and solve again",
                    shard.index,
                    shard.count,
                    found.values_crc,
                    found.q_crc.map_or("none".into(), |c| format!("{c:#010x}")),
                    marker.values_crc,
                    marker.q_crc.map_or("none".into(), |c| format!("{c:#010x}")),
                ),
            ));
        }
        // Recomputing a finished shard only proves that this build gives the marker's bytes,
        // not that the files still hold them: they are checked too.
        Some(found) => {
            verify_shard_on_disk(&dir, &marker_path, &found, &range, n_states, n_actions)?;
        }
        None => {
            if let Some(f) = &values_file {
                f.sync_all().map_err(io_err(&values_path))?;
            }
            if let Some(f) = &q_file {
                f.sync_all().map_err(io_err(&q_path))?;
            }
            write_atomic(&marker_path, &marker.text(), false)?;
        }
    }
    Ok(ShardReport {
        states: range,
        verified_existing,
        updates,
        elapsed: backups_started.elapsed(),
        input_elapsed,
        rows_cache,
    })
}

/// Which steps of a work directory are complete (markers covering every state), by step index.
pub fn completed_steps(work: &Path, options: &SolveOptions) -> Result<Vec<bool>, MdpError> {
    (0..step_count(options))
        .map(|step| {
            let markers = read_markers(&step_dir(work, step))?;
            let Some(count) = step_shard_count(&markers)? else {
                return Ok(false);
            };
            Ok((0..count).all(|index| {
                markers
                    .iter()
                    .any(|(_, m)| m.shard == Shard { index, count })
            }))
        })
        .collect()
}

/// Join the Q rows of every tau layer in `work` into the table file `out` (written to a
/// temporary name and renamed). Every layer is checked complete and uncorrupted before a byte of
/// `out` is written; nothing partial is assembled.
pub fn assemble(
    header: &TableHeader,
    options: &SolveOptions,
    work: &Path,
    out: &Path,
) -> Result<(), MdpError> {
    options.validate()?;
    if header.tau_values != options.tau_values {
        return Err(MdpError::InvalidOption {
            option: "tau_values",
            reason: "the header's tau values differ from the options'".into(),
        });
    }
    let manifest = work.join(MANIFEST);
    if !manifest.exists() {
        return Err(work_err(
            &manifest,
            "missing: not a sharded-solve work directory (no worker has run here)",
        ));
    }
    check_manifest(&manifest, &manifest_text(header, options))?;
    let n_states = header.n_states();
    let n_actions = header.n_actions();
    let steps: Vec<CompleteStep> = (0..options.tau_values.len())
        .map(|layer| {
            open_complete_step(
                work,
                options.warm_start_iterations + layer,
                n_states,
                n_actions,
                options.chunk_states,
                true,
            )
        })
        .collect::<Result<_, _>>()?;
    let parts: Vec<&[f32]> = steps
        .iter()
        .map(|s| bytemuck::cast_slice::<u8, f32>(&s.q.as_ref().expect("want_q")[..]))
        .collect();
    write_parts(out, header, &parts)
}

/// What [`clean`] removed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanReport {
    /// Files and step directories removed.
    pub removed: Vec<PathBuf>,
    /// Bytes of the removed files.
    pub freed_bytes: u64,
}

/// Remove the step files of the work directory `work` that nothing needs any more.
///
/// - Without `assembled`: the values of every complete step whose next step is complete too
///   (that step has read them; the assembly reads only Q rows). A `values.removed` note takes
///   their place, so the assembly knows the layer is still complete and a worker that would
///   need them fails naming it. The last complete step keeps its values (the next step needs
///   them), and so does every step that is not complete.
/// - With `assembled` (the caller has just written the table from this directory): every step
///   directory; the manifest stays.
///
/// The manifest is checked first: another solve's directory is refused, nothing removed.
pub fn clean(
    header: &TableHeader,
    options: &SolveOptions,
    work: &Path,
    assembled: bool,
) -> Result<CleanReport, MdpError> {
    options.validate()?;
    let manifest = work.join(MANIFEST);
    if !manifest.exists() {
        return Err(work_err(
            &manifest,
            "missing: not a sharded-solve work directory (nothing removed)",
        ));
    }
    check_manifest(&manifest, &manifest_text(header, options))?;
    let mut report = CleanReport::default();
    let size = |p: &Path| std::fs::metadata(p).map_or(0, |m| m.len());
    if assembled {
        for step in 0..step_count(options) {
            let dir = step_dir(work, step);
            if !dir.exists() {
                continue;
            }
            let entries = std::fs::read_dir(&dir).map_err(io_err(&dir))?;
            for entry in entries {
                let entry = entry.map_err(io_err(&dir))?;
                report.freed_bytes += size(&entry.path());
            }
            std::fs::remove_dir_all(&dir).map_err(io_err(&dir))?;
            report.removed.push(dir);
        }
        return Ok(report);
    }
    let complete = completed_steps(work, options)?;
    for step in 0..complete.len().saturating_sub(1) {
        if !(complete[step] && complete[step + 1]) {
            continue;
        }
        let dir = step_dir(work, step);
        let values = dir.join("values.f64");
        if !values.exists() {
            continue;
        }
        let note = dir.join(VALUES_REMOVED);
        write_atomic(
            &note,
            &format!(
                "values.f64 of step {step} removed by a clean-up: step {} is complete and the assembly reads only Q rows\n",
                step + 1
            ),
            false,
        )?;
        report.freed_bytes += size(&values);
        std::fs::remove_file(&values).map_err(io_err(&values))?;
        report.removed.push(values);
    }
    Ok(report)
}

/// Measured cost of real streaming backups on a sample of chunks (see [`measure_backups`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackupSample {
    /// States backed up.
    pub states: usize,
    /// Chunks sampled.
    pub chunks: usize,
    /// Successor-corner multiply-adds per state (one step, all actions).
    pub updates_per_state: f64,
    /// Merged successor entries per stored row.
    pub entries_per_row: f64,
    /// Seconds on one thread (its on-CPU time where the OS reports it, else wall time) to build
    /// the rows of one state (successors, interpolation, merge).
    pub build_seconds_per_state: f64,
    /// Seconds on one thread for the backup of one state from built rows with the rewards the
    /// in-memory solver caches (the in-memory solver's per-step cost).
    pub backup_seconds_per_state: f64,
    /// Seconds on one thread for the backup of one state from built rows with its rewards
    /// computed (a streaming worker caches none).
    pub streaming_backup_seconds_per_state: f64,
    /// Seconds on one thread to build the rows of one state with the rewards the in-memory
    /// solver caches and write them to a rows cache (the first step of a worker with
    /// `--rows-cache`, besides its backup).
    pub cache_build_seconds_per_state: f64,
    /// Seconds on one thread for the backup of one state from rows read back from a rows cache
    /// file (read, CRC-32 check, backup with the cached rewards): a later step of a worker with
    /// `--rows-cache`, the page cache warm.
    pub cached_backup_seconds_per_state: f64,
    /// Seconds on one thread per state and step of a whole solve with a rows cache: the first
    /// step builds and writes, the others read (steps whose rewards vary by layer computing
    /// them), averaged over the solve's steps.
    pub amortised_cached_seconds_per_state: f64,
    /// Bytes of the rows cache per state (rows, offsets, cached rewards, file headers).
    pub rows_cache_bytes_per_state: f64,
    /// Bytes of the rows of one chunk (one thread's working set in a worker).
    pub chunk_bytes: f64,
    /// States per layer.
    pub n_states: usize,
    /// Actions.
    pub n_actions: usize,
}

impl BackupSample {
    /// Seconds on one core for one streaming step of one state (build, rewards and backup).
    pub fn streaming_seconds_per_state(&self) -> f64 {
        self.build_seconds_per_state + self.streaming_backup_seconds_per_state
    }
}

/// Build and back up `sample_chunks` chunks spread evenly over the grid, on the calling thread,
/// and time both parts, the backup twice: with the rewards computed (a streaming worker) and
/// with the rewards the in-memory solver caches (its per-step cost); then the chunks built with
/// those rewards are written to a rows cache file in a temporary directory and read back, and
/// that read and backup timed (a later step of a worker with a rows cache). The previous values are
/// ones in real memory when they take at most 1 GiB (so a backup reads memory as in a solve)
/// and the zero page otherwise (the paper grid's 11.6 GiB: the backup is then timed too
/// short, since every load hits the one cached zero page).
pub fn measure_backups<M: LayeredMdp>(
    mdp: &M,
    options: &SolveOptions,
    sample_chunks: usize,
) -> Result<BackupSample, MdpError> {
    options.validate()?;
    check_mdp(mdp)?;
    let grid = mdp.state_grid();
    let n_states = grid.len();
    let n_actions = mdp.action_names().len();
    let shared = mdp.action_changes_only_discrete_axes();
    let cs = options.chunk_states;
    let n_chunks = n_states.div_ceil(cs);
    let k = sample_chunks.clamp(1, n_chunks);
    let cache = RewardCache::plan(
        mdp,
        &SolveOptions {
            cache_rewards: false,
            ..options.clone()
        },
    );
    let in_memory_cache = RewardCache::plan(mdp, options);
    let u_prev = if 8 * n_states <= 1 << 30 {
        vec![1.0f64; n_states]
    } else {
        vec![0.0f64; n_states]
    };
    let mut u_out = vec![0.0f64; cs];
    let mut q_out = vec![0.0f32; cs * n_actions];
    let (mut states, mut updates, mut entries, mut rows, mut bytes) =
        (0usize, 0u64, 0u64, 0u64, 0u64);
    let (mut build, mut backup, mut streaming_backup) = (0.0f64, 0.0f64, 0.0f64);
    // The sampled chunks also go through a real rows cache file in a temporary directory.
    let scratch = tempfile::tempdir().map_err(|error| MdpError::Io {
        path: std::env::temp_dir(),
        error,
    })?;
    let key = RowsCacheKey {
        crate_version: rows_cache::CRATE_VERSION,
        solve_hash: 0,
        logic_hash: 0,
        shard_index: 0,
        shard_count: 1,
        chunk_states: cs as u64,
        n_states: n_states as u64,
        n_actions: n_actions as u64,
        first_chunk: 0,
        n_chunks: k as u64,
        shared,
        layer0: in_memory_cache.layer0,
        steady_from: in_memory_cache.steady_from,
    };
    let cache_file = rows_cache::cache_path(scratch.path(), &key);
    let mut writer = RowsCacheWriter::create(&cache_file, key)?;
    let mut sampled = Vec::with_capacity(k);
    let mut cache_build = 0.0f64;
    for i in 0..k {
        let c = if k == 1 {
            0
        } else {
            i * (n_chunks - 1) / (k - 1)
        };
        let first = c * cs;
        let len = cs.min(n_states - first);
        let t = Stopwatch::start();
        let chunk = build_chunk(mdp, first, len, shared, n_actions, cache)?;
        build += t.stop().0;
        let t = Stopwatch::start();
        backup_chunk(
            mdp,
            cache.source(0),
            &chunk,
            n_actions,
            0,
            options.discount,
            &u_prev,
            &mut u_out[..len],
            Some(&mut q_out[..len * n_actions]),
        );
        streaming_backup += t.stop().0;
        std::hint::black_box(&u_out);
        // The in-memory solver's chunk carries its cached rewards (built untimed).
        let cached = build_chunk(mdp, first, len, shared, n_actions, in_memory_cache)?;
        let t = Stopwatch::start();
        backup_chunk(
            mdp,
            in_memory_cache.source(0),
            &cached,
            n_actions,
            0,
            options.discount,
            &u_prev,
            &mut u_out[..len],
            Some(&mut q_out[..len * n_actions]),
        );
        backup += t.stop().0;
        std::hint::black_box(&u_out);
        drop(cached);
        // What a worker with a rows cache does in its first step, besides the backup.
        let t = Stopwatch::start();
        let cached = build_chunk(mdp, first, len, shared, n_actions, in_memory_cache)?;
        writer.append(&cached)?;
        cache_build += t.stop().0;
        sampled.push((first, len, cached.corners.len()));
        states += len;
        updates += chunk_updates(&chunk, shared, n_actions);
        entries += chunk.corners.len() as u64;
        rows += (chunk.row_starts.len() - 1) as u64;
        bytes += chunk.bytes();
    }
    let t = Stopwatch::start();
    let cache_bytes = writer.finish()?;
    cache_build += t.stop().0;
    let reader = RowsCacheReader::open(&cache_file, &key)?;
    // A worker reads thousands of chunks into the same per-thread buffers, which soon have the
    // capacity of its largest chunk: grow them to that untimed (growing costs page faults).
    let mut chunk = Chunk::empty();
    if let Some((i, &(first, len, _))) = sampled.iter().enumerate().max_by_key(|(_, s)| s.2) {
        reader.read_chunk(i, first, len, in_memory_cache.source(0), &mut chunk)?;
    }
    let mut cached_backup = 0.0f64;
    for (i, &(first, len, _)) in sampled.iter().enumerate() {
        let t = Stopwatch::start();
        reader.read_chunk(i, first, len, in_memory_cache.source(0), &mut chunk)?;
        backup_chunk(
            mdp,
            in_memory_cache.source(0),
            &chunk,
            n_actions,
            0,
            options.discount,
            &u_prev,
            &mut u_out[..len],
            Some(&mut q_out[..len * n_actions]),
        );
        cached_backup += t.stop().0;
        std::hint::black_box(&u_out);
    }
    let per_state = |seconds: f64| seconds / states as f64;
    // A whole solve with a rows cache: step 0 builds and writes (its backup uses the rewards it
    // built), every later step reads; a step whose rewards vary by layer computes them (the
    // measured difference between the two backups).
    let compute_extra = per_state(streaming_backup - backup).max(0.0);
    let steps = step_count(options);
    let total: f64 = (0..steps)
        .map(|step| {
            let tau_index = step_layer(options, step).unwrap_or(0);
            let rewards = match in_memory_cache.source(tau_index) {
                RewardSource::Compute => compute_extra,
                _ => 0.0,
            };
            let rows = if step == 0 {
                per_state(cache_build) + per_state(backup)
            } else {
                per_state(cached_backup)
            };
            rows + rewards
        })
        .sum();
    Ok(BackupSample {
        cache_build_seconds_per_state: per_state(cache_build),
        cached_backup_seconds_per_state: per_state(cached_backup),
        amortised_cached_seconds_per_state: total / steps as f64,
        rows_cache_bytes_per_state: cache_bytes as f64 / states as f64,
        states,
        chunks: k,
        updates_per_state: updates as f64 / states as f64,
        entries_per_row: entries as f64 / rows.max(1) as f64,
        build_seconds_per_state: build / states as f64,
        backup_seconds_per_state: backup / states as f64,
        streaming_backup_seconds_per_state: streaming_backup / states as f64,
        chunk_bytes: bytes as f64 / k as f64,
        n_states,
        n_actions,
    })
}

/// What a sharded solve needs, from a [`BackupSample`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShardPlan {
    /// Backup steps (warm-up iterations plus tau layers).
    pub steps: usize,
    /// Tau layers.
    pub layers: usize,
    /// Memory of one worker with `threads_per_worker` threads: the previous layer's values
    /// (memory-mapped), the output batch and one chunk's rows per thread.
    pub worker_memory_bytes: u64,
    /// Disk of the work directory when every step's values are kept, plus the Q rows.
    pub work_disk_bytes: u64,
    /// Disk of the assembled table file.
    pub table_bytes: u64,
    /// Core-hours of the whole solve (all steps, streaming).
    pub core_hours: f64,
    /// What the in-memory solve would need (from [`estimate_memory`]), for comparison.
    pub in_memory_bytes: u64,
    /// Disk of the rows caches of all shards (`--rows-cache`), from the measured bytes per
    /// state; [`ShardPlan::rows_cache_bytes_per_worker`] for one worker's.
    pub rows_cache_bytes: u64,
    /// Core-hours of the whole solve with a rows cache (built in the first step, read after).
    pub core_hours_with_rows_cache: f64,
    /// Extra memory of a worker while it writes its rows cache (the batch's chunks wait to be
    /// written in order).
    pub rows_cache_write_memory_bytes: u64,
    rows_cache_bytes_per_state: f64,
    n_states: usize,
    chunk_states: usize,
}

impl ShardPlan {
    /// Disk of the rows cache of the largest shard of `shards`.
    pub fn rows_cache_bytes_per_worker(&self, shards: usize) -> u64 {
        let n_chunks = self.n_states.div_ceil(self.chunk_states);
        let states = (n_chunks.div_ceil(shards.max(1)) * self.chunk_states).min(self.n_states);
        (states as f64 * self.rows_cache_bytes_per_state) as u64
    }
}

/// Plan a sharded solve from a measured sample.
pub fn plan<M: LayeredMdp>(
    mdp: &M,
    options: &SolveOptions,
    sample: &BackupSample,
    threads_per_worker: usize,
) -> Result<ShardPlan, MdpError> {
    let n = sample.n_states as u64;
    let a = sample.n_actions as u64;
    let steps = step_count(options);
    let layers = options.tau_values.len();
    let threads = threads_per_worker.max(1) as u64;
    let cs = options.chunk_states as u64;
    let batch = (4 * threads).max(8) * cs;
    let worker_memory_bytes =
        8 * n + batch * (8 + 4 * a) + threads * (sample.chunk_bytes * 1.1) as u64 + (64 << 20);
    let q_bytes = 4 * n * a * layers as u64;
    let work_disk_bytes = 8 * n * steps as u64 + q_bytes;
    let core_hours = sample.streaming_seconds_per_state() * n as f64 * steps as f64 / 3600.0;
    let in_memory_bytes = estimate_memory(mdp, options)?.total_bytes();
    Ok(ShardPlan {
        steps,
        layers,
        worker_memory_bytes,
        work_disk_bytes,
        table_bytes: q_bytes + 4096,
        core_hours,
        in_memory_bytes,
        rows_cache_bytes: (sample.rows_cache_bytes_per_state * n as f64) as u64,
        core_hours_with_rows_cache: sample.amortised_cached_seconds_per_state
            * n as f64
            * steps as f64
            / 3600.0,
        rows_cache_write_memory_bytes: (batch as f64 * sample.rows_cache_bytes_per_state) as u64,
        rows_cache_bytes_per_state: sample.rows_cache_bytes_per_state,
        n_states: sample.n_states,
        chunk_states: options.chunk_states,
    })
}
