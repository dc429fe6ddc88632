//! NumPy `.npy` export (format version 1.0), readable by `numpy.load` and Julia's NPZ.jl.

use std::io::{BufWriter, Write};
use std::path::Path;

use super::{destination_dir, for_each_le_block, io_error};
use crate::error::MdpError;

/// The `.npy` header for little-endian f32 in C order: magic, version 1.0, header length, and
/// the dict padded with spaces so that the data starts on a 64-byte boundary.
pub(crate) fn header_f32(shape: &[usize]) -> Vec<u8> {
    header("<f4", shape)
}

/// The `.npy` header for the NumPy type `descr` (e.g. `<f4`, `<i8`) in C order.
pub(crate) fn header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let shape_text = match dims.len() {
        1 => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}");
    // magic (6) + version (2) + header length (2) + dict + '\n' must be a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat(unpadded.div_ceil(64) * 64 - unpadded));
    dict.push('\n');
    let mut out = Vec::with_capacity(10 + dict.len());
    out.extend_from_slice(b"\x93NUMPY");
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// A number type that `.npy` files store little-endian.
pub(crate) trait NpyScalar: bytemuck::Pod {
    /// The NumPy type string.
    const DESCR: &'static str;
    /// The little-endian bytes of one value.
    fn le_bytes(self) -> Vec<u8>;
}

macro_rules! npy_scalar {
    ($t:ty, $descr:literal) => {
        impl NpyScalar for $t {
            const DESCR: &'static str = $descr;
            fn le_bytes(self) -> Vec<u8> {
                self.to_le_bytes().to_vec()
            }
        }
    };
}
npy_scalar!(u32, "<u4");
npy_scalar!(i64, "<i8");
npy_scalar!(f32, "<f4");
npy_scalar!(f64, "<f8");

/// Write `values` with `shape` (C order) to `path`, via a temporary file renamed when complete.
pub(crate) fn write_array<T: NpyScalar>(
    path: &Path,
    shape: &[usize],
    values: &[T],
) -> Result<(), MdpError> {
    let io = io_error(path);
    let expected: usize = shape.iter().product();
    if expected != values.len() {
        return Err(MdpError::InvalidTable {
            reason: format!(
                "npy export: shape {shape:?} holds {expected} values, got {}",
                values.len()
            ),
        });
    }
    let temp = tempfile::NamedTempFile::new_in(destination_dir(path)).map_err(&io)?;
    {
        let mut out = BufWriter::with_capacity(1 << 20, temp.as_file());
        out.write_all(&header(T::DESCR, shape)).map_err(&io)?;
        if cfg!(target_endian = "little") {
            out.write_all(bytemuck::cast_slice(values)).map_err(&io)?;
        } else {
            for &v in values {
                out.write_all(&v.le_bytes()).map_err(&io)?;
            }
        }
        out.flush().map_err(&io)?;
    }
    crate::atomic::check_destination(path).map_err(&io)?;
    temp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// Write `values` with `shape` (C order) to `path`, via a temporary file renamed when complete.
pub(crate) fn write_f32(path: &Path, shape: &[usize], values: &[f32]) -> Result<(), MdpError> {
    let io = io_error(path);
    let expected: usize = shape.iter().product();
    if expected != values.len() {
        return Err(MdpError::InvalidTable {
            reason: format!(
                "npy export: shape {shape:?} holds {expected} values, got {}",
                values.len()
            ),
        });
    }
    let header = header_f32(shape);
    if header.len() - 10 > usize::from(u16::MAX) {
        return Err(MdpError::InvalidTable {
            reason: format!("npy export: shape {shape:?} header too long"),
        });
    }
    let temp = tempfile::NamedTempFile::new_in(destination_dir(path)).map_err(&io)?;
    {
        let mut out = BufWriter::with_capacity(1 << 20, temp.as_file());
        out.write_all(&header).map_err(&io)?;
        let mut result = Ok(());
        for_each_le_block(values, |bytes| {
            if result.is_ok() {
                result = out.write_all(bytes);
            }
        });
        result.map_err(&io)?;
        out.flush().map_err(&io)?;
    }
    crate::atomic::check_destination(path).map_err(&io)?;
    temp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_64_byte_aligned_and_names_the_shape() {
        for shape in [
            vec![3usize],
            vec![2, 5, 7, 3],
            vec![61, 5, 1, 1, 41, 41, 32, 5],
        ] {
            let h = header_f32(&shape);
            assert_eq!(h.len() % 64, 0, "{shape:?}");
            assert_eq!(&h[..8], b"\x93NUMPY\x01\x00");
            assert_eq!(u16::from_le_bytes([h[8], h[9]]) as usize, h.len() - 10);
            assert_eq!(*h.last().unwrap(), b'\n');
            let text = std::str::from_utf8(&h[10..]).unwrap();
            assert!(
                text.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': ("),
                "{text}"
            );
        }
        let h = header_f32(&[3]);
        assert!(
            std::str::from_utf8(&h[10..])
                .unwrap()
                .contains("'shape': (3,)")
        );
        let h = header_f32(&[2, 5]);
        assert!(
            std::str::from_utf8(&h[10..])
                .unwrap()
                .contains("'shape': (2, 5)")
        );
    }
}
