//! MS-SSIM (Wang, Simoncelli, Bovik 2003).
//!
//! Five scales with the published exponents [`WEIGHTS`] `[0.0448, 0.2856, 0.3001, 0.2363,
//! 0.1333]`; at each scale the SSIM terms of [`crate::ssim()`] (11×11 Gaussian window, σ = 1.5,
//! valid region); the contrast-structure means `cs` of scales 1..n−1 and the full SSIM of the last
//! scale, each clipped at 0 (as `tf.image.ssim_multiscale` and `pytorch_msssim` do), raised to
//! their exponents and multiplied. Between scales the images are 2×2-averaged; a side of odd
//! length is first padded by repeating its last row/column (TensorFlow's convention; for sides that
//! stay even this equals `pytorch_msssim`, which zero-pads odd sides instead).
//!
//! **Small images.** Five scales need the smallest side to stay ≥ 11 after four halvings (≥ 161
//! pixels, as `pytorch_msssim` requires). For smaller images we use as many scales `n` as fit (the
//! smallest side at scale `n` still ≥ 11, sides halving as `⌈s/2⌉`) and rescale the first `n`
//! exponents so that they sum to the same total as the five published ones (1.0001; with five
//! scales the published exponents are used unchanged); images under 11×11 are an error.

use std::cell::RefCell;

use ndarray::Array2;

use crate::ssim::{SsimScale, WINDOW};
use crate::{IqaError, Metric, PreparedMetric, check_candidate, check_image, check_pair};

/// The published MS-SSIM exponents, finest scale first.
pub const WEIGHTS: [f64; 5] = [0.0448, 0.2856, 0.3001, 0.2363, 0.1333];

/// MS-SSIM of two images in its standard orientation (1 = identical).
pub fn ms_ssim(a: &Array2<f32>, b: &Array2<f32>) -> Result<f64, IqaError> {
    check_pair(a, b)?;
    let p = PreparedMsSsim::new(a)?;
    p.similarity(b)
}

/// The number of scales used for an image of `rows × cols` (see the module docs), 0 if under 11.
pub fn scales_for(rows: usize, cols: usize) -> usize {
    let mut s = rows.min(cols);
    let mut n = 0;
    while n < WEIGHTS.len() && s >= WINDOW {
        n += 1;
        s = s.div_ceil(2);
    }
    n
}

/// The MS-SSIM metric ([`Metric`] name `ms-ssim`); its distance form is 1 − MS-SSIM.
#[derive(Debug, Clone, Copy, Default)]
pub struct MsSsim;

impl Metric for MsSsim {
    fn name(&self) -> &str {
        "ms-ssim"
    }
    fn prepare(&self, reference: &Array2<f32>) -> Result<Box<dyn PreparedMetric>, IqaError> {
        check_image(reference, "reference")?;
        Ok(Box::new(PreparedMsSsim::new(reference)?))
    }
}

/// MS-SSIM with the reference pyramid and its filtered moments cached.
#[derive(Debug, Clone)]
pub struct PreparedMsSsim {
    rows: usize,
    cols: usize,
    scales: Vec<SsimScale>,
    weights: Vec<f64>,
}

/// 2×2 average of a `rows × cols` image; an odd side is padded by repeating its last row/column.
/// Returns the new size.
fn downsample(src: &[f64], rows: usize, cols: usize, dst: &mut Vec<f64>) -> (usize, usize) {
    let (nr, nc) = (rows.div_ceil(2), cols.div_ceil(2));
    dst.clear();
    dst.reserve(nr * nc);
    for r in 0..nr {
        let r0 = 2 * r;
        let r1 = (2 * r + 1).min(rows - 1);
        for c in 0..nc {
            let c0 = 2 * c;
            let c1 = (2 * c + 1).min(cols - 1);
            let s = src[r0 * cols + c0]
                + src[r0 * cols + c1]
                + src[r1 * cols + c0]
                + src[r1 * cols + c1];
            dst.push(s * 0.25);
        }
    }
    (nr, nc)
}

thread_local! {
    static PYRAMID: RefCell<(Vec<f64>, Vec<f64>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

impl PreparedMsSsim {
    fn new(reference: &Array2<f32>) -> Result<Self, IqaError> {
        let (rows, cols) = reference.dim();
        let n = scales_for(rows, cols);
        if n == 0 {
            return Err(IqaError::TooSmall {
                metric: "ms-ssim",
                min: WINDOW,
                rows,
                cols,
            });
        }
        let weights = if n == WEIGHTS.len() {
            WEIGHTS.to_vec()
        } else {
            let scale = WEIGHTS.iter().sum::<f64>() / WEIGHTS[..n].iter().sum::<f64>();
            WEIGHTS[..n].iter().map(|w| w * scale).collect()
        };
        let mut scales = Vec::with_capacity(n);
        let mut cur: Vec<f64> = reference.iter().map(|&v| v as f64).collect();
        let (mut r, mut c) = (rows, cols);
        for k in 0..n {
            let mut next = Vec::new();
            let (nr, nc) = if k + 1 < n {
                downsample(&cur, r, c, &mut next)
            } else {
                (0, 0)
            };
            scales.push(SsimScale::new(cur, r, c, "ms-ssim")?);
            cur = next;
            (r, c) = (nr, nc);
        }
        Ok(Self {
            rows,
            cols,
            scales,
            weights,
        })
    }

    /// Number of scales used (5 unless the image is too small, see the module docs).
    pub fn n_scales(&self) -> usize {
        self.scales.len()
    }

    /// MS-SSIM (similarity, 1 = identical) of `candidate` against the prepared reference.
    pub fn similarity(&self, candidate: &Array2<f32>) -> Result<f64, IqaError> {
        check_candidate((self.rows, self.cols), candidate)?;
        let cand = candidate.as_standard_layout();
        let y0 = cand.as_slice().expect("standard layout");
        let n = self.scales.len();
        let mut value = 1.0f64;
        PYRAMID.with(|cell| {
            let mut bufs = cell.borrow_mut();
            let (a, b) = &mut *bufs;
            a.clear();
            a.extend(y0.iter().map(|&v| v as f64));
            let (mut r, mut c) = (self.rows, self.cols);
            for (k, scale) in self.scales.iter().enumerate() {
                let (s, cs) = scale.eval(&a[..]);
                let term = if k + 1 < n { cs } else { s };
                value *= term.max(0.0).powf(self.weights[k]);
                if k + 1 < n {
                    (r, c) = downsample(a, r, c, b);
                    std::mem::swap(a, b);
                }
            }
        });
        Ok(value)
    }
}

impl PreparedMetric for PreparedMsSsim {
    fn distance(&self, candidate: &Array2<f32>) -> Result<f64, IqaError> {
        Ok(1.0 - self.similarity(candidate)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_rule() {
        assert_eq!(scales_for(230, 230), 5);
        assert_eq!(scales_for(161, 300), 5);
        assert_eq!(scales_for(160, 300), 4);
        assert_eq!(scales_for(64, 64), 3);
        assert_eq!(scales_for(11, 11), 1);
        assert_eq!(scales_for(10, 50), 0);
    }

    #[test]
    fn identity() {
        let a = Array2::from_shape_fn((70, 90), |(r, c)| ((r * 3 + c * 5) % 13) as f32 / 13.0);
        assert!((ms_ssim(&a, &a).unwrap() - 1.0).abs() < 1e-12);
    }
}
