//! The encounter-set file (`.casxe`): a versioned binary file read and written one encounter at
//! a time.
//!
//! Layout (little endian):
//! - magic `CASXENC\0` (8 bytes), format version (u32), header length (u32), the header as JSON,
//!   CRC-32 of the header JSON (u32);
//! - `count` records, each: payload length (u32), payload, CRC-32 of the payload (u32);
//! - end of file (anything after the last record is an error).
//!
//! A payload is: id (u64), weight, hmd, vmd, tca, relative heading (f64), the variables (u32
//! count, f64 each), then the ownship and intruder tracks: kind (u8: 0 fixed-wing, 1 rotorcraft),
//! initial state (x, y, h, ground speed, heading, vertical rate: f64), number of commands (u32),
//! number of runs (u32) and the runs of identical consecutive commands (u32 length, accel,
//! vertical rate, turn rate: f64). Every value is stored exactly (no rounding).
//!
//! Version 2 (written only for a set that carries disturbances, [`SetWriter::create_carrying`];
//! version 1 files are still read, and sets without disturbances are still written as version 1,
//! byte for byte as before) appends to every payload a carried-disturbance block: a flag (u8: 0
//! none, 1 present), then the master seed (u64), the three command-perturbation standard
//! deviations (f64), the number of seconds (u32), the values per second (u32, 30) and the values
//! (f64 each, second by second): a failure found by `casx stress`, replayed by `casx simulate`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use casx_dynamics::{AircraftKind, AircraftState, Command};
use tempfile::NamedTempFile;

use crate::encounter::{Encounter, EncounterTrack, NominalGeometry};
use crate::error::{EncounterError, Result};
use crate::generate::{EncounterGenerator, SetDescription};

/// The file's first 8 bytes.
pub const SET_MAGIC: [u8; 8] = *b"CASXENC\0";
/// The format version of a set without disturbances (this build writes it and reads it).
pub const SET_FORMAT_VERSION: u32 = 1;
/// The format version of a set that carries a disturbance sequence per encounter (read and
/// written by this build; see the module docs).
pub const SET_FORMAT_VERSION_CARRYING: u32 = 2;
/// Values per second of a carried disturbance (the simulator's `StepDisturbance`, field order).
pub const CARRIED_VALUES_PER_SECOND: usize = 30;

/// A disturbance sequence carried with an encounter: what the simulator flew when a failure
/// search found it, so that a replay flies the same seconds whatever the replay's own seed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CarriedDisturbance {
    /// The master seed of the per-encounter draws (intruder NACp, altimetry, pilots, beliefs).
    pub seed: u64,
    /// The command perturbations' standard deviations (acceleration ft/s^2, vertical rate ft/s,
    /// turn rate rad/s) the values are scaled by.
    pub command_sds: [f64; 3],
    /// The standard-normal values of each second from the start, in the simulator's order;
    /// seconds after the last are flown with every value 0.
    pub seconds: Vec<[f64; CARRIED_VALUES_PER_SECOND]>,
}
/// Upper bound on a header or record length (guards against reading garbage lengths).
const MAX_BLOCK_BYTES: u32 = 64 << 20;

/// The header of an encounter-set file.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetHeader {
    /// Model name (`llcem`, `llcem-close`, `opsuit`, ...).
    pub model: String,
    /// Generator parameters (provenance).
    pub parameters: BTreeMap<String, serde_json::Value>,
    /// Master seed.
    pub seed: u64,
    /// Global index of the first encounter (non-zero for a shard of a larger set).
    pub first_index: u64,
    /// Number of encounters in the file.
    pub count: u64,
    /// Names of the per-encounter variables.
    pub variable_names: Vec<String>,
    /// The program that wrote the file.
    pub generator: String,
}

impl SetHeader {
    /// A header for `count` encounters from index `first_index` of a generator's set.
    pub fn new(description: SetDescription, seed: u64, first_index: u64, count: u64) -> Self {
        Self {
            model: description.model,
            parameters: description.parameters,
            seed,
            first_index,
            count,
            variable_names: description.variable_names,
            generator: concat!("casx-encounters ", env!("CARGO_PKG_VERSION")).to_string(),
        }
    }
}

