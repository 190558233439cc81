//! `.npy` arrays: 2-D `float32`/`float64`, the header's shape checked against the data and
//! the decoding limit before anything is allocated.

use std::path::Path;

use ndarray::{Array2, ArrayD, Ix2};
use ndarray_npy::{ReadNpyError, ReadNpyExt};

use super::limits::{check_nonempty, check_values, read_capped};
use crate::{IoError, MAX_DECODE_BYTES, MAX_FILE_BYTES, io_err};

/// Read a 2-D `float64` or `float32` `.npy` array as `f64` (e.g. a kernel written by
/// [`crate::write_npy_f64`]). Values are taken as they are; NaN/inf are rejected.
pub fn read_npy_f64(path: impl AsRef<Path>) -> Result<Array2<f64>, IoError> {
    let path = path.as_ref();
    let bytes = read_capped(path, MAX_FILE_BYTES)?;
    check_npy_size(path, &bytes)?;
    let arr = match ArrayD::<f64>::read_npy(&bytes[..]) {
        Ok(a) => a,
        Err(ReadNpyError::WrongDescriptor(_)) => ArrayD::<f32>::read_npy(&bytes[..])
            .map_err(|e| npy_err(path, e))?
            .mapv(f64::from),
        Err(e) => return Err(npy_err(path, e)),
    };
    let arr = into_2d(path, arr)?;
    check_nonempty(path, arr.dim())?;
    check_values(path, arr.iter().copied(), arr.ncols())?;
    Ok(arr)
}

fn npy_err(path: &Path, e: ReadNpyError) -> IoError {
    match e {
        ReadNpyError::Io(io) => io_err(path, io),
        ReadNpyError::WrongDescriptor(d) => IoError::UnsupportedFormat {
            path: path.to_path_buf(),
            detail: format!("array dtype {d} (only float32 and float64 are read)"),
        },
        ReadNpyError::WrongNdim(_, found) => IoError::WrongDimensionality {
            path: path.to_path_buf(),
            ndim: found,
            shape: vec![],
        },
        other => IoError::Corrupt {
            path: path.to_path_buf(),
            detail: other.to_string(),
        },
    }
}

fn into_2d<A>(path: &Path, arr: ArrayD<A>) -> Result<Array2<A>, IoError>
where
    A: Clone,
{
    if arr.ndim() != 2 {
        return Err(IoError::WrongDimensionality {
            path: path.to_path_buf(),
            ndim: arr.ndim(),
            shape: arr.shape().to_vec(),
        });
    }
    let arr = arr
        .into_dimensionality::<Ix2>()
        .map_err(|e| IoError::Corrupt {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
    if arr.is_standard_layout() {
        Ok(arr)
    } else {
        Ok(arr.as_standard_layout().into_owned())
    }
}

pub(super) fn decode_npy_f32(path: &Path, bytes: &[u8]) -> Result<Array2<f32>, IoError> {
    check_npy_size(path, bytes)?;
    let arr = match ArrayD::<f32>::read_npy(bytes) {
        Ok(a) => a,
        Err(ReadNpyError::WrongDescriptor(_)) => {
            let a64 = ArrayD::<f64>::read_npy(bytes).map_err(|e| npy_err(path, e))?;
            let a64 = into_2d(path, a64)?;
            check_nonempty(path, a64.dim())?;
            check_values(path, a64.iter().copied(), a64.ncols())?;
            if let Some((i, v)) = a64
                .iter()
                .enumerate()
                .find(|(_, v)| v.abs() > f32::MAX as f64)
            {
                return Err(IoError::UnsupportedFormat {
                    path: path.to_path_buf(),
                    detail: format!(
                        "value {v} at [{}, {}] does not fit in f32",
                        i / a64.ncols(),
                        i % a64.ncols()
                    ),
                });
            }
            return Ok(a64.mapv(|v| v as f32));
        }
        Err(e) => return Err(npy_err(path, e)),
    };
    into_2d(path, arr)
}

/// Check an `.npy` header's shape against the bytes that follow it (and the decoding limit)
/// before anything is allocated: the reader would otherwise trust a header claiming
/// 10^18 elements. Headers it cannot parse are left to the reader, which reports them.
fn check_npy_size(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let Some((item, dims, data_len)) = npy_header_shape(bytes) else {
        return Ok(());
    };
    let count = dims.iter().try_fold(1u64, |a, &d| a.checked_mul(d));
    let needed = count.and_then(|c| c.checked_mul(item));
    let shape = format!("{dims:?}");
    match needed {
        Some(n) if n <= data_len as u64 => {}
        Some(n) => {
            return Err(IoError::Corrupt {
                path: path.to_path_buf(),
                detail: format!(
                    "the header's shape {shape} needs {n} bytes of data, the file holds {data_len} \
                     (truncated?)"
                ),
            });
        }
        None => {
            return Err(IoError::Corrupt {
                path: path.to_path_buf(),
                detail: format!("the header's shape {shape} overflows"),
            });
        }
    }
    // 4-byte floats are what we keep in memory.
    let kept = count.unwrap_or(u64::MAX).saturating_mul(8);
    if kept > MAX_DECODE_BYTES * 2 {
        return Err(IoError::UnsupportedFormat {
            path: path.to_path_buf(),
            detail: format!("an array of shape {shape} is above the decoding limit of 1 GiB"),
        });
    }
    Ok(())
}

/// `(item size, shape, data length)` of an `.npy` header, if it parses.
fn npy_header_shape(bytes: &[u8]) -> Option<(u64, Vec<u64>, usize)> {
    let rest = bytes.strip_prefix(b"\x93NUMPY")?;
    let (&major, rest) = rest.split_first()?;
    let (_, rest) = rest.split_first()?;
    let (len, rest) = match major {
        1 => {
            let (l, r) = rest.split_at_checked(2)?;
            (u16::from_le_bytes([l[0], l[1]]) as usize, r)
        }
        2 | 3 => {
            let (l, r) = rest.split_at_checked(4)?;
            (u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as usize, r)
        }
        _ => return None,
    };
    let (header, data) = rest.split_at_checked(len)?;
    let header = std::str::from_utf8(header).ok()?;
    let descr_at = header.find("'descr'")?;
    let d = &header[descr_at + 7..];
    let q1 = d.find('\'')?;
    let d = &d[q1 + 1..];
    let q2 = d.find('\'')?;
    let descr = &d[..q2];
    let digits: String = descr.chars().skip_while(|c| !c.is_ascii_digit()).collect();
    let item: u64 = digits.parse().ok()?;
    let shape_at = header.find("'shape'")?;
    let sh = &header[shape_at + 7..];
    let open = sh.find('(')?;
    let close = sh.find(')')?;
    let inner = sh.get(open + 1..close)?;
    let mut dims = Vec::new();
    for part in inner.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        dims.push(part.trim_end_matches('L').parse::<u64>().ok()?);
    }
    Some((item.max(1), dims, data.len()))
}
