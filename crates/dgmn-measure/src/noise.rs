//! The noise level function (NLF) of a photograph, from the photograph alone.
//!
//! # Method
//!
//! 1. **Flat regions.** The gradient magnitude of the image smoothed with σ = `flat_sigma` is
//!    compared with its own distribution: pixels above `median + flat_k · 1.4826 · MAD` are
//!    structure (edges, the spot, texture) and are excluded, as are clipped pixels (within
//!    `clip_margin` of 0 or 1, whose noise the sensor cut off) and, when given, pixels outside
//!    a region of interest.
//! 2. **Pseudo-residuals at a lag.** At every flat pixel whose two neighbours at distance
//!    `lag` along a row (and, separately, a column) are flat too, the second difference
//!    `e = (z(x−h) − 2 z(x) + z(x+h)) / √6` is taken: the difference-based variance estimator
//!    of Gasser, Sroka & Jennen-Steinmetz (1986, *Biometrika* 73:625), which cancels any
//!    locally linear signal (a tilted backlight) exactly. For white noise of variance σ² its
//!    variance is σ² at any lag. For spatially **correlated** noise (JPEG compression,
//!    demosaicing, a sensor's crosstalk) the variance at lag h is `σ²(6 − 8ρ(h) + 2ρ(2h))/6`,
//!    which equals the per-pixel σ² once `h` exceeds the correlation range (Hall & Van
//!    Keilegom 2003, *Ann. Statist.* 31:1337, use lags beyond the error's dependence range for
//!    the same reason). The default lag 6 px is beyond the range of JPEG's 8×8-block
//!    quantisation noise and of interpolation kernels; a lag-1 estimator (Immerkær's Laplacian,
//!    the finest wavelet band of Donoho's MAD or of Foi et al. 2008) would see only the
//!    high-frequency part of such noise — on the JPEG photographs of `../shared/droplets` the
//!    finest Haar band gives σ ≈ 0.003 where the per-pixel σ is ≈ 0.009.
//! 3. **Binning by intensity.** Residuals are binned by the local mean (σ = `intensity_sigma`
//!    smoothing) into `bins` equal-width intensity bins; each bin with at least `min_bin`
//!    residuals gives σ by 3σ-clipped standard deviation ([`crate::clipped_sigma`], robust to
//!    the few structure pixels the flatness test lets through and not quantised on 8-bit
//!    data, as the MAD is).
//!    Bins within 2.5 σ of 0 or 1 are dropped: the clipped pixels they lose would bias them
//!    low (Foi et al. model the clipping instead; dropping is simpler and the droplet
//!    photographs have no such bins).
//! 4. **Poisson–Gaussian fit.** `σ²(I) = a·I + b` (Foi, Trimeche, Katkovnik & Egiazarian 2008,
//!    *IEEE TIP* 17:1737) is fitted to the bins by iteratively reweighted least squares (weights
//!    `n_k / σ̂⁴(I_k)`, the inverse variance of a variance estimate), with `a, b >= 0`.
//!
//! The per-pixel (marginal) σ is what DGMN's white noise must reproduce; the lag-1 correlation
//! `ρ(1) = 1 − var(z(x+1) − z(x)) / 2σ²` is reported beside it to show how far the photograph's
//! noise is from white.

use crate::stats::clipped_sigma;
use crate::{MeasureError, Result, check_image};
use dgmn_droplet::gaussian_smooth;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// Options of [`estimate_noise`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseOptions {
    /// Lag `h` (px) of the second differences (default 6).
    pub lag: usize,
    /// σ (px) of the smoothing whose gradient decides flatness (default 1.5).
    pub flat_sigma: f64,
    /// Gradient threshold in robust σ above the median gradient (default 3).
    pub flat_k: f64,
    /// σ (px) of the local mean that bins residuals by intensity (default 2).
    pub intensity_sigma: f64,
    /// Number of equal-width intensity bins (default 16).
    pub bins: usize,
    /// Residuals a bin needs to report σ (default 150).
    pub min_bin: usize,
    /// Pixels within this of 0 or 1 count as clipped (default 1/512).
    pub clip_margin: f32,
}

impl Default for NoiseOptions {
    fn default() -> Self {
        Self {
            lag: 6,
            flat_sigma: 1.5,
            flat_k: 3.0,
            intensity_sigma: 2.0,
            bins: 16,
            min_bin: 150,
            clip_margin: 1.0 / 512.0,
        }
    }
}

