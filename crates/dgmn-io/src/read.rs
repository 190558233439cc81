//! Decoding: PNG, TIFF and `.npy` to gray `f32` (the rules are in the crate docs).

use std::fs;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageError, ImageFormat};
use ndarray::{Array2, Array3, ArrayD, Axis, Ix2};
use ndarray_npy::{ReadNpyError, ReadNpyExt};

use crate::{
    FileKind, IoError, LUMA_WEIGHTS, MAX_ABS_VALUE, MAX_DECODE_BYTES, MAX_FILE_BYTES,
    MAX_TEXT_BYTES, io_err,
};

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

/// [`check_file`] for a path that exists: a directory, device or socket is refused before its
/// extension is looked at; a missing path passes (the extension, then the read, report it).
fn check_not_special(path: &Path) -> Result<(), IoError> {
    match check_file(path) {
        Err(IoError::NotFound { .. }) => Ok(()),
        other => other,
    }
}

/// Refuse a directory, a device or a socket ([`IoError::NotAFile`]) before its extension or
/// content is looked at; a regular file or a pipe passes. A missing path is
/// [`IoError::NotFound`].
fn check_file(path: &Path) -> Result<(), IoError> {
    let meta = fs::metadata(path).map_err(|e| io_err(path, e))?;
    let ft = meta.file_type();
    if ft.is_file() {
        return Ok(());
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return Ok(());
        }
    }
    Err(IoError::NotAFile {
        path: path.to_path_buf(),
        what: if ft.is_dir() {
            "a directory"
        } else {
            "a device or socket"
        },
    })
}

/// The bytes of `path`, at most `limit` of them: a directory, a device or a socket is
/// [`IoError::NotAFile`] (nothing is read), a longer file or pipe [`IoError::TooLarge`]
/// (reading stops at `limit + 1` bytes).
///
/// # Errors
/// Those above, [`IoError::NotFound`], [`IoError::Io`].
pub fn read_capped(path: impl AsRef<Path>, limit: u64) -> Result<Vec<u8>, IoError> {
    use std::io::Read;
    let path = path.as_ref();
    check_file(path)?;
    let file = fs::File::open(path).map_err(|e| io_err(path, e))?;
    let hint = file.metadata().map(|m| m.len()).unwrap_or(0).min(limit);
    let mut bytes = Vec::with_capacity(hint as usize + 1);
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| io_err(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(IoError::TooLarge {
            path: path.to_path_buf(),
            limit,
        });
    }
    Ok(bytes)
}

/// A text file (a TOML configuration, parameter or range file) of at most
/// [`MAX_TEXT_BYTES`], as [`read_capped`] reads it; text that is not UTF-8 is
/// [`IoError::Corrupt`].
///
/// # Errors
/// As [`read_capped`], and [`IoError::Corrupt`].
pub fn read_text(path: impl AsRef<Path>) -> Result<String, IoError> {
    let path = path.as_ref();
    let bytes = read_capped(path, MAX_TEXT_BYTES)?;
    String::from_utf8(bytes).map_err(|e| IoError::Corrupt {
        path: path.to_path_buf(),
        detail: format!("not UTF-8 text ({e})"),
    })
}

/// The bytes of `path` ([`read_capped`] at [`MAX_FILE_BYTES`]); an empty file is
/// [`IoError::Corrupt`].
fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    let bytes = read_capped(path, MAX_FILE_BYTES)?;
    if bytes.is_empty() {
        return Err(IoError::Corrupt {
            path: path.to_path_buf(),
            detail: "empty file (0 bytes)".into(),
        });
    }
    Ok(bytes)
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

pub(crate) fn check_nonempty(path: &Path, (rows, cols): (usize, usize)) -> Result<(), IoError> {
    if rows == 0 || cols == 0 {
        return Err(IoError::Empty {
            path: path.to_path_buf(),
            rows,
            cols,
        });
    }
    Ok(())
}

