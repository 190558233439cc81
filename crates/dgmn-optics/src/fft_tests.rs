//! [`FftConvolver::image_spectrum`] (only the image's own rows transformed, the padded rows'
//! spectra copied) against the transform of the whole edge-replicated grid that it replaced.

use super::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// The spectrum the old `image_spectrum` computed: every row of the padded grid filled
/// (nearest image pixel) and transformed.
fn full_grid_spectrum(conv: &FftConvolver, image: ArrayView2<'_, f32>) -> Spectrum {
    let mut out = conv.new_spectrum();
    let mut work = conv.new_work();
    let (h, w, pr, pc) = (
        conv.h as isize,
        conv.w as isize,
        conv.pad_r as isize,
        conv.pad_c as isize,
    );
    conv.fft
        .forward(&mut out.data, &mut work.inner, |p, row| {
            let src = (p as isize - pr).clamp(0, h - 1) as usize;
            for (q, v) in row.iter_mut().enumerate() {
                *v = image[[src, (q as isize - pc).clamp(0, w - 1) as usize]];
            }
            true
        })
        .unwrap();
    out
}

#[test]
fn replicated_rows_give_the_full_grid_spectrum_bit_for_bit() {
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    // (height, width, max kernel rows, max kernel cols): one-pixel images, no padding at all,
    // padding on one axis only, the generator's 230×230 with params_example's and Table 3's
    // largest kernels.
    for (h, w, kr, kc) in [
        (1, 1, 1, 1),
        (1, 7, 5, 3),
        (6, 1, 9, 1),
        (9, 11, 1, 1),
        (9, 11, 1, 7),
        (9, 11, 7, 1),
        (17, 12, 15, 15),
        (64, 48, 31, 61),
        (230, 230, 131, 131),
    ] {
        let conv = FftConvolver::new(h, w, kr, kc).unwrap();
        let image = Array2::from_shape_fn((h, w), |_| rng.random::<f32>());
        let want = full_grid_spectrum(&conv, image.view());
        let mut got = conv.new_spectrum();
        conv.image_spectrum(image.view(), &mut conv.new_work(), &mut got)
            .unwrap();
        // A transposed view of the same pixels (rows not contiguous) takes the same path.
        let t = image.t().to_owned();
        let mut got_t = conv.new_spectrum();
        conv.image_spectrum(t.t(), &mut conv.new_work(), &mut got_t)
            .unwrap();
        for (k, ((a, b), c)) in got.data.iter().zip(&want.data).zip(&got_t.data).enumerate() {
            assert!(
                a.re.to_bits() == b.re.to_bits() && a.im.to_bits() == b.im.to_bits(),
                "{h}x{w}, kernel {kr}x{kc}: bin {k}: {a} vs {b}"
            );
            assert!(a.re.to_bits() == c.re.to_bits() && a.im.to_bits() == c.im.to_bits());
        }
    }
}

#[test]
fn replicated_row_range_is_checked() {
    let conv = FftConvolver::new(4, 4, 3, 3).unwrap();
    let mut out = conv.new_spectrum();
    let mut work = conv.new_work();
    let nr = conv.fft.nr;
    for rows in [0..0, 2..2, 0..nr + 1] {
        let r =
            conv.fft
                .forward_replicated(&mut out.data, &mut work.inner, rows.clone(), |_, _| true);
        assert!(
            matches!(r, Err(OpticsError::ShapeMismatch { .. })),
            "{rows:?}: {r:?}"
        );
    }
}

/// The row pass one row at a time, as before the rows were moved in blocks: transform row `p`,
/// write its spectrum down column `c` at `c * nr + p`; zero rows give zero spectra.
fn forward_row_by_row(
    fft: &Fft2<f32>,
    spec: &mut [Complex<f32>],
    mut fill: impl FnMut(usize, &mut [f32]) -> bool,
) {
    let mut real = vec![0.0f32; fft.nc];
    let mut row = vec![Complex::new(0.0f32, 0.0); fft.nfc];
    for p in 0..fft.nr {
        if fill(p, &mut real) {
            fft.r2c.process(&mut real, &mut row).unwrap();
        } else {
            row.fill(Complex::new(0.0, 0.0));
        }
        for (c, v) in row.iter().enumerate() {
            spec[c * fft.nr + p] = *v;
        }
    }
    fft.col_fwd.process(spec);
}

