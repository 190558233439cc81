//! The blocked row passes of [`Fft2`] against the row-by-row passes they replaced.

use super::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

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
fn a_bad_inverse_row_range_is_refused_before_the_spectrum_is_touched() {
    let fft = Fft2::<f32>::new(12, 10);
    let mut work = fft.work();
    let spec: Vec<Complex<f32>> = (0..fft.spec_len())
        .map(|k| Complex::new(k as f32, -(k as f32)))
        .collect();
    for rows in [0..13, 11..15] {
        let mut s = spec.clone();
        let e = fft.inverse(&mut s, &mut work, rows.clone(), |_, _| {});
        assert!(
            matches!(
                e,
                Err(OpticsError::ShapeMismatch {
                    what: "inverse row range",
                    ..
                })
            ),
            "{rows:?}: {e:?}"
        );
        assert!(same_bits(&s, &spec), "{rows:?}: the spectrum was changed");
    }
    let mut s = spec.clone();
    let mut short = spec[..spec.len() - 1].to_vec();
    assert!(
        fft.inverse(&mut short, &mut work, 0..12, |_, _| {})
            .is_err()
    );
    assert!(fft.inverse(&mut s, &mut work, 0..12, |_, _| {}).is_ok());
}
