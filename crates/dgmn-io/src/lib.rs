//! Image and array I/O of the DGMN toolkit: the edge where files come in and go out.
//!
//! Images are `ndarray::Array2<f32>` indexed `[row, col]` with values in `[0, 1]`
//! (1 = bright backlit background, droplets dark).
//!
//! # Reading ([`read_gray`])
//! * **PNG and TIFF**, 8- or 16-bit, gray or colour, with or without alpha. Integer samples are
//!   scaled to `[0, 1]` by dividing by `2^bits − 1` (255 or 65535). Float TIFFs are taken as
//!   they are (non-finite values are rejected).
//! * **JPEG** (`.jpg`, `.jpeg`; read only: the sharp photographs of public image sets), 8-bit
//!   gray or colour, by the same rules.
//! * [`read_planes`] keeps the colour channels apart (`C × H × W`, alpha dropped) instead of
//!   converting to gray; [`list_images`] lists the readable images under a folder in a fixed
//!   order and [`image_size`] reads an image's size from its header.
//! * **Colour → gray** uses the Rec. 709 / sRGB luma weights on the stored (gamma-encoded)
//!   values, `Y = 0.2126 R + 0.7152 G + 0.0722 B` ([`LUMA_WEIGHTS`]), the same weights as the
//!   `image` crate and scikit-image's `rgb2gray` (to 1e-4). An alpha channel is ignored
//!   (droplet photographs are opaque).
//! * **`.npy`**: 2-D `float32` or `float64` arrays (C or Fortran order), values taken as they
//!   are (no scaling, no clamping); NaN or ±inf are rejected with the position of the first one.
//!
//! # Writing
//! * [`write_gray`] dispatches on the extension: `.png` and `.tif`/`.tiff` are quantised to 8 or
//!   16 bits ([`BitDepth`]) after clamping to `[0, 1]` and rounding to nearest; `.npy` stores the
//!   `f32` values as they are.
//! * [`encode_png`] / [`encode_png_into`] encode to memory with settings chosen for speed
//!   (the dataset generator writes thousands of images per second; see [`PngCompression`]).
//! * Every file is written with [`write_atomic`]: a temporary name in the same directory, then a
//!   rename, so a killed process never leaves a half-written file under the final name.
//!   Temporary names start with `.` and end with `.tmp` (see [`is_temporary_name`]).
//!
//! Errors ([`IoError`]) name the file and the problem.

use std::fs;
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::codecs::tiff::TiffEncoder;
use image::{DynamicImage, ExtendedColorType, ImageEncoder, ImageError, ImageFormat};
use ndarray::{Array2, Array3, ArrayD, Axis, Ix2};
use ndarray_npy::{ReadNpyError, ReadNpyExt, WriteNpyExt};

/// Luma weights (R, G, B) used to convert colour images to gray: Rec. 709 / sRGB primaries,
/// applied to the stored (gamma-encoded) values.
pub const LUMA_WEIGHTS: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Row filter of [`encode_png`]: `Sub` (difference to the left neighbour) suits the smooth,
/// mostly flat droplet images and costs one subtraction per byte, unlike `Adaptive`, which tries
/// all five filters on every row (measured 2× slower for ≤ 10 % smaller files).
pub const PNG_FILTER: FilterType = FilterType::Sub;

/// Mean absolute difference between horizontal neighbours, in 16-bit sample units, above which
/// [`PngCompression::Auto`] stores 16-bit data without deflate. Measured on 230×230 droplet
/// images (`cargo run --release -p dgmn-io --example png_settings`): with the DGMN noise
/// (σ ≥ 0.009, mean |Δ| ≳ 700) the fast deflater saves at most ~5 % of the size at 3–6× the
/// time of storing, and nothing at all at σ = 0.02; below the limit (sharp ideals, blur
/// without noise) it saves 55–97 %.
pub const INCOMPRESSIBLE_MEAN_DIFF_16: f32 = 512.0;

