//! What a JPEG file tells of the camera that wrote it: its luminance quantisation table.
//!
//! A camera that writes JPEG quantises every 8 × 8 block's DCT coefficients by the steps of
//! a table stored in the file (the DQT segment, ITU-T T.81, B.2.4.1). The table decides how much
//! of the sensor's noise survives and how it is correlated, so `dgmn fit` reads it and codes its
//! synthetic images with the same table (`dgmn_degrade::texture`). Only the markers before the
//! first scan are read; nothing is decoded.

/// Natural (row-major) index of the `k`-th coefficient in JPEG's zig-zag order (T.81, A.3.6).
pub const ZIGZAG: [usize; 64] = [
    0, 1, 8, 16, 9, 2, 3, 10, 17, 24, 32, 25, 18, 11, 4, 5, 12, 19, 26, 33, 40, 48, 41, 34, 27, 20,
    13, 6, 7, 14, 21, 28, 35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23, 30, 37, 44, 51, 58, 59,
    52, 45, 38, 31, 39, 46, 53, 60, 61, 54, 47, 55, 62, 63,
];

/// The quantisation table of the first image component (the luminance of a YCbCr JPEG, the
/// only component of a gray one) in natural order, `table[8·v + u]`; `None` when `bytes` is not
/// a JPEG, is truncated before the table, or names a table it does not hold. Never panics.
pub fn jpeg_luma_table(bytes: &[u8]) -> Option<Vec<u16>> {
    if bytes.len() < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8 {
        return None;
    }
    let mut tables: [Option<[u16; 64]>; 4] = [None; 4];
    let mut first_tq: Option<usize> = None;
    let mut i = 2usize;
    while i + 1 < bytes.len() {
        if bytes[i] != 0xFF {
            return None;
        }
        // Fill bytes.
        let mut j = i + 1;
        while j < bytes.len() && bytes[j] == 0xFF {
            j += 1;
        }
        let marker = *bytes.get(j)?;
        i = j + 1;
        match marker {
            0xD8 | 0x01 | 0xD0..=0xD7 => continue,
            0xD9 | 0xDA => break,
            _ => {}
        }
        let len = usize::from(u16::from_be_bytes([*bytes.get(i)?, *bytes.get(i + 1)?]));
        if len < 2 || i + len > bytes.len() {
            return None;
        }
        let seg = &bytes[i + 2..i + len];
        match marker {
            0xDB => {
                let mut k = 0usize;
                while k < seg.len() {
                    let pq = seg[k] >> 4;
                    let tq = usize::from(seg[k] & 0x0F);
                    k += 1;
                    let width = if pq == 0 { 1 } else { 2 };
                    if pq > 1 || tq > 3 || k + 64 * width > seg.len() {
                        return None;
                    }
                    let mut t = [0u16; 64];
                    for (z, &nat) in ZIGZAG.iter().enumerate() {
                        t[nat] = if width == 1 {
                            u16::from(seg[k + z])
                        } else {
                            u16::from_be_bytes([seg[k + 2 * z], seg[k + 2 * z + 1]])
                        };
                    }
                    tables[tq] = Some(t);
                    k += 64 * width;
                }
            }
            // Start of frame (baseline, extended, progressive, lossless; Huffman or
            // arithmetic): P, Y, X, Nf, then Ci, HiVi, Tqi per component.
            0xC0..=0xC3 | 0xC5..=0xC7 | 0xC9..=0xCB | 0xCD..=0xCF
                if seg.len() >= 9 && seg[5] >= 1 =>
            {
                first_tq = Some(usize::from(seg[8] & 0x0F));
            }
            _ => {}
        }
        i += len;
    }
    let tq = first_tq?;
    tables.get(tq).copied().flatten().map(|t| t.to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SOI, a DQT with table 1 (16-bit) and table 0 (8-bit), a SOF0 whose first component
    /// uses table 0, SOS.
    fn header(table0: &[u8; 64], sof_tq: u8) -> Vec<u8> {
        let mut b = vec![0xFF, 0xD8];
        // An APP0 to skip.
        b.extend_from_slice(&[0xFF, 0xE0, 0x00, 0x04, 0xAA, 0xBB]);
        let mut dqt = vec![0x11];
        for z in 0..64u16 {
            dqt.extend_from_slice(&(300 + z).to_be_bytes());
        }
        dqt.push(0x00);
        dqt.extend_from_slice(table0);
        b.extend_from_slice(&[0xFF, 0xDB]);
        b.extend_from_slice(&((dqt.len() + 2) as u16).to_be_bytes());
        b.extend_from_slice(&dqt);
        let sof = [8u8, 0, 16, 0, 16, 1, 1, 0x11, sof_tq];
        b.extend_from_slice(&[0xFF, 0xC0, 0x00, (sof.len() + 2) as u8]);
        b.extend_from_slice(&sof);
        b.extend_from_slice(&[0xFF, 0xDA, 0x00, 0x02]);
        b
    }

    #[test]
    fn reads_the_first_components_table_in_natural_order() {
        let mut zz = [0u8; 64];
        for (k, v) in zz.iter_mut().enumerate() {
            *v = k as u8 + 1; // step = zig-zag position + 1
        }
        let t = jpeg_luma_table(&header(&zz, 0)).unwrap();
        assert_eq!(t.len(), 64);
        // Natural index 8 (v = 1, u = 0) is zig-zag position 2.
        assert_eq!((t[0], t[1], t[8], t[9], t[63]), (1, 2, 3, 5, 64));
        // The first component may name the 16-bit table 1.
        let t = jpeg_luma_table(&header(&zz, 1)).unwrap();
        assert_eq!((t[0], t[1], t[8]), (300, 301, 302));
        // A table the file does not hold, truncation and non-JPEG bytes give None.
        assert_eq!(jpeg_luma_table(&header(&zz, 2)), None);
        let h = header(&zz, 0);
        for cut in [3, 10, 30, 100, 150] {
            assert_eq!(jpeg_luma_table(&h[..cut]), None, "cut at {cut}");
        }
        assert_eq!(jpeg_luma_table(b"\x89PNG\r\n\x1a\n"), None);
        assert_eq!(jpeg_luma_table(&[]), None);
    }
}
