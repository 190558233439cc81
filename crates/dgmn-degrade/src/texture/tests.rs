//! Tests of the noise textures and the JPEG coder.

use super::*;

#[test]
fn ijg_tables_and_quality() {
    assert_eq!(ijg_luma_table(50), STD_LUMA_TABLE);
    let q75 = ijg_luma_table(75);
    assert_eq!(&q75[..8], &[8, 6, 5, 8, 12, 20, 26, 31]);
    for q in [10, 50, 75, 90, 95] {
        assert_eq!(jpeg_quality_estimate(&ijg_luma_table(q)), Some(q));
    }
}

#[test]
fn rounding_matches_f32_round() {
    for x in [
        0.0f32,
        -0.0,
        0.5,
        -0.5,
        1.5,
        -1.5,
        2.5,
        0.499_999_97,
        -0.499_999_97,
        254.5,
        1e7 + 0.5,
        -3.2,
        7.7,
        1e9,
    ] {
        assert_eq!(round_half_away(x), x.round(), "{x}");
    }
    let mut s = 1u32;
    for _ in 0..100_000 {
        s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let x = (s as f32 / u32::MAX as f32 - 0.5) * 600.0;
        assert_eq!(round_half_away(x), x.round(), "{x}");
    }
}

#[test]
fn dct_basis_is_orthonormal() {
    let c = dct_basis();
    for a in 0..8 {
        for b in 0..8 {
            let s: f32 = (0..8).map(|x| c[a][x] * c[b][x]).sum();
            let want = if a == b { 1.0 } else { 0.0 };
            assert!((s - want).abs() < 1e-6, "{a} {b} {s}");
        }
    }
}

/// With every step 1 the coding is nearly lossless: the coefficients' rounding moves a
/// pixel by at most one level, and few pixels at all.
#[test]
fn unit_steps_are_nearly_lossless() {
    let mut img = Array2::from_shape_fn((21, 19), |(r, c)| {
        (0.5 + 0.4 * ((r * 7 + c * 3) as f32 * 0.37).sin()).clamp(0.0, 1.0)
    });
    let want = img.mapv(|v| (v * 255.0).round());
    for off in [[0, 0], [3, 5]] {
        let mut x = img.clone();
        jpeg_code(x.view_mut(), &[1; 64], off).unwrap();
        let moved = x
            .iter()
            .zip(&want)
            .filter(|&(&a, &b)| (a * 255.0).round() != b)
            .count();
        let worst = x
            .iter()
            .zip(&want)
            .map(|(&a, &b)| ((a * 255.0).round() - b).abs())
            .fold(0.0f32, f32::max);
        assert!(
            worst <= 1.0 && moved * 10 < x.len(),
            "{off:?}: {moved} moved, worst {worst}"
        );
    }
    // Coarse steps change a textured image, and the coded image is 8-bit.
    jpeg_code(img.view_mut(), &ijg_luma_table(30), [0, 0]).unwrap();
    let moved = img
        .iter()
        .zip(&want)
        .filter(|&(&a, &b)| (a * 255.0).round() != b)
        .count();
    assert!(moved * 2 > img.len(), "{moved}");
    assert!(
        img.iter()
            .all(|&v| ((v * 255.0).round() - v * 255.0).abs() < 1e-3)
    );
}

/// A flat block keeps its level when the DC step divides its DC coefficient `8 (v − 128)`
/// (quality 75: step 8) and moves to the nearest multiple otherwise (quality 10: step 80),
/// as JPEG does.
#[test]
fn a_flat_block_keeps_or_rounds_its_dc() {
    let mut img = Array2::from_elem((16, 16), 100.0 / 255.0);
    jpeg_code(img.view_mut(), &ijg_luma_table(75), [2, 6]).unwrap();
    assert!(img.iter().all(|&v| (v - 100.0 / 255.0).abs() < 1e-6));
    // DC = 8 · (100 − 128) = −224 → −240 (3 steps of 80) → level 128 − 30 = 98.
    let mut img = Array2::from_elem((8, 8), 100.0 / 255.0);
    jpeg_code(img.view_mut(), &ijg_luma_table(10), [0, 0]).unwrap();
    assert!(
        img.iter().all(|&v| (v - 98.0 / 255.0).abs() < 1e-6),
        "{img:?}"
    );
}