/// The most encounters one set may hold: 10^9 (at LLCEM's 1 KB a record, a terabyte, and
/// weeks of simulation on one machine). Counts are refused above it before any work.
pub const MAX_SET_ENCOUNTERS: u64 = 1_000_000_000;

/// What writing a set will take, estimated before any work ([`estimate_set_file`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetFileEstimate {
    /// Encounters sampled.
    pub sampled: u64,
    /// Mean bytes of a sampled record (length, payload and CRC).
    pub mean_record_bytes: f64,
    /// Estimated file size (header and every record, with a 10% margin).
    pub total_bytes: u64,
}

/// Estimates the size of the set file `header` announces from up to `samples` encounters of
/// `generator` spread evenly over its index range (records vary with the track lengths and how
/// many commands repeat), and refuses a count above [`MAX_SET_ENCOUNTERS`].
///
/// # Errors
/// [`EncounterError::InvalidParameter`] naming `n` when the count is 0 or above the maximum.
pub fn estimate_set_file<G: EncounterGenerator + ?Sized>(
    generator: &G,
    header: &SetHeader,
    samples: u64,
) -> Result<SetFileEstimate> {
    if header.count == 0 || header.count > MAX_SET_ENCOUNTERS {
        return Err(EncounterError::InvalidParameter {
            name: "n".into(),
            value: header.count.to_string(),
            expected: format!("a number of encounters from 1 to {MAX_SET_ENCOUNTERS}"),
        });
    }
    let json = serde_json::to_vec(header).expect("a header always serializes");
    let header_bytes = (SET_MAGIC.len() + 12 + json.len()) as f64;
    let sampled = samples.clamp(1, header.count);
    let mut stats = crate::bayes::SampleStats::default();
    let mut buffer = Vec::new();
    let mut record_bytes = 0.0;
    for k in 0..sampled {
        // Evenly spread: k * count / sampled (in u128, no overflow).
        let offset = (u128::from(k) * u128::from(header.count) / u128::from(sampled)) as u64;
        let index = header.first_index.saturating_add(offset);
        buffer.clear();
        encode(
            &generator.generate(header.seed, index, &mut stats),
            &mut buffer,
        );
        record_bytes += (buffer.len() + 8) as f64;
    }
    let mean_record_bytes = record_bytes / sampled as f64;
    let total = 1.1 * (header_bytes + mean_record_bytes * header.count as f64);
    Ok(SetFileEstimate {
        sampled,
        mean_record_bytes,
        total_bytes: total.min(u64::MAX as f64) as u64,
    })
}

/// Bytes available to this user on the file system that holds the directory `path` would be
/// written in (`statvfs`), or `None` when it cannot be read.
pub fn available_disk_bytes(path: &Path) -> Option<u64> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let stat = rustix::fs::statvfs(dir).ok()?;
    Some(stat.f_bavail.saturating_mul(stat.f_frsize))
}

/// Refuses to write a set whose estimated size exceeds the free space where it would be written
/// (a full disk would stop the write part-way, after all the work).
///
/// # Errors
/// [`EncounterError::InsufficientDisk`] naming the file, what it needs and what is free.
pub fn check_disk_space(path: &Path, estimate: &SetFileEstimate) -> Result<()> {
    match available_disk_bytes(path) {
        Some(free) if estimate.total_bytes > free => Err(EncounterError::InsufficientDisk {
            path: path.to_path_buf(),
            needed_bytes: estimate.total_bytes,
            available_bytes: free,
        }),
        _ => Ok(()),
    }
}

/// Writes an encounter set to a temporary file next to `path`, renamed to `path` by
/// [`finish`](SetWriter::finish) (dropping the writer unfinished leaves nothing behind).
pub struct SetWriter {
    path: PathBuf,
    out: BufWriter<NamedTempFile>,
    announced: u64,
    written: u64,
    variables: usize,
    buffer: Vec<u8>,
    carrying: bool,
}

impl std::fmt::Debug for SetWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SetWriter")
            .field("path", &self.path)
            .field("announced", &self.announced)
            .field("written", &self.written)
            .finish()
    }
}

impl SetWriter {
    /// Starts writing a set with `header` to `path`.
    pub fn create(path: &Path, header: &SetHeader) -> Result<Self> {
        Self::create_version(path, header, false)
    }

