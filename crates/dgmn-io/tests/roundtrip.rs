//! Round trips and error cases of `dgmn-io`.

use std::path::Path;

use dgmn_io::{
    BitDepth, FileKind, IoError, decode_gray, encode_png, read_gray, read_npy_f64, write_atomic,
    write_gray, write_npy_f64, write_rgb_png,
};
use image::{ImageBuffer, Luma, Rgb, Rgba};
use ndarray::{Array2, ArrayD, IxDyn, ShapeBuilder};
use ndarray_npy::WriteNpyExt;

/// A smooth test image with the full range and some structure (values in [0, 1]).
fn test_image(h: usize, w: usize) -> Array2<f32> {
    Array2::from_shape_fn((h, w), |(r, c)| {
        let x = c as f32 / (w - 1) as f32;
        let y = r as f32 / (h - 1) as f32;
        (0.5 + 0.5 * (6.0 * x).sin() * (4.0 * y).cos()).clamp(0.0, 1.0)
    })
}

fn max_abs_diff(a: &Array2<f32>, b: &Array2<f32>) -> f32 {
    assert_eq!(a.dim(), b.dim());
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

fn roundtrip(ext: &str, depth: BitDepth) -> (Array2<f32>, Array2<f32>) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("img.{ext}"));
    let img = test_image(37, 53);
    write_gray(&path, &img, depth).unwrap();
    let back = read_gray(&path).unwrap();
    (img, back)
}

#[test]
fn png_8_and_16_bit_round_trip_within_half_a_step() {
    for (depth, step) in [(BitDepth::Eight, 255.0f32), (BitDepth::Sixteen, 65535.0)] {
        let (img, back) = roundtrip("png", depth);
        let err = max_abs_diff(&img, &back);
        assert!(err <= 0.5 / step + 1e-6, "{depth}-bit PNG error {err}");
        // 8-bit really is 8-bit: values are multiples of 1/255.
        if depth == BitDepth::Eight {
            for &v in back.iter() {
                let k = v * 255.0;
                assert!((k - k.round()).abs() < 1e-4);
            }
        }
    }
}

#[test]
fn tiff_8_and_16_bit_round_trip_within_half_a_step() {
    for ext in ["tif", "TIFF"] {
        for (depth, step) in [(BitDepth::Eight, 255.0f32), (BitDepth::Sixteen, 65535.0)] {
            let (img, back) = roundtrip(ext, depth);
            let err = max_abs_diff(&img, &back);
            assert!(err <= 0.5 / step + 1e-6, "{depth}-bit {ext} error {err}");
        }
    }
}

#[test]
fn npy_f32_round_trip_is_exact_and_keeps_values_outside_unit_range() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("a.npy");
    let mut img = test_image(5, 7);
    img[[0, 0]] = -0.25;
    img[[4, 6]] = 3.5;
    write_gray(&path, &img, BitDepth::Eight).unwrap();
    let back = read_gray(&path).unwrap();
    assert_eq!(img, back);
}

#[test]
fn npy_f64_and_fortran_order_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("k.npy");
    let arr = Array2::from_shape_fn((3, 4), |(r, c)| (r * 10 + c) as f64 * 0.125);
    write_npy_f64(&path, &arr).unwrap();
    assert_eq!(read_npy_f64(&path).unwrap(), arr);
    let as_f32 = read_gray(&path).unwrap();
    assert_eq!(as_f32, arr.mapv(|v| v as f32));
    // Fortran-ordered array: same logical values.
    let fpath = dir.path().join("f.npy");
    let t = arr.t().as_standard_layout().into_owned();
    let fortran = t.reversed_axes(); // logical arr, memory in column-major order
    assert!(!fortran.is_standard_layout());
    let mut buf = Vec::new();
    fortran.write_npy(&mut buf).unwrap();
    std::fs::write(&fpath, &buf).unwrap();
    assert_eq!(read_npy_f64(&fpath).unwrap(), arr);
}

