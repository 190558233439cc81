//! PNG, TIFF and JPEG decoded through the `image` crate, and its images converted to gray
//! values or colour planes in `[0, 1]`.

use std::path::Path;

use image::{DynamicImage, ImageError, ImageFormat};
use ndarray::{Array2, Array3};

use super::limits::check_nonempty;
use super::png_check::check_png;
use super::tiff_direct::decode_tiff_direct;
use crate::{IoError, LUMA_WEIGHTS};

pub(super) fn image_err(path: &Path, e: ImageError) -> IoError {
    match e {
        ImageError::Unsupported(u) => IoError::UnsupportedFormat {
            path: path.to_path_buf(),
            detail: u.to_string(),
        },
        ImageError::Limits(l) => IoError::UnsupportedFormat {
            path: path.to_path_buf(),
            detail: l.to_string(),
        },
        ImageError::IoError(io) => IoError::Corrupt {
            path: path.to_path_buf(),
            detail: if io.kind() == std::io::ErrorKind::UnexpectedEof {
                "unexpected end of file (truncated?)".to_string()
            } else {
                io.to_string()
            },
        },
        other => IoError::Corrupt {
            path: path.to_path_buf(),
            detail: other.to_string(),
        },
    }
}

/// A clearer message when the content is another format than the extension says.
pub(super) fn check_format(path: &Path, bytes: &[u8], format: ImageFormat) -> Result<(), IoError> {
    if let Ok(found) = image::guess_format(bytes)
        && found != format
    {
        return Err(IoError::Corrupt {
            path: path.to_path_buf(),
            detail: format!(
                "the extension says {} but the content looks like {}",
                format_name(format),
                format_name(found)
            ),
        });
    }
    Ok(())
}

pub(super) fn decode_image(
    path: &Path,
    bytes: &[u8],
    format: ImageFormat,
) -> Result<Array2<f32>, IoError> {
    check_format(path, bytes, format)?;
    if format == ImageFormat::Png {
        check_png(path, bytes)?;
    }
    if format == ImageFormat::Tiff
        && let Some(img) = decode_tiff_direct(path, bytes)?
    {
        return Ok(img);
    }
    let dynimg =
        image::load_from_memory_with_format(bytes, format).map_err(|e| image_err(path, e))?;
    dynamic_to_gray(path, dynimg)
}

fn format_name(f: ImageFormat) -> &'static str {
    f.extensions_str().first().copied().unwrap_or("unknown")
}

fn luma(r: f64, g: f64, b: f64) -> f64 {
    LUMA_WEIGHTS[0] * r + LUMA_WEIGHTS[1] * g + LUMA_WEIGHTS[2] * b
}

/// Convert a decoded image to gray values in `[0, 1]` (integer samples scaled by `2^bits − 1`,
/// colour by [`LUMA_WEIGHTS`], alpha ignored).
fn dynamic_to_gray(path: &Path, img: DynamicImage) -> Result<Array2<f32>, IoError> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    check_nonempty(path, (h, w))?;
    let vec: Vec<f32> = match img {
        DynamicImage::ImageLuma8(b) => b.into_raw().iter().map(|&v| v as f32 / 255.0).collect(),
        DynamicImage::ImageLumaA8(b) => b
            .into_raw()
            .chunks_exact(2)
            .map(|p| p[0] as f32 / 255.0)
            .collect(),
        DynamicImage::ImageLuma16(b) => b.into_raw().iter().map(|&v| v as f32 / 65535.0).collect(),
        DynamicImage::ImageLumaA16(b) => b
            .into_raw()
            .chunks_exact(2)
            .map(|p| p[0] as f32 / 65535.0)
            .collect(),
        DynamicImage::ImageRgb8(b) => rgb_to_gray(&b.into_raw(), 3, 255.0),
        DynamicImage::ImageRgba8(b) => rgb_to_gray(&b.into_raw(), 4, 255.0),
        DynamicImage::ImageRgb16(b) => rgb_to_gray(&b.into_raw(), 3, 65535.0),
        DynamicImage::ImageRgba16(b) => rgb_to_gray(&b.into_raw(), 4, 65535.0),
        DynamicImage::ImageRgb32F(b) => rgb_to_gray(&b.into_raw(), 3, 1.0),
        DynamicImage::ImageRgba32F(b) => rgb_to_gray(&b.into_raw(), 4, 1.0),
        other => {
            return Err(IoError::UnsupportedFormat {
                path: path.to_path_buf(),
                detail: format!("sample layout {:?}", other.color()),
            });
        }
    };
    Array2::from_shape_vec((h, w), vec).map_err(|e| IoError::Corrupt {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })
}

/// Convert a decoded image to `C × H × W` planes in `[0, 1]` (alpha dropped).
pub(super) fn dynamic_to_planes(path: &Path, img: DynamicImage) -> Result<Array3<f32>, IoError> {
    let (w, h) = (img.width() as usize, img.height() as usize);
    check_nonempty(path, (h, w))?;
    fn planes<T: Copy + Into<f64>>(
        raw: &[T],
        (h, w): (usize, usize),
        stride: usize,
        keep: usize,
        max: f64,
    ) -> Array3<f32> {
        Array3::from_shape_fn((keep, h, w), |(c, r, col)| {
            let v: f64 = raw[(r * w + col) * stride + c].into();
            (v / max) as f32
        })
    }
    let hw = (h, w);
    Ok(match img {
        DynamicImage::ImageLuma8(b) => planes(&b.into_raw(), hw, 1, 1, 255.0),
        DynamicImage::ImageLumaA8(b) => planes(&b.into_raw(), hw, 2, 1, 255.0),
        DynamicImage::ImageLuma16(b) => planes(&b.into_raw(), hw, 1, 1, 65535.0),
        DynamicImage::ImageLumaA16(b) => planes(&b.into_raw(), hw, 2, 1, 65535.0),
        DynamicImage::ImageRgb8(b) => planes(&b.into_raw(), hw, 3, 3, 255.0),
        DynamicImage::ImageRgba8(b) => planes(&b.into_raw(), hw, 4, 3, 255.0),
        DynamicImage::ImageRgb16(b) => planes(&b.into_raw(), hw, 3, 3, 65535.0),
        DynamicImage::ImageRgba16(b) => planes(&b.into_raw(), hw, 4, 3, 65535.0),
        DynamicImage::ImageRgb32F(b) => planes(&b.into_raw(), hw, 3, 3, 1.0),
        DynamicImage::ImageRgba32F(b) => planes(&b.into_raw(), hw, 4, 3, 1.0),
        other => {
            return Err(IoError::UnsupportedFormat {
                path: path.to_path_buf(),
                detail: format!("sample layout {:?}", other.color()),
            });
        }
    })
}

fn rgb_to_gray<T: Copy + Into<f64>>(raw: &[T], channels: usize, max: f64) -> Vec<f32> {
    raw.chunks_exact(channels)
        .map(|p| {
            let y = luma(p[0].into(), p[1].into(), p[2].into()) / max;
            // The weights sum to 1 up to rounding: keep gray stored as RGB exactly in range.
            if max > 1.0 {
                y.clamp(0.0, 1.0) as f32
            } else {
                y as f32
            }
        })
        .collect()
}
