//! The noise estimator on images whose noise is known: white noise at several levels,
//! Poisson–Gaussian noise, spatially correlated noise and real JPEG compression, on a scene
//! with a droplet and an uneven backlight (so that edges and the tilt must be ignored).

use dgmn_droplet::gaussian_smooth;
use dgmn_measure::{NoiseOptions, estimate_noise};
use image::ImageEncoder;
use ndarray::Array2;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;

const N: usize = 230;

/// A tilted, vignetted backlight (0.45–0.65) with a dark disc (0.04) of diameter 90 px.
fn scene() -> Array2<f32> {
    let sharp = Array2::from_shape_fn((N, N), |(r, c)| {
        let (u, v) = ((c as f64 - 115.0) / 115.0, (r as f64 - 115.0) / 115.0);
        let b = 0.58 + 0.06 * u - 0.03 * v - 0.05 * (u * u + v * v);
        let d = ((r as f64 - 110.0).powi(2) + (c as f64 - 120.0).powi(2)).sqrt();
        if d < 45.0 { 0.04 } else { b as f32 }
    });
    gaussian_smooth(&sharp, 1.5)
}

fn normals(seed: u64) -> Array2<f32> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    Array2::from_shape_fn((N, N), |_| StandardNormal.sample(&mut rng))
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

#[test]
fn white_noise_at_several_levels_within_1_4_percent() {
    let clean = scene();
    for (k, sigma) in [0.003f32, 0.01, 0.03].into_iter().enumerate() {
        let z = normals(10 + k as u64);
        let img = &clean + &z.mapv(|v| v * sigma);
        let e = estimate_noise(&img, None, &NoiseOptions::default()).unwrap();
        eprintln!(
            "white σ {sigma}: estimate {:.5}, ρ1 {:.3}",
            e.sigma, e.lag1_correlation
        );
        assert!(
            rel(e.sigma, f64::from(sigma)) < 0.014,
            "σ {sigma}: {}",
            e.sigma
        );
        assert!(e.lag1_correlation.abs() < 0.1, "{}", e.lag1_correlation);
        // The noise level function is flat: every bin within 10 % (bins within 2.5 σ of 0,
        // which clipping would bias, are dropped: the dark disc's at σ = 0.03).
        assert!(!e.bins.is_empty());
        for b in &e.bins {
            assert!(b.intensity - 2.5 * b.sigma > 0.0, "bin {b:?}");
            assert!(rel(b.sigma, f64::from(sigma)) < 0.10, "bin {b:?}");
        }
    }
}

#[test]
fn poisson_gaussian_noise_level_function() {
    let clean = scene();
    let (a, b) = (2.0e-4f64, 4.0e-6f64);
    let z = normals(3);
    let img = ndarray::Zip::from(&clean)
        .and(&z)
        .map_collect(|&v, &n| v + ((a * f64::from(v) + b).sqrt() as f32) * n);
    let e = estimate_noise(&img, None, &NoiseOptions::default()).unwrap();
    eprintln!("PG: a {:.3e} b {:.3e}, bins {:?}", e.a, e.b, e.bins);
    for i in [0.04, 0.3, 0.5, 0.62] {
        let want = (a * i + b).sqrt();
        assert!(
            rel(e.sigma_at(i), want) < 0.03,
            "σ({i}) = {} vs {want}",
            e.sigma_at(i)
        );
    }
    assert!(e.bins.len() >= 3, "{:?}", e.bins);
}

#[test]
fn correlated_noise_gives_the_per_pixel_sigma() {
    let clean = scene();
    for (k, (sigma, corr)) in [(0.01f32, 0.7f64), (0.02, 1.0)].into_iter().enumerate() {
        // White noise smoothed with a Gaussian of σ = corr px, rescaled to per-pixel σ.
        let z = gaussian_smooth(&normals(20 + k as u64), corr);
        let sd = (z.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>() / (N * N) as f64).sqrt();
        let noise = z.mapv(|v| (f64::from(v) / sd) as f32 * sigma);
        let img = &clean + &noise;
        let e = estimate_noise(&img, None, &NoiseOptions::default()).unwrap();
        eprintln!(
            "correlated σ {sigma} ({corr} px): {:.5}, ρ1 {:.2}",
            e.sigma, e.lag1_correlation
        );
        assert!(
            rel(e.sigma, f64::from(sigma)) < 0.03,
            "{} vs {sigma}",
            e.sigma
        );
        assert!(e.lag1_correlation > 0.4, "ρ1 {}", e.lag1_correlation);
        // A lag-1 estimator would see far less: the reason for the lag.
        let lag1 = estimate_noise(
            &img,
            None,
            &NoiseOptions {
                lag: 1,
                ..NoiseOptions::default()
            },
        )
        .unwrap();
        assert!(lag1.sigma < 0.6 * e.sigma, "lag 1: {}", lag1.sigma);
    }
}

fn jpeg_round_trip(img: &Array2<f32>, quality: u8) -> Array2<f32> {
    let bytes: Vec<u8> = img
        .iter()
        .map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect();
    let mut buf = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut buf, quality)
        .write_image(&bytes, N as u32, N as u32, image::ExtendedColorType::L8)
        .unwrap();
    let d = image::load_from_memory(&buf).unwrap().to_luma8();
    Array2::from_shape_fn((N, N), |(r, c)| {
        f32::from(d.get_pixel(c as u32, r as u32)[0]) / 255.0
    })
}

/// Real JPEG compression of a noisy 8-bit image: the truth is the per-pixel σ of
/// (decoded − clean), measured on the background.
#[test]
fn jpeg_compressed_noise_within_1_5_percent() {
    let clean = scene();
    for (k, (sigma, q)) in [(0.01f32, 90u8), (0.02, 85)].into_iter().enumerate() {
        let noisy = &clean + &normals(40 + k as u64).mapv(|v| v * sigma);
        let dec = jpeg_round_trip(&noisy, q);
        // Truth over the background away from the disc.
        let mut s2 = 0.0;
        let mut n = 0usize;
        for ((r, c), &v) in dec.indexed_iter() {
            let d = ((r as f64 - 110.0).powi(2) + (c as f64 - 120.0).powi(2)).sqrt();
            if d > 60.0 {
                s2 += f64::from(v - clean[[r, c]]).powi(2);
                n += 1;
            }
        }
        let truth = (s2 / n as f64).sqrt();
        let e = estimate_noise(&dec, None, &NoiseOptions::default()).unwrap();
        eprintln!(
            "jpeg q{q} σ {sigma}: truth {truth:.5}, estimate {:.5}, ρ1 {:.2}",
            e.sigma, e.lag1_correlation
        );
        assert!(rel(e.sigma, truth) < 0.015, "{} vs {truth}", e.sigma);
    }
}

#[test]
fn too_little_flat_area_is_an_error_not_a_number() {
    let tiny = Array2::from_elem((8, 8), 0.5f32);
    assert!(estimate_noise(&tiny, None, &NoiseOptions::default()).is_err());
    let mut nan = Array2::from_elem((40, 40), 0.5f32);
    nan[[3, 4]] = f32::NAN;
    let msg = estimate_noise(&nan, None, &NoiseOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("non-finite") && msg.contains("[3, 4]"),
        "{msg}"
    );
    // A uniform image has flat area and no noise: σ = 0, no error.
    let flat = Array2::from_elem((64, 64), 0.5f32);
    let e = estimate_noise(&flat, None, &NoiseOptions::default()).unwrap();
    assert_eq!(e.sigma, 0.0);
}
