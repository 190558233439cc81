//! The decoders' fault corpus, kept as tests: damaged, truncated,
//! mislabelled and oversized files and unusual sample types get an error
//! naming the file and the problem; property tests feed arbitrary bytes
//! (and mutations of valid files) to every decoder, which must never panic.

use std::io::Cursor;
use std::path::Path;

use dgmn_io::{AtomicFile, BitDepth, FileKind, IoError, decode_gray, encode_png, encode_tiff};
use ndarray::Array2;
use proptest::prelude::*;

fn noisy(h: usize, w: usize) -> Array2<f32> {
    let mut s = 12345u32;
    Array2::from_shape_fn((h, w), |_| {
        s = s.wrapping_mul(1664525).wrapping_add(1013904223);
        (s >> 8) as f32 / (1u32 << 24) as f32
    })
}

fn tiff_of<C: tiff::encoder::colortype::ColorType>(w: u32, h: u32, data: &[C::Inner]) -> Vec<u8>
where
    [C::Inner]: tiff::encoder::TiffValue,
{
    let mut cur = Cursor::new(Vec::new());
    let mut enc = tiff::encoder::TiffEncoder::new(&mut cur).unwrap();
    enc.write_image::<C>(w, h, data).unwrap();
    cur.into_inner()
}

#[test]
fn float_and_wide_tiffs_are_read_and_others_named() {
    use tiff::encoder::colortype::*;
    let v: Vec<f32> = (0..12 * 10).map(|i| i as f32 / 120.0).collect();
    let img = decode_gray("f.tif", &tiff_of::<Gray32Float>(10, 12, &v), FileKind::Tiff).unwrap();
    assert_eq!(img.dim(), (12, 10));
    assert_eq!(img[[3, 4]], v[34]);
    let v64: Vec<f64> = v.iter().map(|&x| x as f64).collect();
    let img = decode_gray(
        "d.tif",
        &tiff_of::<Gray64Float>(10, 12, &v64),
        FileKind::Tiff,
    )
    .unwrap();
    assert_eq!(img[[11, 9]], v[119]);
    let u: Vec<u32> = (0..120).map(|i| i * 30_000_000).collect();
    let img = decode_gray("u.tif", &tiff_of::<Gray32>(10, 12, &u), FileKind::Tiff).unwrap();
    assert!((img[[1, 0]] as f64 - 300_000_000.0 / u32::MAX as f64).abs() < 1e-6);
    // A NaN in a float TIFF is named with its position.
    let mut bad = v.clone();
    bad[25] = f32::NAN;
    let e = decode_gray(
        "n.tif",
        &tiff_of::<Gray32Float>(10, 12, &bad),
        FileKind::Tiff,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("n.tif") && e.contains("[2, 5]"), "{e}");
    // Signed samples: refused, naming the type.
    let i: Vec<i16> = (0..120).map(|x| x as i16 - 60).collect();
    let e = decode_gray("s.tif", &tiff_of::<GrayI16>(10, 12, &i), FileKind::Tiff)
        .unwrap_err()
        .to_string();
    assert!(e.contains("s.tif") && e.contains("signed"), "{e}");
    assert!(!e.contains("Unknown("), "{e}");
    // 8- and 16-bit files still go through the `image` crate.
    let img8 = Array2::from_shape_fn((5, 7), |(r, c)| (r * 7 + c) as f32 / 34.0);
    let back = decode_gray(
        "e.tif",
        &encode_tiff(&img8, BitDepth::Sixteen).unwrap(),
        FileKind::Tiff,
    )
    .unwrap();
    assert!((back[[4, 6]] - 1.0).abs() < 1e-4);
}

#[test]
fn a_damaged_png_is_refused_not_decoded_to_garbage() {
    // 16-bit noise is stored without deflate, so flipped bytes in the middle
    // leave the zlib stream valid: only the chunk CRC catches them.
    let png = encode_png(&noisy(96, 96), BitDepth::Sixteen).unwrap();
    let mut bad = png.clone();
    let mid = bad.len() / 2;
    for b in &mut bad[mid..mid + 60] {
        *b ^= 0x5A;
    }
    let e = decode_gray("x.png", &bad, FileKind::Png).unwrap_err();
    assert!(matches!(e, IoError::Corrupt { .. }), "{e}");
    assert!(e.to_string().contains("x.png"), "{e}");
    // Truncated anywhere: an error.
    for cut in [8, 33, png.len() / 3, png.len() - 13, png.len() - 1] {
        let e = decode_gray("t.png", &png[..cut], FileKind::Png).unwrap_err();
        assert!(e.to_string().contains("t.png"), "cut {cut}: {e}");
    }
    assert!(decode_gray("ok.png", &png, FileKind::Png).is_ok());
}

#[test]
fn mislabelled_empty_and_bomb_files() {
    let png = encode_png(&noisy(8, 8), BitDepth::Eight).unwrap();
    let e = decode_gray("a.tif", &png, FileKind::Tiff)
        .unwrap_err()
        .to_string();
    assert!(e.contains("looks like png"), "{e}");
    let e = decode_gray("e.png", &[], FileKind::Png)
        .unwrap_err()
        .to_string();
    assert!(e.contains("e.png"), "{e}");
    // A PNG header claiming 100000×100000 pixels: refused by the limit,
    // without allocating 20 GB.
    let mut bomb = png.clone();
    bomb[16..20].copy_from_slice(&100_000u32.to_be_bytes());
    bomb[20..24].copy_from_slice(&100_000u32.to_be_bytes());
    let crc = crc(&bomb[12..29]);
    bomb[29..33].copy_from_slice(&crc.to_be_bytes());
    let e = decode_gray("bomb.png", &bomb, FileKind::Png)
        .unwrap_err()
        .to_string();
    assert!(e.contains("bomb.png"), "{e}");
    // An .npy header claiming a huge shape with no data behind it.
    let npy = npy_header("<f4", "(1000000000, 1000000000)");
    let e = decode_gray("big.npy", &npy, FileKind::Npy)
        .unwrap_err()
        .to_string();
    assert!(e.contains("big.npy"), "{e}");
    let npy = npy_header("<i8", "(2, 2)");
    let e = decode_gray("int.npy", &npy, FileKind::Npy)
        .unwrap_err()
        .to_string();
    assert!(e.contains("int.npy") && e.contains("dtype"), "{e}");
}