#[test]
fn validation_names_the_problem() {
    let e = NoiseTexture::Kernel {
        size: 3,
        taps: vec![1.0; 9],
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("Σ taps²"), "{e}");
    let e = NoiseTexture::Jpeg {
        table: vec![1; 63],
        grid_offset: [0, 0],
        pre_kernel: vec![],
    }
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("63 entries"), "{e}");
    let mut t = vec![1u16; 64];
    t[5] = 0;
    assert!(jpeg_code(Array2::zeros((4, 4)).view_mut(), &t, [0, 0]).is_err());
    assert!(jpeg_code(Array2::zeros((4, 4)).view_mut(), &[1; 64], [8, 0]).is_err());
}

/// A kernel made from the autocorrelation of a known kernel has nearly that
/// autocorrelation.
#[test]
fn kernel_from_correlation_reproduces_it() {
    // A 3×3 separable blur, normalised.
    let k1 = [0.25f64, 0.5, 0.25];
    let mut taps: Vec<f32> = Vec::new();
    for a in k1 {
        for b in k1 {
            taps.push((a * b) as f32);
        }
    }
    let e: f32 = taps.iter().map(|t| t * t).sum();
    taps.iter_mut().for_each(|t| *t /= e.sqrt());
    let want = kernel_autocorrelation(3, &taps, 2);
    let NoiseTexture::Kernel { size, taps: got } =
        NoiseTexture::kernel_from_correlation(&want).unwrap()
    else {
        panic!("a kernel")
    };
    assert_eq!(size, 5);
    let have = kernel_autocorrelation(5, &got, 2);
    for (a, b) in want.iter().zip(&have) {
        assert!((a - b).abs() < 0.02, "{want:?} vs {have:?}");
    }
    // White noise's correlation gives (nearly) the identity kernel.
    let mut white = vec![0.0; 9];
    white[4] = 1.0;
    let NoiseTexture::Kernel { taps, .. } = NoiseTexture::kernel_from_correlation(&white).unwrap()
    else {
        panic!()
    };
    assert!((taps[4] - 1.0).abs() < 1e-4, "{taps:?}");
    assert!(NoiseTexture::kernel_from_correlation(&[0.0; 4]).is_err());
}

/// Correlated normals have unit variance and the kernel's autocorrelation.
#[test]
fn textured_normals_have_the_kernel_correlation() {
    let corr = [
        0.0, 0.05, 0.1, 0.05, 0.0, //
        0.05, 0.2, 0.45, 0.2, 0.05, //
        0.1, 0.5, 1.0, 0.5, 0.1, //
        0.05, 0.2, 0.45, 0.2, 0.05, //
        0.0, 0.05, 0.1, 0.05, 0.0,
    ];
    let NoiseTexture::Kernel { size, taps } = NoiseTexture::kernel_from_correlation(&corr).unwrap()
    else {
        panic!()
    };
    let want = kernel_autocorrelation(size, &taps, 2);
    let mut z = Array2::zeros((400, 400));
    let mut pad = Array2::zeros((0, 0));
    fill_textured_normals(z.view_mut(), 9, size, &taps, &mut pad);
    let n = z.len() as f64;
    let var: f64 = z.iter().map(|&v| f64::from(v).powi(2)).sum::<f64>() / n;
    assert!((var - 1.0).abs() < 0.02, "variance {var}");
    let lag = |dy: usize, dx: usize| -> f64 {
        let (h, w) = z.dim();
        let mut s = 0.0;
        for r in 0..h - dy {
            for c in 0..w - dx {
                s += f64::from(z[[r, c]]) * f64::from(z[[r + dy, c + dx]]);
            }
        }
        s / ((h - dy) * (w - dx)) as f64 / var
    };
    for (dy, dx) in [(0usize, 1usize), (1, 0), (1, 1), (0, 2), (2, 0)] {
        let w = want[(dy + 2) * 5 + dx + 2];
        assert!(
            (lag(dy, dx) - w).abs() < 0.02,
            "lag ({dy},{dx}): {} vs {w}",
            lag(dy, dx)
        );
    }
}

#[test]
fn jpeg_removes_noise_and_the_gain_curve_increases() {
    let t = ijg_luma_table(75);
    let g = jpeg_noise_gain(&t, &[], 0.57, &[0.005, 0.01, 0.02, 0.04], 3).unwrap();
    for w in g.windows(2) {
        assert!(w[1].1 > w[0].1, "{g:?}");
    }
    for &(s, c) in &g {
        assert!(c < s, "{g:?}");
    }
    // Quality 100 (steps 1) keeps the noise but for the 8-bit rounding.
    let g = jpeg_noise_gain(&[1; 64], &[], 0.5, &[0.02], 3).unwrap();
    assert!((g[0].1 / 0.02 - 1.0).abs() < 0.02, "{g:?}");
}
