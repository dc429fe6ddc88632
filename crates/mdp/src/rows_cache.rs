//! The on-disk rows cache of a sharded worker: the successor rows of every chunk of one shard,
//! and the rewards the in-memory solver caches (layer 0, steady), written by the first step a
//! worker runs and read by its later steps instead of rebuilding them.
//!
//! # File
//! ```text
//! header   128 bytes: magic, format version, header CRC-32 (of the rest of the header and the
//!          index), and the key: solve hash (of the work directory's manifest), logic hash,
//!          shard I/N, chunk size, states, actions, first chunk, chunks, shared rows, which
//!          rewards are cached, file length
//! index    per chunk: record offset, CRC-32 of its rows, of its layer-0 and of its steady rewards
//! records  per chunk: 48-byte record header (first state, states, rows, entries, offset kind,
//!          offsets), row starts (u32), corners (u32), weights (f32), action offsets (i64),
//!          layer-0 rewards (f64), steady rewards (f64); all little-endian
//! ```
//! A record's arrays are the [`Chunk`] `build_chunk` returns, byte for byte, so a backup from a
//! read chunk is bitwise the backup from a built one. A reader checks the header against the
//! key the worker expects (a file of another solve, shard count or chunk size is refused, the
//! error naming the field) and each part's CRC-32 as it reads it, and reads only the rewards the
//! step uses. Records are read with `pread` into the caller's reusable [`Chunk`], one chunk per
//! thread: the shard's rows are never held in memory.
//!
//! A writer writes a temporary sibling, syncs it and renames it over the final name, so a killed
//! worker never leaves a partial file under that name.

use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use crate::error::MdpError;
use crate::solver::{ActionOffsets, Chunk, RewardSource};

const MAGIC: &[u8; 16] = b"casx rows cache\0";
/// Format version; a file of another version is refused.
pub const FORMAT_VERSION: u32 = 1;
const HEADER_BYTES: usize = 128;
const INDEX_ENTRY_BYTES: usize = 24;
const RECORD_HEADER_BYTES: usize = 48;
const NO_STEADY: u64 = u64::MAX;

/// What a rows cache file is for: a file whose key differs is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RowsCacheKey {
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
    /// The key fields in header order, with their names for messages.
    fn fields(&self) -> [(&'static str, u64); 12] {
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

/// Where the rows cache of `shard_index` lives in the cache directory `dir`. The name carries
/// only the shard index, so a directory reused for another solve or shard count is refused
/// (by the key in the header), never silently mixed.
pub(crate) fn cache_path(dir: &Path, shard_index: usize) -> PathBuf {
    dir.join(format!("shard-{shard_index:04}.rows"))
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
    out.extend_from_slice(&file_bytes.to_le_bytes());
    debug_assert_eq!(out.len(), HEADER_BYTES);
    for e in index {
        out.extend_from_slice(&e.offset.to_le_bytes());
        out.extend_from_slice(&e.rows_crc.to_le_bytes());
        out.extend_from_slice(&e.layer0_crc.to_le_bytes());
        out.extend_from_slice(&e.steady_crc.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
    }
    let crc = crc32fast::hash(&out[24..]);
    out[20..24].copy_from_slice(&crc.to_le_bytes());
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
}

impl RowsCacheWriter {
    /// Start the cache `path` (its directory is created if needed).
    pub(crate) fn create(path: &Path, key: RowsCacheKey) -> Result<Self, MdpError> {
        check_host()?;
        let dir = crate::table::destination_dir(path);
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let temp = tempfile::NamedTempFile::new_in(dir).map_err(io_err(path))?;
        Ok(Self {
            temp,
            path: path.to_path_buf(),
            key,
            index: Vec::with_capacity(key.n_chunks as usize),
            position: (HEADER_BYTES + key.n_chunks as usize * INDEX_ENTRY_BYTES) as u64,
            buffer: Vec::new(),
        })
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
        if file_bytes < HEADER_BYTES as u64 {
            return Err(corrupt(
                path,
                format!("{file_bytes} bytes, shorter than the {HEADER_BYTES}-byte header"),
            ));
        }
        let mut header = vec![0u8; HEADER_BYTES];
        file.read_exact_at(&mut header, 0).map_err(&io)?;
        if &header[..16] != MAGIC {
            return Err(corrupt(path, "not a casx rows cache (bad magic)"));
        }
        let version = u32_at(&header, 16);
        if version != FORMAT_VERSION {
            return Err(MdpError::RowsCacheMismatch {
                path: path.to_path_buf(),
                field: "format version",
                expected: FORMAT_VERSION.to_string(),
                found: version.to_string(),
            });
        }
        // Length before the key: a cut-off file is corrupt, whatever its header says.
        let recorded_bytes = u64_at(&header, 24 + 8 * 12);
        if recorded_bytes != file_bytes {
            return Err(corrupt(
                path,
                format!(
                    "{file_bytes} bytes, the header records {recorded_bytes} (a cut-off or foreign file)"
                ),
            ));
        }
        let n_chunks = u64_at(&header, 24 + 8 * 8);
        let index_bytes = n_chunks
            .checked_mul(INDEX_ENTRY_BYTES as u64)
            .filter(|&b| b <= file_bytes - HEADER_BYTES as u64)
            .ok_or_else(|| corrupt(path, format!("an index of {n_chunks} chunks does not fit")))?;
        let mut all = header;
        all.resize(HEADER_BYTES + index_bytes as usize, 0);
        file.read_exact_at(&mut all[HEADER_BYTES..], HEADER_BYTES as u64)
            .map_err(&io)?;
        let stored = u32_at(&all, 20);
        let computed = crc32fast::hash(&all[24..]);
        if stored != computed {
            return Err(corrupt(
                path,
                format!(
                    "header CRC-32 {computed:#010x}, stored {stored:#010x} (a flipped byte in the header or index)"
                ),
            ));
        }
        for (i, (field, want)) in key.fields().into_iter().enumerate() {
            let found = u64_at(&all, 24 + 8 * i);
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
        let path = cache_path(dir.path(), 0);
        let key = key(n_states, 100, n_chunks, cache);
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

        // Another shard count: refused by name.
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
}