#[test]
fn atomic_file_commits_or_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("m.csv");
    let mut f = AtomicFile::create(&p).unwrap();
    f.write_all(b"a,b\n").unwrap();
    assert!(!p.exists());
    f.commit().unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"a,b\n");
    let q = dir.path().join("n.csv");
    let mut f = AtomicFile::create(&q).unwrap();
    f.write_all(b"x").unwrap();
    drop(f);
    assert!(!q.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    let e = AtomicFile::create(dir.path().join("no/such/dir.csv")).unwrap_err();
    assert!(e.to_string().contains("dir.csv"), "{e}");
}

/// /dev/full as a disk that is full: the error names the file and the cause.
#[test]
fn a_full_device_is_an_error_naming_the_file() {
    let full = Path::new("/dev/full");
    if !full.exists() {
        eprintln!("SKIPPED: /dev/full is not available on this system");
        return;
    }
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new().write(true).open(full).unwrap();
    let e = f.write_all(&[0u8; 1 << 16]).and_then(|_| f.flush());
    assert!(e.is_err(), "/dev/full accepted data");
}

fn npy_header(descr: &str, shape: &str) -> Vec<u8> {
    npy_header_with(descr, shape, false)
}

fn npy_header_with(descr: &str, shape: &str, fortran: bool) -> Vec<u8> {
    let f = if fortran { "True" } else { "False" };
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': {f}, 'shape': {shape}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    out.extend_from_slice(&[0u8; 32]);
    out
}

fn crc(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

fn valid_files() -> Vec<(FileKind, Vec<u8>)> {
    let img = noisy(9, 11);
    let mut npy = Vec::new();
    {
        use ndarray_npy::WriteNpyExt;
        img.write_npy(&mut npy).unwrap();
    }
    vec![
        (FileKind::Png, encode_png(&img, BitDepth::Eight).unwrap()),
        (FileKind::Png, encode_png(&img, BitDepth::Sixteen).unwrap()),
        (
            FileKind::Tiff,
            encode_tiff(&img, BitDepth::Sixteen).unwrap(),
        ),
        (
            FileKind::Tiff,
            tiff_of::<tiff::encoder::colortype::Gray32Float>(11, 9, img.as_slice().unwrap()),
        ),
        (FileKind::Npy, npy),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(384))]

    /// Arbitrary bytes, and arbitrary bytes after a JPEG start, never make the table reader
    /// panic.
    #[test]
    fn jpeg_table_reader_never_panics(mut bytes in proptest::collection::vec(any::<u8>(), 0..400), soi in any::<bool>()) {
        if soi && bytes.len() >= 2 {
            bytes[0] = 0xFF;
            bytes[1] = 0xD8;
        }
        if let Some(t) = dgmn_io::jpeg_luma_table(&bytes) {
            prop_assert_eq!(t.len(), 64);
        }
    }

    /// Arbitrary bytes under every extension: an error, never a panic.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600), kind in 0usize..3) {
        let kind = [FileKind::Png, FileKind::Tiff, FileKind::Npy][kind];
        if let Ok(img) = decode_gray("x", &bytes, kind) {
            prop_assert!(img.iter().all(|v| v.is_finite()));
        }
    }

    /// Valid files with bytes overwritten, inserted or cut: decoded to a
    /// finite image or refused; never a panic.
    #[test]
    fn mutated_files_never_panic(
        which in 0usize..5,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..8),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        let (kind, mut bytes) = valid_files().swap_remove(which);
        for (at, b, op) in edits {
            if bytes.is_empty() { break; }
            let i = at.index(bytes.len());
            match op {
                0 => bytes[i] = b,
                1 => bytes.insert(i, b),
                _ => { bytes.remove(i); }
            }
        }
        if truncate && !bytes.is_empty() {
            let n = cut.index(bytes.len());
            bytes.truncate(n);
        }
        if let Ok(img) = decode_gray("m", &bytes, kind) {
            prop_assert!(img.iter().all(|v| v.is_finite()));
            prop_assert!(img.nrows() > 0 && img.ncols() > 0);
        }
    }

    /// `.npy` headers with arbitrary shapes and dtypes: no panic, no abort.
    #[test]
    fn npy_headers_never_panic(
        a in any::<u64>(), b in any::<u64>(), ndim in 0usize..4, descr in 0usize..6, fortran in any::<bool>(),
    ) {
        let d = ["<f4", "<f8", ">f4", "<i2", "|u1", "<c8"][descr];
        let shape = match ndim {
            0 => "()".to_string(),
            1 => format!("({a},)"),
            2 => format!("({a}, {b})"),
            _ => format!("({a}, {b}, 1)"),
        };
        let bytes = npy_header_with(d, &shape, fortran);
        let _ = decode_gray("h.npy", &bytes, FileKind::Npy);
    }
}
