//! FFT convolution against direct convolution, and composition equivalences.

use dgmn_optics::*;
use ndarray::Array2;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

fn random_image(h: usize, w: usize, seed: u64) -> Array2<f32> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    Array2::from_shape_fn((h, w), |_| rng.random::<f32>())
}

fn random_kernel(r: usize, c: usize, seed: u64) -> Kernel {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0xABCD);
    Kernel::new(Array2::from_shape_fn((r, c), |_| rng.random::<f64>())).unwrap()
}

fn max_abs_diff(a: &Array2<f32>, b: &Array2<f32>) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn fft_equals_direct(h in 1usize..20, w in 1usize..20, kr2 in 0usize..14, kc2 in 0usize..14,
                         extra in 0usize..6, seed in any::<u64>()) {
        let (kr, kc) = (2 * kr2 + 1, 2 * kc2 + 1);
        let img = random_image(h, w, seed);
        let k = random_kernel(kr, kc, seed);
        // Plan for a larger maximum than the kernel (kernels may also exceed the image).
        let conv = FftConvolver::new(h, w, kr + 2 * extra, kc + 2 * extra).unwrap();
        let fast = conv.convolve(img.view(), &k).unwrap();
        let slow = convolve_direct(img.view(), k.view()).unwrap();
        prop_assert!(max_abs_diff(&fast, &slow) < 2e-5, "diff {}", max_abs_diff(&fast, &slow));
    }
}

#[test]
fn frequency_composition_equals_spatial_composition() {
    let (h, w) = (23, 17);
    let img = random_image(h, w, 7);
    let a = random_kernel(9, 5, 1);
    let b = random_kernel(7, 11, 2);
    let ab = compose(&[&a, &b]);
    assert_eq!(ab.dim(), (15, 15));
    let conv = FftConvolver::new(h, w, 15, 15).unwrap();
    let mut work = conv.new_work();
    let mut si = conv.new_spectrum();
    let mut sa = conv.new_spectrum();
    let mut sb = conv.new_spectrum();
    conv.image_spectrum(img.view(), &mut work, &mut si).unwrap();
    conv.kernel_spectrum(a.view(), &mut work, &mut sa).unwrap();
    conv.kernel_spectrum(b.view(), &mut work, &mut sb).unwrap();
    sa.mul_assign(&sb).unwrap();
    si.mul_assign(&sa).unwrap();
    let mut out = Array2::zeros((h, w));
    conv.inverse(&mut si, &mut work, out.view_mut()).unwrap();
    let direct = convolve_direct(img.view(), ab.view()).unwrap();
    assert!(max_abs_diff(&out, &direct) < 2e-5);

    // Equivalent: pad once by the composite radius, convolve by A then B
    // without re-padding (valid region).
    let (pr, pc) = (7usize, 7usize);
    let padded = Array2::from_shape_fn((h + 2 * pr, w + 2 * pc), |(i, j)| {
        img[[
            (i as isize - pr as isize).clamp(0, h as isize - 1) as usize,
            (j as isize - pc as isize).clamp(0, w as isize - 1) as usize,
        ]] as f64
    });
    let pa = convolve_full(padded.view(), a.view());
    let pab = convolve_full(pa.view(), b.view());
    // full conv of padded (h+14) with 15-wide composite: output index i+14 ↔ image i.
    let mut worst = 0.0f64;
    for i in 0..h {
        for j in 0..w {
            worst = worst.max((pab[[i + 14, j + 14]] - direct[[i, j]] as f64).abs());
        }
    }
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn separable_gaussian_factors_equal_kernel_spectrum() {
    let (h, w) = (30, 26);
    let img = random_image(h, w, 3);
    let mix = DefocusMixture::default();
    let g = defocus_kernel(21, 3.0, &mix).unwrap();
    let conv = FftConvolver::new(h, w, 21, 21).unwrap();
    let mut work = conv.new_work();
    let mut si = conv.new_spectrum();
    conv.image_spectrum(img.view(), &mut work, &mut si).unwrap();
    let (nfc, nr) = conv.factor_lens();
    let mut facs = Vec::new();
    let mut prof = vec![0.0; 21];
    for (&s, &wt) in mix.scales().iter().zip(mix.weights()) {
        gaussian_profile_into(&mut prof, 3.0 * s).unwrap();
        let mut cf = vec![0.0f32; nfc];
        let mut rf = vec![0.0f32; nr];
        conv.profile_factors(&prof, &mut work, &mut cf, &mut rf)
            .unwrap();
        facs.push((wt as f32, cf, rf));
    }
    let terms: Vec<(f32, &[f32], &[f32])> = facs
        .iter()
        .map(|(w, c, r)| (*w, c.as_slice(), r.as_slice()))
        .collect();
    si.mul_separable_sum(&terms).unwrap();
    let mut out = Array2::zeros((h, w));
    conv.inverse(&mut si, &mut work, out.view_mut()).unwrap();
    let direct = convolve_direct(img.view(), g.view()).unwrap();
    assert!(
        max_abs_diff(&out, &direct) < 2e-5,
        "{}",
        max_abs_diff(&out, &direct)
    );
}

#[test]
fn convolver_rejects_bad_buffers() {
    let conv = FftConvolver::new(10, 12, 7, 7).unwrap();
    let other = FftConvolver::new(40, 40, 7, 7).unwrap();
    let img = random_image(10, 12, 1);
    let mut work = conv.new_work();
    let mut spec = other.new_spectrum();
    assert!(
        conv.image_spectrum(img.view(), &mut work, &mut spec)
            .is_err()
    );
    let mut spec = conv.new_spectrum();
    let mut wrong_work = other.new_work();
    assert!(
        conv.image_spectrum(img.view(), &mut wrong_work, &mut spec)
            .is_err()
    );
    let big = random_kernel(9, 9, 1);
    assert!(matches!(
        conv.kernel_spectrum(big.view(), &mut work, &mut spec),
        Err(OpticsError::KernelTooLarge { .. })
    ));
    let bad = random_image(11, 12, 1);
    assert!(
        conv.image_spectrum(bad.view(), &mut work, &mut spec)
            .is_err()
    );
    let mut nan = img.clone();
    nan[[3, 4]] = f32::NAN;
    assert!(matches!(
        conv.image_spectrum(nan.view(), &mut work, &mut spec),
        Err(OpticsError::NonFiniteImage { row: 3, col: 4 })
    ));
    assert!(FftConvolver::new(0, 5, 3, 3).is_err());
    assert!(FftConvolver::new(5, 5, 4, 3).is_err());
    let mut out = Array2::zeros((10, 11));
    assert!(conv.inverse(&mut spec, &mut work, out.view_mut()).is_err());
}
