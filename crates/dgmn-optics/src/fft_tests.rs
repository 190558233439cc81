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

/// `(a, b, c, d)` with `m = 2^a·3^b·5^c·7^d`, or `None` for another prime factor.
fn exponents(mut m: usize) -> Option<[u32; 4]> {
    let mut e = [0u32; 4];
    for (k, p) in [2, 3, 5, 7].into_iter().enumerate() {
        while m % p == 0 {
            m /= p;
            e[k] += 1;
        }
    }
    (m == 1).then_some(e)
}

fn allowed(m: usize) -> bool {
    matches!(exponents(m), Some([a, _, c, d]) if a >= 1 && c + d <= 1)
}

#[test]
fn good_fft_size_is_the_smallest_allowed_size() {
    for n in 0..3000 {
        let m = good_fft_size(n);
        assert!(m >= n.max(2) && allowed(m), "{n} -> {m}");
        assert!(
            (n.max(2)..m).all(|k| !allowed(k)),
            "{n} -> {m}: a smaller size is allowed"
        );
    }
    // The grids of `params_example` (386 -> 432, not 2³·7² = 392), Table 3 fits on 230 × 230
    // images (532 -> 540) and the photographs' ranges (352 -> 360).
    assert_eq!(good_fft_size(386), 432);
    assert_eq!(good_fft_size(532), 540);
    assert_eq!(good_fft_size(352), 360);
    assert_eq!(good_fft_size(491), 504);
}

#[test]
fn good_fft_size_is_fast_and_total_for_any_size() {
    // Large sizes: an allowed size less than a third above n (2^a and 3·2^a alone are never
    // more than 1.5× apart), found without a search over the integers; beyond the largest
    // allowed size, usize::MAX.
    for n in [
        1usize << 20,
        1_000_003,
        (1 << 40) + 1,
        123_456_789_012,
        1 << 62,
    ] {
        let m = good_fft_size(n);
        assert!(
            m >= n && allowed(m) && (m as f64) < n as f64 * 1.34,
            "{n} -> {m}"
        );
    }
    assert_eq!(good_fft_size(usize::MAX), usize::MAX);
    assert_eq!(good_fft_size(usize::MAX - 1), usize::MAX);
    assert_eq!(good_fft_size(0), 2);
}

#[test]
fn an_absurd_grid_is_refused_before_allocating() {
    for (h, w, k) in [
        (usize::MAX, 10, 3),
        (10, usize::MAX / 2, 3),
        (1 << 25, 4, 1),
        (8, 8, usize::MAX),
    ] {
        let k = if k % 2 == 0 { k - 1 } else { k };
        match FftConvolver::new(h, w, k, k) {
            Err(OpticsError::GridTooLarge { .. }) => {}
            other => panic!("{h}×{w}, kernel {k}: {other:?}"),
        }
    }
    assert!(FftConvolver::new(230, 230, 303, 303).is_ok());
}
