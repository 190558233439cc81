//! Otsu threshold and Gaussian smoothing against scikit-image / SciPy goldens
//! (`tools/droplet_goldens.py`, stored in `fixtures/droplet/otsu_goldens.json`).

mod common;

use dgmn_droplet::{gaussian_smooth, otsu_threshold};
use ndarray::Array2;
use serde_json::Value;

fn goldens() -> Value {
    let path = common::repo_root().join("fixtures/droplet/otsu_goldens.json");
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn check(name: &str, img: &Array2<f32>, case: &Value, sigma: f64) {
    let g = |k: &str| case[k].as_f64().unwrap();
    let lo = img.iter().copied().fold(f32::INFINITY, f32::min);
    let hi = img.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    // Goldens are float32 values printed by Python; compare as f32 (serde_json's float
    // parsing may be one f64 ulp off, which vanishes in the cast).
    assert_eq!(lo, g("min") as f32, "{name}: min (the input differs)");
    assert_eq!(hi, g("max") as f32, "{name}: max (the input differs)");
    // Raw image: the same float32 histogram as numpy, so the same threshold, bit for bit.
    let t = otsu_threshold(img).unwrap();
    assert_eq!(t, g("otsu_raw") as f32, "{name}: Otsu of the raw image");
    // Smoothing: SciPy's gaussian_filter to float32 rounding.
    let sm = gaussian_smooth(img, sigma);
    for s in case["smoothed_samples"].as_array().unwrap() {
        let (r, c, v) = (
            s[0].as_u64().unwrap() as usize,
            s[1].as_u64().unwrap() as usize,
            s[2].as_f64().unwrap(),
        );
        assert!(
            (sm[[r, c]] as f64 - v).abs() <= 2e-7,
            "{name}: smoothed [{r}, {c}] = {} vs SciPy {v}",
            sm[[r, c]]
        );
    }
    let sum: f64 = sm.iter().map(|&v| v as f64).sum();
    assert!(
        (sum / g("smoothed_sum") - 1.0).abs() < 1e-6,
        "{name}: smoothed sum {sum} vs {}",
        g("smoothed_sum")
    );
    // Smoothed image: a one-ulp difference in a pixel could move it across a bin edge, so
    // allow one bin width; in practice it is exact.
    let ts = otsu_threshold(&sm).unwrap() as f64;
    let (slo, shi) = (
        sm.iter().copied().fold(f32::INFINITY, f32::min),
        sm.iter().copied().fold(f32::NEG_INFINITY, f32::max),
    );
    let bin = (shi - slo) as f64 / 256.0;
    assert!(
        (ts - g("otsu_smoothed")).abs() <= bin + 1e-7,
        "{name}: Otsu of the smoothed image {ts} vs {}",
        g("otsu_smoothed")
    );
    eprintln!(
        "{name}: otsu raw {t} (skimage {}), smoothed {ts} (skimage {}, |Δ| = {:.2e}, bin {bin:.2e})",
        g("otsu_raw"),
        g("otsu_smoothed"),
        (ts - g("otsu_smoothed")).abs()
    );
}

#[test]
fn otsu_and_smoothing_match_scikit_image_on_synthetic_images() {
    let doc = goldens();
    let sigma = doc["sigma"].as_f64().unwrap();
    let mut n = 0;
    for case in doc["cases"].as_array().unwrap() {
        if case["kind"] != "synthetic" {
            continue;
        }
        let name = case["name"].as_str().unwrap();
        let path = common::repo_root().join(format!("fixtures/droplet/synthetic/{name}.npy"));
        let img = dgmn_io::read_gray(&path).unwrap();
        check(name, &img, case, sigma);
        n += 1;
    }
    assert!(n >= 4);
}

#[test]
#[cfg_attr(
    not(dgmn_photos),
    ignore = "real photographs not found at ../shared/droplets or $DGMN_DROPLETS (see build.rs)"
)]
fn otsu_and_smoothing_match_scikit_image_on_the_real_photographs() {
    let Some(dir) = common::photos_dir("otsu goldens on real photographs") else {
        return;
    };
    let doc = goldens();
    let sigma = doc["sigma"].as_f64().unwrap();
    let mut n = 0;
    for case in doc["cases"].as_array().unwrap() {
        if case["kind"] != "photo" {
            continue;
        }
        let name = case["name"].as_str().unwrap();
        let img = dgmn_io::read_gray(dir.join(format!("{name}.png"))).unwrap();
        check(name, &img, case, sigma);
        n += 1;
    }
    assert_eq!(n, 9);
}
