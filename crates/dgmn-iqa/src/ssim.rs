//! SSIM (Wang, Bovik, Sheikh, Simoncelli 2004) in scikit-image's convention.
//!
//! Matches `skimage.metrics.structural_similarity(a, b, gaussian_weights=True, sigma=1.5,
//! use_sample_covariance=False, data_range=1)`: an 11-tap Gaussian window (σ = 1.5, truncated at
//! 3.5σ as `scipy.ndimage.gaussian_filter` does), K1 = 0.01, K2 = 0.03, L = 1, population
//! (co)variances, and the mean of the SSIM map over the pixels at least 5 pixels from the border
//! (scikit-image crops that border). On that cropped region the 11×11 window lies wholly inside the
//! image, so the border mode of the filter never enters and the value equals the "valid" SSIM of
//! Wang et al. (and of `pytorch_msssim`). Images must be at least 11×11. Filtering is separable and
//! computed in `f64`.

use ndarray::Array2;

use crate::filters::{gaussian_window, with_scratch_f64};
use crate::{IqaError, Metric, PreparedMetric, check_candidate, check_image, check_pair};

/// Window side length (11) of SSIM.
pub const WINDOW: usize = 11;
/// K1 of SSIM.
pub const K1: f64 = 0.01;
/// K2 of SSIM.
pub const K2: f64 = 0.03;
/// Gaussian σ of the window.
pub const SIGMA: f64 = 1.5;

pub(crate) const C1: f64 = (K1 * 1.0) * (K1 * 1.0);
pub(crate) const C2: f64 = (K2 * 1.0) * (K2 * 1.0);

/// SSIM of two images in its standard orientation (1 = identical), scikit-image convention.
pub fn ssim(a: &Array2<f32>, b: &Array2<f32>) -> Result<f64, IqaError> {
    check_pair(a, b)?;
    let r = SsimScale::from_f32(a, "ssim")?;
    let b = b.as_standard_layout();
    Ok(r.eval(b.as_slice().expect("standard layout")).0)
}

/// The SSIM metric ([`Metric`] name `ssim`); its distance form is 1 − SSIM.
#[derive(Debug, Clone, Copy, Default)]
pub struct Ssim;

impl Metric for Ssim {
    fn name(&self) -> &str {
        "ssim"
    }
    fn prepare(&self, reference: &Array2<f32>) -> Result<Box<dyn PreparedMetric>, IqaError> {
        check_image(reference, "reference")?;
        Ok(Box::new(PreparedSsim {
            scale: SsimScale::from_f32(reference, "ssim")?,
        }))
    }
}

/// SSIM with a prepared reference (its Gaussian-filtered mean and second moment cached).
#[derive(Debug, Clone)]
pub struct PreparedSsim {
    scale: SsimScale,
}

impl PreparedSsim {
    /// SSIM (similarity, 1 = identical) of `candidate` against the prepared reference.
    pub fn similarity(&self, candidate: &Array2<f32>) -> Result<f64, IqaError> {
        check_candidate((self.scale.rows, self.scale.cols), candidate)?;
        let c = candidate.as_standard_layout();
        Ok(self.scale.eval(c.as_slice().expect("standard layout")).0)
    }
}

impl PreparedMetric for PreparedSsim {
    fn distance(&self, candidate: &Array2<f32>) -> Result<f64, IqaError> {
        Ok(1.0 - self.similarity(candidate)?)
    }
}

/// One scale of a prepared SSIM reference: the image and its filtered moments on the valid region.
#[derive(Debug, Clone)]
pub(crate) struct SsimScale {
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    x: Vec<f64>,
    ux: Vec<f64>,
    uxx: Vec<f64>,
    win: [f64; WINDOW],
}

impl SsimScale {
    fn from_f32(img: &Array2<f32>, metric: &'static str) -> Result<Self, IqaError> {
        let (rows, cols) = img.dim();
        let x: Vec<f64> = img.iter().map(|&v| v as f64).collect();
        Self::new(x, rows, cols, metric)
    }

    /// Prepares a reference of `rows × cols` (row-major `x`).
    pub(crate) fn new(
        x: Vec<f64>,
        rows: usize,
        cols: usize,
        metric: &'static str,
    ) -> Result<Self, IqaError> {
        if rows < WINDOW || cols < WINDOW {
            return Err(IqaError::TooSmall {
                metric,
                min: WINDOW,
                rows,
                cols,
            });
        }
        let w = gaussian_window(SIGMA, 3.5);
        let mut win = [0.0; WINDOW];
        win.copy_from_slice(&w);
        let (oh, ow) = (rows - WINDOW + 1, cols - WINDOW + 1);
        let mut ux = vec![0.0; oh * ow];
        let mut uxx = vec![0.0; oh * ow];
        let mut vx = vec![0.0; cols];
        let mut vxx = vec![0.0; cols];
        for r in 0..oh {
            vx.fill(0.0);
            vxx.fill(0.0);
            for (k, &g) in win.iter().enumerate() {
                let xr = &x[(r + k) * cols..(r + k + 1) * cols];
                for c in 0..cols {
                    vx[c] += g * xr[c];
                    vxx[c] += g * (xr[c] * xr[c]);
                }
            }
            let (hx, hxx) = (
                &mut ux[r * ow..(r + 1) * ow],
                &mut uxx[r * ow..(r + 1) * ow],
            );
            for (k, &g) in win.iter().enumerate() {
                for c in 0..ow {
                    hx[c] += g * vx[c + k];
                    hxx[c] += g * vxx[c + k];
                }
            }
        }
        Ok(Self {
            rows,
            cols,
            x,
            ux,
            uxx,
            win,
        })
    }