pub(crate) fn check_finite(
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

/// Check sample values (row-major, `ncols` per row): the first NaN or ±inf is
/// [`IoError::NonFinite`], the first finite value beyond ±[`MAX_ABS_VALUE`]
/// [`IoError::OutOfRange`], each with its position. `path` names the data in the message
/// (`<memory>`, an argument's name).
///
/// # Errors
/// Those above.
pub fn check_values(
    path: impl AsRef<Path>,
    values: impl Iterator<Item = f64>,
    ncols: usize,
) -> Result<(), IoError> {
    let path = path.as_ref();
    for (i, v) in values.enumerate() {
        if v.is_nan() || v.abs() > MAX_ABS_VALUE {
            let (row, col) = (i / ncols.max(1), i % ncols.max(1));
            let path = path.to_path_buf();
            return Err(if v.is_finite() {
                IoError::OutOfRange {
                    path,
                    row,
                    col,
                    value: v,
                }
            } else {
                IoError::NonFinite {
                    path,
                    row,
                    col,
                    value: v,
                }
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

/// The header of a PNG file whose every chunk checked out (see [`check_png`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PngHeader {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Bits per sample (1, 2, 4, 8 or 16).
    pub bit_depth: u8,
    /// PNG colour type (0 gray, 2 RGB, 3 palette, 4 gray + alpha, 6 RGBA).
    pub color_type: u8,
}

/// Check a PNG file's integrity without decoding it: the signature, a well-formed `IHDR`
/// first, at least one `IDAT`, `IEND` last with nothing after it, and the CRC-32 of **every**
/// chunk. All bytes of a PNG except the signature and the chunk lengths are covered by a chunk
/// CRC, and a damaged length breaks the chunk walk, so this catches any damage a full decode
/// would (and more: the `image` crate stops reading once it has the pixels and never checks the
/// last `IDAT` chunk's CRC, so a flipped byte there decodes silently to a wrong image). It
/// costs one CRC-32 pass over the bytes.
///
/// # Errors
/// [`IoError::Corrupt`] naming `name`, the chunk and its byte offset.
pub fn check_png(name: impl AsRef<Path>, bytes: &[u8]) -> Result<PngHeader, IoError> {
    const SIG: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    let path = name.as_ref();
    let bad = |detail: String| IoError::Corrupt {
        path: path.to_path_buf(),
        detail,
    };
    if bytes.len() < 8 || bytes[..8] != SIG {
        return Err(bad("not a PNG file (no PNG signature)".into()));
    }
    let mut at = 8usize;
    let mut header: Option<PngHeader> = None;
    let mut idat = false;
    loop {
        let Some(head) = bytes.get(at..at + 8) else {
            return Err(bad(format!(
                "unexpected end of file at byte {at} (truncated?): no IEND chunk"
            )));
        };
        let len = u32::from_be_bytes([head[0], head[1], head[2], head[3]]) as usize;
        let kind = [head[4], head[5], head[6], head[7]];
        let shown = String::from_utf8_lossy(&kind).into_owned();
        let end = at
            .checked_add(12)
            .and_then(|v| v.checked_add(len))
            .filter(|&e| e <= bytes.len())
            .ok_or_else(|| {
                bad(format!(
                    "chunk {shown:?} at byte {at} claims {len} bytes, past the end of the file \
                     (truncated or damaged)"
                ))
            })?;
        let data = &bytes[at + 8..at + 8 + len];
        let stored = u32::from_be_bytes([
            bytes[end - 4],
            bytes[end - 3],
            bytes[end - 2],
            bytes[end - 1],
        ]);
        let mut h = crc32fast::Hasher::new();
        h.update(&kind);
        h.update(data);
        if h.finalize() != stored {
            return Err(bad(format!(
                "chunk {shown:?} at byte {at}: CRC mismatch (the file is damaged)"
            )));
        }
        match &kind {
            b"IHDR" => {
                if header.is_some() || at != 8 || len != 13 {
                    return Err(bad("malformed IHDR chunk".into()));
                }
                header = Some(PngHeader {
                    width: u32::from_be_bytes([data[0], data[1], data[2], data[3]]),
                    height: u32::from_be_bytes([data[4], data[5], data[6], data[7]]),
                    bit_depth: data[8],
                    color_type: data[9],
                });
            }
            _ if header.is_none() => {
                return Err(bad(format!("chunk {shown:?} before IHDR")));
            }
            b"IDAT" => idat = true,
            b"IEND" => {
                if !idat {
                    return Err(bad("no image data (IDAT)".into()));
                }
                if end != bytes.len() {
                    return Err(bad(format!(
                        "{} bytes after the IEND chunk",
                        bytes.len() - end
                    )));
                }
                return Ok(header.expect("checked above"));
            }
            _ => {}
        }
        at = end;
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

/// Single-channel TIFFs with 32/64-bit samples, which the `image` crate does not read, and
/// clear refusals of the sample types nobody reads; `None` hands the file to `image`.
fn decode_tiff_direct(path: &Path, bytes: &[u8]) -> Result<Option<Array2<f32>>, IoError> {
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
