//! The spatial correlation of a photograph's noise (its *texture*), from the photograph alone.
//!
//! # Method
//!
//! The noise level function ([`crate::noise`]) gives the per-pixel σ from second differences
//! at a lag (6 px) beyond the correlation range of JPEG and demosaicing noise. The same
//! differences at shorter lags see the correlation: for noise `n` of unit variance and
//! autocorrelation ρ, the second difference along a direction `u` at lag `h`,
//! `e = (z(x − h·u) − 2 z(x) + z(x + h·u)) / √6`, has variance
//!
//! ```text
//! v_h(u) = σ² · (1 − 4/3 ρ(h·u) + 1/3 ρ(2h·u)),
//! ```
//!
//! and it cancels any locally linear signal (a tilted backlight) exactly, as the noise level
//! function's estimator does. Residuals are taken at flat pixels only (the same flatness test),
//! each divided by σ(I) of the noise level function at its local intensity (so that
//! signal-dependent noise counts equally everywhere), and their variances are taken over the
//! values within 10 robust σ (gross outliers out, the noise's own heavy tails in). With
//! `v_ref(u)` the variance at the reference lag (`ρ` vanishes there and at twice it) and
//! `r_h = v_h / v_ref`:
//!
//! * along the rows, columns and diagonals, `ρ(2u) = ¾ (1 − r_2)` (taking `ρ(4u) = 0`) and then
//!   `ρ(u) = ¾ (1 − r_1 + ρ(2u)/3)`;
//! * along the knight's moves `(1, 2)`, `(2, 1)`, … , `ρ(u) = ¾ (1 − r_1)` (taking `ρ(2u) = 0`).
//!
//! That fills the autocorrelation at every lag `|dy|, |dx| ≤ 2` (a 5 × 5 map, symmetric),
//! enough for JPEG's and interpolation's texture (on the InkJetDroplet frames ρ(0, 3) ≈ −0.03
//! and ρ at 8 px ≈ 0). `dgmn_degrade::NoiseTexture::kernel_from_correlation` turns the map
//! into a kernel; JPEG files give their own coding instead (`dgmn-fit`'s camera module decides).

use crate::noise::{NoiseEstimate, NoiseOptions, flat_mask};
use crate::{MeasureError, Result, clipped_sigma};
use dgmn_droplet::gaussian_smooth;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// The radius of the measured autocorrelation map (lags `|dy|, |dx| ≤ 2`).
pub const CORRELATION_RADIUS: usize = 2;

/// The measured correlation of a photograph's noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseCorrelation {
    /// Radius `r` of the map.
    pub radius: usize,
    /// The autocorrelation at lags `|dy|, |dx| ≤ r`, row-major `(dy + r)·(2r + 1) + dx + r`,
    /// 1 at the centre, symmetric.
    pub map: Vec<f64>,
    /// `ρ(0, 1)`: between horizontal neighbours.
    pub horizontal: f64,
    /// `ρ(1, 0)`: between vertical neighbours.
    pub vertical: f64,
    /// The mean of the horizontal and vertical lag-1 correlations.
    pub lag1: f64,
    /// The mean of `ρ(0, 2)` and `ρ(2, 0)`.
    pub lag2: f64,
    /// `ρ(1, 1)` and `ρ(1, −1)`, mean.
    pub diagonal: f64,
    /// Approximate standard error of `lag1` (from the residual counts).
    pub standard_error: f64,
    /// Residuals behind the lag-1 values.
    pub samples: usize,
    /// Whether the noise is significantly correlated: `|lag1| > 0.05` and above three
    /// standard errors.
    pub significant: bool,
}

impl NoiseCorrelation {
    /// `ρ(dy, dx)` for `|dy|, |dx| ≤ radius`.
    pub fn at(&self, dy: isize, dx: isize) -> f64 {
        let r = self.radius as isize;
        let side = 2 * r + 1;
        self.map[((dy + r) * side + dx + r) as usize]
    }
}

