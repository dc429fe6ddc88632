//! Q tables: the solver's output, in memory or in a `.casxq` file read by memory map.
//!
//! # Value layout
//! A table holds one f32 per (tau layer, state, action):
//! `value index = ((tau_index * n_states) + state_index) * n_actions + action`.
//! Actions vary fastest, so one grid corner gives every action's Q value from one cache line;
//! states follow the state grid's linear order (first axis fastest); tau varies slowest. The state
//! axes plus tau therefore form one grid ([`QTable::tau_grid`]: the state axes, then tau as a
//! last continuous axis) whose linear index times `n_actions` is the offset of a corner's values.
//!
//! # File format (version 1, all integers little-endian)
//! ```text
//! offset size
//!      0    8  magic "CASXQTAB"
//!      8    4  format version (u32, 1)
//!     12    4  header checksum: CRC-32 of bytes 16 .. 48 + body_len
//!     16    8  body_len (u64)
//!     24    8  payload_offset (u64, a multiple of 64)
//!     32    8  value count (u64) = n_tau * n_states * n_actions
//!     40    4  payload checksum: CRC-32 of the payload bytes
//!     44    4  value type (u32, 1 = f32 little-endian)
//!     48    .  body:
//!              logic_hash u64
//!              n_axes u32, then per axis: name (string), kind u8 (0 continuous, 1 discrete),
//!                count u64, and for a continuous axis `count` cut points (f64)
//!              n_actions u32, then the action names (strings)
//!              n_tau u32, then the tau values (f64)
//!              metadata (u64 length + UTF-8 bytes; free-form, the logics crate stores the
//!                logic's kind, name and TOML configuration)
//!              (a string is a u32 byte length + UTF-8 bytes)
//!      .    .  zero padding up to payload_offset
//! payload    .  value count f32 values, in the value layout above; the file ends there.
//! ```
//! The payload starts on a 64-byte boundary, so a memory map (page-aligned) views it as `&[f32]`
//! without copying.

pub mod f16;
mod info;
pub(crate) mod mapped;
pub(crate) mod npy;

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::MdpError;
use crate::grid::{Axis, RectilinearGrid};
use crate::model::MAX_AXES;
pub use info::{AxisInfo, TableInfo, ValuesInfo};
use mapped::MappedValues;

/// The file magic.
pub const MAGIC: &[u8; 8] = b"CASXQTAB";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Value-type code of little-endian f32.
const VALUE_TYPE_F32: u32 = 1;
/// Size of the fixed preamble before the header body.
const PREAMBLE_LEN: usize = 48;
/// Payload alignment in the file.
const PAYLOAD_ALIGN: usize = 64;

/// A stable 64-bit FNV-1a hash, for callers that need a logic-configuration hash
/// (for example of the canonical TOML text of a logic).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        hash ^= u64::from(b);
        hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
    }
    hash
}

/// Everything a table says about itself except its values.
#[derive(Debug, Clone, PartialEq)]
pub struct TableHeader {
    /// The state grid (tau is not one of its axes).
    pub state_grid: RectilinearGrid,
    /// Action names, in action-index order.
    pub action_names: Vec<String>,
    /// The tau value of each layer, strictly increasing (layer 0 first).
    pub tau_values: Vec<f64>,
    /// Hash of the logic configuration the table was solved for (0 if unset).
    pub logic_hash: u64,
    /// Free-form metadata (the logics crate stores the logic's kind, name and configuration).
    pub metadata: String,
}

impl TableHeader {
    /// Number of states per layer.
    pub fn n_states(&self) -> usize {
        self.state_grid.len()
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.action_names.len()
    }

    /// Number of tau layers.
    pub fn n_tau(&self) -> usize {
        self.tau_values.len()
    }

