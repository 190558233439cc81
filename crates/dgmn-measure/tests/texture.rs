//! The noise-texture estimator on noise of known correlation: white, correlated by a known
//! kernel (its autocorrelation is computed exactly), and JPEG-coded at several qualities (the
//! truth measured directly on a flat field of the same noise), under a tilted backlight and
//! around a dark droplet that the estimator must ignore.

use dgmn_degrade::NoiseTexture;
use dgmn_degrade::normals::fill_standard_normals;
use dgmn_degrade::texture::{
    fill_textured_normals, ijg_luma_table, jpeg_code, kernel_autocorrelation,
};
use dgmn_measure::{NoiseOptions, estimate_correlation, estimate_noise};
use ndarray::Array2;

const N: usize = 320;

/// A tilted backlight with a dark disc.
fn scene(tilt: bool, disc: bool) -> Array2<f32> {
    Array2::from_shape_fn((N, N), |(r, c)| {
        let b = if tilt {
            0.45 + 0.25 * c as f32 / N as f32 + 0.1 * r as f32 / N as f32
        } else {
            0.57
        };
        let d = ((r as f32 - 150.0).powi(2) + (c as f32 - 170.0).powi(2)).sqrt();
        if disc && d < 40.0 { 0.05 * b } else { b }
    })
}

fn noisy(scene: &Array2<f32>, z: &Array2<f32>, sigma: f32) -> Array2<f32> {
    ndarray::Zip::from(scene)
        .and(z)
        .map_collect(|&s, &n| (s + sigma * n).clamp(0.0, 1.0))
}

/// Direct autocorrelation of a flat field's values at `(dy, dx)`.
fn direct(img: &Array2<f32>, dy: isize, dx: isize) -> f64 {
    let (h, w) = img.dim();
    let mean = img.iter().map(|&v| f64::from(v)).sum::<f64>() / (h * w) as f64;
    let var = img
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / (h * w) as f64;
    let mut s = 0.0;
    let mut n = 0usize;
    for r in 0..h as isize {
        for c in 0..w as isize {
            let (r2, c2) = (r + dy, c + dx);
            if r2 < 0 || c2 < 0 || r2 >= h as isize || c2 >= w as isize {
                continue;
            }
            s += (f64::from(img[[r as usize, c as usize]]) - mean)
                * (f64::from(img[[r2 as usize, c2 as usize]]) - mean);
            n += 1;
        }
    }
    s / n as f64 / var
}

const LAGS: [(isize, isize); 8] = [
    (0, 1),
    (1, 0),
    (1, 1),
    (1, -1),
    (0, 2),
    (2, 0),
    (1, 2),
    (2, 1),
];

fn measure(img: &Array2<f32>) -> dgmn_measure::NoiseCorrelation {
    let opts = NoiseOptions::default();
    let nlf = estimate_noise(img, None, &opts).unwrap();
    estimate_correlation(img, None, &nlf, &opts).unwrap()
}

#[test]
fn white_noise_is_white() {
    let mut z = Array2::zeros((N, N));
    fill_standard_normals(z.view_mut(), 11);
    for (tilt, disc) in [(false, false), (true, true)] {
        let c = measure(&noisy(&scene(tilt, disc), &z, 0.01));
        for (dy, dx) in LAGS {
            assert!(
                c.at(dy, dx).abs() < 0.04,
                "tilt {tilt}: ρ({dy},{dx}) = {}",
                c.at(dy, dx)
            );
        }
        assert!(!c.significant, "{c:?}");
        assert!(c.standard_error < 0.02, "{c:?}");
    }
}

#[test]
fn kernel_correlated_noise_has_the_kernels_autocorrelation() {
    for sigma_k in [0.5f64, 0.8] {
        // A Gaussian kernel of σ_k, 5×5, normalised to Σk² = 1.
        let mut taps: Vec<f32> = Vec::new();
        for y in -2i32..=2 {
            for x in -2i32..=2 {
                taps.push((-(f64::from(x * x + y * y)) / (2.0 * sigma_k * sigma_k)).exp() as f32);
            }
        }
        let e: f32 = taps.iter().map(|t| t * t).sum();
        taps.iter_mut().for_each(|t| *t /= e.sqrt());
        let truth = kernel_autocorrelation(5, &taps, 2);
        let mut z = Array2::zeros((N, N));
        let mut pad = Array2::zeros((0, 0));
        fill_textured_normals(z.view_mut(), 5, 5, &taps, &mut pad);
        let c = measure(&noisy(&scene(true, true), &z, 0.012));
        for (dy, dx) in LAGS {
            let t = truth[((dy + 2) * 5 + dx + 2) as usize];
            assert!(
                (c.at(dy, dx) - t).abs() < 0.04,
                "σ_k {sigma_k}: ρ({dy},{dx}) = {} vs {t}",
                c.at(dy, dx)
            );
        }
        assert!(c.significant);
        // The kernel made from the measured map reproduces the lag-1 and lag-2 values.
        let NoiseTexture::Kernel { size, taps } =
            NoiseTexture::kernel_from_correlation(&c.map).unwrap()
        else {
            panic!("a kernel")
        };
        let back = kernel_autocorrelation(size, &taps, 2);
        for (dy, dx) in [(0isize, 1isize), (1, 0), (0, 2), (2, 0)] {
            let i = ((dy + 2) * 5 + dx + 2) as usize;
            assert!((back[i] - c.map[i]).abs() < 0.05, "{back:?} vs {:?}", c.map);
        }
    }
}

#[test]
fn jpeg_coded_noise_is_measured_as_coded() {
    let mut z = Array2::zeros((N, N));
    fill_standard_normals(z.view_mut(), 23);
    for q in [50u32, 75, 90] {
        let table = ijg_luma_table(q);
        let mut flat = noisy(&scene(false, false), &z, 0.015);
        jpeg_code(flat.view_mut(), &table, [0, 0]).unwrap();
        let mut img = noisy(&scene(true, true), &z, 0.015);
        jpeg_code(img.view_mut(), &table, [0, 0]).unwrap();
        let c = measure(&img);
        let cf = measure(&flat);
        for (dy, dx) in LAGS {
            let t = direct(&flat, dy, dx);
            assert!(
                (cf.at(dy, dx) - t).abs() < 0.04,
                "q{q} flat: ρ({dy},{dx}) = {} vs {t}",
                cf.at(dy, dx)
            );
            assert!(
                (c.at(dy, dx) - t).abs() < 0.06,
                "q{q} scene: ρ({dy},{dx}) = {} vs {t}",
                c.at(dy, dx)
            );
        }
        assert!(c.significant && c.lag1 > 0.1, "q{q}: {c:?}");
    }
}
