//! The on-disk rows cache of a sharded worker: the successor rows of every chunk of one shard,
//! and the rewards the in-memory solver caches (layer 0, steady), written by the first step a
//! worker runs and read by its later steps instead of rebuilding them.
//!
//! # Name
//! A cache file is named by its key: `shard-IIII-of-NNNN-HHHHHHHHHHHHHHHH.rows`, where `H` is
//! the FNV-1a 64 hash (16 hex digits) of the whole key: the casx-mdp version, the format
//! version, the solve hash, logic hash, shard I/N, chunk size, states, actions, first chunk,
//! chunks, shared rows and which rewards are stored. So the files of different solves, shard
//! counts, chunk sizes or casx versions coexist in one directory and a worker only ever opens
//! the file of its own key (see [`cache_path`]).
//!
//! # File
//! ```text
//! header   160 bytes: magic, format version, header CRC-32 (of the rest of the header and the
//!          index), the key: solve hash (of the work directory's manifest), logic hash, shard
//!          I/N, chunk size, states, actions, first chunk, chunks, shared rows, which rewards
//!          are cached; the casx-mdp version (32 bytes, NUL-padded UTF-8), file length
//! index    per chunk: record offset, CRC-32 of its rows, of its layer-0 and of its steady rewards
//! records  per chunk: 48-byte record header (first state, states, rows, entries, offset kind,
//!          offsets), row starts (u32), corners (u32), weights (f32), action offsets (i64),
//!          layer-0 rewards (f64), steady rewards (f64); all little-endian
//! ```
//! A record's arrays are the [`Chunk`] `build_chunk` returns, byte for byte, so a backup from a
//! read chunk is bitwise the backup from a built one. A reader checks the header against the
//! key the worker expects, field by field, the error naming the file and the field (at the
//! keyed name that only happens to a file copied or renamed by hand, or on a collision of the
//! 64-bit hash), and each part's CRC-32 as it reads it, and reads only the rewards the step
//! uses. A cut-off file or a failed CRC-32 is an error too, not a rebuild: a chunk's CRC is
//! checked in the middle of a step, after other chunks' values are computed, and a damaged
//! file on a node's scratch disk is worth a look, not a silent rewrite. Records are read with
//! `pread` into the caller's reusable [`Chunk`], one chunk per thread: the shard's rows are
//! never held in memory.
//!
//! # Temporary files
//! A writer writes the temporary sibling `.NAME.tmp.PID.HOST.XXXXXX` (`NAME` the final name,
//! `PID` the writer's process id, `HOST` its host name, `XXXXXX` random), syncs it and renames
//! it over the final name, so a killed worker never leaves a partial file under that name.
//! Before it starts, a writer removes the temporaries of the *same* final name left by killed
//! writers ([`remove_stale_temporaries`]): one of this host (its host name), of this user, whose
//! process `/proc/PID` no longer exists; and, where that cannot be told (no `/proc`, another
//! host, another user, a name it cannot parse), one not modified for [`STALE_AFTER`] (a live
//! writer writes its temporary every batch of chunks). A temporary of a live process on this
//! host is never removed, however old; nor is any other file of the directory.

use std::fs::File;
use std::os::unix::fs::{FileExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use crate::error::MdpError;
use crate::solver::{ActionOffsets, Chunk, RewardSource};
use crate::table::fnv1a64;

const MAGIC: &[u8; 16] = b"casx rows cache\0";
/// Format version; part of the key (and so of the file name). A file of another version is
/// refused.
pub const FORMAT_VERSION: u32 = 2;
/// The version of casx-mdp, whose code builds the rows; part of the key (and so of the file
/// name), so a cache kept across an upgrade is never read by another version.
pub(crate) const CRATE_VERSION: &str = env!("CARGO_PKG_VERSION");
const VERSION_BYTES: usize = 32;
const _: () = assert!(CRATE_VERSION.len() <= VERSION_BYTES);
const KEY_FIELDS: usize = 12;
const KEY_AT: usize = 24;
const VERSION_AT: usize = KEY_AT + 8 * KEY_FIELDS;
const LENGTH_AT: usize = VERSION_AT + VERSION_BYTES;
const HEADER_BYTES: usize = LENGTH_AT + 8;
const INDEX_ENTRY_BYTES: usize = 24;
const RECORD_HEADER_BYTES: usize = 48;
const NO_STEADY: u64 = u64::MAX;
/// A temporary whose writer cannot be checked is stale once unmodified for this long.
pub(crate) const STALE_AFTER: Duration = Duration::from_secs(24 * 3600);

/// What a rows cache file is for: its name is a hash of the key, and a file whose header
/// records another key is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RowsCacheKey {
    /// The casx-mdp version that builds the rows: [`CRATE_VERSION`] (another one in tests).
    pub(crate) crate_version: &'static str,
    /// FNV-1a 64 of the work directory's manifest (grid, actions, tau, options, logic hash).
    pub(crate) solve_hash: u64,
    pub(crate) logic_hash: u64,
    pub(crate) shard_index: u64,
    pub(crate) shard_count: u64,
    pub(crate) chunk_states: u64,
    pub(crate) n_states: u64,
    pub(crate) n_actions: u64,
    pub(crate) first_chunk: u64,
    pub(crate) n_chunks: u64,
    pub(crate) shared: bool,
    /// Layer-0 rewards are stored.
    pub(crate) layer0: bool,
    /// Rewards of this layer (and every later one) are stored.
    pub(crate) steady_from: Option<usize>,
}