    /// Mean SSIM and mean contrast-structure term `cs` over the valid region, for a candidate of
    /// the same size (row-major).
    ///
    /// Each input row is filtered horizontally once (for `y`, `y²` and `x·y`) into a ring of the
    /// last 11 rows; each output row is then the vertical combination of the ring. Both passes use
    /// the window's symmetry (6 multiplications per tap pair instead of 11).
    pub(crate) fn eval<T: Copy + Into<f64>>(&self, y: &[T]) -> (f64, f64) {
        let (rows, cols) = (self.rows, self.cols);
        debug_assert_eq!(y.len(), rows * cols);
        let (oh, ow) = (rows - WINDOW + 1, cols - WINDOW + 1);
        let win = &self.win;
        let ring_len = 3 * WINDOW * ow;
        with_scratch_f64(ring_len + 3 * cols + 3 * ow, |buf| {
            let (ring, rest) = buf.split_at_mut(ring_len);
            let (tmp, rest) = rest.split_at_mut(3 * cols);
            let (out, _) = rest.split_at_mut(3 * ow);
            let mut sum_ssim = 0.0f64;
            let mut sum_cs = 0.0f64;
            for i in 0..rows {
                // Row products.
                let off = i * cols;
                let (ty, rest) = tmp.split_at_mut(cols);
                let (tyy, txy) = rest.split_at_mut(cols);
                for (((a, b), d), (&yv, &xv)) in ty
                    .iter_mut()
                    .zip(tyy.iter_mut())
                    .zip(txy.iter_mut())
                    .zip(y[off..off + cols].iter().zip(&self.x[off..off + cols]))
                {
                    let yv: f64 = yv.into();
                    *a = yv;
                    *b = yv * yv;
                    *d = xv * yv;
                }
                // Horizontal pass into ring slot i % 11.
                let slot = i % WINDOW;
                for (p, src) in [&*ty, &*tyy, &*txy].into_iter().enumerate() {
                    let dst = &mut ring[(p * WINDOW + slot) * ow..(p * WINDOW + slot + 1) * ow];
                    sym_filter(src, win, dst);
                }
                if i + 1 < WINDOW {
                    continue;
                }
                // Vertical pass for output row r = i − 10.
                let r = i + 1 - WINDOW;
                for p in 0..3 {
                    let o = &mut out[p * ow..(p + 1) * ow];
                    let plane = &ring[p * WINDOW * ow..(p + 1) * WINDOW * ow];
                    let row = |k: usize| {
                        let s = (r + k) % WINDOW;
                        &plane[s * ow..(s + 1) * ow]
                    };
                    let h = WINDOW / 2;
                    let (gc, mid) = (win[h], row(h));
                    for (o, &m) in o.iter_mut().zip(mid) {
                        *o = gc * m;
                    }
                    for k in 0..h {
                        let (g, a, b) = (win[k], row(k), row(WINDOW - 1 - k));
                        for ((o, &a), &b) in o.iter_mut().zip(a).zip(b) {
                            *o += g * (a + b);
                        }
                    }
                }
                let (hy, rest) = out.split_at(ow);
                let (hyy, hxy) = rest.split_at(ow);
                let ux = &self.ux[r * ow..(r + 1) * ow];
                let uxx = &self.uxx[r * ow..(r + 1) * ow];
                let mut row_ssim = 0.0;
                let mut row_cs = 0.0;
                for c in 0..ow {
                    let (mx, my) = (ux[c], hy[c]);
                    let vx = uxx[c] - mx * mx;
                    let vyv = hyy[c] - my * my;
                    let vxyv = hxy[c] - mx * my;
                    let cs = (2.0 * vxyv + C2) / (vx + vyv + C2);
                    let l = (2.0 * mx * my + C1) / (mx * mx + my * my + C1);
                    row_ssim += l * cs;
                    row_cs += cs;
                }
                sum_ssim += row_ssim;
                sum_cs += row_cs;
            }
            let n = (oh * ow) as f64;
            (sum_ssim / n, sum_cs / n)
        })
    }
}

/// Valid correlation of `src` with the symmetric 11-tap window into `dst` (`src.len() − 10`).
fn sym_filter(src: &[f64], win: &[f64; WINDOW], dst: &mut [f64]) {
    let n = dst.len();
    let h = WINDOW / 2;
    let gc = win[h];
    for (d, &m) in dst.iter_mut().zip(&src[h..h + n]) {
        *d = gc * m;
    }
    for k in 0..h {
        let g = win[k];
        let a = &src[k..k + n];
        let b = &src[WINDOW - 1 - k..WINDOW - 1 - k + n];
        for ((d, &a), &b) in dst.iter_mut().zip(a).zip(b) {
            *d += g * (a + b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(rows: usize, cols: usize, f: impl Fn(usize, usize) -> f32) -> Array2<f32> {
        Array2::from_shape_fn((rows, cols), |(r, c)| f(r, c))
    }

    #[test]
    fn identity_is_one() {
        let a = img(30, 40, |r, c| ((r * 7 + c * 3) % 11) as f32 / 11.0);
        assert!((ssim(&a, &a).unwrap() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn too_small() {
        let a = Array2::<f32>::zeros((10, 30));
        assert!(matches!(ssim(&a, &a), Err(IqaError::TooSmall { .. })));
    }

    #[test]
    fn symmetric_and_below_one() {
        let a = img(25, 31, |r, c| ((r * c) % 5) as f32 / 5.0);
        let b = img(25, 31, |r, c| ((r + 2 * c) % 7) as f32 / 7.0);
        let ab = ssim(&a, &b).unwrap();
        let ba = ssim(&b, &a).unwrap();
        assert!((ab - ba).abs() < 1e-12);
        assert!(ab < 0.9);
    }
}