#[test]
fn npy_with_nan_or_inf_is_rejected_with_position() {
    let dir = tempfile::tempdir().unwrap();
    for (bad, name) in [(f32::NAN, "nan.npy"), (f32::INFINITY, "inf.npy")] {
        let path = dir.path().join(name);
        let mut a = Array2::<f32>::zeros((4, 5));
        a[[2, 3]] = bad;
        let mut buf = Vec::new();
        a.write_npy(&mut buf).unwrap();
        std::fs::write(&path, &buf).unwrap();
        match read_gray(&path) {
            Err(IoError::NonFinite {
                row, col, path: p, ..
            }) => {
                assert_eq!((row, col), (2, 3));
                assert_eq!(p, path);
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
        let msg = read_gray(&path).unwrap_err().to_string();
        assert!(msg.contains(name) && msg.contains("non-finite"), "{msg}");
    }
}

#[test]
fn npy_wrong_dimensionality_and_dtype_are_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let p3 = dir.path().join("cube.npy");
    let cube = ArrayD::<f32>::zeros(IxDyn(&[2, 3, 4]));
    let mut buf = Vec::new();
    cube.write_npy(&mut buf).unwrap();
    std::fs::write(&p3, &buf).unwrap();
    match read_gray(&p3) {
        Err(IoError::WrongDimensionality { ndim: 3, shape, .. }) => assert_eq!(shape, [2, 3, 4]),
        other => panic!("expected WrongDimensionality, got {other:?}"),
    }
    let pi = dir.path().join("ints.npy");
    let ints = Array2::<i32>::zeros((2, 2));
    let mut buf = Vec::new();
    ints.write_npy(&mut buf).unwrap();
    std::fs::write(&pi, &buf).unwrap();
    assert!(matches!(
        read_gray(&pi),
        Err(IoError::UnsupportedFormat { .. })
    ));
}

#[test]
fn colour_png_is_converted_with_rec709_luma() {
    let dir = tempfile::tempdir().unwrap();
    // 8-bit RGB: pure primaries and a gray.
    let px = [[255u8, 0, 0], [0, 255, 0], [0, 0, 255], [100, 100, 100]];
    let img = ImageBuffer::from_fn(4, 1, |x, _| Rgb(px[x as usize]));
    let p = dir.path().join("rgb.png");
    img.save(&p).unwrap();
    let g = read_gray(&p).unwrap();
    let expect = [0.2126f32, 0.7152, 0.0722, 100.0 / 255.0];
    for (i, e) in expect.iter().enumerate() {
        assert!((g[[0, i]] - e).abs() < 1e-6, "{i}: {} vs {e}", g[[0, i]]);
    }
    // 16-bit RGBA: alpha ignored.
    let img16 = ImageBuffer::from_fn(2, 1, |x, _| {
        if x == 0 {
            Rgba([65535u16, 65535, 65535, 0])
        } else {
            Rgba([0u16, 65535, 0, 65535])
        }
    });
    let p16 = dir.path().join("rgba16.png");
    img16.save(&p16).unwrap();
    let g16 = read_gray(&p16).unwrap();
    assert!((g16[[0, 0]] - 1.0).abs() < 1e-6);
    assert!((g16[[0, 1]] - 0.7152).abs() < 1e-6);
    // 16-bit gray PNG written by another encoder reads as v / 65535.
    let gray16 = ImageBuffer::from_fn(3, 2, |x, y| Luma([(x * 20000 + y) as u16]));
    let pg = dir.path().join("g16.png");
    gray16.save(&pg).unwrap();
    let g = read_gray(&pg).unwrap();
    assert_eq!(g.dim(), (2, 3));
    assert!((g[[1, 2]] - 40001.0 / 65535.0).abs() < 1e-7);
}

#[test]
fn truncated_png_is_a_corrupt_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = encode_png(&test_image(40, 40), BitDepth::Sixteen).unwrap();
    let p = dir.path().join("cut.png");
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let err = read_gray(&p).unwrap_err();
    assert!(matches!(err, IoError::Corrupt { .. }), "{err:?}");
    assert!(err.to_string().contains("cut.png"), "{err}");
    // Garbage after a valid signature, and garbage in a .tif.
    let p2 = dir.path().join("junk.tif");
    std::fs::write(&p2, b"II*\0garbage garbage").unwrap();
    assert!(matches!(read_gray(&p2), Err(IoError::Corrupt { .. })));
    assert!(matches!(
        decode_gray("mem.png", b"not a png", FileKind::Png),
        Err(IoError::Corrupt { .. })
    ));
}

#[test]
fn content_not_matching_extension_is_reported() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = encode_png(&test_image(8, 8), BitDepth::Eight).unwrap();
    let p = dir.path().join("really_png.tif");
    std::fs::write(&p, &bytes).unwrap();
    let msg = read_gray(&p).unwrap_err().to_string();
    assert!(msg.contains("looks like png"), "{msg}");
}

