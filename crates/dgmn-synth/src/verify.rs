//! The resume rule: which sample files a rerun may keep.
//!
//! A sample is kept only when both of its PNGs pass [`check_sample_png`]:
//! the file is a PNG whose **every chunk CRC** is right
//! ([`dgmn_io::check_png`]: every byte except the signature and the chunk
//! lengths is covered, and a damaged length breaks the walk), it ends with
//! `IEND`, and its header is the dataset's gray size and bit depth. This
//! reads every byte of every kept file, so a flipped byte anywhere, a
//! truncation or a file of another dataset size is redone, never listed in
//! the manifest.
//!
//! Why the PNG's own CRCs rather than a full decode or a checksum recorded
//! in the manifest (measured on 100,000 pairs, see the README's "Resume"
//! section): a decode costs several times more and, through the `image`
//! crate, does not even read the last chunk's CRC (a flipped byte in the
//! final `IDAT` chunk of a stored 16-bit image decodes silently to a wrong
//! image); a recorded checksum costs the same reading but needs a journal
//! written during the run (the manifest is only written at its end), which
//! a kill can tear and a user can lose, while the CRCs travel with each
//! file. What a checksum would add, that the content is *this* dataset's,
//! is `dataset.toml`'s job ([`crate::DatasetInfo::check_identity`]):
//! samples are a pure function of the settings.

/// Why a sample file cannot be kept (for the log of a resume).
pub fn check_sample_png(name: &str, bytes: &[u8], size: usize, bits: u8) -> Result<(), String> {
    let h = dgmn_io::check_png(name, bytes).map_err(|e| e.to_string())?;
    if h.width as usize != size || h.height as usize != size {
        return Err(format!(
            "{name}: {}×{} pixels, the dataset's are {size}×{size}",
            h.width, h.height
        ));
    }
    if h.bit_depth != bits || h.color_type != 0 {
        return Err(format!(
            "{name}: {}-bit colour type {}, the dataset's are {bits}-bit gray",
            h.bit_depth, h.color_type
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use dgmn_io::BitDepth;
    use ndarray::Array2;

    #[test]
    fn keeps_whole_files_of_the_right_kind_only() {
        let img = Array2::from_shape_fn((20, 20), |(i, j)| ((i * 7 + j * 13) % 29) as f32 / 29.0);
        let png = dgmn_io::encode_png(&img, BitDepth::Sixteen).unwrap();
        assert!(check_sample_png("a", &png, 20, 16).is_ok());
        assert!(
            check_sample_png("a", &png, 21, 16)
                .unwrap_err()
                .contains("20×20")
        );
        assert!(
            check_sample_png("a", &png, 20, 8)
                .unwrap_err()
                .contains("16-bit")
        );
        let mut bad = png.clone();
        let mid = bad.len() / 2;
        bad[mid] ^= 1;
        assert!(
            check_sample_png("a", &bad, 20, 16)
                .unwrap_err()
                .contains("CRC")
        );
        assert!(check_sample_png("a", &png[..png.len() - 1], 20, 16).is_err());
    }
}
