//! Decoding: PNG, TIFF and `.npy` to gray `f32` (the rules are in the crate docs).
//!
//! The pieces: `limits` (files, not devices; size caps; empty images and sample values),
//! `png_check` (chunk CRCs without decoding), `decode` (the `image` crate's formats, colour to
//! gray), `tiff_direct` (32/64-bit TIFFs) and `npy`.

use std::fs;
use std::path::{Path, PathBuf};

use image::ImageFormat;
use ndarray::{Array2, Array3, Axis};

use crate::{FileKind, IoError, io_err};

mod decode;
mod limits;
mod npy;
mod png_check;
mod tiff_direct;

use decode::{check_format, decode_image, dynamic_to_planes, image_err};
pub(crate) use limits::{check_finite, check_nonempty};
use limits::{check_not_special, read_bytes};
pub use limits::{check_values, read_capped, read_text};
use npy::decode_npy_f32;
pub use npy::read_npy_f64;
pub use png_check::{PngHeader, check_png};
use tiff_direct::decode_tiff_direct;

/// Read an image or a 2-D float array as gray values (see the crate docs for the rules).
///
/// # Errors
/// [`IoError::NotFound`], [`IoError::UnsupportedExtension`], [`IoError::UnsupportedFormat`],
/// [`IoError::Corrupt`], [`IoError::WrongDimensionality`], [`IoError::Empty`],
/// [`IoError::NonFinite`], [`IoError::Io`].
pub fn read_gray(path: impl AsRef<Path>) -> Result<Array2<f32>, IoError> {
    let path = path.as_ref();
    check_not_special(path)?;
    let kind = FileKind::from_path(path)?;
    decode_gray(path, &read_bytes(path)?, kind)
}

/// A photograph as a camera wrote it: its gray values and what its file tells of the camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Photo {
    /// Gray values in `[0, 1]`, as [`read_gray`] reads them.
    pub image: Array2<f32>,
    /// The luminance quantisation table of a JPEG file (natural order), `None` for other
    /// formats ([`crate::jpeg_luma_table`]).
    pub jpeg_table: Option<Vec<u16>>,
}

/// Read a photograph: [`read_gray`]'s image, and for a JPEG its luminance quantisation table.
///
/// # Errors
/// As [`read_gray`].
pub fn read_photo(path: impl AsRef<Path>) -> Result<Photo, IoError> {
    let path = path.as_ref();
    check_not_special(path)?;
    let kind = FileKind::from_path(path)?;
    let bytes = read_bytes(path)?;
    let image = decode_gray(path, &bytes, kind)?;
    let jpeg_table = match kind {
        FileKind::Jpeg => crate::jpeg_luma_table(&bytes),
        _ => None,
    };
    Ok(Photo { image, jpeg_table })
}

/// The `image` crate's format of an image kind (`None` for `.npy`).
fn image_format(kind: FileKind) -> Option<ImageFormat> {
    match kind {
        FileKind::Png => Some(ImageFormat::Png),
        FileKind::Tiff => Some(ImageFormat::Tiff),
        FileKind::Jpeg => Some(ImageFormat::Jpeg),
        FileKind::Npy => None,
    }
}

/// Decode PNG or TIFF bytes (already in memory) to gray values in `[0, 1]`; `name` is only used
/// in error messages.
pub fn decode_gray(
    name: impl AsRef<Path>,
    bytes: &[u8],
    kind: FileKind,
) -> Result<Array2<f32>, IoError> {
    let path = name.as_ref();
    let img = match image_format(kind) {
        Some(format) => decode_image(path, bytes, format)?,
        None => decode_npy_f32(path, bytes)?,
    };
    check_nonempty(path, img.dim())?;
    check_values(path, img.iter().map(|&v| v as f64), img.ncols())?;
    Ok(img)
}

/// Read an image keeping its colour channels apart: `C × H × W` values in `[0, 1]` (`C` = 1 for
/// gray, 3 for colour; alpha dropped), integer samples scaled as in [`read_gray`]. A `.npy` file
/// or a single-channel 32/64-bit TIFF gives one plane. Channel 0 of a gray image equals
/// [`read_gray`]'s result.
///
/// # Errors
/// As [`read_gray`].
pub fn read_planes(path: impl AsRef<Path>) -> Result<Array3<f32>, IoError> {
    let path = path.as_ref();
    check_not_special(path)?;
    let kind = FileKind::from_path(path)?;
    let bytes = read_bytes(path)?;
    let Some(format) = image_format(kind) else {
        return Ok(decode_gray(path, &bytes, kind)?.insert_axis(Axis(0)));
    };
    check_format(path, &bytes, format)?;
    if format == ImageFormat::Png {
        check_png(path, &bytes)?;
    }
    if format == ImageFormat::Tiff
        && let Some(img) = decode_tiff_direct(path, &bytes)?
    {
        check_values(path, img.iter().map(|&v| v as f64), img.ncols())?;
        return Ok(img.insert_axis(Axis(0)));
    }
    let dynimg =
        image::load_from_memory_with_format(&bytes, format).map_err(|e| image_err(path, e))?;
    let planes = dynamic_to_planes(path, dynimg)?;
    check_values(
        path,
        planes.iter().map(|&v| v as f64),
        planes.len_of(Axis(2)) * planes.len_of(Axis(0)),
    )?;
    Ok(planes)
}

