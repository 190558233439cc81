//! Image and array I/O of the DGMN toolkit: the edge where files come in and go out.
//!
//! Images are `ndarray::Array2<f32>` indexed `[row, col]` with values in `[0, 1]`
//! (1 = bright backlit background, droplets dark).
//!
//! # Reading ([`read_gray`])
//! * **PNG and TIFF**, 8- or 16-bit, gray or colour, with or without alpha. Integer samples are
//!   scaled to `[0, 1]` by dividing by `2^bits − 1` (255 or 65535). Float TIFFs (32- or 64-bit
//!   gray, 32-bit RGB/RGBA) are taken as they are (non-finite values are rejected); 32-bit
//!   unsigned gray TIFFs are divided by `2^32 − 1`. Other sample types (signed integers,
//!   16-bit floats, palettes, CMYK) are refused with a message naming the type. Decoding is
//!   bounded: an image whose pixels would need more than [`MAX_DECODE_BYTES`] is refused before
//!   it is decoded (a small "decompression bomb" file cannot take the memory).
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
//! * **Float values** beyond ±[`MAX_ABS_VALUE`] (1e6), in a float TIFF or a `.npy`, are refused
//!   like non-finite ones: finite, but every sum of squares over such an image overflows.
//! * **Files, not devices**: a directory, a device (`/dev/zero`) or a socket is refused before
//!   anything is read; a file (or pipe) is read up to [`MAX_FILE_BYTES`] (1 GiB; text files
//!   [`read_text`]: [`MAX_TEXT_BYTES`], 16 MiB), and a longer one is refused naming the cap.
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

use std::path::{Path, PathBuf};

use image::codecs::png::FilterType;

mod fitset;
mod jpeg;
mod read;
mod write;

pub use fitset::{FIT_SET_FILE, FitSetStatus, begin_fit_set, check_fit_set, finish_fit_set};
pub use jpeg::{ZIGZAG, jpeg_luma_table};
pub use read::{
    FitDirFiles, Photo, PngHeader, check_png, check_values, decode_gray, image_size, list_images,
    read_capped, read_fit_dir, read_gray, read_npy_f64, read_photo, read_planes, read_text,
};
pub use write::{
    AtomicFile, encode_png, encode_png_into, encode_png_with, encode_rgb_png, encode_tiff,
    is_temporary_name, write_atomic, write_atomic_synced, write_gray, write_npy_f64, write_rgb_png,
};

/// The most memory a decoded image may take (512 MiB, the `image` crate's default; about
/// 16k × 16k 16-bit gray pixels).
pub const MAX_DECODE_BYTES: u64 = 512 << 20;

/// The most bytes an image or array file may have (1 GiB, twice [`MAX_DECODE_BYTES`]: room
/// for a `float64` `.npy` at the decoding limit). Reading stops there, so an unbounded input
/// (a pipe that never ends) cannot take the memory.
pub const MAX_FILE_BYTES: u64 = 2 * MAX_DECODE_BYTES;

/// The most bytes a text file (a TOML configuration, parameter or range file) may have:
/// 16 MiB, far above any real one (they are a few hundred bytes to a few MiB).
pub const MAX_TEXT_BYTES: u64 = 16 << 20;

/// The largest magnitude a float sample may have (`1e6`). Images are gray values in `[0, 1]`;
/// floats are taken as they are, but beyond this their squares and sums over an image lose
/// all precision or overflow (a float TIFF at `3e38` made every metric NaN), so such a file is
/// refused with the position of the first such value.
pub const MAX_ABS_VALUE: f64 = 1e6;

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
    /// A finite value beyond [`MAX_ABS_VALUE`].
    #[error("{}: value {value:.3e} at [{row}, {col}] is outside the accepted range ±{:e} (images are gray values in [0, 1]; rescale the data)", path.display(), MAX_ABS_VALUE)]
    OutOfRange {
        /// The file (`<memory>` for in-memory data).
        path: PathBuf,
        /// Row of the first such value.
        row: usize,
        /// Column of the first such value.
        col: usize,
        /// The value.
        value: f64,
    },
    /// The path is a directory, a device or a socket, not a file that can be read.
    #[error("{}: is {what}, not a regular file", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
        /// What it is ("a directory", "a device or socket").
        what: &'static str,
    },
    /// The file has more bytes than the cap for its kind.
    #[error("{}: larger than the limit of {} for this kind of file (reading stopped there)", path.display(), human_bytes(*limit))]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The cap in bytes ([`MAX_FILE_BYTES`], [`MAX_TEXT_BYTES`]).
        limit: u64,
    },
    /// Encoding failed, or the arguments of an encoder do not fit together.
    #[error("{}: cannot encode: {detail}", path.display())]
    Encode {
        /// The file (`<memory>` for in-memory encoding).
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
    /// A fit directory's files do not come from one fit (see [`check_fit_set`]).
    #[error("fit directory {}: {detail}", path.display())]
    MixedFitSet {
        /// The directory.
        path: PathBuf,
        /// Which file and why.
        detail: String,
    },
}

/// `bytes` as `1 GiB`, `16 MiB` or `512 bytes`, for messages.
pub(crate) fn human_bytes(bytes: u64) -> String {
    if bytes >= 1 << 30 && bytes % (1 << 30) == 0 {
        format!("{} GiB", bytes >> 30)
    } else if bytes >= 1 << 20 && bytes % (1 << 20) == 0 {
        format!("{} MiB", bytes >> 20)
    } else {
        format!("{bytes} bytes")
    }
}

pub(crate) fn memory_path() -> PathBuf {
    PathBuf::from("<memory>")
}

pub(crate) fn io_err(path: &Path, source: std::io::Error) -> IoError {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::write::quantise_int;

    fn quantise(v: f32, max: f32) -> f32 {
        quantise_int(v, max) as f32
    }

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
    fn integer_quantiser_equals_the_unsigned_conversion() {
        // Over a spread of all bit patterns (NaN, ±inf, subnormals, huge values included).
        for bits in (0..=u32::MAX)
            .step_by(4099)
            .chain([0x7fc0_0000, 0x7f80_0000, 0xff80_0000])
        {
            let v = f32::from_bits(bits);
            for max in [255.0f32, 65535.0] {
                let want = (v.clamp(0.0, 1.0) * max + 0.5) as u32;
                assert_eq!(
                    crate::write::quantise_int(v, max) as u32,
                    want,
                    "{v:e} {max}"
                );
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