impl RowsCacheKey {
    /// The numeric key fields in header order, with their names for messages.
    fn fields(&self) -> [(&'static str, u64); KEY_FIELDS] {
        [
            (
                "solve hash (the work directory's manifest)",
                self.solve_hash,
            ),
            ("logic hash", self.logic_hash),
            ("shard index", self.shard_index),
            ("shard count", self.shard_count),
            ("chunk size (states)", self.chunk_states),
            ("states", self.n_states),
            ("actions", self.n_actions),
            ("first chunk", self.first_chunk),
            ("chunks", self.n_chunks),
            ("shared rows", u64::from(self.shared)),
            ("layer-0 rewards stored", u64::from(self.layer0)),
            (
                "steady rewards from layer",
                self.steady_from.map_or(NO_STEADY, |k| k as u64),
            ),
        ]
    }

    fn rewards_per_chunk(&self, states: usize) -> usize {
        states * self.n_actions as usize
    }

    /// FNV-1a 64 of the whole key, with the file format version `format`.
    fn hash(&self, format: u32) -> u64 {
        let mut bytes = Vec::with_capacity(64 + 8 * KEY_FIELDS);
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&format.to_le_bytes());
        bytes.extend_from_slice(&(self.crate_version.len() as u64).to_le_bytes());
        bytes.extend_from_slice(self.crate_version.as_bytes());
        for (_, value) in self.fields() {
            bytes.extend_from_slice(&value.to_le_bytes());
        }
        fnv1a64(&bytes)
    }

    /// The file name of the key's cache with the file format version `format`.
    fn file_name(&self, format: u32) -> String {
        format!(
            "shard-{:04}-of-{:04}-{:016x}.rows",
            self.shard_index,
            self.shard_count,
            self.hash(format)
        )
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> MdpError + '_ {
    move |error| MdpError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn corrupt(path: &Path, reason: impl Into<String>) -> MdpError {
    MdpError::RowsCacheCorrupt {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

fn check_host() -> Result<(), MdpError> {
    if cfg!(target_endian = "big") {
        return Err(MdpError::InvalidOption {
            option: "rows_cache",
            reason: "the rows cache stores little-endian arrays and needs a little-endian host"
                .into(),
        });
    }
    Ok(())
}

/// Where the rows cache of `key` lives in the cache directory `dir`:
/// `dir/shard-IIII-of-NNNN-HHHHHHHHHHHHHHHH.rows`, `H` the hash of the whole key (with the
/// casx-mdp and format versions). Another solve, shard count, chunk size or version has
/// another name, so caches of different solves share a directory without colliding.
pub(crate) fn cache_path(dir: &Path, key: &RowsCacheKey) -> PathBuf {
    dir.join(key.file_name(FORMAT_VERSION))
}

/// The start of the temporaries' names of the cache `path`: `.NAME.tmp.`.
fn temp_prefix(path: &Path) -> String {
    let name = path.file_name().map_or_else(
        || path.to_string_lossy().into_owned(),
        |n| n.to_string_lossy().into_owned(),
    );
    format!(".{name}.tmp.")
}

/// This host's name as it goes into a temporary's name (characters other than ASCII letters,
/// digits and `-` replaced by `-`), or `None` when it cannot be read (then no temporary is
/// judged by its process id).
pub(crate) fn host_tag() -> Option<String> {
    let name = std::fs::read_to_string("/proc/sys/kernel/hostname").ok()?;
    let tag: String = name
        .trim()
        .chars()
        .take(64)
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect();
    (!tag.is_empty()).then_some(tag)
}

/// What is known of a temporary's writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Writer {
    Alive,
    Dead,
    /// Another host's or user's, no `/proc`, or a name that does not parse.
    Unknown,
}

/// Whether the writer of the temporary named `rest` (what follows its prefix: `PID.HOST.XXXXXX`)
/// with metadata `meta` still runs, judged from this host (`host`) with `/proc`.
fn writer_of(rest: &str, meta: &std::fs::Metadata, host: Option<&str>) -> Writer {
    let mut parts = rest.split('.');
    let (Some(pid), Some(their_host), Some(_), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        return Writer::Unknown;
    };
    let Ok(pid) = pid.parse::<u32>() else {
        return Writer::Unknown;
    };
    if host != Some(their_host) {
        return Writer::Unknown;
    }
    if pid == std::process::id() {
        return Writer::Alive;
    }
    // `/proc/self` is owned by this process's user; another user's processes may be hidden
    // (`hidepid`), so only this user's temporaries are judged by their process.
    match std::fs::metadata("/proc/self") {
        Ok(me) if me.uid() == meta.uid() => {
            if Path::new("/proc").join(pid.to_string()).exists() {
                Writer::Alive
            } else {
                Writer::Dead
            }
        }
        _ => Writer::Unknown,
    }
}

/// Temporaries of killed writers a writer removed before writing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct StaleTemporaries {
    /// Files removed.
    pub(crate) files: usize,
    /// Their bytes.
    pub(crate) bytes: u64,
}

/// Remove the temporaries of the cache `path` (`.NAME.tmp.*` beside it) whose writer is dead:
/// of this host and user and no longer in `/proc`, or, when that cannot be told, unmodified
/// for `stale_after`. A temporary of a live writer is kept, and so is every other file. A file
/// that cannot be removed (gone meanwhile, no permission) is left as it is.
pub(crate) fn remove_stale_temporaries(
    path: &Path,
    stale_after: Duration,
) -> Result<StaleTemporaries, MdpError> {
    let dir = crate::table::destination_dir(path);
    let prefix = temp_prefix(path);
    let host = host_tag();
    let now = SystemTime::now();
    let mut removed = StaleTemporaries::default();
    for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let entry = entry.map_err(io_err(dir))?;
        let name = entry.file_name();
        let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(prefix.as_str())) else {
            continue;
        };
        let Ok(meta) = entry.metadata() else {
            continue;
        };
        if !meta.is_file() {
            continue;
        }
        let stale = match writer_of(rest, &meta, host.as_deref()) {
            Writer::Alive => false,
            Writer::Dead => true,
            Writer::Unknown => meta
                .modified()
                .ok()
                .and_then(|m| now.duration_since(m).ok())
                .is_some_and(|age| age >= stale_after),
        };
        if stale && std::fs::remove_file(entry.path()).is_ok() {
            removed.files += 1;
            removed.bytes += meta.len();
        }
    }
    Ok(removed)
}

