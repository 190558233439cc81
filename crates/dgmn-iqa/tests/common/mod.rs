//! Shared helpers of the integration tests: the golden image pairs.
#![allow(dead_code)]

use ndarray::Array2;
use serde::Deserialize;

/// One golden image pair.
#[derive(Debug, Deserialize)]
pub struct Case {
    pub name: String,
    pub rows: usize,
    pub cols: usize,
    pub a_hex: String,
    pub b_hex: String,
    pub ssim_skimage: f64,
    pub ms_ssim_tf_numpy: f64,
    pub ms_ssim_pytorch_msssim: Option<f64>,
    pub ms_ssim_scales: usize,
}

#[derive(Debug, Deserialize)]
struct Doc {
    cases: Vec<Case>,
}

pub fn fixture(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/iqa")
        .join(name)
}

pub fn cases() -> Vec<Case> {
    let text = std::fs::read_to_string(fixture("ssim_goldens.json"))
        .expect("fixtures/iqa/ssim_goldens.json");
    serde_json::from_str::<Doc>(&text)
        .expect("valid goldens")
        .cases
}

pub fn decode(hex: &str, rows: usize, cols: usize) -> Array2<f32> {
    let bytes: Vec<u8> = (0..hex.len() / 2)
        .map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).expect("hex"))
        .collect();
    assert_eq!(bytes.len(), rows * cols);
    Array2::from_shape_vec(
        (rows, cols),
        bytes
            .into_iter()
            .map(|b| (b as f64 / 255.0) as f32)
            .collect(),
    )
    .expect("shape")
}

impl Case {
    pub fn images(&self) -> (Array2<f32>, Array2<f32>) {
        (
            decode(&self.a_hex, self.rows, self.cols),
            decode(&self.b_hex, self.rows, self.cols),
        )
    }
}