    /// Number of values `n_tau * n_states * n_actions`, or `None` on overflow.
    pub fn value_count(&self) -> Option<usize> {
        self.n_tau()
            .checked_mul(self.n_states())?
            .checked_mul(self.n_actions())
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        if self.state_grid.dims() + 1 > MAX_AXES {
            return Err(format!(
                "the state grid has {} axes; a table allows at most {} (tau is one more axis)",
                self.state_grid.dims(),
                MAX_AXES - 1
            ));
        }
        if self.action_names.is_empty() {
            return Err("no actions".into());
        }
        if self.action_names.len() > 64 {
            return Err(format!(
                "{} actions; at most 64 are supported",
                self.action_names.len()
            ));
        }
        Axis::continuous("tau", self.tau_values.clone()).map_err(|e| format!("tau values: {e}"))?;
        if self.value_count().is_none() {
            return Err("n_tau * n_states * n_actions overflows".into());
        }
        Ok(())
    }
}

/// Summary statistics of a table's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValueStats {
    /// Smallest non-NaN value.
    pub min: f64,
    /// Largest non-NaN value.
    pub max: f64,
    /// Mean of the non-NaN values (accumulated in f64).
    pub mean: f64,
    /// Number of values.
    pub count: usize,
    /// Number of NaN values.
    pub nan_count: usize,
}

#[derive(Debug)]
enum Values {
    Owned(Vec<f32>),
    Mapped(MappedValues),
}

/// A Q table: header plus values, owned in memory or memory-mapped from a file. Both variants
/// answer the same queries.
#[derive(Debug)]
pub struct QTable {
    header: TableHeader,
    values: Values,
    /// The file and its stored payload checksum when [`QTable::open_deferred`] skipped the check.
    unverified: Option<(PathBuf, u32)>,
}

impl QTable {
    /// A table from a header and its values (in the value layout of the module docs).
    pub fn new(header: TableHeader, values: Vec<f32>) -> Result<Self, MdpError> {
        header
            .validate()
            .map_err(|reason| MdpError::InvalidTable { reason })?;
        let expected = header.value_count().expect("validated");
        if values.len() != expected {
            return Err(MdpError::InvalidTable {
                reason: format!(
                    "{} values for {} tau layers x {} states x {} actions = {expected}",
                    values.len(),
                    header.n_tau(),
                    header.n_states(),
                    header.n_actions()
                ),
            });
        }
        Ok(Self {
            header,
            values: Values::Owned(values),
            unverified: None,
        })
    }

    /// The header.
    pub fn header(&self) -> &TableHeader {
        &self.header
    }

    /// The state grid.
    pub fn state_grid(&self) -> &RectilinearGrid {
        &self.header.state_grid
    }

    /// Action names.
    pub fn action_names(&self) -> &[String] {
        &self.header.action_names
    }

    /// Tau value of each layer.
    pub fn tau_values(&self) -> &[f64] {
        &self.header.tau_values
    }

    /// Number of states per layer.
    pub fn n_states(&self) -> usize {
        self.header.n_states()
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.header.n_actions()
    }

    /// Number of tau layers.
    pub fn n_tau(&self) -> usize {
        self.header.n_tau()
    }

    /// Hash of the logic configuration.
    pub fn logic_hash(&self) -> u64 {
        self.header.logic_hash
    }

    /// Free-form metadata.
    pub fn metadata(&self) -> &str {
        &self.header.metadata
    }

    /// Record which logic configuration the table belongs to (the solver leaves hash 0 and empty
    /// metadata; the logics crate fills them before writing).
    pub fn set_logic(&mut self, logic_hash: u64, metadata: impl Into<String>) {
        self.header.logic_hash = logic_hash;
        self.header.metadata = metadata.into();
    }

    /// `true` when the values are memory-mapped from a file.
    pub fn is_memory_mapped(&self) -> bool {
        matches!(self.values, Values::Mapped(_))
    }

    /// All values, in the value layout of the module docs.
    pub fn values(&self) -> &[f32] {
        match &self.values {
            Values::Owned(v) => v,
            Values::Mapped(m) => m.values(),
        }
    }

    /// Position of (tau layer, state, action) in [`QTable::values`].
    #[inline]
    pub fn value_index(&self, tau_index: usize, state: usize, action: usize) -> usize {
        (tau_index * self.n_states() + state) * self.n_actions() + action
    }

    /// Q value of (tau layer, state, action).
    ///
    /// # Panics
    /// When an index is out of range.
    #[inline]
    pub fn q(&self, tau_index: usize, state: usize, action: usize) -> f32 {
        assert!(
            tau_index < self.n_tau() && state < self.n_states() && action < self.n_actions(),
            "q({tau_index}, {state}, {action}) out of range"
        );
        self.values()[self.value_index(tau_index, state, action)]
    }

