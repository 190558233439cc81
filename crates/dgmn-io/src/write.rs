//! Encoding and atomic writing.

use std::fs;
use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::codecs::tiff::TiffEncoder;
use image::{ExtendedColorType, ImageEncoder};
use ndarray::Array2;
use ndarray_npy::WriteNpyExt;

use crate::read::{check_finite, check_nonempty};
use crate::{
    BitDepth, FileKind, INCOMPRESSIBLE_MEAN_DIFF_16, IoError, PNG_FILTER, PngCompression, io_err,
    memory_path,
};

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
    let (dir, tmp) = temporary_for(path)?;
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
        return Err(create_err(path, &dir, e));
    }
    Ok(())
}

/// A file written in pieces and published atomically: the data go to a temporary name in the
/// same directory (as [`write_atomic`]'s), and [`AtomicFile::commit`] renames it over the final
/// name. Dropped without a commit, the temporary is removed. For files too large to build in
/// memory first (the manifest of a large dataset).
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<std::io::BufWriter<fs::File>>,
}

impl std::fmt::Debug for AtomicFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "AtomicFile({})", self.path.display())
    }
}

impl AtomicFile {
    /// Start writing `path`.
    ///
    /// # Errors
    /// [`IoError::Io`] when the temporary cannot be created (missing directory, permissions).
    pub fn create(path: impl AsRef<Path>) -> Result<Self, IoError> {
        let path = path.as_ref().to_path_buf();
        let (dir, tmp) = temporary_for(&path)?;
        let f = fs::File::create(&tmp).map_err(|e| create_err(&path, &dir, e))?;
        Ok(AtomicFile {
            path,
            tmp,
            out: Some(std::io::BufWriter::with_capacity(1 << 16, f)),
        })
    }

    /// Append bytes.
    ///
    /// # Errors
    /// [`IoError::Io`] naming the final path (a full disk, …).
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), IoError> {
        let out = self.out.as_mut().expect("not committed");
        out.write_all(bytes).map_err(|e| io_err(&self.path, e))
    }

    /// Flush and rename the temporary over the final name.
    ///
    /// # Errors
    /// [`IoError::Io`] naming the final path.
    pub fn commit(mut self) -> Result<(), IoError> {
        let out = self.out.take().expect("not committed");
        let r = out.into_inner().map_err(|e| e.into_error()).and_then(|f| {
            drop(f);
            fs::rename(&self.tmp, &self.path)
        });
        r.map_err(|e| io_err(&self.path, e))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.is_some() {
            self.out = None;
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// The directory and a fresh temporary name for `path`.
fn temporary_for(path: &Path) -> Result<(PathBuf, PathBuf), IoError> {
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
    Ok((dir, tmp))
}

fn create_err(path: &Path, dir: &Path, e: std::io::Error) -> IoError {
    if e.kind() == std::io::ErrorKind::NotFound {
        IoError::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(
                e.kind(),
                format!("cannot create the file (does {} exist?)", dir.display()),
            ),
        }
    } else {
        io_err(path, e)
    }
}

fn check_image(path: &Path, img: &Array2<f32>) -> Result<(), IoError> {
    check_nonempty(path, img.dim())?;
    // A branch-free pass first (an exponent of all ones is NaN or ±inf; vectorised), the
    // element-wise search that names the pixel only when it finds one.
    let any_non_finite = match img.as_slice() {
        Some(s) => s.iter().fold(false, |acc, v| {
            acc | (v.to_bits() & 0x7f80_0000 == 0x7f80_0000)
        }),
        None => true,
    };
    if !any_non_finite {
        return Ok(());
    }
    check_finite(path, img.iter().map(|&v| v as f64), img.ncols())
}

/// Quantise one value: clamp to `[0, 1]`, scale by `max`, round to nearest (half up), i.e.
/// `floor(v·max + 0.5)`, which is what truncating `v·max + 0.5` with `as u32` gives; computed
/// without a float-to-integer conversion: `y = v·max + 0.5` lies in `[0.5, max + 0.5]` (NaN
/// clamps to 0 here, as `as` maps it to 0), so `y + 2²³` rounds `y` to the nearest integer in
/// its low mantissa bits, and one comparison turns that into the floor. The same value as the
/// `as u32` truncation (tested over a spread of all bit patterns), but a few vector
/// instructions on baseline x86-64, where the saturating `f32 → u32` (or `i32`) conversion is
/// a scalar sequence per value (it was 15 % of `dgmn synth`'s time).
#[inline(always)]
// `max`/`min` rather than `clamp`: they map NaN to 0 instead of passing it on.
#[allow(clippy::manual_clamp)]
pub(crate) fn quantise_int(v: f32, max: f32) -> i32 {
    const TWO_POW_23: f32 = 8_388_608.0;
    let y = v.max(0.0).min(1.0) * max + 0.5;
    let nearest = (y + TWO_POW_23).to_bits() as i32 - TWO_POW_23.to_bits() as i32;
    nearest - i32::from(nearest as f32 > y)
}

/// Byte order of 16-bit samples: native for the `image` encoders (TIFF), big-endian for PNG
/// (which is what the file stores, so the encoder copies nothing).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Order {
    Native,
    Big,
}