#[derive(Debug, Clone, Copy, Default)]
struct IndexEntry {
    offset: u64,
    rows_crc: u32,
    layer0_crc: u32,
    steady_crc: u32,
}

fn encode_header(key: &RowsCacheKey, file_bytes: u64, index: &[IndexEntry]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES + index.len() * INDEX_ENTRY_BYTES);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes()); // header CRC, set below
    for (_, value) in key.fields() {
        out.extend_from_slice(&value.to_le_bytes());
    }
    let mut version = [0u8; VERSION_BYTES];
    version[..key.crate_version.len()].copy_from_slice(key.crate_version.as_bytes());
    out.extend_from_slice(&version);
    out.extend_from_slice(&file_bytes.to_le_bytes());
    debug_assert_eq!(out.len(), HEADER_BYTES);
    for e in index {
        out.extend_from_slice(&e.offset.to_le_bytes());
        out.extend_from_slice(&e.rows_crc.to_le_bytes());
        out.extend_from_slice(&e.layer0_crc.to_le_bytes());
        out.extend_from_slice(&e.steady_crc.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
    }
    let crc = crc32fast::hash(&out[KEY_AT..]);
    out[20..KEY_AT].copy_from_slice(&crc.to_le_bytes());
    out
}

fn u64_at(bytes: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"))
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"))
}

/// Writes a rows cache, chunk after chunk in order, to a temporary sibling of its final name.
pub(crate) struct RowsCacheWriter {
    temp: tempfile::NamedTempFile,
    path: PathBuf,
    key: RowsCacheKey,
    index: Vec<IndexEntry>,
    position: u64,
    buffer: Vec<u8>,
    stale: StaleTemporaries,
}

impl RowsCacheWriter {
    /// Start the cache `path` (its directory is created if needed), first removing the
    /// temporaries of killed writers of the same name ([`remove_stale_temporaries`]).
    pub(crate) fn create(path: &Path, key: RowsCacheKey) -> Result<Self, MdpError> {
        check_host()?;
        let dir = crate::table::destination_dir(path);
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let stale = remove_stale_temporaries(path, STALE_AFTER)?;
        let prefix = format!(
            "{}{}.{}.",
            temp_prefix(path),
            std::process::id(),
            host_tag().as_deref().unwrap_or("unknown-host")
        );
        let temp = tempfile::Builder::new()
            .prefix(&prefix)
            .rand_bytes(6)
            .tempfile_in(dir)
            .map_err(io_err(path))?;
        Ok(Self {
            temp,
            path: path.to_path_buf(),
            key,
            index: Vec::with_capacity(key.n_chunks as usize),
            position: (HEADER_BYTES + key.n_chunks as usize * INDEX_ENTRY_BYTES) as u64,
            buffer: Vec::new(),
            stale,
        })
    }

    /// The temporaries of killed writers removed by [`RowsCacheWriter::create`].
    pub(crate) fn stale_removed(&self) -> StaleTemporaries {
        self.stale
    }

    /// The temporary file being written.
    #[cfg(test)]
    fn temp_path(&self) -> &Path {
        self.temp.path()
    }