impl NoiseOptions {
    fn validate(&self) -> Result<()> {
        let bad = |name, reason: String| Err(MeasureError::InvalidOption { name, reason });
        if !(1..=64).contains(&self.lag) {
            return bad("lag", format!("{} (must be 1 to 64 px)", self.lag));
        }
        for (name, v) in [
            ("flat_sigma", self.flat_sigma),
            ("intensity_sigma", self.intensity_sigma),
        ] {
            if !(v.is_finite() && (0.0..=20.0).contains(&v)) {
                return bad(name, format!("{v} (must be in [0, 20] px)"));
            }
        }
        if !(self.flat_k.is_finite() && self.flat_k > 0.0) {
            return bad("flat_k", format!("{} (must be > 0)", self.flat_k));
        }
        if !(1..=256).contains(&self.bins) || self.min_bin < 2 {
            return bad(
                "bins / min_bin",
                format!(
                    "{} / {} (1–256 bins of at least 2)",
                    self.bins, self.min_bin
                ),
            );
        }
        if !(self.clip_margin.is_finite() && (0.0..0.5).contains(&self.clip_margin)) {
            return bad("clip_margin", format!("{}", self.clip_margin));
        }
        Ok(())
    }
}

/// One point of the noise level function.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NlfBin {
    /// Mean local intensity of the bin.
    pub intensity: f64,
    /// Noise σ measured in the bin.
    pub sigma: f64,
    /// Residuals in the bin.
    pub count: usize,
}

/// The measured noise of an image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseEstimate {
    /// How it was measured, in words.
    pub method: String,
    /// The lag of the second differences (px).
    pub lag: usize,
    /// σ pooled over every flat residual (the noise level if it does not depend on intensity).
    pub sigma: f64,
    /// The noise level function, bin by bin (intensity ascending).
    pub bins: Vec<NlfBin>,
    /// Poisson–Gaussian `σ²(I) = a·I + b`: `a`.
    pub a: f64,
    /// Poisson–Gaussian `σ²(I) = a·I + b`: `b`.
    pub b: f64,
    /// Correlation of the noise between horizontally or vertically adjacent pixels
    /// (0 = white).
    pub lag1_correlation: f64,
    /// Fraction of the image (or of the region) found flat.
    pub flat_fraction: f64,
    /// Residuals used.
    pub samples: usize,
}

impl NoiseEstimate {
    /// σ at intensity `i` from the Poisson–Gaussian fit.
    pub fn sigma_at(&self, i: f64) -> f64 {
        (self.a * i + self.b).max(0.0).sqrt()
    }

    /// The intensity range the bins cover.
    pub fn intensity_range(&self) -> Option<(f64, f64)> {
        Some((self.bins.first()?.intensity, self.bins.last()?.intensity))
    }
}

fn gradient_magnitude(s: &Array2<f32>) -> Array2<f32> {
    let (h, w) = s.dim();
    Array2::from_shape_fn((h, w), |(r, c)| {
        let gx = if w < 2 {
            0.0
        } else if c == 0 {
            s[[r, 1]] - s[[r, 0]]
        } else if c == w - 1 {
            s[[r, c]] - s[[r, c - 1]]
        } else {
            0.5 * (s[[r, c + 1]] - s[[r, c - 1]])
        };
        let gy = if h < 2 {
            0.0
        } else if r == 0 {
            s[[1, c]] - s[[0, c]]
        } else if r == h - 1 {
            s[[r, c]] - s[[r - 1, c]]
        } else {
            0.5 * (s[[r + 1, c]] - s[[r - 1, c]])
        };
        (gx * gx + gy * gy).sqrt()
    })
}