    /// Starts writing a set whose encounters may each carry a disturbance sequence (format
    /// version 2; write them with [`SetWriter::write_carrying`]).
    pub fn create_carrying(path: &Path, header: &SetHeader) -> Result<Self> {
        Self::create_version(path, header, true)
    }

    fn create_version(path: &Path, header: &SetHeader, carrying: bool) -> Result<Self> {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let temp = NamedTempFile::new_in(&dir).map_err(|e| EncounterError::io(&dir, e))?;
        let mut out = BufWriter::with_capacity(1 << 20, temp);
        let json = serde_json::to_vec(header).expect("a header always serializes");
        let io = |e| EncounterError::io(path, e);
        out.write_all(&SET_MAGIC).map_err(io)?;
        let version = if carrying {
            SET_FORMAT_VERSION_CARRYING
        } else {
            SET_FORMAT_VERSION
        };
        out.write_all(&version.to_le_bytes()).map_err(io)?;
        out.write_all(&(json.len() as u32).to_le_bytes())
            .map_err(io)?;
        out.write_all(&json).map_err(io)?;
        out.write_all(&crc32fast::hash(&json).to_le_bytes())
            .map_err(io)?;
        Ok(Self {
            path: path.to_path_buf(),
            out,
            announced: header.count,
            written: 0,
            variables: header.variable_names.len(),
            buffer: Vec::with_capacity(4096),
            carrying,
        })
    }

    /// Appends one encounter (with no disturbance in a carrying set).
    pub fn write(&mut self, encounter: &Encounter) -> Result<()> {
        self.write_carrying(encounter, None)
    }

    /// Appends one encounter and the disturbance sequence it carries.
    ///
    /// # Errors
    /// [`EncounterError::InvalidParameter`] for a disturbance in a set created without
    /// [`SetWriter::create_carrying`], or one with non-finite values.
    pub fn write_carrying(
        &mut self,
        encounter: &Encounter,
        disturbance: Option<&CarriedDisturbance>,
    ) -> Result<()> {
        if let Some(d) = disturbance {
            let finite = d.command_sds.iter().all(|v| v.is_finite() && *v >= 0.0)
                && d.seconds.iter().flatten().all(|v| v.is_finite());
            if !self.carrying || !finite {
                return Err(EncounterError::InvalidParameter {
                    name: format!("encounter {} disturbance", encounter.id),
                    value: if finite {
                        "a disturbance".into()
                    } else {
                        "non-finite values".into()
                    },
                    expected: "finite values in a set created to carry disturbances".into(),
                });
            }
        }
        if encounter.variables.len() != self.variables {
            return Err(EncounterError::InvalidParameter {
                name: format!("encounter {} variables", encounter.id),
                value: encounter.variables.len().to_string(),
                expected: format!("{} values (one per header variable name)", self.variables),
            });
        }
        self.buffer.clear();
        encode(encounter, &mut self.buffer);
        if self.carrying {
            encode_disturbance(disturbance, &mut self.buffer);
        }
        let io = |e| EncounterError::io(&self.path, e);
        self.out
            .write_all(&(self.buffer.len() as u32).to_le_bytes())
            .map_err(io)?;
        self.out.write_all(&self.buffer).map_err(io)?;
        self.out
            .write_all(&crc32fast::hash(&self.buffer).to_le_bytes())
            .map_err(io)?;
        self.written += 1;
        Ok(())
    }

    /// Number of encounters written so far.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Flushes, checks the count against the header and renames the file into place.
    pub fn finish(self) -> Result<PathBuf> {
        if self.written != self.announced {
            return Err(EncounterError::CountMismatch {
                announced: self.announced,
                written: self.written,
            });
        }
        let path = self.path;
        let temp = self
            .out
            .into_inner()
            .map_err(|e| EncounterError::io(&path, e.into_error()))?;
        temp.as_file()
            .sync_all()
            .map_err(|e| EncounterError::io(&path, e))?;
        make_readable(temp.as_file()).map_err(|e| EncounterError::io(&path, e))?;
        temp.persist(&path)
            .map_err(|e| EncounterError::io(&path, e.error))?;
        Ok(path)
    }
}

/// Gives a finished temporary file the usual permissions (temporary files are created 0600).
pub(crate) fn make_readable(file: &File) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    #[cfg(not(unix))]
    let _ = file;
    Ok(())
}

fn put_f64(buf: &mut Vec<u8>, v: f64) {
    buf.extend_from_slice(&v.to_le_bytes());
}