/// Fill `samples` with the quantised image, 16-bit samples in byte order `order`.
fn quantise_into(img: &Array2<f32>, depth: BitDepth, order: Order, samples: &mut Vec<u8>) {
    samples.clear();
    let width = match depth {
        BitDepth::Eight => 1,
        BitDepth::Sixteen => 2,
    };
    samples.resize(img.len() * width, 0);
    // Into a pre-sized buffer; one contiguous pass when the image is, vectorised under
    // `pulp`'s dispatch (AVX2 where the CPU has it, the same values; the `extend` of one
    // sample at a time that this replaced cost 3× more).
    match img.as_slice() {
        Some(src) => pulp::Arch::new().dispatch(QuantiseSlice {
            src,
            out: samples,
            depth,
            order,
        }),
        None => quantise_values(img.iter(), depth, order, samples),
    }
}

/// Quantise `values` into `out` (`depth`'s bytes per value, 16-bit ones in `order`).
#[inline(always)]
fn quantise_values<'a>(
    values: impl Iterator<Item = &'a f32>,
    depth: BitDepth,
    order: Order,
    out: &mut [u8],
) {
    match (depth, order) {
        (BitDepth::Eight, _) => {
            for (d, &v) in out.iter_mut().zip(values) {
                *d = quantise_int(v, 255.0) as u8;
            }
        }
        (BitDepth::Sixteen, Order::Native) => {
            for (d, &v) in out.chunks_exact_mut(2).zip(values) {
                d.copy_from_slice(&(quantise_int(v, 65535.0) as u16).to_ne_bytes());
            }
        }
        (BitDepth::Sixteen, Order::Big) => {
            for (d, &v) in out.chunks_exact_mut(2).zip(values) {
                d.copy_from_slice(&(quantise_int(v, 65535.0) as u16).to_be_bytes());
            }
        }
    }
}

/// The contiguous case of [`quantise_into`] as a `pulp` operation.
struct QuantiseSlice<'a> {
    src: &'a [f32],
    out: &'a mut [u8],
    depth: BitDepth,
    order: Order,
}

impl pulp::WithSimd for QuantiseSlice<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        quantise_values(self.src.iter(), self.depth, self.order, self.out);
    }
}

/// The `png` crate's filter for one of `image`'s (the mapping `image`'s `PngEncoder` makes).
fn png_filter(f: FilterType) -> png::Filter {
    match f {
        FilterType::NoFilter => png::Filter::NoFilter,
        FilterType::Sub => png::Filter::Sub,
        FilterType::Up => png::Filter::Up,
        FilterType::Avg => png::Filter::Avg,
        FilterType::Paeth => png::Filter::Paeth,
        // `Adaptive`, and any filter a later `image` adds (the enum is non-exhaustive).
        _ => png::Filter::Adaptive,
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
    // The settings and the `png` calls are those `image`'s `PngEncoder` makes for these
    // options (the files are byte-identical, tested), but the samples are quantised straight
    // into big-endian order instead of being reordered into a second buffer.
    let (comp, filter) = match compression {
        PngCompression::Auto => {
            if depth == BitDepth::Sixteen
                && sampled_mean_diff(img, 65535.0) > INCOMPRESSIBLE_MEAN_DIFF_16
            {
                (png::Compression::NoCompression, png::Filter::NoFilter)
            } else {
                (png::Compression::Fast, png_filter(PNG_FILTER))
            }
        }
        PngCompression::Fast => (png::Compression::Fast, png_filter(PNG_FILTER)),
        PngCompression::Stored => (png::Compression::NoCompression, png::Filter::NoFilter),
        PngCompression::Best => (png::Compression::High, png::Filter::Adaptive),
    };
    quantise_into(img, depth, Order::Big, samples);
    out.clear();
    let (h, w) = img.dim();
    let encode_err = |e: png::EncodingError| IoError::Encode {
        path: path.clone(),
        detail: e.to_string(),
    };
    let (w32, h32) = match (u32::try_from(w), u32::try_from(h)) {
        (Ok(w32), Ok(h32)) => (w32, h32),
        _ => {
            return Err(IoError::Encode {
                path,
                detail: format!("{h}×{w} pixels is beyond PNG's 2^32 − 1 per side"),
            });
        }
    };
    let mut enc = png::Encoder::new(&mut *out, w32, h32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(match depth {
        BitDepth::Eight => png::BitDepth::Eight,
        BitDepth::Sixteen => png::BitDepth::Sixteen,
    });
    enc.set_compression(comp);
    enc.set_filter(filter);
    let mut writer = enc.write_header().map_err(encode_err)?;
    writer.write_image_data(samples).map_err(encode_err)?;
    writer.finish().map_err(encode_err)
}

/// Encode a gray image as TIFF in memory (clamped, rounded to `depth`, uncompressed).
pub fn encode_tiff(img: &Array2<f32>, depth: BitDepth) -> Result<Vec<u8>, IoError> {
    let path = memory_path();
    check_image(&path, img)?;
    let mut samples = Vec::new();
    quantise_into(img, depth, Order::Native, &mut samples);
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