    /// Append the next chunk (built with the rewards the key says are stored).
    pub(crate) fn append(&mut self, chunk: &Chunk) -> Result<(), MdpError> {
        let expected = self.key.rewards_per_chunk(chunk.states);
        let check = |stored: bool, len: usize, what: &str| {
            if (stored && len != expected) || (!stored && len != 0) {
                return Err(corrupt(
                    &self.path,
                    format!("internal: a chunk with {len} {what} rewards, expected {expected}"),
                ));
            }
            Ok(())
        };
        check(self.key.layer0, chunk.layer0_rewards.len(), "layer-0")?;
        check(
            self.key.steady_from.is_some(),
            chunk.steady_rewards.len(),
            "steady",
        )?;
        let (kind, offsets): (u32, &[i64]) = match &chunk.offsets {
            ActionOffsets::None => (0, &[]),
            ActionOffsets::PerAction(o) => (1, o),
            ActionOffsets::PerState(o) => (2, o),
        };
        let b = &mut self.buffer;
        b.clear();
        for v in [
            chunk.first_state as u64,
            chunk.states as u64,
            (chunk.row_starts.len() - 1) as u64,
            chunk.corners.len() as u64,
        ] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&kind.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
        b.extend_from_slice(&(offsets.len() as u64).to_le_bytes());
        b.extend_from_slice(bytemuck::cast_slice(&chunk.row_starts));
        b.extend_from_slice(bytemuck::cast_slice(&chunk.corners));
        b.extend_from_slice(bytemuck::cast_slice(&chunk.weights));
        b.extend_from_slice(bytemuck::cast_slice(offsets));
        let rows_end = b.len();
        b.extend_from_slice(bytemuck::cast_slice(&chunk.layer0_rewards));
        let layer0_end = b.len();
        b.extend_from_slice(bytemuck::cast_slice(&chunk.steady_rewards));
        self.index.push(IndexEntry {
            offset: self.position,
            rows_crc: crc32fast::hash(&b[..rows_end]),
            layer0_crc: crc32fast::hash(&b[rows_end..layer0_end]),
            steady_crc: crc32fast::hash(&b[layer0_end..]),
        });
        self.temp
            .as_file()
            .write_all_at(b, self.position)
            .map_err(io_err(&self.path))?;
        self.position += b.len() as u64;
        Ok(())
    }

    /// Write the header and index, sync, and rename to the final name. Returns the file's bytes.
    pub(crate) fn finish(self) -> Result<u64, MdpError> {
        if self.index.len() as u64 != self.key.n_chunks {
            return Err(corrupt(
                &self.path,
                format!(
                    "internal: {} chunks written, the key says {}",
                    self.index.len(),
                    self.key.n_chunks
                ),
            ));
        }
        let io = io_err(&self.path);
        let header = encode_header(&self.key, self.position, &self.index);
        self.temp.as_file().write_all_at(&header, 0).map_err(&io)?;
        self.temp.as_file().sync_all().map_err(&io)?;
        self.temp.persist(&self.path).map_err(|e| io(e.error))?;
        Ok(self.position)
    }
}

/// Reads the chunks of a rows cache whose header matched the expected key.
#[derive(Debug)]
pub(crate) struct RowsCacheReader {
    file: File,
    path: PathBuf,
    key: RowsCacheKey,
    index: Vec<IndexEntry>,
    file_bytes: u64,
}

impl RowsCacheReader {
    /// Open the cache `path` and check its header against `key`.
    pub(crate) fn open(path: &Path, key: &RowsCacheKey) -> Result<Self, MdpError> {
        check_host()?;
        let io = io_err(path);
        let file = File::open(path).map_err(&io)?;
        let file_bytes = file.metadata().map_err(&io)?.len();
        // Magic and format version first: a file of another format may have another header.
        if file_bytes < KEY_AT as u64 {
            return Err(corrupt(
                path,
                format!("{file_bytes} bytes, shorter than a rows cache's magic and format version"),
            ));
        }
        let mut head = [0u8; KEY_AT];
        file.read_exact_at(&mut head, 0).map_err(&io)?;
        if &head[..16] != MAGIC {
            return Err(corrupt(path, "not a casx rows cache (bad magic)"));
        }
        let version = u32_at(&head, 16);
        if version != FORMAT_VERSION {
            return Err(MdpError::RowsCacheMismatch {
                path: path.to_path_buf(),
                field: "format version",
                expected: FORMAT_VERSION.to_string(),
                found: version.to_string(),
            });
        }
        if file_bytes < HEADER_BYTES as u64 {
            return Err(corrupt(
                path,
                format!("{file_bytes} bytes, shorter than the {HEADER_BYTES}-byte header"),
            ));
        }
        let mut header = vec![0u8; HEADER_BYTES];
        file.read_exact_at(&mut header, 0).map_err(&io)?;
        // Length before the key: a cut-off file is corrupt, whatever its header says.
        let recorded_bytes = u64_at(&header, LENGTH_AT);
        if recorded_bytes != file_bytes {
            return Err(corrupt(
                path,
                format!(
                    "{file_bytes} bytes, the header records {recorded_bytes} (a cut-off or foreign file)"
                ),
            ));
        }
        let n_chunks = u64_at(&header, KEY_AT + 8 * 8);
        let index_bytes = n_chunks
            .checked_mul(INDEX_ENTRY_BYTES as u64)
            .filter(|&b| b <= file_bytes - HEADER_BYTES as u64)
            .ok_or_else(|| corrupt(path, format!("an index of {n_chunks} chunks does not fit")))?;
        let mut all = header;
        all.resize(HEADER_BYTES + index_bytes as usize, 0);
        file.read_exact_at(&mut all[HEADER_BYTES..], HEADER_BYTES as u64)
            .map_err(&io)?;
        let stored = u32_at(&all, 20);
        let computed = crc32fast::hash(&all[KEY_AT..]);
        if stored != computed {
            return Err(corrupt(
                path,
                format!(
                    "header CRC-32 {computed:#010x}, stored {stored:#010x} (a flipped byte in the header or index)"
                ),
            ));
        }
        // The version before the other fields: another version may lay out its rows otherwise.
        let version = &all[VERSION_AT..LENGTH_AT];
        let found = String::from_utf8_lossy(version.split(|&b| b == 0).next().unwrap_or(&[]));
        if found != key.crate_version {
            return Err(MdpError::RowsCacheMismatch {
                path: path.to_path_buf(),
                field: "casx-mdp version",
                expected: key.crate_version.to_string(),
                found: found.into_owned(),
            });
        }
        for (i, (field, want)) in key.fields().into_iter().enumerate() {
            let found = u64_at(&all, KEY_AT + 8 * i);
            if found != want {
                let show = |v: u64| {
                    if field.contains("hash") {
                        format!("{v:#018x}")
                    } else if v == NO_STEADY {
                        "none".to_string()
                    } else {
                        v.to_string()
                    }
                };
                return Err(MdpError::RowsCacheMismatch {
                    path: path.to_path_buf(),
                    field,
                    expected: show(want),
                    found: show(found),
                });
            }
        }
        let index = all[HEADER_BYTES..]
            .chunks_exact(INDEX_ENTRY_BYTES)
            .map(|e| IndexEntry {
                offset: u64_at(e, 0),
                rows_crc: u32_at(e, 8),
                layer0_crc: u32_at(e, 12),
                steady_crc: u32_at(e, 16),
            })
            .collect();
        Ok(Self {
            file,
            path: path.to_path_buf(),
            key: *key,
            index,
            file_bytes,
        })
    }