fn put_u32(buf: &mut Vec<u8>, v: u32) {
    buf.extend_from_slice(&v.to_le_bytes());
}

fn encode(e: &Encounter, buf: &mut Vec<u8>) {
    buf.extend_from_slice(&e.id.to_le_bytes());
    for v in [
        e.weight,
        e.nominal.hmd_ft,
        e.nominal.vmd_ft,
        e.nominal.tca_s,
        e.nominal.rel_heading_rad,
    ] {
        put_f64(buf, v);
    }
    put_u32(buf, e.variables.len() as u32);
    for &v in &e.variables {
        put_f64(buf, v);
    }
    for track in [&e.own, &e.intruder] {
        buf.push(match track.kind {
            AircraftKind::FixedWing => 0,
            AircraftKind::Rotorcraft => 1,
        });
        let s = &track.initial;
        for v in [
            s.x_ft,
            s.y_ft,
            s.h_ft,
            s.ground_speed_fps,
            s.heading_rad,
            s.vertical_rate_fps,
        ] {
            put_f64(buf, v);
        }
        put_u32(buf, track.commands.len() as u32);
        let mut runs: Vec<(u32, &Command)> = Vec::new();
        for c in &track.commands {
            match runs.last_mut() {
                Some((n, last)) if same_bits(last, c) => *n += 1,
                _ => runs.push((1, c)),
            }
        }
        put_u32(buf, runs.len() as u32);
        for (n, c) in runs {
            put_u32(buf, n);
            put_f64(buf, c.accel_fps2);
            put_f64(buf, c.vertical_rate_fps);
            put_f64(buf, c.turn_rate_radps);
        }
    }
}

fn encode_disturbance(d: Option<&CarriedDisturbance>, buf: &mut Vec<u8>) {
    let Some(d) = d else {
        buf.push(0);
        return;
    };
    buf.push(1);
    buf.extend_from_slice(&d.seed.to_le_bytes());
    for &v in &d.command_sds {
        put_f64(buf, v);
    }
    put_u32(buf, d.seconds.len() as u32);
    put_u32(buf, CARRIED_VALUES_PER_SECOND as u32);
    for &v in d.seconds.iter().flatten() {
        put_f64(buf, v);
    }
}

fn same_bits(a: &Command, b: &Command) -> bool {
    a.accel_fps2.to_bits() == b.accel_fps2.to_bits()
        && a.vertical_rate_fps.to_bits() == b.vertical_rate_fps.to_bits()
        && a.turn_rate_radps.to_bits() == b.turn_rate_radps.to_bits()
}

/// Reads an encounter set one encounter at a time (an iterator of `Result<Encounter>`).
pub struct SetReader {
    path: PathBuf,
    input: BufReader<File>,
    header: SetHeader,
    offset: u64,
    read: u64,
    failed: bool,
    buffer: Vec<u8>,
    carrying: bool,
}

impl std::fmt::Debug for SetReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SetReader")
            .field("path", &self.path)
            .field("header", &self.header)
            .field("read", &self.read)
            .finish()
    }
}

impl SetReader {
    /// Opens a set file and reads its header.
    pub fn open(path: &Path) -> Result<Self> {
        let file = File::open(path).map_err(|e| EncounterError::io(path, e))?;
        let mut reader = Self {
            path: path.to_path_buf(),
            input: BufReader::with_capacity(1 << 20, file),
            header: SetHeader::new(
                SetDescription {
                    model: String::new(),
                    parameters: BTreeMap::new(),
                    variable_names: Vec::new(),
                },
                0,
                0,
                0,
            ),
            offset: 0,
            read: 0,
            failed: false,
            buffer: Vec::new(),
            carrying: false,
        };
        let mut magic = [0u8; 8];
        let got = reader.read_up_to(&mut magic)?;
        if got < magic.len() || magic != SET_MAGIC {
            return Err(EncounterError::BadMagic {
                path: path.to_path_buf(),
                found: magic[..got].to_vec(),
                expected: SET_MAGIC.to_vec(),
            });
        }
        let version = reader.read_u32("format version")?;
        if version != SET_FORMAT_VERSION && version != SET_FORMAT_VERSION_CARRYING {
            return Err(EncounterError::UnsupportedVersion {
                path: path.to_path_buf(),
                found: version,
                supported: SET_FORMAT_VERSION_CARRYING,
            });
        }
        reader.carrying = version == SET_FORMAT_VERSION_CARRYING;
        let start = reader.offset;
        let len = reader.read_u32("header length")?;
        if len > MAX_BLOCK_BYTES {
            return Err(reader.corrupt(
                start,
                "header length",
                format!("{len} bytes is implausible"),
            ));
        }
        let mut json = vec![0u8; len as usize];
        reader.read_exact_named(&mut json, "header")?;
        let crc = reader.read_u32("header checksum")?;
        if crc != crc32fast::hash(&json) {
            return Err(reader.corrupt(start, "header", "CRC-32 mismatch".to_string()));
        }
        reader.header = serde_json::from_slice(&json)
            .map_err(|e| reader.corrupt(start + 4, "header JSON", e.to_string()))?;
        Ok(reader)
    }