#[test]
fn wrong_extension_and_missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("img.bmp");
    std::fs::write(&p, b"whatever").unwrap();
    match read_gray(&p) {
        Err(IoError::UnsupportedExtension { ext, .. }) => assert_eq!(ext, "bmp"),
        other => panic!("{other:?}"),
    }
    // JPEG is read, never written; garbage under a .jpg name is a clear decode error.
    let j = dir.path().join("img.jpg");
    std::fs::write(&j, b"whatever").unwrap();
    assert!(
        matches!(read_gray(&j), Err(IoError::Corrupt { .. })),
        "{:?}",
        read_gray(&j)
    );
    assert!(matches!(
        write_gray(dir.path().join("x.jpg"), &test_image(4, 4), BitDepth::Eight),
        Err(IoError::UnsupportedExtension { .. })
    ));
    assert!(matches!(
        write_gray(dir.path().join("x.bmp"), &test_image(4, 4), BitDepth::Eight),
        Err(IoError::UnsupportedExtension { .. })
    ));
    assert!(matches!(
        read_gray(dir.path().join("noext")),
        Err(IoError::UnsupportedExtension { .. })
    ));
    let missing = dir.path().join("missing.png");
    let err = read_gray(&missing).unwrap_err();
    assert!(matches!(err, IoError::NotFound { .. }));
    assert!(err.to_string().contains("missing.png"));
}

#[test]
fn empty_and_non_finite_images_are_refused_on_write() {
    let dir = tempfile::tempdir().unwrap();
    let empty = Array2::<f32>::zeros((0, 5));
    assert!(matches!(
        write_gray(dir.path().join("e.png"), &empty, BitDepth::Eight),
        Err(IoError::Empty { .. })
    ));
    assert!(matches!(
        encode_png(&empty, BitDepth::Eight),
        Err(IoError::Empty { .. })
    ));
    let mut nan = test_image(3, 3);
    nan[[1, 1]] = f32::NAN;
    for ext in ["png", "tif", "npy"] {
        assert!(matches!(
            write_gray(dir.path().join(format!("n.{ext}")), &nan, BitDepth::Sixteen),
            Err(IoError::NonFinite { row: 1, col: 1, .. })
        ));
    }
    // Nothing was left behind, not even temporary files.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn out_of_range_values_are_clamped_in_integer_formats() {
    let dir = tempfile::tempdir().unwrap();
    let img = Array2::from_shape_vec((1, 3), vec![-0.5f32, 0.5, 1.5]).unwrap();
    let p = dir.path().join("c.png");
    write_gray(&p, &img, BitDepth::Eight).unwrap();
    let back = read_gray(&p).unwrap();
    assert_eq!(back[[0, 0]], 0.0);
    assert!((back[[0, 1]] - 128.0 / 255.0).abs() < 1e-7);
    assert_eq!(back[[0, 2]], 1.0);
}

#[test]
fn atomic_write_replaces_and_cleans_up() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("f.bin");
    write_atomic(&p, b"first").unwrap();
    write_atomic(&p, b"second").unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"second");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1);
    // Into a directory that does not exist: an error naming the file.
    let bad = dir.path().join("no/such/dir/f.bin");
    let err = write_atomic(&bad, b"x").unwrap_err();
    assert!(err.to_string().contains("f.bin"), "{err}");
}

#[test]
fn rgb_png_is_written_and_checked() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("panel.png");
    let rgb: Vec<u8> = (0..4 * 2 * 3).map(|i| (i * 10) as u8).collect();
    write_rgb_png(&p, 4, 2, &rgb).unwrap();
    let img = image::open(&p).unwrap().to_rgb8();
    assert_eq!(img.into_raw(), rgb);
    assert!(matches!(
        write_rgb_png(&p, 4, 3, &rgb),
        Err(IoError::Encode { .. })
    ));
}

#[test]
fn encoded_png_decodes_to_the_same_quantised_pixels() {
    let img = test_image(230, 230);
    for depth in [BitDepth::Eight, BitDepth::Sixteen] {
        let bytes = encode_png(&img, depth).unwrap();
        let back = decode_gray(Path::new("mem.png"), &bytes, FileKind::Png).unwrap();
        let m = depth.max_value() as f32;
        for (a, b) in img.iter().zip(back.iter()) {
            assert_eq!((a * m).round(), (b * m).round());
        }
    }
}