/// Deflate strategy of the PNG encoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum PngCompression {
    /// The `png` crate's fast (`fdeflate`) compressor, except for 16-bit images whose sampled
    /// neighbour differences exceed [`INCOMPRESSIBLE_MEAN_DIFF_16`] (noisy degraded images),
    /// which are stored: the fastest choice at a size within ~5 % of deflating them.
    #[default]
    Auto,
    /// Always the fast (`fdeflate`) compressor.
    Fast,
    /// No compression (stored deflate blocks): largest files, fastest.
    Stored,
    /// The best (slow) zlib level, for files that are written once and kept.
    Best,
}

/// Sample depth of integer image files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum BitDepth {
    /// 8 bits per sample (0–255).
    Eight,
    /// 16 bits per sample (0–65535).
    #[default]
    Sixteen,
}

impl BitDepth {
    /// The largest sample value, `2^bits − 1`.
    pub fn max_value(self) -> u32 {
        match self {
            BitDepth::Eight => 255,
            BitDepth::Sixteen => 65535,
        }
    }
}

impl std::str::FromStr for BitDepth {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "8" => Ok(BitDepth::Eight),
            "16" => Ok(BitDepth::Sixteen),
            other => Err(format!("bit depth must be 8 or 16, got {other:?}")),
        }
    }
}

impl std::fmt::Display for BitDepth {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BitDepth::Eight => write!(f, "8"),
            BitDepth::Sixteen => write!(f, "16"),
        }
    }
}