    /// The Q values of layer `tau_index` (states x actions).
    ///
    /// # Panics
    /// When `tau_index >= self.n_tau()`.
    pub fn layer(&self, tau_index: usize) -> &[f32] {
        let per_layer = self.n_states() * self.n_actions();
        &self.values()[tau_index * per_layer..(tau_index + 1) * per_layer]
    }

    /// The grid of the state axes followed by a continuous `tau` axis over the tau values: its
    /// linear index `i` addresses the values `i * n_actions .. (i + 1) * n_actions`.
    pub fn tau_grid(&self) -> Result<RectilinearGrid, MdpError> {
        let mut axes = self.header.state_grid.axes().to_vec();
        axes.push(Axis::continuous("tau", self.header.tau_values.clone())?);
        RectilinearGrid::new(axes)
    }

    /// Min, max and mean of the values.
    pub fn stats(&self) -> ValueStats {
        let values = self.values();
        let mut min = f64::INFINITY;
        let mut max = f64::NEG_INFINITY;
        let mut sum = 0.0f64;
        let mut nan_count = 0;
        for &v in values {
            if v.is_nan() {
                nan_count += 1;
                continue;
            }
            let v = f64::from(v);
            min = min.min(v);
            max = max.max(v);
            sum += v;
        }
        let finite = values.len() - nan_count;
        let mean = if finite > 0 {
            sum / finite as f64
        } else {
            f64::NAN
        };
        ValueStats {
            min,
            max,
            mean,
            count: values.len(),
            nan_count,
        }
    }

    /// Write the table to `path` (see the module docs for the format). The file is written to a
    /// temporary name in the destination directory and renamed when complete.
    pub fn write(&self, path: &Path) -> Result<(), MdpError> {
        write_parts(path, &self.header, &[self.values()])
    }

    /// Open a table file by memory map (no copy of the values). Checks, in order: magic, version,
    /// length, header checksum, header fields, `expected_logic_hash` (when given), payload
    /// checksum; each failure has its own [`MdpError`] variant. The file must not be modified in
    /// place while it is open (casx itself only ever replaces table files by renaming).
    pub fn open(path: &Path, expected_logic_hash: Option<u64>) -> Result<Self, MdpError> {
        Self::open_mapped(path, expected_logic_hash, true)
    }

    /// [`QTable::open`] without the payload checksum, which reads every page of the file: opening
    /// then costs the header alone (a 3 GB table opens in milliseconds and stays out of resident
    /// memory until it is queried). [`QTable::verify_payload`] runs the deferred check.
    pub fn open_deferred(path: &Path, expected_logic_hash: Option<u64>) -> Result<Self, MdpError> {
        Self::open_mapped(path, expected_logic_hash, false)
    }

    /// `true` for a table opened by [`QTable::open_deferred`] (its payload checksum was not
    /// checked at open).
    pub fn payload_deferred(&self) -> bool {
        self.unverified.is_some()
    }

    /// Check the payload checksum that [`QTable::open_deferred`] skipped (reads every value);
    /// a no-op for a table whose payload was checked when it was opened or built.
    pub fn verify_payload(&self) -> Result<(), MdpError> {
        let Some((path, stored)) = &self.unverified else {
            return Ok(());
        };
        let mut crc = crc32fast::Hasher::new();
        for_each_le_block(self.values(), |bytes| crc.update(bytes));
        let computed = crc.finalize();
        if computed != *stored {
            return Err(MdpError::ChecksumMismatch {
                path: path.clone(),
                part: "payload",
                stored: *stored,
                computed,
            });
        }
        Ok(())
    }

