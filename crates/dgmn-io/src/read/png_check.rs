//! A PNG file's integrity checked without decoding it: the chunk walk and every chunk CRC.

use std::path::Path;

use crate::IoError;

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