/// Errors of this crate. Each names the file (where there is one) and the problem.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file does not exist.
    #[error("{}: no such file", path.display())]
    NotFound {
        /// The file.
        path: PathBuf,
    },
    /// An operating-system error while reading or writing.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The extension is not one this crate reads or writes.
    #[error("{}: unsupported file extension {ext:?} (reads .png, .tif, .tiff, .jpg, .jpeg, .npy; writes .png, .tif, .tiff, .npy)", path.display())]
    UnsupportedExtension {
        /// The file.
        path: PathBuf,
        /// The extension found (empty when there is none).
        ext: String,
    },
    /// The file is of a kind or a sample type this crate does not handle.
    #[error("{}: unsupported format: {detail}", path.display())]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
        /// What is not supported.
        detail: String,
    },
    /// The file could not be decoded (truncated, damaged, or not what its extension says).
    #[error("{}: corrupt or unreadable data: {detail}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
    /// A `.npy` array that is not 2-D.
    #[error("{}: expected a 2-D array, found {ndim} dimension(s) (shape {shape:?})", path.display())]
    WrongDimensionality {
        /// The file.
        path: PathBuf,
        /// Number of dimensions found.
        ndim: usize,
        /// Shape found.
        shape: Vec<usize>,
    },
    /// An image or array with zero rows or columns.
    #[error("{}: empty image ({rows}×{cols})", path.display())]
    Empty {
        /// The file (`<memory>` for in-memory encoding).
        path: PathBuf,
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// A NaN or infinite value.
    #[error("{}: non-finite value {value} at [{row}, {col}]", path.display())]
    NonFinite {
        /// The file (`<memory>` for in-memory encoding).
        path: PathBuf,
        /// Row of the first non-finite value.
        row: usize,
        /// Column of the first non-finite value.
        col: usize,
        /// The value.
        value: f64,
    },
    /// Encoding failed, or the arguments of an encoder do not fit together.
    #[error("{}: cannot encode: {detail}", path.display())]
    Encode {
        /// The file (`<memory>` for in-memory encoding).
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
}

fn memory_path() -> PathBuf {
    PathBuf::from("<memory>")
}

fn io_err(path: &Path, source: std::io::Error) -> IoError {
    if source.kind() == std::io::ErrorKind::NotFound {
        IoError::NotFound {
            path: path.to_path_buf(),
        }
    } else {
        IoError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The file kinds this crate reads and writes, decided by extension (case-insensitive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    /// `.png`
    Png,
    /// `.tif` or `.tiff`
    Tiff,
    /// `.npy`
    Npy,
    /// `.jpg` or `.jpeg` (read only).
    Jpeg,
}

impl FileKind {
    /// The kind of `path` from its extension.
    pub fn from_path(path: &Path) -> Result<FileKind, IoError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            "png" => Ok(FileKind::Png),
            "tif" | "tiff" => Ok(FileKind::Tiff),
            "npy" => Ok(FileKind::Npy),
            "jpg" | "jpeg" => Ok(FileKind::Jpeg),
            _ => Err(IoError::UnsupportedExtension {
                path: path.to_path_buf(),
                ext,
            }),
        }
    }
}

// ------------------------------------------------------------------------------------------
// Reading
// ------------------------------------------------------------------------------------------

/// Read an image or a 2-D float array as gray values (see the crate docs for the rules).
///
/// # Errors
/// [`IoError::NotFound`], [`IoError::UnsupportedExtension`], [`IoError::UnsupportedFormat`],
/// [`IoError::Corrupt`], [`IoError::WrongDimensionality`], [`IoError::Empty`],
/// [`IoError::NonFinite`], [`IoError::Io`].
pub fn read_gray(path: impl AsRef<Path>) -> Result<Array2<f32>, IoError> {
    let path = path.as_ref();
    let kind = FileKind::from_path(path)?;
    let bytes = fs::read(path).map_err(|e| io_err(path, e))?;
    let img = match kind {
        FileKind::Png => decode_image(path, &bytes, ImageFormat::Png)?,
        FileKind::Tiff => decode_image(path, &bytes, ImageFormat::Tiff)?,
        FileKind::Jpeg => decode_image(path, &bytes, ImageFormat::Jpeg)?,
        FileKind::Npy => decode_npy_f32(path, &bytes)?,
    };
    check_nonempty(path, img.dim())?;
    check_finite(path, img.iter().map(|&v| v as f64), img.ncols())?;
    Ok(img)
}

/// Decode PNG or TIFF bytes (already in memory) to gray values in `[0, 1]`; `name` is only used
/// in error messages.
pub fn decode_gray(
    name: impl AsRef<Path>,
    bytes: &[u8],
    kind: FileKind,
) -> Result<Array2<f32>, IoError> {
    let path = name.as_ref();
    let img = match kind {
        FileKind::Png => decode_image(path, bytes, ImageFormat::Png)?,
        FileKind::Tiff => decode_image(path, bytes, ImageFormat::Tiff)?,
        FileKind::Jpeg => decode_image(path, bytes, ImageFormat::Jpeg)?,
        FileKind::Npy => decode_npy_f32(path, bytes)?,
    };
    check_nonempty(path, img.dim())?;
    check_finite(path, img.iter().map(|&v| v as f64), img.ncols())?;
    Ok(img)
}

/// Read an image keeping its colour channels apart: `C × H × W` values in `[0, 1]` (`C` = 1 for
/// gray, 3 for colour; alpha dropped), integer samples scaled as in [`read_gray`]. A `.npy` file
/// gives one plane. Channel 0 of a gray image equals [`read_gray`]'s result.
///
/// # Errors
/// As [`read_gray`].
pub fn read_planes(path: impl AsRef<Path>) -> Result<Array3<f32>, IoError> {
    let path = path.as_ref();
    let kind = FileKind::from_path(path)?;
    let bytes = fs::read(path).map_err(|e| io_err(path, e))?;
    let format = match kind {
        FileKind::Png => ImageFormat::Png,
        FileKind::Tiff => ImageFormat::Tiff,
        FileKind::Jpeg => ImageFormat::Jpeg,
        FileKind::Npy => {
            let img = decode_npy_f32(path, &bytes)?;
            check_nonempty(path, img.dim())?;
            check_finite(path, img.iter().map(|&v| v as f64), img.ncols())?;
            return Ok(img.insert_axis(Axis(0)));
        }
    };
    check_format(path, &bytes, format)?;
    let dynimg =
        image::load_from_memory_with_format(&bytes, format).map_err(|e| image_err(path, e))?;
    let planes = dynamic_to_planes(path, dynimg)?;
    check_finite(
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
    let format = match FileKind::from_path(path)? {
        FileKind::Png => ImageFormat::Png,
        FileKind::Tiff => ImageFormat::Tiff,
        FileKind::Jpeg => ImageFormat::Jpeg,
        FileKind::Npy => return read_gray(path).map(|a| a.dim()),
    };
    let file = fs::File::open(path).map_err(|e| io_err(path, e))?;
    let reader = image::ImageReader::with_format(std::io::BufReader::new(file), format);
    let (w, h) = reader.into_dimensions().map_err(|e| image_err(path, e))?;
    check_nonempty(path, (h as usize, w as usize))?;
    Ok((h as usize, w as usize))
}

/// The image files under `dir` (PNG, TIFF, JPEG by extension, case-insensitive; sub-folders
/// included; hidden files and folders, such as [`write_atomic`]'s temporaries, skipped), as
/// paths relative to `dir` sorted by their UTF-8 text: the same order on every machine.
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

/// Read a 2-D `float64` or `float32` `.npy` array as `f64` (e.g. a kernel written by
/// [`write_npy_f64`]). Values are taken as they are; NaN/inf are rejected.
pub fn read_npy_f64(path: impl AsRef<Path>) -> Result<Array2<f64>, IoError> {
    let path = path.as_ref();
    let bytes = fs::read(path).map_err(|e| io_err(path, e))?;
    let arr = match ArrayD::<f64>::read_npy(&bytes[..]) {
        Ok(a) => a,
        Err(ReadNpyError::WrongDescriptor(_)) => ArrayD::<f32>::read_npy(&bytes[..])
            .map_err(|e| npy_err(path, e))?
            .mapv(f64::from),
        Err(e) => return Err(npy_err(path, e)),
    };
    let arr = into_2d(path, arr)?;
    check_nonempty(path, arr.dim())?;
    check_finite(path, arr.iter().copied(), arr.ncols())?;
    Ok(arr)
}

fn check_nonempty(path: &Path, (rows, cols): (usize, usize)) -> Result<(), IoError> {
    if rows == 0 || cols == 0 {
        return Err(IoError::Empty {
            path: path.to_path_buf(),
            rows,
            cols,
        });
    }
    Ok(())
}

fn check_finite(
    path: &Path,
    values: impl Iterator<Item = f64>,
    ncols: usize,
) -> Result<(), IoError> {
    for (i, v) in values.enumerate() {
        if !v.is_finite() {
            return Err(IoError::NonFinite {
                path: path.to_path_buf(),
                row: i / ncols.max(1),
                col: i % ncols.max(1),
                value: v,
            });
        }
    }
    Ok(())
}

fn image_err(path: &Path, e: ImageError) -> IoError {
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
fn check_format(path: &Path, bytes: &[u8], format: ImageFormat) -> Result<(), IoError> {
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

fn decode_image(path: &Path, bytes: &[u8], format: ImageFormat) -> Result<Array2<f32>, IoError> {
    check_format(path, bytes, format)?;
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
fn dynamic_to_planes(path: &Path, img: DynamicImage) -> Result<Array3<f32>, IoError> {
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

fn decode_npy_f32(path: &Path, bytes: &[u8]) -> Result<Array2<f32>, IoError> {
    let arr = match ArrayD::<f32>::read_npy(bytes) {
        Ok(a) => a,
        Err(ReadNpyError::WrongDescriptor(_)) => {
            let a64 = ArrayD::<f64>::read_npy(bytes).map_err(|e| npy_err(path, e))?;
            let a64 = into_2d(path, a64)?;
            check_nonempty(path, a64.dim())?;
            check_finite(path, a64.iter().copied(), a64.ncols())?;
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

// ------------------------------------------------------------------------------------------
// Writing
// ------------------------------------------------------------------------------------------

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Whether a file name is one of [`write_atomic`]'s temporary names (`.<name>.<pid>-<n>.tmp`),
/// so that a resuming job can ignore or delete leftovers of a killed run.
pub fn is_temporary_name(file_name: &str) -> bool {
    file_name.starts_with('.') && file_name.ends_with(".tmp")
}

/// Write `bytes` to `path` atomically: write a temporary file in the same directory, then rename
/// it over `path`. Readers never see a partial file under `path`. No `fsync` (fast; a power cut
/// may lose the data but not leave it half-written under the final name on journalled file
/// systems); use [`write_atomic_synced`] for that.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_impl(path.as_ref(), bytes, false)
}

/// As [`write_atomic`], but `fsync`s the temporary file before the rename.
pub fn write_atomic_synced(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_impl(path.as_ref(), bytes, true)
}

fn write_atomic_impl(path: &Path, bytes: &[u8], sync: bool) -> Result<(), IoError> {
    let file_name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| IoError::Encode {
            path: path.to_path_buf(),
            detail: "the path has no (UTF-8) file name".into(),
        })?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(".{file_name}.{}-{n}.tmp", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        if sync {
            f.sync_all()?;
        }
        drop(f);
        fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&tmp);
        return Err(if e.kind() == std::io::ErrorKind::NotFound {
            IoError::Io {
                path: path.to_path_buf(),
                source: std::io::Error::new(
                    e.kind(),
                    format!("cannot create the file (does {} exist?)", dir.display()),
                ),
            }
        } else {
            io_err(path, e)
        });
    }
    Ok(())
}

fn check_image(path: &Path, img: &Array2<f32>) -> Result<(), IoError> {
    check_nonempty(path, img.dim())?;
    // A branch-free pass first (an exponent of all ones is NaN or ±inf; vectorised), the
    // element-wise search that names the pixel only when it finds one.
    let any_non_finite = match img.as_slice() {
        Some(s) => s
            .iter()
            .fold(false, |acc, v| acc | (v.to_bits() & 0x7f80_0000 == 0x7f80_0000)),
        None => true,
    };
    if !any_non_finite {
        return Ok(());
    }
    check_finite(path, img.iter().map(|&v| v as f64), img.ncols())
}

/// Quantise one value: clamp to `[0, 1]`, scale by `max`, round to nearest (half up).
///
/// The value `v·max + 0.5` is non-negative, so truncating it (`as`) is its floor: exactly the
/// same result as `.floor()`, without the libm call that `f32::floor` compiles to on baseline
/// x86-64 (a stored 16-bit 230×230 encode went from 225 to 199 µs).
#[inline]
fn quantise(v: f32, max: f32) -> f32 {
    ((v.clamp(0.0, 1.0) * max + 0.5) as u32) as f32
}

/// Fill `samples` with the quantised image in native-endian byte order (what the `image`
/// encoders take).
fn quantise_into(img: &Array2<f32>, depth: BitDepth, samples: &mut Vec<u8>) {
    samples.clear();
    let width = match depth {
        BitDepth::Eight => 1,
        BitDepth::Sixteen => 2,
    };
    samples.resize(img.len() * width, 0);
    // Into a pre-sized buffer, one contiguous pass when the image is (vectorised; the
    // `extend` of one sample at a time that this replaced cost 3× more).
    match (img.as_slice(), depth) {
        (Some(src), BitDepth::Eight) => {
            for (d, &v) in samples.iter_mut().zip(src) {
                *d = quantise(v, 255.0) as u8;
            }
        }
        (Some(src), BitDepth::Sixteen) => {
            for (d, &v) in samples.chunks_exact_mut(2).zip(src) {
                d.copy_from_slice(&(quantise(v, 65535.0) as u16).to_ne_bytes());
            }
        }
        (None, BitDepth::Eight) => {
            for (d, &v) in samples.iter_mut().zip(img.iter()) {
                *d = quantise(v, 255.0) as u8;
            }
        }
        (None, BitDepth::Sixteen) => {
            for (d, &v) in samples.chunks_exact_mut(2).zip(img.iter()) {
                d.copy_from_slice(&(quantise(v, 65535.0) as u16).to_ne_bytes());
            }
        }
    }
}

fn color_type(depth: BitDepth) -> ExtendedColorType {
    match depth {
        BitDepth::Eight => ExtendedColorType::L8,
        BitDepth::Sixteen => ExtendedColorType::L16,
    }
}

/// Encode a gray image as PNG in memory (clamped to `[0, 1]`, rounded to `depth`), with the
/// fast settings ([`PngCompression::Auto`], filter [`PNG_FILTER`]).
///
/// # Errors
/// [`IoError::Empty`] and [`IoError::NonFinite`] (NaN/inf pixels), [`IoError::Encode`].
pub fn encode_png(img: &Array2<f32>, depth: BitDepth) -> Result<Vec<u8>, IoError> {
    let mut samples = Vec::new();
    let mut out = Vec::new();
    encode_png_into(img, depth, &mut samples, &mut out)?;
    Ok(out)
}

/// As [`encode_png`], reusing two buffers (`samples`: the quantised pixels; `out`: the PNG
/// bytes, cleared first) so that a loop writing many images does not reallocate.
pub fn encode_png_into(
    img: &Array2<f32>,
    depth: BitDepth,
    samples: &mut Vec<u8>,
    out: &mut Vec<u8>,
) -> Result<(), IoError> {
    encode_png_with(img, depth, PngCompression::Auto, samples, out)
}

/// Mean absolute horizontal difference over every 8th row, in units of one sample step.
fn sampled_mean_diff(img: &Array2<f32>, max: f32) -> f32 {
    let (h, w) = img.dim();
    if w < 2 {
        return 0.0;
    }
    let (mut sum, mut n) = (0.0f32, 0usize);
    for r in (0..h).step_by(8) {
        let row = img.row(r);
        let mut acc = 0.0f32;
        for c in 1..w {
            acc += (row[c].clamp(0.0, 1.0) - row[c - 1].clamp(0.0, 1.0)).abs();
        }
        sum += acc;
        n += w - 1;
    }
    sum / n as f32 * max
}

/// PNG encoding with an explicit deflate strategy (see [`PngCompression`]).
pub fn encode_png_with(
    img: &Array2<f32>,
    depth: BitDepth,
    compression: PngCompression,
    samples: &mut Vec<u8>,
    out: &mut Vec<u8>,
) -> Result<(), IoError> {
    let path = memory_path();
    check_image(&path, img)?;
    let (comp, filter) = match compression {
        PngCompression::Auto => {
            if depth == BitDepth::Sixteen
                && sampled_mean_diff(img, 65535.0) > INCOMPRESSIBLE_MEAN_DIFF_16
            {
                (CompressionType::Uncompressed, FilterType::NoFilter)
            } else {
                (CompressionType::Fast, PNG_FILTER)
            }
        }
        PngCompression::Fast => (CompressionType::Fast, PNG_FILTER),
        PngCompression::Stored => (CompressionType::Uncompressed, FilterType::NoFilter),
        PngCompression::Best => (CompressionType::Best, FilterType::Adaptive),
    };
    quantise_into(img, depth, samples);
    out.clear();
    let (h, w) = img.dim();
    let enc = PngEncoder::new_with_quality(&mut *out, comp, filter);
    enc.write_image(samples, w as u32, h as u32, color_type(depth))
        .map_err(|e| IoError::Encode {
            path,
            detail: e.to_string(),
        })
}

/// Encode a gray image as TIFF in memory (clamped, rounded to `depth`, uncompressed).
pub fn encode_tiff(img: &Array2<f32>, depth: BitDepth) -> Result<Vec<u8>, IoError> {
    let path = memory_path();
    check_image(&path, img)?;
    let mut samples = Vec::new();
    quantise_into(img, depth, &mut samples);
    let (h, w) = img.dim();
    let mut cur = Cursor::new(Vec::new());
    TiffEncoder::new(&mut cur)
        .write_image(&samples, w as u32, h as u32, color_type(depth))
        .map_err(|e| IoError::Encode {
            path,
            detail: e.to_string(),
        })?;
    Ok(cur.into_inner())
}

/// Write a gray image, the format chosen by the extension: `.png` or `.tif`/`.tiff` (clamped to
/// `[0, 1]`, rounded to `depth`), or `.npy` (`float32`, values as they are; `depth` ignored).
/// Written atomically ([`write_atomic`]).
///
/// # Errors
/// [`IoError::UnsupportedExtension`], [`IoError::Empty`], [`IoError::NonFinite`] (NaN/inf pixels
/// are refused for every format), [`IoError::Io`].
pub fn write_gray(
    path: impl AsRef<Path>,
    img: &Array2<f32>,
    depth: BitDepth,
) -> Result<(), IoError> {
    let path = path.as_ref();
    let kind = FileKind::from_path(path)?;
    check_image(path, img)?;
    let with_path = |e: IoError| match e {
        IoError::Encode { detail, .. } => IoError::Encode {
            path: path.to_path_buf(),
            detail,
        },
        other => other,
    };
    let bytes = match kind {
        FileKind::Jpeg => {
            // Lossy: never written (the extension error lists what is).
            return Err(IoError::UnsupportedExtension {
                path: path.to_path_buf(),
                ext: path
                    .extension()
                    .and_then(|e| e.to_str())
                    .unwrap_or("")
                    .to_ascii_lowercase(),
            });
        }
        FileKind::Png => encode_png(img, depth).map_err(with_path)?,
        FileKind::Tiff => encode_tiff(img, depth).map_err(with_path)?,
        FileKind::Npy => {
            let mut buf = Vec::with_capacity(img.len() * 4 + 128);
            img.as_standard_layout()
                .write_npy(&mut buf)
                .map_err(|e| IoError::Encode {
                    path: path.to_path_buf(),
                    detail: e.to_string(),
                })?;
            buf
        }
    };
    write_atomic(path, &bytes)
}

/// Write a 2-D `f64` array (e.g. a kernel) as a `float64` `.npy` file, atomically. Values are
/// written as they are (NaN/inf refused). The extension is not checked.
pub fn write_npy_f64(path: impl AsRef<Path>, arr: &Array2<f64>) -> Result<(), IoError> {
    let path = path.as_ref();
    check_nonempty(path, arr.dim())?;
    check_finite(path, arr.iter().copied(), arr.ncols())?;
    let mut buf = Vec::with_capacity(arr.len() * 8 + 128);
    arr.as_standard_layout()
        .write_npy(&mut buf)
        .map_err(|e| IoError::Encode {
            path: path.to_path_buf(),
            detail: e.to_string(),
        })?;
    write_atomic(path, &buf)
}

/// Encode an 8-bit RGB image (`rgb` is row-major `R, G, B` bytes, `width × height × 3` of
/// them) as PNG in memory.
///
/// # Errors
/// An empty size or a buffer of the wrong length.
pub fn encode_rgb_png(width: u32, height: u32, rgb: &[u8]) -> Result<Vec<u8>, IoError> {
    let here = Path::new("<rgb image>");
    check_nonempty(here, (height as usize, width as usize))?;
    let expected = width as usize * height as usize * 3;
    if rgb.len() != expected {
        return Err(IoError::Encode {
            path: here.to_path_buf(),
            detail: format!(
                "buffer has {} bytes, {width}×{height} RGB needs {expected}",
                rgb.len()
            ),
        });
    }
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Default, FilterType::Adaptive)
        .write_image(rgb, width, height, ExtendedColorType::Rgb8)
        .map_err(|e| IoError::Encode {
            path: here.to_path_buf(),
            detail: e.to_string(),
        })?;
    Ok(out)
}

/// Write an 8-bit RGB image (see [`encode_rgb_png`]) as PNG, atomically (for panels and
/// figures).
///
/// # Errors
/// As [`encode_rgb_png`], and write failures naming the file.
pub fn write_rgb_png(
    path: impl AsRef<Path>,
    width: u32,
    height: u32,
    rgb: &[u8],
) -> Result<(), IoError> {
    let path = path.as_ref();
    let out = encode_rgb_png(width, height, rgb).map_err(|e| match e {
        IoError::Encode { detail, .. } => IoError::Encode {
            path: path.to_path_buf(),
            detail,
        },
        other => other,
    })?;
    write_atomic(path, &out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantise_rounds_and_clamps() {
        assert_eq!(quantise(-0.3, 255.0), 0.0);
        assert_eq!(quantise(1.7, 255.0), 255.0);
        assert_eq!(quantise(0.5, 255.0), 128.0);
        assert_eq!(quantise(0.4 / 255.0, 255.0), 0.0);
        assert_eq!(quantise(0.6 / 255.0, 255.0), 1.0);
        // Truncation equals floor for every representable step, at both depths.
        for max in [255.0f32, 65535.0] {
            for i in 0..=200_000u32 {
                let v = i as f32 / 200_000.0;
                assert_eq!(quantise(v, max), (v * max + 0.5).floor(), "{v} {max}");
            }
        }
    }

    #[test]
    fn luma_weights_sum_to_one() {
        assert!((LUMA_WEIGHTS.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn temporary_names_are_recognised() {
        assert!(is_temporary_name(".000001.png.123-4.tmp"));
        assert!(!is_temporary_name("000001.png"));
    }
}