    /// The set's header.
    pub fn header(&self) -> &SetHeader {
        &self.header
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the set's encounters may carry disturbance sequences (format version 2).
    pub fn carries_disturbances(&self) -> bool {
        self.carrying
    }

    /// The encounters with the disturbance each carries (`None` in a version 1 set).
    pub fn carrying(self) -> impl Iterator<Item = Result<(Encounter, Option<CarriedDisturbance>)>> {
        let mut reader = self;
        std::iter::from_fn(move || {
            if reader.failed {
                return None;
            }
            match reader.next_record() {
                Ok(Some(pair)) => Some(Ok(pair)),
                Ok(None) => None,
                Err(e) => {
                    reader.failed = true;
                    Some(Err(e))
                }
            }
        })
    }

    fn corrupt(&self, offset: u64, what: &str, detail: String) -> EncounterError {
        EncounterError::Corrupt {
            path: self.path.clone(),
            offset,
            what: what.to_string(),
            detail,
        }
    }

    fn read_up_to(&mut self, buf: &mut [u8]) -> Result<usize> {
        let mut got = 0;
        while got < buf.len() {
            match self.input.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(EncounterError::io(&self.path, e)),
            }
        }
        self.offset += got as u64;
        Ok(got)
    }

    fn read_exact_named(&mut self, buf: &mut [u8], what: &str) -> Result<()> {
        let got = self.read_up_to(buf)?;
        if got < buf.len() {
            return Err(EncounterError::Truncated {
                path: self.path.clone(),
                offset: self.offset,
                what: what.to_string(),
            });
        }
        Ok(())
    }

    fn read_u32(&mut self, what: &str) -> Result<u32> {
        let mut b = [0u8; 4];
        self.read_exact_named(&mut b, what)?;
        Ok(u32::from_le_bytes(b))
    }

    fn next_record(&mut self) -> Result<Option<(Encounter, Option<CarriedDisturbance>)>> {
        let start = self.offset;
        if self.read == self.header.count {
            let mut probe = [0u8; 1];
            if self.read_up_to(&mut probe)? > 0 {
                return Err(self.corrupt(
                    start,
                    "end of file",
                    format!(
                        "data after the {} encounters the header announces",
                        self.header.count
                    ),
                ));
            }
            return Ok(None);
        }
        let what = format!("encounter record {} of {}", self.read, self.header.count);
        let len = self.read_u32(&what)?;
        if len > MAX_BLOCK_BYTES {
            return Err(self.corrupt(start, &what, format!("length {len} bytes is implausible")));
        }
        let mut buffer = std::mem::take(&mut self.buffer);
        buffer.resize(len as usize, 0);
        self.read_exact_named(&mut buffer, &what)?;
        let crc = self.read_u32(&what)?;
        if crc != crc32fast::hash(&buffer) {
            return Err(self.corrupt(start, &what, "CRC-32 mismatch".to_string()));
        }
        let (encounter, disturbance) =
            decode(&buffer, self.carrying).map_err(|detail| self.corrupt(start, &what, detail))?;
        if encounter.variables.len() != self.header.variable_names.len() {
            return Err(self.corrupt(
                start,
                &what,
                format!(
                    "{} variables, the header names {}",
                    encounter.variables.len(),
                    self.header.variable_names.len()
                ),
            ));
        }
        self.buffer = buffer;
        self.read += 1;
        Ok(Some((encounter, disturbance)))
    }
}

