//! The memory map behind [`super::QTable::open`]: the crate's one `unsafe` block.
#![allow(unsafe_code)]

use std::fs::File;

use memmap2::Mmap;

/// A read-only memory map of a whole table file, and where its f32 payload lies in it.
#[derive(Debug)]
pub(crate) struct MappedValues {
    map: Mmap,
    offset: usize,
    count: usize,
}

impl MappedValues {
    /// Map `file` read-only.
    pub(crate) fn map_file(file: &File) -> std::io::Result<Mmap> {
        // SAFETY (also for the work-directory files of a sharded solve, `crate::sharded`: a
        // step's `values.f64` / `q.f32` are written in place by that step's workers, but a file is
        // mapped only once every shard marker of its step exists, that is after every writer
        // finished and synced; a worker whose marker exists never writes again, and a worker of
        // another shard count is refused before it opens the file): `Mmap::map` is unsafe because the mapped bytes may change (or vanish, SIGBUS)
        // if another process modifies or truncates the file while it is mapped. casx never
        // modifies a table file in place: every write goes to a temporary file that is renamed
        // over the destination, which replaces the directory entry and leaves the mapped inode
        // untouched. A table file edited in place by an outside tool while mapped is documented
        // as unsupported (`QTable::open`).
        unsafe { Mmap::map(file) }
    }

    /// Wrap `map`, whose bytes `offset .. offset + 4 * count` are the little-endian f32 payload.
    /// Returns `None` if that range is out of bounds or not 4-byte aligned in memory.
    pub(crate) fn new(map: Mmap, offset: usize, count: usize) -> Option<Self> {
        let end = offset.checked_add(count.checked_mul(4)?)?;
        let bytes = map.get(offset..end)?;
        bytemuck::try_cast_slice::<u8, f32>(bytes).ok()?;
        Some(Self { map, offset, count })
    }

    /// The whole mapped file.
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.map
    }

    /// The payload as f32 values, without copying (the host must be little-endian: checked by
    /// the caller, which decodes into an owned table otherwise).
    pub(crate) fn values(&self) -> &[f32] {
        // Alignment and bounds were checked in `new`.
        bytemuck::cast_slice(&self.map[self.offset..self.offset + 4 * self.count])
    }
}