    /// Bytes of the file.
    pub(crate) fn file_bytes(&self) -> u64 {
        self.file_bytes
    }

    /// Read chunk `position` (0-based within the file) into `chunk`, reusing its buffers, with
    /// the rewards `rewards` needs (none for [`RewardSource::Compute`]). `first_state` and
    /// `states` are what the caller expects the chunk to be.
    pub(crate) fn read_chunk(
        &self,
        position: usize,
        first_state: usize,
        states: usize,
        rewards: RewardSource,
        chunk: &mut Chunk,
    ) -> Result<(), MdpError> {
        let path = &self.path;
        let entry = self.index.get(position).ok_or_else(|| {
            corrupt(
                path,
                format!(
                    "chunk {position} asked for, the file has {}",
                    self.index.len()
                ),
            )
        })?;
        let io = io_err(path);
        let mut head = [0u8; RECORD_HEADER_BYTES];
        self.file
            .read_exact_at(&mut head, entry.offset)
            .map_err(&io)?;
        let (rec_first, rec_states, rows, entries, kind, n_offsets) = (
            u64_at(&head, 0),
            u64_at(&head, 8),
            u64_at(&head, 16),
            u64_at(&head, 24),
            u32_at(&head, 32),
            u64_at(&head, 40),
        );
        let n_actions = self.key.n_actions;
        let expected_rows = if self.key.shared {
            states as u64
        } else {
            states as u64 * n_actions
        };
        let expected_offsets = match kind {
            0 => 0,
            1 => n_actions,
            _ => states as u64 * n_actions,
        };
        let rewards_len = self.key.rewards_per_chunk(states) as u64;
        let rows_bytes = RECORD_HEADER_BYTES as u64 + 4 * (rows + 1) + 8 * entries + 8 * n_offsets;
        let record_bytes = rows_bytes
            + 8 * rewards_len
                * (u64::from(self.key.layer0) + u64::from(self.key.steady_from.is_some()));
        if rec_first != first_state as u64
            || rec_states != states as u64
            || rows != expected_rows
            || kind > 2
            || (kind == 0) == self.key.shared
            || n_offsets != expected_offsets
            || entries > self.file_bytes
            || entry.offset.saturating_add(record_bytes) > self.file_bytes
        {
            return Err(corrupt(
                path,
                format!(
                    "chunk {position}: record header says states {rec_first}+{rec_states}, {rows} rows, {entries} entries, offset kind {kind} ({n_offsets}); expected states {first_state}+{states}, {expected_rows} rows, within {} bytes",
                    self.file_bytes
                ),
            ));
        }
        let mut crc = crc32fast::Hasher::new();
        crc.update(&head);
        let mut at = entry.offset + RECORD_HEADER_BYTES as u64;
        read_into(
            &self.file,
            path,
            &mut at,
            rows as usize + 1,
            &mut chunk.row_starts,
            &mut crc,
        )?;
        read_into(
            &self.file,
            path,
            &mut at,
            entries as usize,
            &mut chunk.corners,
            &mut crc,
        )?;
        read_into(
            &self.file,
            path,
            &mut at,
            entries as usize,
            &mut chunk.weights,
            &mut crc,
        )?;
        let mut offsets = match std::mem::replace(&mut chunk.offsets, ActionOffsets::None) {
            ActionOffsets::None => Vec::new(),
            ActionOffsets::PerAction(v) | ActionOffsets::PerState(v) => v,
        };
        read_into(
            &self.file,
            path,
            &mut at,
            n_offsets as usize,
            &mut offsets,
            &mut crc,
        )?;
        let check = |part: &str, stored: u32, computed: u32| {
            if stored != computed {
                return Err(corrupt(
                    path,
                    format!(
                        "chunk {position} (states {first_state}..{}): {part} CRC-32 {computed:#010x}, stored {stored:#010x}",
                        first_state + states
                    ),
                ));
            }
            Ok(())
        };
        check("rows", entry.rows_crc, crc.finalize())?;
        chunk.offsets = match kind {
            0 => ActionOffsets::None,
            1 => ActionOffsets::PerAction(offsets),
            _ => ActionOffsets::PerState(offsets),
        };
        chunk.first_state = first_state;
        chunk.states = states;
        chunk.layer0_rewards.clear();
        chunk.steady_rewards.clear();
        let layer0_at = at;
        let steady_at = at + if self.key.layer0 { 8 * rewards_len } else { 0 };
        match rewards {
            RewardSource::Layer0 if self.key.layer0 => {
                let (mut crc, mut at) = (crc32fast::Hasher::new(), layer0_at);
                let n = rewards_len as usize;
                read_into(
                    &self.file,
                    path,
                    &mut at,
                    n,
                    &mut chunk.layer0_rewards,
                    &mut crc,
                )?;
                check("layer-0 rewards", entry.layer0_crc, crc.finalize())?;
            }
            RewardSource::Steady if self.key.steady_from.is_some() => {
                let (mut crc, mut at) = (crc32fast::Hasher::new(), steady_at);
                let n = rewards_len as usize;
                read_into(
                    &self.file,
                    path,
                    &mut at,
                    n,
                    &mut chunk.steady_rewards,
                    &mut crc,
                )?;
                check("steady rewards", entry.steady_crc, crc.finalize())?;
            }
            RewardSource::Compute => {}
            other => {
                return Err(corrupt(
                    path,
                    format!("internal: {other:?} rewards asked for, but the file stores none"),
                ));
            }
        }
        Ok(())
    }
}

