//! What is refused around decoding: a path that is not a file, a file or text above its
//! size cap (read capped, so an endless pipe cannot take the memory), an empty image, and
//! non-finite or out-of-range sample values.

use std::fs;
use std::path::Path;

use crate::{IoError, MAX_ABS_VALUE, MAX_FILE_BYTES, MAX_TEXT_BYTES, io_err};

/// [`check_file`] for a path that exists: a directory, device or socket is refused before its
/// extension is looked at; a missing path passes (the extension, then the read, report it).
pub(super) fn check_not_special(path: &Path) -> Result<(), IoError> {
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
pub(super) fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    let bytes = read_capped(path, MAX_FILE_BYTES)?;
    if bytes.is_empty() {
        return Err(IoError::Corrupt {
            path: path.to_path_buf(),
            detail: "empty file (0 bytes)".into(),
        });
    }
    Ok(bytes)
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