/// The flat pixels of `img` (see the module docs), restricted to `region` if given.
///
/// # Errors
/// Empty or non-finite image, a region of another shape.
pub fn flat_mask(
    img: &Array2<f32>,
    region: Option<&Array2<bool>>,
    opts: &NoiseOptions,
) -> Result<Array2<bool>> {
    check_image(img, "image")?;
    opts.validate()?;
    if let Some(r) = region
        && r.dim() != img.dim()
    {
        return Err(MeasureError::ShapeMismatch {
            what: "noise region",
            got: r.dim(),
            expected: img.dim(),
        });
    }
    let g = gradient_magnitude(&gaussian_smooth(img, opts.flat_sigma));
    let mut vals: Vec<f64> = g
        .iter()
        .zip(img.iter())
        .enumerate()
        .filter(|(i, _)| region.is_none_or(|r| r.as_slice().is_some_and(|s| s[*i])))
        .map(|(_, (&v, _))| f64::from(v))
        .collect();
    if vals.is_empty() {
        return Ok(Array2::from_elem(img.dim(), false));
    }
    let med = crate::stats::median(&mut vals).unwrap_or(0.0);
    let mut dev: Vec<f64> = vals.iter().map(|v| (v - med).abs()).collect();
    let mad = 1.4826 * crate::stats::median(&mut dev).unwrap_or(0.0);
    let thr = (med + opts.flat_k * mad) as f32;
    let m = opts.clip_margin;
    let (h, w) = img.dim();
    let flat = Array2::from_shape_fn((h, w), |(r, c)| {
        let v = img[[r, c]];
        g[[r, c]] <= thr && v > m && v < 1.0 - m && region.is_none_or(|reg| reg[[r, c]])
    });
    Ok(flat)
}

/// Estimate the noise level function of `img` (see the module docs), over `region` if given.
///
/// # Errors
/// Empty or non-finite image, invalid options, a region of another shape, and
/// [`MeasureError::TooFewSamples`] when fewer than 100 flat residuals are found (a uniform
/// image works; an image that is all structure, or smaller than `2·lag + 1`, does not).
pub fn estimate_noise(
    img: &Array2<f32>,
    region: Option<&Array2<bool>>,
    opts: &NoiseOptions,
) -> Result<NoiseEstimate> {
    let flat = flat_mask(img, region, opts)?;
    let (h, w) = img.dim();
    let local = gaussian_smooth(img, opts.intensity_sigma);
    let lag = opts.lag;
    let inv6 = 1.0 / 6f64.sqrt();
    let mut res: Vec<(f32, f64)> = Vec::new(); // (local intensity, residual)
    let mut d1: Vec<f64> = Vec::new();
    for r in 0..h {
        for c in 0..w {
            if !flat[[r, c]] {
                continue;
            }
            let z = f64::from(img[[r, c]]);
            if c >= lag && c + lag < w && flat[[r, c - lag]] && flat[[r, c + lag]] {
                let e =
                    (f64::from(img[[r, c - lag]]) - 2.0 * z + f64::from(img[[r, c + lag]])) * inv6;
                res.push((local[[r, c]], e));
            }
            if r >= lag && r + lag < h && flat[[r - lag, c]] && flat[[r + lag, c]] {
                let e =
                    (f64::from(img[[r - lag, c]]) - 2.0 * z + f64::from(img[[r + lag, c]])) * inv6;
                res.push((local[[r, c]], e));
            }
            if c + 1 < w && flat[[r, c + 1]] {
                d1.push(f64::from(img[[r, c + 1]]) - z);
            }
            if r + 1 < h && flat[[r + 1, c]] {
                d1.push(f64::from(img[[r + 1, c]]) - z);
            }
        }
    }
    let n_flat = flat.iter().filter(|f| **f).count();
    let n_region = region.map_or(h * w, |r| r.iter().filter(|v| **v).count());
    if res.len() < 100 {
        return Err(MeasureError::TooFewSamples {
            what: "the noise level",
            reason: format!(
                "{} residuals at lag {lag} px from {n_flat} flat pixels of {n_region} (need 100): \
                 the image has too little flat area",
                res.len()
            ),
        });
    }
    let all: Vec<f64> = res.iter().map(|p| p.1).collect();
    let sigma = clipped_sigma(&all).unwrap_or(0.0);
    let rho1 = match clipped_sigma(&d1) {
        Some(s1) if sigma > 0.0 => (1.0 - s1 * s1 / (2.0 * sigma * sigma)).clamp(-1.0, 1.0),
        _ => 0.0,
    };
    // Bins.
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &(i, _) in &res {
        lo = lo.min(i);
        hi = hi.max(i);
    }
    let nb = opts.bins;
    let width = ((hi - lo) / nb as f32).max(1e-6);
    let mut per_bin: Vec<Vec<f64>> = vec![Vec::new(); nb];
    let mut per_int: Vec<f64> = vec![0.0; nb];
    for &(i, e) in &res {
        let k = (((i - lo) / width) as usize).min(nb - 1);
        per_bin[k].push(e);
        per_int[k] += f64::from(i);
    }
    let mut bins = Vec::new();
    for k in 0..nb {
        let n = per_bin[k].len();
        // A bin within 2.5 σ of 0 or 1 has lost the tail its clipped pixels carried (they are
        // excluded), so its σ is biased low: it is dropped rather than reported wrong.
        let mean_i = per_int[k] / n.max(1) as f64;
        if n >= opts.min_bin
            && let Some(s) = clipped_sigma(&per_bin[k])
            && mean_i - 2.5 * s > 0.0
            && mean_i + 2.5 * s < 1.0
        {
            bins.push(NlfBin {
                intensity: per_int[k] / n as f64,
                sigma: s,
                count: n,
            });
        }
    }
    if bins.is_empty() {
        bins.push(NlfBin {
            intensity: res.iter().map(|p| f64::from(p.0)).sum::<f64>() / res.len() as f64,
            sigma,
            count: res.len(),
        });
    }
    let (a, b) = fit_poisson_gaussian(&bins);
    Ok(NoiseEstimate {
        method: format!(
            "lag-{lag} second differences over flat regions (Gasser et al. 1986), 3σ-clipped σ \
             per intensity bin, Poisson–Gaussian fit (Foi et al. 2008)"
        ),
        lag,
        sigma,
        bins,
        a,
        b,
        lag1_correlation: rho1,
        flat_fraction: n_flat as f64 / n_region.max(1) as f64,
        samples: res.len(),
    })
}