    fn open_mapped(
        path: &Path,
        expected_logic_hash: Option<u64>,
        verify_payload: bool,
    ) -> Result<Self, MdpError> {
        let io = |source| MdpError::Io {
            path: path.to_path_buf(),
            error: source,
        };
        let file = File::open(path).map_err(io)?;
        let file_len = file.metadata().map_err(io)?.len();
        if file_len < PREAMBLE_LEN as u64 || cfg!(target_endian = "big") {
            // Too short to map usefully (the parser reports what is missing), or a host that
            // cannot view little-endian f32 in place.
            return Self::read_owned(path, expected_logic_hash);
        }
        let map = MappedValues::map_file(&file).map_err(io)?;
        let parsed = parse(&map, path, expected_logic_hash, verify_payload)?;
        let mapped =
            MappedValues::new(map, parsed.payload_offset, parsed.count).ok_or_else(|| {
                MdpError::MalformedHeader {
                    path: path.to_path_buf(),
                    offset: 24,
                    field: "payload_offset",
                    reason: "payload is not 4-byte aligned in the mapping".into(),
                }
            })?;
        debug_assert_eq!(mapped.bytes().len() as u64, file_len);
        Ok(Self {
            header: parsed.header,
            values: Values::Mapped(mapped),
            unverified: (!verify_payload).then(|| (path.to_path_buf(), parsed.payload_crc)),
        })
    }

    /// Read a table file into memory (same checks as [`QTable::open`]).
    pub fn read_owned(path: &Path, expected_logic_hash: Option<u64>) -> Result<Self, MdpError> {
        let bytes = std::fs::read(path).map_err(|source| MdpError::Io {
            path: path.to_path_buf(),
            error: source,
        })?;
        let parsed = parse(&bytes, path, expected_logic_hash, true)?;
        let payload = &bytes[parsed.payload_offset..parsed.payload_offset + 4 * parsed.count];
        let values = payload
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Ok(Self {
            header: parsed.header,
            values: Values::Owned(values),
            unverified: None,
        })
    }

    /// Export the values as a NumPy `.npy` file (format 1.0, little-endian f32, C order) of shape
    /// `(n_tau, n_{k-1}, ..., n_1, n_0, n_actions)` where `n_0` is the length of the first
    /// (fastest) state axis: C order with the last index fastest is exactly the table layout.
    /// Written to a temporary file and renamed when complete.
    pub fn export_npy(&self, path: &Path) -> Result<(), MdpError> {
        let mut shape = vec![self.n_tau()];
        shape.extend(self.state_grid().axes().iter().rev().map(Axis::len));
        shape.push(self.n_actions());
        npy::write_f32(path, &shape, self.values())
    }
}