/// The size `(rows, cols)` of an image file, read from its header (the pixels are not decoded;
/// a `.npy` file is read whole).
///
/// # Errors
/// As [`read_gray`] for a missing, unsupported or unreadable file.
pub fn image_size(path: impl AsRef<Path>) -> Result<(usize, usize), IoError> {
    let path = path.as_ref();
    let Some(format) = image_format(FileKind::from_path(path)?) else {
        return read_gray(path).map(|a| a.dim());
    };
    let file = fs::File::open(path).map_err(|e| io_err(path, e))?;
    let reader = image::ImageReader::with_format(std::io::BufReader::new(file), format);
    let (w, h) = reader.into_dimensions().map_err(|e| image_err(path, e))?;
    check_nonempty(path, (h as usize, w as usize))?;
    Ok((h as usize, w as usize))
}

/// The image files under `dir` (PNG, TIFF, JPEG by extension, case-insensitive; sub-folders
/// included; hidden files and folders, such as [`crate::write_atomic`]'s temporaries, skipped),
/// as paths relative to `dir` sorted by their UTF-8 text: the same order on every machine.
///
/// # Errors
/// [`IoError::NotFound`] when `dir` does not exist, [`IoError::Io`] when it cannot be listed,
/// [`IoError::UnsupportedFormat`] for a non-UTF-8 file name.
pub fn list_images(dir: impl AsRef<Path>) -> Result<Vec<PathBuf>, IoError> {
    let dir = dir.as_ref();
    let meta = fs::metadata(dir).map_err(|e| io_err(dir, e))?;
    if !meta.is_dir() {
        return Err(IoError::Io {
            path: dir.to_path_buf(),
            source: std::io::Error::other("not a directory"),
        });
    }
    let mut out: Vec<PathBuf> = Vec::new();
    let mut stack: Vec<PathBuf> = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let here = dir.join(&rel);
        for entry in fs::read_dir(&here).map_err(|e| io_err(&here, e))? {
            let entry = entry.map_err(|e| io_err(&here, e))?;
            let name = entry.file_name();
            let Some(name) = name.to_str() else {
                return Err(IoError::UnsupportedFormat {
                    path: entry.path(),
                    detail: "file name is not UTF-8".into(),
                });
            };
            if name.starts_with('.') {
                continue;
            }
            let path = entry.path();
            let meta = fs::metadata(&path).map_err(|e| io_err(&path, e))?;
            if meta.is_dir() {
                stack.push(rel.join(name));
            } else if matches!(
                FileKind::from_path(Path::new(name)),
                Ok(FileKind::Png | FileKind::Tiff | FileKind::Jpeg)
            ) {
                out.push(rel.join(name));
            }
        }
    }
    out.sort_by(|a, b| a.to_string_lossy().cmp(&b.to_string_lossy()));
    Ok(out)
}

/// The files of a `dgmn fit` output directory that describe its camera.
#[derive(Debug, Clone, PartialEq)]
pub struct FitDirFiles {
    /// `ideal.png`.
    pub ideal: Array2<f32>,
    /// The text of `params.toml`.
    pub params: String,
    /// The text of `report.json`.
    pub report: String,
}

/// Read `ideal.png`, `params.toml` and `report.json` of a fit's output directory.
///
/// # Errors
/// A directory that does not exist, a missing or unreadable file (named, with a hint that
/// the directory should be a `dgmn fit --out`).
pub fn read_fit_dir(dir: impl AsRef<Path>) -> Result<FitDirFiles, IoError> {
    let dir = dir.as_ref();
    if !dir.is_dir() {
        return Err(IoError::NotFound {
            path: dir.to_path_buf(),
        });
    }
    let text = |name: &str| -> Result<String, IoError> {
        let p = dir.join(name);
        read_text(&p).map_err(|e| match e {
            IoError::NotFound { path } => IoError::Corrupt {
                path,
                detail: "missing: is this directory the --out of `dgmn fit`?".into(),
            },
            other => other,
        })
    };
    let params = text("params.toml")?;
    let report = text("report.json")?;
    let ideal = read_gray(dir.join("ideal.png"))?;
    // The three must come from one fit (checked after reading, so that a missing file is
    // named as missing first).
    crate::check_fit_set(dir, &["params.toml", "report.json", "ideal.png"])?;
    Ok(FitDirFiles {
        ideal,
        params,
        report,
    })
}