/// Read `len` little-endian values at `*at` into `out` (resized; its capacity is reused, and
/// only a grown tail is zeroed first: every element is overwritten by the read).
fn read_into<T: bytemuck::Pod>(
    file: &File,
    path: &Path,
    at: &mut u64,
    len: usize,
    out: &mut Vec<T>,
    crc: &mut crc32fast::Hasher,
) -> Result<(), MdpError> {
    out.resize(len, T::zeroed());
    let bytes: &mut [u8] = bytemuck::cast_slice_mut(out.as_mut_slice());
    file.read_exact_at(bytes, *at).map_err(io_err(path))?;
    crc.update(bytes);
    *at += bytes.len() as u64;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::BackupBenchMdp;
    use crate::solver::{RewardCache, SolveOptions, build_chunk};

    fn key(
        n_states: usize,
        chunk_states: usize,
        n_chunks: usize,
        cache: RewardCache,
    ) -> RowsCacheKey {
        RowsCacheKey {
            crate_version: CRATE_VERSION,
            solve_hash: 0x1234,
            logic_hash: 0x5678,
            shard_index: 0,
            shard_count: 1,
            chunk_states: chunk_states as u64,
            n_states: n_states as u64,
            n_actions: 3,
            first_chunk: 0,
            n_chunks: n_chunks as u64,
            shared: false,
            layer0: cache.layer0,
            steady_from: cache.steady_from,
        }
    }

    #[test]
    fn chunks_read_back_bitwise_and_damage_is_refused() {
        let mdp = BackupBenchMdp::new(6, 5, 4).unwrap();
        let mut options = SolveOptions::new(vec![0.0, 1.0]);
        options.warm_start_iterations = 2;
        options.chunk_states = 100;
        let cache = RewardCache::plan(&mdp, &options);
        assert!(cache.layer0, "the warm start caches the layer-0 rewards");
        let n_states: usize = 6 * 5 * 4 * 16;
        let n_chunks = n_states.div_ceil(100);
        let built: Vec<Chunk> = (0..n_chunks)
            .map(|c| {
                let first = c * 100;
                build_chunk(&mdp, first, 100.min(n_states - first), false, 3, cache).unwrap()
            })
            .collect();
        let dir = tempfile::tempdir().unwrap();
        let key = key(n_states, 100, n_chunks, cache);
        let path = cache_path(dir.path(), &key);
        let mut writer = RowsCacheWriter::create(&path, key).unwrap();
        for chunk in &built {
            writer.append(chunk).unwrap();
        }
        let bytes = writer.finish().unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().len(), bytes);
        // No temporary file is left beside the cache.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);

        let reader = RowsCacheReader::open(&path, &key).unwrap();
        let mut chunk = Chunk::empty();
        // Backwards, so the reused buffers shrink and grow.
        for (i, want) in built.iter().enumerate().rev() {
            reader
                .read_chunk(
                    i,
                    want.first_state,
                    want.states,
                    RewardSource::Layer0,
                    &mut chunk,
                )
                .unwrap();
            assert_eq!(chunk.row_starts, want.row_starts);
            assert_eq!(chunk.corners, want.corners);
            let bits = |v: &[f32]| v.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&chunk.weights), bits(&want.weights));
            let bits64 = |v: &[f64]| v.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits64(&chunk.layer0_rewards), bits64(&want.layer0_rewards));
            assert!(matches!(chunk.offsets, ActionOffsets::None));
            reader
                .read_chunk(
                    i,
                    want.first_state,
                    want.states,
                    RewardSource::Compute,
                    &mut chunk,
                )
                .unwrap();
            assert!(chunk.layer0_rewards.is_empty());
        }

        // A file at this name that records another key (copied by hand, or a hash
        // collision): refused, naming the field.
        let other = RowsCacheKey {
            shard_count: 2,
            ..key
        };
        let e = RowsCacheReader::open(&path, &other).unwrap_err();
        assert!(
            matches!(&e, MdpError::RowsCacheMismatch { field: "shard count", expected, found, .. } if expected == "2" && found == "1"),
            "{e}"
        );

        // A flipped byte in a chunk's weights: that chunk fails its CRC.
        let mut data = std::fs::read(&path).unwrap();
        let at = data.len() - 8 * built.last().unwrap().layer0_rewards.len() - 3;
        data[at] ^= 0x40;
        std::fs::write(&path, &data).unwrap();
        let reader = RowsCacheReader::open(&path, &key).unwrap();
        let last = built.last().unwrap();
        let e = reader
            .read_chunk(
                n_chunks - 1,
                last.first_state,
                last.states,
                RewardSource::Compute,
                &mut chunk,
            )
            .unwrap_err();
        assert!(matches!(e, MdpError::RowsCacheCorrupt { .. }), "{e}");
        assert!(e.to_string().contains("rows CRC-32"), "{e}");
        // A flipped byte in the header; a cut-off file.
        data[at] ^= 0x40;
        data[40] ^= 1;
        std::fs::write(&path, &data).unwrap();
        let e = RowsCacheReader::open(&path, &key).unwrap_err();
        assert!(e.to_string().contains("header CRC-32"), "{e}");
        data[40] ^= 1;
        data.truncate(data.len() - 1);
        std::fs::write(&path, &data).unwrap();
        let e = RowsCacheReader::open(&path, &key).unwrap_err();
        assert!(e.to_string().contains("cut-off"), "{e}");
    }

    /// A small cache of `key`'s chunks of a bench MDP (3 actions, 6 x 5 x 4 x 16 states), with
    /// no rewards stored.
    fn write_cache(dir: &Path, key: RowsCacheKey) -> PathBuf {
        let mdp = BackupBenchMdp::new(6, 5, 4).unwrap();
        let cache = no_rewards();
        assert!(!key.layer0 && key.steady_from.is_none());
        let path = cache_path(dir, &key);
        let mut writer = RowsCacheWriter::create(&path, key).unwrap();
        let cs = key.chunk_states as usize;
        for c in 0..key.n_chunks as usize {
            let first = c * cs;
            let states = cs.min(key.n_states as usize - first);
            writer
                .append(&build_chunk(&mdp, first, states, false, 3, cache).unwrap())
                .unwrap();
        }
        writer.finish().unwrap();
        path
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        names
    }

    fn no_rewards() -> RewardCache {
        let mut options = SolveOptions::new(vec![0.0, 1.0]);
        options.cache_rewards = false;
        let cache = RewardCache::plan(&BackupBenchMdp::new(6, 5, 4).unwrap(), &options);
        assert!(!cache.layer0 && cache.steady_from.is_none());
        cache
    }

    #[test]
    fn caches_of_different_keys_coexist_in_one_directory() {
        let dir = tempfile::tempdir().unwrap();
        let n_states = 6 * 5 * 4 * 16;
        let a = key(n_states, 100, n_states.div_ceil(100), no_rewards());
        // Another solve, another shard count, another chunk size.
        let b = RowsCacheKey {
            solve_hash: 0x9999,
            ..a
        };
        let c = RowsCacheKey {
            shard_count: 2,
            n_chunks: 1,
            ..a
        };
        let d = key(n_states, 200, n_states.div_ceil(200), no_rewards());
        let paths: Vec<PathBuf> = [a, b, c, d]
            .iter()
            .map(|&k| write_cache(dir.path(), k))
            .collect();
        let mut want: Vec<String> = paths
            .iter()
            .map(|p| p.file_name().unwrap().to_str().unwrap().to_string())
            .collect();
        want.sort();
        want.dedup();
        assert_eq!(want.len(), 4, "four keys, four names: {want:?}");
        assert_eq!(
            names(dir.path()),
            want,
            "only the four caches, no temporary"
        );
        for name in &want {
            assert!(
                name.starts_with("shard-0000-of-000") && name.ends_with(".rows"),
                "{name}"
            );
            let hash = &name["shard-0000-of-0001-".len()..name.len() - ".rows".len()];
            assert_eq!(hash.len(), 16, "{name}");
            assert!(hash.bytes().all(|b| b.is_ascii_hexdigit()), "{name}");
        }
        assert!(want.iter().any(|n| n.starts_with("shard-0000-of-0002-")));
        // Each reads back under its own key; the later writers left the earlier files alone.
        for (path, k) in paths.iter().zip([a, b, c, d]) {
            let reader = RowsCacheReader::open(path, &k).unwrap();
            assert_eq!(reader.index.len() as u64, k.n_chunks);
        }
        // The name is the key's: the same key, the same name.
        assert_eq!(cache_path(dir.path(), &a), paths[0]);
        // A file at another key's name (renamed by hand) is refused, naming the field.
        let e = RowsCacheReader::open(&paths[1], &a).unwrap_err();
        assert!(
            matches!(&e, MdpError::RowsCacheMismatch { path, field, .. }
                if path == &paths[1] && field.starts_with("solve hash")),
            "{e}"
        );
        assert!(e.to_string().contains(paths[1].to_str().unwrap()), "{e}");
    }

    #[test]
    fn another_casx_or_format_version_has_another_file() {
        let dir = tempfile::tempdir().unwrap();
        let n_states = 6 * 5 * 4 * 16;
        let now = key(n_states, 100, n_states.div_ceil(100), no_rewards());
        let old = RowsCacheKey {
            crate_version: "0.0.1-old",
            ..now
        };
        assert_ne!(cache_path(dir.path(), &old), cache_path(dir.path(), &now));
        assert_ne!(
            now.file_name(FORMAT_VERSION + 1),
            now.file_name(FORMAT_VERSION)
        );
        let old_path = write_cache(dir.path(), old);
        // The current version does not see the old file: its name is another.
        assert!(!cache_path(dir.path(), &now).exists());
        // Moved to the current name by hand: the header names the version.
        let moved = cache_path(dir.path(), &now);
        std::fs::rename(&old_path, &moved).unwrap();
        let e = RowsCacheReader::open(&moved, &now).unwrap_err();
        assert!(
            matches!(&e, MdpError::RowsCacheMismatch { field: "casx-mdp version", expected, found, .. }
                if expected == CRATE_VERSION && found == "0.0.1-old"),
            "{e}"
        );
        // Another format version is named before anything else is read.
        let mut data = std::fs::read(&moved).unwrap();
        data[16..20].copy_from_slice(&1u32.to_le_bytes());
        data.truncate(64);
        std::fs::write(&moved, &data).unwrap();
        let e = RowsCacheReader::open(&moved, &now).unwrap_err();
        assert!(
            matches!(&e, MdpError::RowsCacheMismatch { field: "format version", expected, found, .. }
                if *expected == FORMAT_VERSION.to_string() && found == "1"),
            "{e}"
        );
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_writer_removes_dead_writers_temporaries_of_its_file_only() {
        let dir = tempfile::tempdir().unwrap();
        let n_states = 6 * 5 * 4 * 16;
        let key = key(n_states, 100, n_states.div_ceil(100), no_rewards());
        let other = RowsCacheKey {
            shard_index: 1,
            ..key
        };
        let path = cache_path(dir.path(), &key);
        let host = host_tag().expect("a Linux host has /proc/sys/kernel/hostname");
        // A process that has exited (and been reaped): its pid is dead.
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let dead = child.id();
        child.wait().unwrap();
        assert!(!Path::new(&format!("/proc/{dead}")).exists());
        let me = std::process::id();
        let parent = std::os::unix::process::parent_id();
        let prefix = temp_prefix(&path);
        let other_prefix = temp_prefix(&cache_path(dir.path(), &other));
        let day_ago = SystemTime::now() - STALE_AFTER - Duration::from_secs(3600);
        let files = [
            // (name, bytes, modified a day ago, removed)
            (format!("{prefix}{dead}.{host}.aaaaaa"), 1000, false, true),
            (format!("{prefix}{me}.{host}.bbbbbb"), 10, true, false),
            (format!("{prefix}{parent}.{host}.cccccc"), 10, true, false),
            (format!("{prefix}{dead}.elsewhere.dddddd"), 10, false, false),
            (format!("{prefix}{dead}.elsewhere.eeeeee"), 200, true, true),
            (format!("{prefix}unparsable"), 10, false, false),
            (
                format!("{other_prefix}{dead}.{host}.ffffff"),
                10,
                true,
                false,
            ),
            ("unrelated.tmp".to_string(), 10, true, false),
        ];
        for (name, bytes, old, _) in &files {
            let f = File::create(dir.path().join(name)).unwrap();
            f.set_len(*bytes).unwrap();
            if *old {
                f.set_modified(day_ago).unwrap();
            }
        }
        let writer = RowsCacheWriter::create(&path, key).unwrap();
        assert_eq!(
            writer.stale_removed(),
            StaleTemporaries {
                files: 2,
                bytes: 1200
            }
        );
        // The writer's own temporary carries its pid and host.
        let own = writer.temp_path().file_name().unwrap().to_str().unwrap();
        let own = own.to_string();
        assert!(own.starts_with(&format!("{prefix}{me}.{host}.")), "{own}");
        let mut want: Vec<String> = files
            .iter()
            .filter(|f| !f.3)
            .map(|f| f.0.clone())
            .chain([own.clone()])
            .collect();
        want.sort();
        assert_eq!(names(dir.path()), want);
        drop(writer);
        // A writer that fails is dropped and takes its temporary with it.
        want.retain(|n| *n != own);
        assert_eq!(names(dir.path()), want);
    }
}
