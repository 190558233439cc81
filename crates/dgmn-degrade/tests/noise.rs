//! Noise statistics per eq. 1, the flat-image rule, fixed σ, determinism.

use dgmn_degrade::*;
use ndarray::Array2;

/// Four vertical bands of gray levels, 60 px wide each.
fn bands() -> Array2<f32> {
    let levels = [0.1f32, 0.4, 0.65, 0.85];
    Array2::from_shape_fn((120, 240), |(_, j)| levels[j / 60])
}

/// Mild blur: Airy core ~2 px, kernels at most 21 px, so band centres stay flat.
fn mild() -> DgmnParams {
    DgmnParams {
        na: 0.15,
        kd: 11,
        ks: 1.0,
        gk: 21,
        gs: 1.0,
        kv: 0.0,
        theta: 0.0,
    }
}

fn std_in(noisy: &Array2<f32>, clean: &Array2<f32>, band: usize) -> (f64, f64) {
    let (mut s, mut s2, mut n, mut level) = (0.0, 0.0, 0.0, 0.0);
    for i in 20..100 {
        for j in band * 60 + 20..band * 60 + 40 {
            let d = f64::from(noisy[[i, j]] - clean[[i, j]]);
            s += d;
            s2 += d * d;
            n += 1.0;
            level += f64::from(clean[[i, j]]);
        }
    }
    let mean = s / n;
    ((s2 / n - mean * mean).sqrt(), level / n)
}

#[test]
fn per_region_std_follows_eq1() {
    let ideal = bands();
    let r = Renderer::new(
        ideal.view(),
        &ParamRanges::table3(),
        RenderOptions::default(),
    )
    .unwrap();
    let mut s = r.scratch();
    let mut clean = Array2::zeros(ideal.dim());
    r.blur_into(&mild(), Model::M3, &mut s, &mut clean).unwrap();
    let (lo, hi) = clean
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let mut noisy = Array2::zeros(ideal.dim());
    for seed in [1u64, 2] {
        r.render(&mild(), Model::M3, Some(seed), &mut s, &mut noisy)
            .unwrap();
        for band in 0..4 {
            let (sd, level) = std_in(&noisy, &clean, band);
            let want = PAPER_SIGMA_MIN
                + (PAPER_SIGMA_MAX - PAPER_SIGMA_MIN) * (level - f64::from(lo))
                    / f64::from(hi - lo);
            // 1600 samples: relative standard error of the std ≈ 1.8 %.
            assert!(
                (sd / want - 1.0).abs() < 0.08,
                "band {band}: std {sd}, eq. 1 gives {want}"
            );
        }
    }
    // The darkest band is near σ_min, the brightest near σ_max.
    let (sd0, _) = std_in(&noisy, &clean, 0);
    let (sd3, _) = std_in(&noisy, &clean, 3);
    assert!(sd3 > 2.5 * sd0, "{sd0} {sd3}");
}

#[test]
fn fixed_sigma_for_m1() {
    let ideal = bands();
    let r = Renderer::new(
        ideal.view(),
        &ParamRanges::table3(),
        RenderOptions::default(),
    )
    .unwrap();
    let mut s = r.scratch();
    let mut clean = Array2::zeros(ideal.dim());
    let mut noisy = Array2::zeros(ideal.dim());
    r.blur_into(&mild(), Model::M1, &mut s, &mut clean).unwrap();
    r.render(&mild(), Model::M1, Some(5), &mut s, &mut noisy)
        .unwrap();
    for band in 0..4 {
        let (sd, _) = std_in(&noisy, &clean, band);
        assert!(
            (sd / DEFAULT_FIXED_SIGMA - 1.0).abs() < 0.08,
            "band {band}: {sd}"
        );
    }
}