/// Write a table file whose values are `parts` concatenated (for example one slice per tau layer,
/// each memory-mapped from a sharded solve's work directory), without gathering them in memory.
/// Same format, checks and temporary-file-and-rename as [`QTable::write`]: the bytes equal those
/// of `QTable::new(header, parts.concat())?.write(path)`.
pub fn write_parts(path: &Path, header: &TableHeader, parts: &[&[f32]]) -> Result<(), MdpError> {
    header
        .validate()
        .map_err(|reason| MdpError::InvalidTable { reason })?;
    let count: usize = parts.iter().map(|p| p.len()).sum();
    if Some(count) != header.value_count() {
        return Err(MdpError::InvalidTable {
            reason: format!(
                "{count} values for {} tau layers x {} states x {} actions",
                header.n_tau(),
                header.n_states(),
                header.n_actions()
            ),
        });
    }
    let io = |source| MdpError::Io {
        path: path.to_path_buf(),
        error: source,
    };
    let body = encode_body(header);
    let payload_offset = (PREAMBLE_LEN + body.len()).div_ceil(PAYLOAD_ALIGN) * PAYLOAD_ALIGN;
    let mut payload_crc = crc32fast::Hasher::new();
    for part in parts {
        for_each_le_block(part, |bytes| payload_crc.update(bytes));
    }
    let payload_crc = payload_crc.finalize();

    let mut preamble = Vec::with_capacity(PREAMBLE_LEN);
    preamble.extend_from_slice(MAGIC);
    preamble.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    preamble.extend_from_slice(&0u32.to_le_bytes()); // header checksum, filled below
    preamble.extend_from_slice(&(body.len() as u64).to_le_bytes());
    preamble.extend_from_slice(&(payload_offset as u64).to_le_bytes());
    preamble.extend_from_slice(&(count as u64).to_le_bytes());
    preamble.extend_from_slice(&payload_crc.to_le_bytes());
    preamble.extend_from_slice(&VALUE_TYPE_F32.to_le_bytes());
    debug_assert_eq!(preamble.len(), PREAMBLE_LEN);
    let mut header_crc = crc32fast::Hasher::new();
    header_crc.update(&preamble[16..]);
    header_crc.update(&body);
    preamble[12..16].copy_from_slice(&header_crc.finalize().to_le_bytes());

    let dir = destination_dir(path);
    let temp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    {
        let mut out = BufWriter::with_capacity(1 << 20, temp.as_file());
        out.write_all(&preamble).map_err(io)?;
        out.write_all(&body).map_err(io)?;
        out.write_all(&vec![0u8; payload_offset - PREAMBLE_LEN - body.len()])
            .map_err(io)?;
        let mut result = Ok(());
        for part in parts {
            for_each_le_block(part, |bytes| {
                if result.is_ok() {
                    result = out.write_all(bytes);
                }
            });
        }
        result.map_err(io)?;
        out.flush().map_err(io)?;
    }
    temp.as_file().sync_all().map_err(io)?;
    crate::atomic::check_destination(path).map_err(io)?;
    temp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// The directory a file at `path` lives in (for its temporary sibling).
pub(crate) fn destination_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Call `f` on the little-endian bytes of `values`, block by block (no copy on little-endian
/// hosts).
pub(crate) fn for_each_le_block(values: &[f32], mut f: impl FnMut(&[u8])) {
    if cfg!(target_endian = "little") {
        f(bytemuck::cast_slice(values));
    } else {
        let mut block = Vec::with_capacity(1 << 16);
        for chunk in values.chunks(1 << 14) {
            block.clear();
            block.extend(chunk.iter().flat_map(|v| v.to_le_bytes()));
            f(&block);
        }
    }
}

fn put_str(out: &mut Vec<u8>, s: &str) {
    out.extend_from_slice(&(s.len() as u32).to_le_bytes());
    out.extend_from_slice(s.as_bytes());
}

pub(crate) fn encode_body(header: &TableHeader) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&header.logic_hash.to_le_bytes());
    let axes = header.state_grid.axes();
    out.extend_from_slice(&(axes.len() as u32).to_le_bytes());
    for axis in axes {
        put_str(&mut out, axis.name());
        out.push(u8::from(axis.is_discrete()));
        out.extend_from_slice(&(axis.len() as u64).to_le_bytes());
        if let Some(cuts) = axis.cuts() {
            for c in cuts {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    out.extend_from_slice(&(header.action_names.len() as u32).to_le_bytes());
    for name in &header.action_names {
        put_str(&mut out, name);
    }
    out.extend_from_slice(&(header.tau_values.len() as u32).to_le_bytes());
    for t in &header.tau_values {
        out.extend_from_slice(&t.to_le_bytes());
    }
    out.extend_from_slice(&(header.metadata.len() as u64).to_le_bytes());
    out.extend_from_slice(header.metadata.as_bytes());
    out
}

struct Parsed {
    header: TableHeader,
    payload_offset: usize,
    count: usize,
    /// The payload checksum stored in the file.
    payload_crc: u32,
}

/// A bounds-checked little-endian reader over the header body that names the failing field.
struct BodyReader<'a> {
    bytes: &'a [u8],
    pos: usize,
    base: usize,
    path: &'a Path,
}

impl<'a> BodyReader<'a> {
    fn err(&self, field: &'static str, reason: impl Into<String>) -> MdpError {
        MdpError::MalformedHeader {
            path: self.path.to_path_buf(),
            offset: self.base + self.pos,
            field,
            reason: reason.into(),
        }
    }

    fn take(&mut self, n: usize, field: &'static str) -> Result<&'a [u8], MdpError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        match end {
            Some(end) => {
                let s = &self.bytes[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(self.err(
                field,
                format!(
                    "needs {n} bytes, {} left in the header",
                    self.bytes.len() - self.pos
                ),
            )),
        }
    }

    fn u8(&mut self, field: &'static str) -> Result<u8, MdpError> {
        Ok(self.take(1, field)?[0])
    }

    fn u32(&mut self, field: &'static str) -> Result<u32, MdpError> {
        Ok(u32::from_le_bytes(
            self.take(4, field)?.try_into().expect("4 bytes"),
        ))
    }

    fn u64(&mut self, field: &'static str) -> Result<u64, MdpError> {
        Ok(u64::from_le_bytes(
            self.take(8, field)?.try_into().expect("8 bytes"),
        ))
    }

    fn f64(&mut self, field: &'static str) -> Result<f64, MdpError> {
        Ok(f64::from_le_bytes(
            self.take(8, field)?.try_into().expect("8 bytes"),
        ))
    }

    fn string(&mut self, len: usize, field: &'static str) -> Result<String, MdpError> {
        let at = self.pos;
        let bytes = self.take(len, field)?;
        String::from_utf8(bytes.to_vec()).map_err(|e| MdpError::MalformedHeader {
            path: self.path.to_path_buf(),
            offset: self.base + at,
            field,
            reason: format!("not UTF-8: {e}"),
        })
    }

    fn short_string(&mut self, field: &'static str) -> Result<String, MdpError> {
        let len = self.u32(field)? as usize;
        self.string(len, field)
    }

    /// A count that must be plausible for the bytes left (each item needs >= `min_item_bytes`).
    fn count(
        &mut self,
        value: u64,
        min_item_bytes: usize,
        field: &'static str,
    ) -> Result<usize, MdpError> {
        let left = (self.bytes.len() - self.pos) as u64;
        if value.saturating_mul(min_item_bytes as u64) > left {
            return Err(self.err(
                field,
                format!("count {value} does not fit in the {left} header bytes left"),
            ));
        }
        Ok(value as usize)
    }
}

fn le_u32(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"))
}

fn le_u64(bytes: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes"))
}

fn parse(
    bytes: &[u8],
    path: &Path,
    expected_logic_hash: Option<u64>,
    verify_payload: bool,
) -> Result<Parsed, MdpError> {
    let p = || path.to_path_buf();
    let actual = bytes.len() as u64;
    let truncated = |what, expected: u64| MdpError::Truncated {
        path: p(),
        what,
        expected,
        actual,
    };
    if bytes.len() < MAGIC.len() {
        return Err(truncated("the magic", MAGIC.len() as u64));
    }
    if &bytes[..8] != MAGIC {
        return Err(MdpError::WrongMagic {
            path: p(),
            found: bytes[..8].to_vec(),
            expected: MAGIC,
        });
    }
    if bytes.len() < 12 {
        return Err(truncated("the format version", 12));
    }
    let version = le_u32(bytes, 8);
    if version != FORMAT_VERSION {
        return Err(MdpError::UnsupportedVersion {
            path: p(),
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    if bytes.len() < PREAMBLE_LEN {
        return Err(truncated("the preamble", PREAMBLE_LEN as u64));
    }
    let stored_header_crc = le_u32(bytes, 12);
    let body_len = le_u64(bytes, 16);
    let payload_offset = le_u64(bytes, 24);
    let count = le_u64(bytes, 32);
    let stored_payload_crc = le_u32(bytes, 40);
    let value_type = le_u32(bytes, 44);
    let header_end = (PREAMBLE_LEN as u64).saturating_add(body_len);
    if actual < header_end {
        return Err(truncated("the header", header_end));
    }
    let header_end = header_end as usize;
    let mut crc = crc32fast::Hasher::new();
    crc.update(&bytes[16..header_end]);
    let computed = crc.finalize();
    if computed != stored_header_crc {
        return Err(MdpError::ChecksumMismatch {
            path: p(),
            part: "header",
            stored: stored_header_crc,
            computed,
        });
    }
    let malformed = |offset, field, reason: String| MdpError::MalformedHeader {
        path: p(),
        offset,
        field,
        reason,
    };
    if value_type != VALUE_TYPE_F32 {
        return Err(malformed(
            44,
            "value_type",
            format!("{value_type} (expected 1 = f32)"),
        ));
    }

    let mut r = BodyReader {
        bytes: &bytes[PREAMBLE_LEN..header_end],
        pos: 0,
        base: PREAMBLE_LEN,
        path,
    };
    let logic_hash = r.u64("logic_hash")?;
    let n_axes = r.u32("n_axes")?;
    let n_axes = r.count(u64::from(n_axes), 13, "n_axes")?;
    let mut axes = Vec::with_capacity(n_axes);
    for _ in 0..n_axes {
        let name = r.short_string("axis name")?;
        let kind = r.u8("axis kind")?;
        let len = r.u64("axis count")?;
        let axis = match kind {
            0 => {
                let len = r.count(len, 8, "axis count")?;
                let mut cuts = Vec::with_capacity(len);
                for _ in 0..len {
                    cuts.push(r.f64("cut point")?);
                }
                Axis::continuous(name, cuts)
            }
            1 => Axis::discrete(name, len as usize),
            other => {
                return Err(r.err(
                    "axis kind",
                    format!("{other} (expected 0 continuous or 1 discrete)"),
                ));
            }
        }
        .map_err(|e| r.err("axis", e.to_string()))?;
        axes.push(axis);
    }
    let state_grid = RectilinearGrid::new(axes).map_err(|e| r.err("axes", e.to_string()))?;
    let n_actions = r.u32("n_actions")?;
    let n_actions = r.count(u64::from(n_actions), 4, "n_actions")?;
    let mut action_names = Vec::with_capacity(n_actions);
    for _ in 0..n_actions {
        action_names.push(r.short_string("action name")?);
    }
    let n_tau = r.u32("n_tau")?;
    let n_tau = r.count(u64::from(n_tau), 8, "n_tau")?;
    let mut tau_values = Vec::with_capacity(n_tau);
    for _ in 0..n_tau {
        tau_values.push(r.f64("tau value")?);
    }
    let metadata_len = r.u64("metadata")?;
    let metadata_len = r.count(metadata_len, 1, "metadata")?;
    let metadata = r.string(metadata_len, "metadata")?;
    if r.pos != r.bytes.len() {
        return Err(r.err(
            "body_len",
            format!(
                "{} unread bytes at the end of the header",
                r.bytes.len() - r.pos
            ),
        ));
    }
    let header = TableHeader {
        state_grid,
        action_names,
        tau_values,
        logic_hash,
        metadata,
    };
    header
        .validate()
        .map_err(|reason| malformed(PREAMBLE_LEN, "header", reason))?;
    let expected_count = header.value_count().expect("validated") as u64;
    if count != expected_count {
        return Err(malformed(
            32,
            "value_count",
            format!("{count}, but the header describes {expected_count} values"),
        ));
    }
    if !payload_offset.is_multiple_of(PAYLOAD_ALIGN as u64) || payload_offset < header_end as u64 {
        return Err(malformed(
            24,
            "payload_offset",
            format!(
                "{payload_offset} (expected a multiple of {PAYLOAD_ALIGN} after the header end {header_end})"
            ),
        ));
    }
    let file_end = count
        .checked_mul(4)
        .and_then(|b| b.checked_add(payload_offset));
    let Some(file_end) = file_end else {
        return Err(malformed(
            32,
            "value_count",
            format!("{count} values overflow the file size"),
        ));
    };
    if actual < file_end {
        return Err(truncated("the payload", file_end));
    }
    if actual > file_end {
        return Err(malformed(
            32,
            "value_count",
            format!("{} trailing bytes after the payload", actual - file_end),
        ));
    }
    if let Some(expected) = expected_logic_hash
        && expected != logic_hash
    {
        return Err(MdpError::LogicMismatch {
            path: p(),
            found: logic_hash,
            expected,
        });
    }
    let payload_offset = payload_offset as usize;
    if verify_payload {
        let computed = crc32fast::hash(&bytes[payload_offset..file_end as usize]);
        if computed != stored_payload_crc {
            return Err(MdpError::ChecksumMismatch {
                path: p(),
                part: "payload",
                stored: stored_payload_crc,
                computed,
            });
        }
    }
    Ok(Parsed {
        header,
        payload_offset,
        count: count as usize,
        payload_crc: stored_payload_crc,
    })
}

/// Path helper for error messages in sibling modules.
pub(crate) fn io_error(path: &Path) -> impl Fn(std::io::Error) -> MdpError + '_ {
    move |source| MdpError::Io {
        path: PathBuf::from(path),
        error: source,
    }
}