impl Iterator for SetReader {
    type Item = Result<Encounter>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        match self.next_record() {
            Ok(Some((e, _))) => Some(Ok(e)),
            Ok(None) => None,
            Err(e) => {
                self.failed = true;
                Some(Err(e))
            }
        }
    }
}

struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Cursor<'_> {
    fn take<const N: usize>(&mut self) -> std::result::Result<[u8; N], String> {
        let end = self.at + N;
        let slice = self
            .bytes
            .get(self.at..end)
            .ok_or_else(|| format!("payload ends at byte {} of {}", self.at, self.bytes.len()))?;
        self.at = end;
        Ok(slice.try_into().expect("slice has length N"))
    }
    fn f64(&mut self) -> std::result::Result<f64, String> {
        Ok(f64::from_le_bytes(self.take::<8>()?))
    }
    fn u32(&mut self) -> std::result::Result<u32, String> {
        Ok(u32::from_le_bytes(self.take::<4>()?))
    }
}

type Decoded = (Encounter, Option<CarriedDisturbance>);

fn decode(bytes: &[u8], carrying: bool) -> std::result::Result<Decoded, String> {
    let mut c = Cursor { bytes, at: 0 };
    let id = u64::from_le_bytes(c.take::<8>()?);
    let weight = c.f64()?;
    let nominal = NominalGeometry {
        hmd_ft: c.f64()?,
        vmd_ft: c.f64()?,
        tca_s: c.f64()?,
        rel_heading_rad: c.f64()?,
    };
    let n_vars = c.u32()? as usize;
    if n_vars.saturating_mul(8) > bytes.len() {
        return Err(format!("{n_vars} variables do not fit in the payload"));
    }
    let variables = (0..n_vars)
        .map(|_| c.f64())
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let mut tracks = Vec::with_capacity(2);
    for _ in 0..2 {
        let kind = match c.take::<1>()?[0] {
            0 => AircraftKind::FixedWing,
            1 => AircraftKind::Rotorcraft,
            other => return Err(format!("aircraft kind {other} (expected 0 or 1)")),
        };
        let initial = AircraftState {
            x_ft: c.f64()?,
            y_ft: c.f64()?,
            h_ft: c.f64()?,
            ground_speed_fps: c.f64()?,
            heading_rad: c.f64()?,
            vertical_rate_fps: c.f64()?,
        };
        let n_commands = c.u32()? as usize;
        let n_runs = c.u32()? as usize;
        if n_runs.saturating_mul(28) > bytes.len() || n_commands > 10_000_000 {
            return Err(format!(
                "{n_runs} command runs / {n_commands} commands do not fit in the payload"
            ));
        }
        let mut commands = Vec::with_capacity(n_commands);
        for _ in 0..n_runs {
            let n = c.u32()? as usize;
            let command = Command {
                accel_fps2: c.f64()?,
                vertical_rate_fps: c.f64()?,
                turn_rate_radps: c.f64()?,
            };
            // Checked before expanding: a run length is a u32 from the file, and runs that
            // hold more commands than announced would allocate without bound.
            if n > n_commands - commands.len() {
                return Err(format!(
                    "command runs hold more than the {n_commands} commands the track announces"
                ));
            }
            commands.extend(std::iter::repeat_n(command, n));
        }
        if commands.len() != n_commands {
            return Err(format!(
                "command runs hold {} commands, the track announces {n_commands}",
                commands.len()
            ));
        }
        tracks.push(EncounterTrack {
            kind,
            initial,
            commands,
        });
    }
    let disturbance = if carrying {
        decode_disturbance(&mut c)?
    } else {
        None
    };
    if c.at != bytes.len() {
        return Err(format!(
            "{} unread bytes at the end of the payload",
            bytes.len() - c.at
        ));
    }
    let intruder = tracks.pop().expect("two tracks");
    let own = tracks.pop().expect("two tracks");
    let encounter = Encounter {
        id,
        weight,
        own,
        intruder,
        nominal,
        variables,
    };
    Ok((encounter, disturbance))
}

