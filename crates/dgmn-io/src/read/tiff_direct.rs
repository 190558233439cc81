//! The TIFFs the `image` crate does not read (single-channel 32/64-bit samples), decoded
//! with the `tiff` crate, and clear refusals of the sample types that are not read.

use std::io::Cursor;
use std::path::Path;

use ndarray::Array2;

use super::limits::check_nonempty;
use crate::{IoError, MAX_DECODE_BYTES};

/// Single-channel TIFFs with 32/64-bit samples, which the `image` crate does not read, and
/// clear refusals of the sample types nobody reads; `None` hands the file to `image`.
pub(super) fn decode_tiff_direct(
    path: &Path,
    bytes: &[u8],
) -> Result<Option<Array2<f32>>, IoError> {
    use tiff::ColorType;
    use tiff::decoder::{Decoder, DecodingResult, Limits};
    let corrupt = |e: tiff::TiffError| IoError::Corrupt {
        path: path.to_path_buf(),
        detail: e.to_string(),
    };
    let Ok(dec) = Decoder::new(Cursor::new(bytes)) else {
        // Let `image` report what is wrong with the header.
        return Ok(None);
    };
    let mut limits = Limits::default();
    limits.decoding_buffer_size = MAX_DECODE_BYTES as usize;
    limits.intermediate_buffer_size = MAX_DECODE_BYTES as usize;
    let mut dec = dec.with_limits(limits);
    let color = match dec.colortype() {
        Ok(c) => c,
        Err(tiff::TiffError::UnsupportedError(u)) => {
            return Err(IoError::UnsupportedFormat {
                path: path.to_path_buf(),
                detail: format!(
                    "TIFF {u} (read are 8/16-bit gray or colour, 32/64-bit float gray)"
                ),
            });
        }
        Err(_) => return Ok(None),
    };
    let sample = dec
        .get_tag_unsigned::<u16>(tiff::tags::Tag::SampleFormat)
        .unwrap_or(1);
    let kind = match sample {
        1 => "unsigned integer",
        2 => "signed integer",
        3 => "floating-point",
        _ => "unknown",
    };
    match color {
        ColorType::Gray(32 | 64) if sample == 1 || sample == 3 => {}
        ColorType::Gray(8 | 16) | ColorType::GrayA(8 | 16) if sample == 1 => return Ok(None),
        ColorType::RGB(8 | 16) | ColorType::RGBA(8 | 16) if sample == 1 => return Ok(None),
        ColorType::RGB(32) | ColorType::RGBA(32) if sample == 3 => return Ok(None),
        other => {
            return Err(IoError::UnsupportedFormat {
                path: path.to_path_buf(),
                detail: format!(
                    "TIFF with {kind} samples, colour type {other:?} (read are 8/16-bit unsigned gray \
                     or colour, 32/64-bit float gray, 32-bit unsigned gray and 32-bit float colour; \
                     convert the image, or save it as .npy)"
                ),
            });
        }
    }
    let (w, h) = dec.dimensions().map_err(corrupt)?;
    let (w, h) = (w as usize, h as usize);
    check_nonempty(path, (h, w))?;
    let img = dec.read_image().map_err(|e| match e {
        tiff::TiffError::LimitsExceeded => IoError::UnsupportedFormat {
            path: path.to_path_buf(),
            detail: format!("a {w}×{h} image is above the decoding limit of 512 MiB"),
        },
        other => corrupt(other),
    })?;
    let vec: Vec<f32> = match img {
        DecodingResult::F32(v) => v,
        DecodingResult::F64(v) => {
            if let Some((i, x)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| x.abs() > f32::MAX as f64)
            {
                return Err(IoError::UnsupportedFormat {
                    path: path.to_path_buf(),
                    detail: format!("value {x} at [{}, {}] does not fit in f32", i / w, i % w),
                });
            }
            v.into_iter().map(|x| x as f32).collect()
        }
        DecodingResult::U32(v) => v
            .into_iter()
            .map(|x| (x as f64 / u32::MAX as f64) as f32)
            .collect(),
        DecodingResult::U64(v) => v
            .into_iter()
            .map(|x| (x as f64 / u64::MAX as f64) as f32)
            .collect(),
        _ => {
            return Err(IoError::UnsupportedFormat {
                path: path.to_path_buf(),
                detail: format!("TIFF sample layout {color:?}"),
            });
        }
    };
    if vec.len() != w * h {
        return Err(IoError::Corrupt {
            path: path.to_path_buf(),
            detail: format!("{} samples for a {w}×{h} image", vec.len()),
        });
    }
    Array2::from_shape_vec((h, w), vec)
        .map(Some)
        .map_err(|e| IoError::Corrupt {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })
}