/// The variance of the values within 10 robust σ of their mean (σ from [`clipped_sigma`]):
/// gross outliers (structure the flatness test let through) are dropped, the noise's own
/// tails are kept. JPEG noise is heavy-tailed at lag 1 (the steps at block boundaries), and a
/// 3σ clip would cut its variance and overstate the correlation (by ≈ 0.1 at quality 75).
fn wide_variance(values: &[f64]) -> Option<f64> {
    let s = clipped_sigma(values)?;
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let (mut n, mut a, mut a2) = (0usize, 0.0, 0.0);
    for &v in values {
        if (v - mean).abs() <= 10.0 * s {
            n += 1;
            a += v;
            a2 += v * v;
        }
    }
    if n < 2 {
        return None;
    }
    let m = a / n as f64;
    Some((a2 / n as f64 - m * m).max(0.0) * n as f64 / (n as f64 - 1.0))
}

/// The directions whose second differences are measured: rows, columns, the two diagonals
/// (lags 1 and 2 each), and the four knight's moves (lag 1).
const AXES: [(isize, isize); 4] = [(0, 1), (1, 0), (1, 1), (1, -1)];
const KNIGHTS: [(isize, isize); 4] = [(1, 2), (2, 1), (1, -2), (2, -1)];

/// Measure the correlation of `img`'s noise (see the module docs) with its noise level
/// function `nlf` (from [`crate::estimate_noise`] with the same `opts`), over `region` if
/// given.
///
/// # Errors
/// As [`flat_mask`]; [`MeasureError::TooFewSamples`] when fewer than 200 residuals are found in
/// a direction.
pub fn estimate_correlation(
    img: &Array2<f32>,
    region: Option<&Array2<bool>>,
    nlf: &NoiseEstimate,
    opts: &NoiseOptions,
) -> Result<NoiseCorrelation> {
    // Flatness judged at a coarser scale than the noise level's: correlated noise is smooth,
    // and a fine-scale gradient test would drop exactly the pixels where it changes fastest.
    let flat = flat_mask(
        img,
        region,
        &NoiseOptions {
            flat_sigma: opts.flat_sigma.max(3.0),
            ..opts.clone()
        },
    )?;
    // σ(I) looked up at the backlight's level, smoothed far beyond the noise's correlation:
    // a local mean at the noise's own scale would correlate with the residual it scales.
    let local = gaussian_smooth(img, opts.intensity_sigma.max(6.0));
    let (h, w) = img.dim();
    let inv6 = 1.0 / 6f64.sqrt();
    // The reference lag: JPEG's block size, beyond which its noise decorrelates (at quality 50
    // ρ(6) ≈ 0.03, ρ(8) ≈ 0).
    let reference = opts.lag.max(8) as isize;
    // The standardised second differences along `u` at lag `lag`: their clipped variance and
    // count.
    let variance = |u: (isize, isize), lag: isize| -> Option<(f64, usize)> {
        let (dy, dx) = (u.0 * lag, u.1 * lag);
        let mut vals = Vec::new();
        for r in 0..h as isize {
            let (r0, r1) = (r - dy, r + dy);
            if r0 < 0 || r1 < 0 || r0 >= h as isize || r1 >= h as isize {
                continue;
            }
            for c in 0..w as isize {
                let (c0, c1) = (c - dx, c + dx);
                if c0 < 0 || c1 < 0 || c0 >= w as isize || c1 >= w as isize {
                    continue;
                }
                let (p0, p, p1) = (
                    [r0 as usize, c0 as usize],
                    [r as usize, c as usize],
                    [r1 as usize, c1 as usize],
                );
                if !(flat[p] && flat[p0] && flat[p1]) {
                    continue;
                }
                let s = nlf.sigma_at(f64::from(local[p]));
                if s.is_nan() || s <= 0.0 {
                    continue;
                }
                let e =
                    (f64::from(img[p0]) - 2.0 * f64::from(img[p]) + f64::from(img[p1])) * inv6 / s;
                vals.push(e);
            }
        }
        let n = vals.len();
        if n < 200 {
            return None;
        }
        wide_variance(&vals).map(|v| (v, n))
    };
    let too_few = |u: (isize, isize), lag: isize| MeasureError::TooFewSamples {
        what: "the noise correlation",
        reason: format!(
            "fewer than 200 flat residuals along ({}, {}) at lag {lag} px: the image has too \
             little flat area",
            u.0, u.1
        ),
    };
    let flat_noise = |u: (isize, isize)| MeasureError::TooFewSamples {
        what: "the noise correlation",
        reason: format!(
            "the residuals along ({}, {}) at lag {reference} px have no variance: the image has no \
             measurable noise",
            u.0, u.1
        ),
    };
    let r = CORRELATION_RADIUS as isize;
    let side = (2 * r + 1) as usize;
    let mut map = vec![0.0; side * side];
    let mut set = |dy: isize, dx: isize, v: f64| {
        map[((dy + r) as usize) * side + (dx + r) as usize] = v;
        map[((-dy + r) as usize) * side + (-dx + r) as usize] = v;
    };
    set(0, 0, 1.0);
    let mut lag1_n = 0usize;
    let mut lag1_se2 = 0.0;
    for u in AXES {
        let (v_ref, n_ref) = variance(u, reference).ok_or_else(|| too_few(u, reference))?;
        let (v1, n1) = variance(u, 1).ok_or_else(|| too_few(u, 1))?;
        let (v2, _) = variance(u, 2).ok_or_else(|| too_few(u, 2))?;
        if v_ref.is_nan() || v_ref <= 0.0 {
            return Err(flat_noise(u));
        }
        let (r1, r2) = (v1 / v_ref, v2 / v_ref);
        let rho2 = 0.75 * (1.0 - r2);
        let rho1 = 0.75 * (1.0 - r1 + rho2 / 3.0);
        set(u.0, u.1, rho1.clamp(-1.0, 1.0));
        set(2 * u.0, 2 * u.1, rho2.clamp(-1.0, 1.0));
        if u.0 == 0 || u.1 == 0 {
            lag1_n += n1;
            // Var of a variance estimate ≈ 2 v² / n; of the ratio, the two relative variances.
            lag1_se2 += (0.75 * r1).powi(2) * (2.0 / n1 as f64 + 2.0 / n_ref as f64) / 4.0;
        }
    }
    for u in KNIGHTS {
        let (v_ref, _) = variance(u, reference).ok_or_else(|| too_few(u, reference))?;
        let (v1, _) = variance(u, 1).ok_or_else(|| too_few(u, 1))?;
        if v_ref.is_nan() || v_ref <= 0.0 {
            return Err(flat_noise(u));
        }
        set(u.0, u.1, (0.75 * (1.0 - v1 / v_ref)).clamp(-1.0, 1.0));
    }
    if map.iter().any(|v| !v.is_finite()) {
        return Err(flat_noise((0, 1)));
    }
    let at = |dy: isize, dx: isize| map[((dy + r) as usize) * side + (dx + r) as usize];
    let (horizontal, vertical) = (at(0, 1), at(1, 0));
    let lag1 = 0.5 * (horizontal + vertical);
    let standard_error = lag1_se2.sqrt();
    Ok(NoiseCorrelation {
        radius: CORRELATION_RADIUS,
        horizontal,
        vertical,
        lag1,
        lag2: 0.5 * (at(0, 2) + at(2, 0)),
        diagonal: 0.5 * (at(1, 1) + at(1, -1)),
        standard_error,
        samples: lag1_n,
        significant: lag1.abs() > 0.05 && lag1.abs() > 3.0 * standard_error,
        map,
    })
}