#[test]
fn flat_image_gets_midpoint_sigma_not_nan() {
    let flat = Array2::from_elem((100, 100), 0.5f32);
    let r = Renderer::new(
        flat.view(),
        &ParamRanges::table3(),
        RenderOptions::default(),
    )
    .unwrap();
    let mut s = r.scratch();
    let mut out = Array2::zeros((100, 100));
    r.render(&mild(), Model::Dgmn, Some(3), &mut s, &mut out)
        .unwrap();
    assert!(out.iter().all(|v| v.is_finite()));
    let n = out.len() as f64;
    let mean = out.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let sd = (out
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let want = 0.5 * (PAPER_SIGMA_MIN + PAPER_SIGMA_MAX);
    assert!((sd / want - 1.0).abs() < 0.05, "{sd} vs {want}");
    assert!((mean - 0.5).abs() < 1e-3);
    let nm = NoiseModel::paper_adaptive();
    assert_eq!(nm.sigma_at(0.3, 0.3, 0.3), want);
}

#[test]
fn noise_apply_matches_render_and_clips() {
    let ideal = bands();
    let r = Renderer::new(
        ideal.view(),
        &ParamRanges::table3(),
        RenderOptions::default(),
    )
    .unwrap();
    let mut s = r.scratch();
    let mut a = Array2::zeros(ideal.dim());
    let mut b = Array2::zeros(ideal.dim());
    r.render(&mild(), Model::Dgmn, Some(11), &mut s, &mut a)
        .unwrap();
    r.blur_into(&mild(), Model::Dgmn, &mut s, &mut b).unwrap();
    NoiseModel::paper_adaptive()
        .apply(b.view_mut(), 11)
        .unwrap();
    assert_eq!(a, b);
    let mut bright = Array2::from_elem((50, 50), 0.999f32);
    bright[[0, 0]] = 0.0;
    NoiseModel::Fixed { sigma: 0.5 }
        .apply(bright.view_mut(), 1)
        .unwrap();
    assert!(bright.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(bright.iter().any(|&v| v == 1.0) && bright.iter().any(|&v| v == 0.0));
}

#[test]
fn noise_bad_inputs() {
    let mut img = Array2::from_elem((4, 4), 0.5f32);
    assert!(
        NoiseModel::Fixed { sigma: f64::NAN }
            .apply(img.view_mut(), 0)
            .is_err()
    );
    assert!(
        NoiseModel::Fixed { sigma: -0.1 }
            .apply(img.view_mut(), 0)
            .is_err()
    );
    assert!(
        NoiseModel::IntensityDependent {
            sigma_min: 0.05,
            sigma_max: 0.01
        }
        .apply(img.view_mut(), 0)
        .is_err()
    );
    let mut empty = Array2::<f32>::zeros((0, 4));
    assert!(matches!(
        NoiseModel::paper_fixed().apply(empty.view_mut(), 0),
        Err(DegradeError::EmptyImage { .. })
    ));
}

/// A Poisson–Gaussian noise with a pedestal (`b < 0`): valid while the pedestal `−b / a` is
/// below full scale; no noise below it, `√(a·I + b)` above it, as rendered.
#[test]
fn a_pedestal_is_a_negative_intercept_below_full_scale() {
    let ped = NoiseModel::PoissonGaussian { a: 2e-4, b: -4e-6 };
    assert!(ped.validate().is_ok());
    for bad in [
        NoiseModel::PoissonGaussian { a: 2e-4, b: -2e-4 },
        NoiseModel::PoissonGaussian { a: 0.0, b: -1e-6 },
        NoiseModel::PoissonGaussian { a: -1e-4, b: 1e-6 },
        NoiseModel::PoissonGaussian {
            a: 2e-4,
            b: f64::NAN,
        },
    ] {
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("pedestal"), "{e}");
    }
    assert_eq!(ped.sigma_at(0.01, 0.0, 1.0), 0.0);
    assert!((ped.sigma_at(0.5, 0.0, 1.0) - (2e-4f64 * 0.5 - 4e-6).sqrt()).abs() < 1e-9);
    // Rendered: a flat field below the pedestal stays noise-free, one above it is noisy.
    let mut below = Array2::from_elem((32, 32), 0.01f32);
    ped.apply(below.view_mut(), 3).unwrap();
    assert!(below.iter().all(|&v| v == 0.01));
    let mut above = Array2::from_elem((64, 64), 0.5f32);
    ped.apply(above.view_mut(), 3).unwrap();
    let sd = {
        let m = above.mean().unwrap();
        (above.mapv(|v| (v - m).powi(2)).mean().unwrap() as f64).sqrt()
    };
    let want = (2e-4f64 * 0.5 - 4e-6).sqrt();
    assert!((sd / want - 1.0).abs() < 0.05, "σ {sd} against {want}");
}