/// Weighted least squares of `σ² = a·I + b` over the bins with `a, b >= 0` (IRLS, weights
/// `n / σ⁴` from the current fit).
pub fn fit_poisson_gaussian(bins: &[NlfBin]) -> (f64, f64) {
    let obs: Vec<(f64, f64, f64)> = bins
        .iter()
        .map(|b| (b.intensity, b.sigma * b.sigma, b.count as f64))
        .collect();
    let mut model: Vec<f64> = obs.iter().map(|o| o.1.max(1e-12)).collect();
    let (mut a, mut b) = (0.0, 0.0);
    for _ in 0..5 {
        let wts: Vec<f64> = obs
            .iter()
            .zip(&model)
            .map(|(o, m)| o.2 / (m * m).max(1e-24))
            .collect();
        let (sw, swx, swy, swxx, swxy) = obs.iter().zip(&wts).fold(
            (0.0, 0.0, 0.0, 0.0, 0.0),
            |(s, sx, sy, sxx, sxy), ((x, y, _), w)| {
                (
                    s + w,
                    sx + w * x,
                    sy + w * y,
                    sxx + w * x * x,
                    sxy + w * x * y,
                )
            },
        );
        let det = sw * swxx - swx * swx;
        (a, b) = if obs.len() >= 2 && det.abs() > 1e-18 * sw * swxx.max(1e-30) {
            (
                (sw * swxy - swx * swy) / det,
                (swxx * swy - swx * swxy) / det,
            )
        } else {
            (0.0, swy / sw)
        };
        if a < 0.0 {
            (a, b) = (0.0, swy / sw);
        }
        if b < 0.0 {
            // Through the origin: σ² = a·I.
            (a, b) = ((swxy / swxx.max(1e-30)).max(0.0), 0.0);
        }
        model = obs.iter().map(|o| (a * o.0 + b).max(1e-12)).collect();
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pg_fit_recovers_exact_bins() {
        let bins: Vec<NlfBin> = (0..8)
            .map(|k| {
                let i = 0.1 + 0.1 * k as f64;
                NlfBin {
                    intensity: i,
                    sigma: (2e-4 * i + 1e-5).sqrt(),
                    count: 500,
                }
            })
            .collect();
        let (a, b) = fit_poisson_gaussian(&bins);
        assert!(
            (a - 2e-4).abs() < 1e-9 && (b - 1e-5).abs() < 1e-10,
            "{a} {b}"
        );
        // One bin: constant σ.
        let (a, b) = fit_poisson_gaussian(&bins[..1]);
        assert_eq!(a, 0.0);
        assert!((b - bins[0].sigma.powi(2)).abs() < 1e-15);
    }
}