/// The inverse one row at a time (the reference for the blocked gather).
fn inverse_row_by_row(
    fft: &Fft2<f32>,
    spec: &mut [Complex<f32>],
    rows: std::ops::Range<usize>,
) -> Vec<Vec<f32>> {
    fft.col_inv.process(spec);
    let mut out = Vec::new();
    let mut row = vec![Complex::new(0.0f32, 0.0); fft.nfc];
    let mut real = vec![0.0f32; fft.nc];
    for p in rows {
        for (c, v) in row.iter_mut().enumerate() {
            *v = spec[c * fft.nr + p];
        }
        row[0].im = 0.0;
        if fft.nc % 2 == 0 {
            row[fft.nfc - 1].im = 0.0;
        }
        fft.c2r.process(&mut row, &mut real).unwrap();
        out.push(real.clone());
    }
    out
}

fn same_bits(a: &[Complex<f32>], b: &[Complex<f32>]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| x.re.to_bits() == y.re.to_bits() && x.im.to_bits() == y.im.to_bits())
}

#[test]
fn blocked_row_passes_match_row_by_row_bit_for_bit() {
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    // Row counts below, at and around multiples of the block; odd and even row lengths; some
    // rows zero (a kernel's grid), some blocks all zero.
    for (nr, nc) in [
        (1, 2),
        (2, 1),
        (7, 9),
        (8, 8),
        (9, 16),
        (17, 15),
        (30, 22),
        (64, 40),
    ] {
        let fft = Fft2::<f32>::new(nr, nc);
        let grid: Vec<Vec<f32>> = (0..nr)
            .map(|_| (0..nc).map(|_| rng.random::<f32>() - 0.5).collect())
            .collect();
        let zero_row = |p: usize| p % 5 == 3 || (9..18).contains(&p);
        let fill = |p: usize, row: &mut [f32]| {
            if zero_row(p) {
                return false;
            }
            row.copy_from_slice(&grid[p]);
            true
        };
        let mut want = vec![Complex::new(0.0, 0.0); fft.spec_len()];
        forward_row_by_row(&fft, &mut want, fill);
        let mut got = vec![Complex::new(1.0, 1.0); fft.spec_len()];
        let mut work = fft.work();
        fft.forward(&mut got, &mut work, fill).unwrap();
        assert!(same_bits(&got, &want), "forward {nr}x{nc}");
        // Inverse over all rows and over an inner range.
        for rows in [0..nr, nr / 3..nr - nr / 4] {
            let mut a = want.clone();
            let reference = inverse_row_by_row(&fft, &mut a, rows.clone());
            let mut b = want.clone();
            let mut emitted = Vec::new();
            fft.inverse(&mut b, &mut work, rows.clone(), |p, row| {
                emitted.push((p, row.to_vec()))
            })
            .unwrap();
            assert_eq!(emitted.len(), rows.len());
            for ((p, row), (q, r)) in emitted.iter().zip(rows.clone().zip(&reference)) {
                assert_eq!(*p, q);
                assert!(
                    row.iter().zip(r).all(|(x, y)| x.to_bits() == y.to_bits()),
                    "inverse {nr}x{nc}, row {p}"
                );
            }
        }
        let mut spec = want.clone();
        assert!(
            fft.inverse(&mut spec, &mut work, 0..nr + 1, |_, _| ())
                .is_err()
        );
    }
}

#[test]
fn finiteness_pass_finds_every_non_finite_value() {
    let base = Array2::from_shape_fn((5, 37), |(r, c)| (r * 37 + c) as f32 * 1e-3);
    assert!(all_finite(base.view()));
    assert!(all_finite(base.t()));
    for bad in [
        f32::NAN,
        -f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::from_bits(0x7f80_0001),
    ] {
        for (r, c) in [(0, 0), (2, 17), (4, 36)] {
            let mut a = base.clone();
            a[[r, c]] = bad;
            assert!(!all_finite(a.view()), "{bad} at ({r}, {c})");
            assert!(!all_finite(a.t()), "{bad} at ({r}, {c}), transposed");
        }
    }
    for ok in [
        f32::MAX,
        f32::MIN,
        f32::MIN_POSITIVE,
        f32::from_bits(1),
        -0.0,
    ] {
        let mut a = base.clone();
        a[[1, 1]] = ok;
        assert!(all_finite(a.view()), "{ok}");
    }
}