#[test]
fn auto_compression_stores_noisy_16_bit_and_deflates_smooth_images() {
    use dgmn_io::{PngCompression, encode_png_with};
    let mut state = 12345u64;
    let noisy = Array2::from_shape_fn((230, 230), |_| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        0.5 + 0.1 * ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5)
    });
    // A sharp ideal-like image: flat disc on a flat background.
    let smooth = Array2::from_shape_fn((230, 230), |(r, c)| {
        let d = ((r as f32 - 115.0).powi(2) + (c as f32 - 110.0).powi(2)).sqrt() - 40.0;
        0.9 - 0.8 * (0.5 - d).clamp(0.0, 1.0)
    });
    let (mut s, mut out) = (Vec::new(), Vec::new());
    for (img, stored) in [(&noisy, true), (&smooth, false)] {
        for mode in [
            PngCompression::Auto,
            PngCompression::Fast,
            PngCompression::Stored,
            PngCompression::Best,
        ] {
            encode_png_with(img, BitDepth::Sixteen, mode, &mut s, &mut out).unwrap();
            let back = decode_gray("mem.png", &out, FileKind::Png).unwrap();
            for (a, b) in img.iter().zip(back.iter()) {
                assert_eq!((a * 65535.0).round(), (b * 65535.0).round(), "{mode:?}");
            }
            if mode == PngCompression::Auto {
                let raw = 230 * 230 * 2;
                if stored {
                    assert!(out.len() > raw, "noisy: {} bytes", out.len());
                } else {
                    assert!(out.len() < raw / 4, "smooth: {} bytes", out.len());
                }
            }
        }
    }
}

#[test]
fn stored_png_decodes_exactly_at_both_depths_and_many_sizes() {
    use dgmn_io::{PngCompression, encode_png_with};
    let (mut s, mut out) = (Vec::new(), Vec::new());
    // Tiny, odd sizes, and 300×300×2 bytes (> 65,535: several stored deflate blocks).
    for (h, w) in [(2, 2), (3, 7), (230, 230), (300, 300)] {
        let img = test_image(h, w);
        for depth in [BitDepth::Eight, BitDepth::Sixteen] {
            encode_png_with(&img, depth, PngCompression::Stored, &mut s, &mut out).unwrap();
            let back = decode_gray("mem.png", &out, FileKind::Png).unwrap();
            assert_eq!(back.dim(), (h, w));
            let m = depth.max_value() as f32;
            for (a, b) in img.iter().zip(back.iter()) {
                assert_eq!((a * m).round(), (b * m).round(), "{h}x{w} {depth:?}");
            }
            // A corrupted byte in the pixel data must be caught by the decoder's checksums.
            let mut bad = out.clone();
            let mid = bad.len() / 2;
            bad[mid] ^= 0x55;
            assert!(
                decode_gray("bad.png", &bad, FileKind::Png).is_err(),
                "{h}x{w} {depth:?}: corruption not detected"
            );
        }
    }
}

/// The same pixels in column-major memory order (not standard layout).
fn column_major(img: &Array2<f32>) -> Array2<f32> {
    let mut f = Array2::zeros(img.dim().f());
    f.assign(img);
    assert!(!f.is_standard_layout() && f.as_slice().is_none());
    f
}

#[test]
fn non_finite_pixels_are_found_anywhere_and_extreme_finite_ones_pass() {
    // The write path's vectorised pre-check (exponent bits all ones) and the search that names
    // the pixel: every position, NaN of any payload and ±inf, in both memory orders.
    let (h, w) = (5, 7);
    let quiet_nan_with_payload = f32::from_bits(0x7fc0_1234);
    let negative_nan = f32::from_bits(0xffc0_0000);
    let signalling_nan = f32::from_bits(0x7f80_0001);
    for bad in [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        quiet_nan_with_payload,
        negative_nan,
        signalling_nan,
    ] {
        for (r, c) in [(0, 0), (h - 1, w - 1), (2, 3), (0, w - 1), (h - 1, 0)] {
            let mut img = test_image(h, w);
            img[[r, c]] = bad;
            let fortran = column_major(&img);
            for (which, a) in [("standard", &img), ("column-major", &fortran)] {
                match encode_png(a, BitDepth::Sixteen) {
                    Err(IoError::NonFinite { row, col, .. }) => {
                        assert_eq!((row, col), (r, c), "{which}, {bad}")
                    }
                    other => panic!("{which}, {bad} at {r},{c}: {other:?}"),
                }
            }
        }
    }
    // Finite extremes are written (clamped), not refused.
    let mut img = test_image(h, w);
    img[[0, 0]] = f32::MAX;
    img[[1, 1]] = -f32::MAX;
    img[[2, 2]] = f32::from_bits(1); // the smallest subnormal
    img[[3, 3]] = -0.0;
    let bytes = encode_png(&img, BitDepth::Sixteen).unwrap();
    let back = decode_gray(Path::new("mem.png"), &bytes, FileKind::Png).unwrap();
    assert_eq!(back[[0, 0]], 1.0);
    assert_eq!(back[[1, 1]], 0.0);
    assert_eq!(back[[2, 2]], 0.0);
    assert_eq!(back[[3, 3]], 0.0);
}