fn decode_disturbance(
    c: &mut Cursor<'_>,
) -> std::result::Result<Option<CarriedDisturbance>, String> {
    match c.take::<1>()?[0] {
        0 => return Ok(None),
        1 => {}
        other => return Err(format!("disturbance flag {other} (expected 0 or 1)")),
    }
    let seed = u64::from_le_bytes(c.take::<8>()?);
    let command_sds = [c.f64()?, c.f64()?, c.f64()?];
    let n = c.u32()? as usize;
    let per = c.u32()? as usize;
    if per != CARRIED_VALUES_PER_SECOND {
        return Err(format!(
            "{per} disturbance values per second (expected {CARRIED_VALUES_PER_SECOND})"
        ));
    }
    if n.saturating_mul(per * 8) > c.bytes.len() {
        return Err(format!("{n} disturbance seconds do not fit in the payload"));
    }
    let mut seconds = Vec::with_capacity(n);
    for _ in 0..n {
        let mut values = [0.0; CARRIED_VALUES_PER_SECOND];
        for v in values.iter_mut() {
            *v = c.f64()?;
        }
        seconds.push(values);
    }
    if !command_sds.iter().all(|v| v.is_finite() && *v >= 0.0)
        || !seconds.iter().flatten().all(|v| v.is_finite())
    {
        return Err("non-finite disturbance values".into());
    }
    Ok(Some(CarriedDisturbance {
        seed,
        command_sds,
        seconds,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_encounter(id: u64) -> Encounter {
        let cmd = |a: f64| Command {
            accel_fps2: a,
            vertical_rate_fps: -1.5,
            turn_rate_radps: 0.01,
        };
        Encounter {
            id,
            weight: 0.25 + id as f64,
            own: EncounterTrack {
                kind: AircraftKind::FixedWing,
                initial: AircraftState {
                    x_ft: -1.0e4,
                    y_ft: 3.0,
                    h_ft: 5000.0,
                    ground_speed_fps: 200.0,
                    heading_rad: 0.1,
                    vertical_rate_fps: -1.5,
                },
                commands: vec![cmd(0.0), cmd(0.0), cmd(1.0 / 3.0), cmd(0.0)],
            },
            intruder: EncounterTrack {
                kind: AircraftKind::Rotorcraft,
                initial: AircraftState::default(),
                commands: vec![Command::default(); 7],
            },
            nominal: NominalGeometry {
                hmd_ft: 10.0,
                vmd_ft: 20.0,
                tca_s: 40.0,
                rel_heading_rad: -3.0,
            },
            variables: vec![1.0, f64::MIN_POSITIVE],
        }
    }

    fn header(count: u64) -> SetHeader {
        SetHeader::new(
            SetDescription {
                model: "test".into(),
                parameters: BTreeMap::from([("a".to_string(), serde_json::json!(1.5))]),
                variable_names: vec!["x".into(), "y".into()],
            },
            42,
            0,
            count,
        )
    }

    fn write_set(path: &Path, n: u64) {
        let mut w = SetWriter::create(path, &header(n)).unwrap();
        for i in 0..n {
            w.write(&sample_encounter(i)).unwrap();
        }
        w.finish().unwrap();
    }

    #[test]
    fn round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.casxe");
        write_set(&path, 3);
        let reader = SetReader::open(&path).unwrap();
        assert_eq!(reader.header(), &header(3));
        let back: Vec<Encounter> = reader.collect::<Result<_>>().unwrap();
        assert_eq!(back, (0..3).map(sample_encounter).collect::<Vec<_>>());
        // Only the final file remains (the temporary was renamed), readable by others.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            assert_eq!(
                std::fs::metadata(&path).unwrap().permissions().mode() & 0o777,
                0o644
            );
        }
    }

    #[test]
    fn carried_disturbances_round_trip_and_version_one_is_unchanged() {
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain.casxe");
        write_set(&plain, 2);
        let bytes = std::fs::read(&plain).unwrap();
        // A set without disturbances is still version 1 and reads as before.
        assert_eq!(bytes[8..12], SET_FORMAT_VERSION.to_le_bytes());
        let reader = SetReader::open(&plain).unwrap();
        assert!(!reader.carries_disturbances());
        let pairs: Vec<_> = reader.carrying().collect::<Result<_>>().unwrap();
        assert!(pairs.iter().all(|(_, d)| d.is_none()));

        let carried = CarriedDisturbance {
            seed: 17,
            command_sds: [0.5, 5.0, 0.01],
            seconds: (0..4)
                .map(|k| std::array::from_fn(|i| (k * 30 + i) as f64 * -0.1 + 1e-17))
                .collect(),
        };
        let path = dir.path().join("carrying.casxe");
        let mut w = SetWriter::create_carrying(&path, &header(2)).unwrap();
        w.write_carrying(&sample_encounter(0), Some(&carried))
            .unwrap();
        w.write(&sample_encounter(1)).unwrap();
        w.finish().unwrap();
        let reader = SetReader::open(&path).unwrap();
        assert!(reader.carries_disturbances());
        let pairs: Vec<_> = reader.carrying().collect::<Result<_>>().unwrap();
        assert_eq!(pairs[0], (sample_encounter(0), Some(carried.clone())));
        assert_eq!(pairs[1], (sample_encounter(1), None));
        // The plain iterator still yields the encounters.
        let back: Vec<Encounter> = SetReader::open(&path)
            .unwrap()
            .collect::<Result<_>>()
            .unwrap();
        assert_eq!(back, vec![sample_encounter(0), sample_encounter(1)]);

        // A version 1 writer refuses a disturbance; a non-finite one is refused.
        let mut w = SetWriter::create(&dir.path().join("x.casxe"), &header(1)).unwrap();
        assert!(
            w.write_carrying(&sample_encounter(0), Some(&carried))
                .is_err()
        );
        let mut bad = carried.clone();
        bad.seconds[1][3] = f64::NAN;
        let mut w = SetWriter::create_carrying(&dir.path().join("y.casxe"), &header(1)).unwrap();
        assert!(w.write_carrying(&sample_encounter(0), Some(&bad)).is_err());

        // A flipped disturbance byte fails the record's checksum.
        let mut bytes = std::fs::read(&path).unwrap();
        let at = bytes.len() - 200;
        bytes[at] ^= 1;
        std::fs::write(&path, &bytes).unwrap();
        let err = SetReader::open(&path)
            .unwrap()
            .carrying()
            .find_map(|r| r.err())
            .expect("corruption detected");
        assert!(matches!(err, EncounterError::Corrupt { .. }), "{err}");
    }

    #[test]
    fn unfinished_writer_leaves_nothing_and_count_is_checked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.casxe");
        let mut w = SetWriter::create(&path, &header(2)).unwrap();
        w.write(&sample_encounter(0)).unwrap();
        let err = w.finish().unwrap_err();
        assert!(matches!(
            err,
            EncounterError::CountMismatch {
                announced: 2,
                written: 1
            }
        ));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn rejects_bad_magic_version_truncation_and_corruption() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.casxe");
        write_set(&path, 2);
        let good = std::fs::read(&path).unwrap();
        let bad = dir.path().join("bad.casxe");

        std::fs::write(&bad, b"id,weight\n1,2\n").unwrap();
        assert!(matches!(
            SetReader::open(&bad),
            Err(EncounterError::BadMagic { .. })
        ));

        let mut v3 = good.clone();
        v3[8] = 3;
        std::fs::write(&bad, &v3).unwrap();
        assert!(matches!(
            SetReader::open(&bad),
            Err(EncounterError::UnsupportedVersion {
                found: 3,
                supported: 2,
                ..
            })
        ));

        std::fs::write(&bad, &good[..good.len() - 10]).unwrap();
        let results: Vec<Result<Encounter>> = SetReader::open(&bad).unwrap().collect();
        assert_eq!(results.len(), 2);
        assert!(results[0].is_ok());
        let err = results[1].as_ref().unwrap_err().to_string();
        assert!(
            err.contains("truncated") && err.contains("encounter record 1 of 2"),
            "{err}"
        );

        let mut flipped = good.clone();
        let last = flipped.len() - 20;
        flipped[last] ^= 0x40;
        std::fs::write(&bad, &flipped).unwrap();
        let err = SetReader::open(&bad)
            .unwrap()
            .nth(1)
            .unwrap()
            .unwrap_err()
            .to_string();
        assert!(err.contains("CRC-32 mismatch"), "{err}");

        let mut extra = good.clone();
        extra.push(0);
        std::fs::write(&bad, &extra).unwrap();
        let err = SetReader::open(&bad)
            .unwrap()
            .nth(2)
            .unwrap()
            .unwrap_err()
            .to_string();
        assert!(err.contains("data after the 2 encounters"), "{err}");
    }
}
