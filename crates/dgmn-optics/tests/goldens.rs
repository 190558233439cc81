//! Comparison with independent references computed by SciPy
//! (`tools/optics_goldens.py` → `fixtures/optics/goldens.json`).

use dgmn_optics::*;
use ndarray::Array2;
use serde_json::Value;

fn goldens() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/optics/goldens.json"
    );
    let text = std::fs::read_to_string(path).expect("fixtures/optics/goldens.json");
    serde_json::from_str(&text).unwrap()
}

fn vec_f64(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn mat(v: &Value) -> Array2<f64> {
    let rows: Vec<Vec<f64>> = v.as_array().unwrap().iter().map(vec_f64).collect();
    let (r, c) = (rows.len(), rows[0].len());
    Array2::from_shape_fn((r, c), |(i, j)| rows[i][j])
}

#[test]
fn airy_profile_matches_scipy_j1() {
    let g = goldens();
    let v = vec_f64(&g["airy_profile"]["v"]);
    let want = vec_f64(&g["airy_profile"]["intensity"]);
    for (v, w) in v.iter().zip(&want) {
        assert!((airy_intensity(*v) - w).abs() < 1e-12, "v={v}");
    }
}

#[test]
fn airy_kernels_match_numpy() {
    let g = goldens();
    for case in g["airy_kernels"].as_array().unwrap() {
        let na = case["na"].as_f64().unwrap();
        let kd = case["kd"].as_u64().unwrap() as usize;
        let ks = case["ks"].as_f64().unwrap();
        let lam = case["wavelength_um"].as_f64().unwrap();
        let s = case["supersample"].as_u64().unwrap() as usize;
        let want = mat(&case["kernel"]);
        let k = airy_kernel_with(
            na,
            kd,
            ks,
            &AiryOptions {
                wavelength_um: lam,
                supersample: Supersample::Fixed(s),
            },
        )
        .unwrap();
        let err = (k.array() - &want)
            .mapv(f64::abs)
            .fold(0.0f64, |a, &b| a.max(b));
        // The lookup table interpolates to ~5e-6 of the peak.
        assert!(
            err < 1e-5 * want[[kd / 2, kd / 2]],
            "na={na} s={s}: max error {err}"
        );
    }
}

#[test]
fn gaussian_profiles_match_scipy_ndtr() {
    let g = goldens();
    for case in g["gaussian_profiles"].as_array().unwrap() {
        let n = case["n"].as_u64().unwrap() as usize;
        let sigma = case["sigma"].as_f64().unwrap();
        let want = vec_f64(&case["profile"]);
        let mut got = vec![0.0; n];
        gaussian_profile_into(&mut got, sigma).unwrap();
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}

#[test]
fn fft_convolution_matches_scipy_ndimage_nearest() {
    let g = goldens();
    for case in g["convolutions"].as_array().unwrap() {
        let img = mat(&case["image"]).mapv(|v| v as f32);
        let k = Kernel::new(mat(&case["kernel"])).unwrap();
        let want = mat(&case["expected"]);
        let (h, w) = img.dim();
        let (kr, kc) = k.dim();
        let conv = FftConvolver::new(h, w, kr, kc).unwrap();
        let got = conv.convolve(img.view(), &k).unwrap();
        let direct = convolve_direct(img.view(), k.view()).unwrap();
        for ((a, b), d) in got.iter().zip(&want).zip(&direct) {
            assert!(
                (f64::from(*a) - b).abs() < 2e-6,
                "{h}x{w} * {kr}x{kc}: {a} vs {b}"
            );
            assert!((f64::from(*d) - b).abs() < 1e-6);
        }
    }
}