#[test]
fn quantised_samples_do_not_depend_on_memory_order() {
    // The contiguous fast path and the element-wise path of the sample quantiser give the
    // same PNG bytes, at both depths.
    let img = test_image(31, 45);
    let fortran = column_major(&img);
    assert_eq!(fortran, img);
    for depth in [BitDepth::Eight, BitDepth::Sixteen] {
        assert_eq!(
            encode_png(&img, depth).unwrap(),
            encode_png(&fortran, depth).unwrap()
        );
    }
}

/// `encode_png_with` writes through the `png` crate directly; the files must be the bytes that
/// `image`'s `PngEncoder` writes for the same settings (what it used before), for every mode,
/// both depths, odd sizes and non-contiguous images.
#[test]
fn png_files_are_the_bytes_images_encoder_writes() {
    use dgmn_io::{PngCompression, encode_png_with};
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let reference = |img: &Array2<f32>, depth: BitDepth, comp, filter| {
        let m = depth.max_value() as f32;
        // The `as` cast truncates after + 0.5: round half up, NaN-free inputs here.
        let q: Vec<u32> = img
            .iter()
            .map(|&v| (v.clamp(0.0, 1.0) * m + 0.5) as u32)
            .collect();
        let (bytes, color) = match depth {
            BitDepth::Eight => (
                q.iter().map(|&v| v as u8).collect::<Vec<u8>>(),
                image::ExtendedColorType::L8,
            ),
            BitDepth::Sixteen => (
                q.iter().flat_map(|&v| (v as u16).to_ne_bytes()).collect(),
                image::ExtendedColorType::L16,
            ),
        };
        let mut out = Vec::new();
        let (h, w) = img.dim();
        PngEncoder::new_with_quality(&mut out, comp, filter)
            .write_image(&bytes, w as u32, h as u32, color)
            .unwrap();
        out
    };
    let mut state = 99u64;
    let mut noisy = |h: usize, w: usize| {
        Array2::from_shape_fn((h, w), |_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Some values outside [0, 1] to exercise the clamp.
            1.2 * ((state >> 40) as f32 / (1u64 << 24) as f32) - 0.1
        })
    };
    let images = [
        noisy(1, 1),
        noisy(3, 7),
        noisy(230, 230),
        test_image(230, 230),
        column_major(&test_image(17, 40)),
        noisy(300, 301),
    ];
    let (mut s, mut out) = (Vec::new(), Vec::new());
    for img in &images {
        for depth in [BitDepth::Eight, BitDepth::Sixteen] {
            for (mode, comp, filter) in [
                (PngCompression::Fast, CompressionType::Fast, FilterType::Sub),
                (
                    PngCompression::Stored,
                    CompressionType::Uncompressed,
                    FilterType::NoFilter,
                ),
                (
                    PngCompression::Best,
                    CompressionType::Best,
                    FilterType::Adaptive,
                ),
            ] {
                encode_png_with(img, depth, mode, &mut s, &mut out).unwrap();
                assert!(
                    out == reference(img, depth, comp, filter),
                    "{:?} {depth:?} {mode:?}",
                    img.dim()
                );
            }
            // Auto is one of the two fast settings.
            encode_png_with(img, depth, PngCompression::Auto, &mut s, &mut out).unwrap();
            assert!(
                out == reference(img, depth, CompressionType::Fast, FilterType::Sub)
                    || out
                        == reference(
                            img,
                            depth,
                            CompressionType::Uncompressed,
                            FilterType::NoFilter
                        ),
                "{:?} {depth:?} auto",
                img.dim()
            );
        }
    }
}
