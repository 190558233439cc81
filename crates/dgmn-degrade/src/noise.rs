//! Additive Gaussian noise: fixed σ (BDDF, M1/M2), intensity dependent
//! (eq. 1, M3/DGMN) or a sensor's Poisson–Gaussian noise level function,
//! seeded, clipped to `[0, 1]`.
//!
//! The Poisson–Gaussian model (Foi et al. 2008, "Practical
//! Poissonian-Gaussian noise modeling and fitting for single-image raw
//! data") is `σ²(I) = a·I + b` in absolute intensity: `a` is the
//! signal-dependent (photon shot noise) part, `b` the signal-independent
//! (read noise) part. Unlike eq. 1 it does not depend on the image's own
//! minimum and maximum, so a measured camera keeps its noise whatever the
//! scene. `dgmn-measure` estimates `a` and `b` from a photograph.
//!
//! Eq. 1: `σ(I_m) = σ_min + (σ_max − σ_min) · (I_m − min I_m) / (max I_m −
//! min I_m)`, with `I_m` the blurred (noise-free) image; the paper's values
//! are `σ_min = 0.009`, `σ_max = 0.031`. When `max I_m == min I_m` (a flat
//! image; eq. 1 divides by zero) every pixel gets the **midpoint**
//! `(σ_min + σ_max)/2`: the image carries no contrast to rank it, so the
//! neutral middle of the calibrated range is used (never NaN). "Flat"
//! means `max − min <= 1e-6` (below the 16-bit step 1.5e-5, above the
//! ~1e-7 rounding of the FFT blur of a flat image).
//!
//! The fixed σ of M1/M2 defaults to the same midpoint, 0.02, so that the
//! ablation M1 → M3 changes only the intensity dependence, not the mean
//! noise level.
//!
//! Noise for seed `s` comes from the words of `Pcg64Mcg::seed_from_u64(s)`, one standard
//! normal per pixel in row-major order, by the Box–Muller transform of
//! [`crate::normals`]: the same (image, model, seed) always give the same result, on any
//! machine.

use crate::error::{DegradeError, Result};
pub use crate::normals::fill_standard_normals;
use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use serde::{Deserialize, Serialize};

/// The paper's σ_min.
pub const PAPER_SIGMA_MIN: f64 = 0.009;
/// The paper's σ_max.
pub const PAPER_SIGMA_MAX: f64 = 0.031;
/// Default fixed σ of M1/M2: `(σ_min + σ_max)/2`.
pub const DEFAULT_FIXED_SIGMA: f64 = 0.5 * (PAPER_SIGMA_MIN + PAPER_SIGMA_MAX);
/// Contrast below which an image counts as flat for eq. 1.
pub const FLAT_CONTRAST: f32 = 1e-6;

/// A noise model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum NoiseModel {
    /// No noise (only clipping to `[0, 1]`).
    None,
    /// The same σ everywhere.
    Fixed {
        /// Standard deviation (intensity units, image in `[0, 1]`).
        sigma: f64,
    },
    /// Eq. 1.
    IntensityDependent {
        /// σ at the darkest pixel.
        sigma_min: f64,
        /// σ at the brightest pixel.
        sigma_max: f64,
    },
    /// A sensor's noise level function `σ²(I) = a·I + b` (absolute
    /// intensity `I` in `[0, 1]`; negative variances clamp to 0).
    PoissonGaussian {
        /// Signal-dependent variance per unit intensity (`>= 0`).
        a: f64,
        /// Signal-independent variance: `>= 0` for a read-noise floor; `> −a` for a
        /// pedestal, light in the signal that carries no noise (a black-level offset, flare),
        /// at `−b / a` of full scale (Foi et al. 2008), below which the variance is 0.
        b: f64,
    },
}

impl NoiseModel {
    /// `Fixed { sigma: 0.02 }`.
    pub fn paper_fixed() -> Self {
        NoiseModel::Fixed {
            sigma: DEFAULT_FIXED_SIGMA,
        }
    }

    /// `IntensityDependent { 0.009, 0.031 }`.
    pub fn paper_adaptive() -> Self {
        NoiseModel::IntensityDependent {
            sigma_min: PAPER_SIGMA_MIN,
            sigma_max: PAPER_SIGMA_MAX,
        }
    }

    /// Check σ values: finite and `>= 0`, `σ_min <= σ_max`.
    ///
    /// # Errors
    /// [`DegradeError::InvalidNoise`].
    pub fn validate(&self) -> Result<()> {
        let ok = |s: f64| s.is_finite() && s >= 0.0;
        match *self {
            NoiseModel::None => Ok(()),
            NoiseModel::Fixed { sigma } if ok(sigma) => Ok(()),
            NoiseModel::Fixed { sigma } => Err(DegradeError::InvalidNoise(format!(
                "sigma = {sigma} must be finite and >= 0"
            ))),
            NoiseModel::IntensityDependent {
                sigma_min,
                sigma_max,
            } if ok(sigma_min) && ok(sigma_max) && sigma_min <= sigma_max => Ok(()),
            NoiseModel::IntensityDependent {
                sigma_min,
                sigma_max,
            } => Err(DegradeError::InvalidNoise(format!(
                "sigma_min = {sigma_min}, sigma_max = {sigma_max}: need finite 0 <= sigma_min <= sigma_max"
            ))),
            NoiseModel::PoissonGaussian { a, b }
                if ok(a) && b.is_finite() && (b >= 0.0 || b > -a) && a + b <= 1.0 =>
            {
                Ok(())
            }
            NoiseModel::PoissonGaussian { a, b } => Err(DegradeError::InvalidNoise(format!(
                "poisson_gaussian a = {a}, b = {b}: need finite a >= 0, b > -a (a pedestal below full scale) and a + b <= 1 (σ <= 1 at full scale)"
            ))),
        }
    }

    /// A short human-readable description (`"eq. 1, σ 0.009–0.031"`).
    pub fn describe(&self) -> String {
        match *self {
            NoiseModel::None => "none".into(),
            NoiseModel::Fixed { sigma } => format!("fixed σ = {sigma:.5}"),
            NoiseModel::IntensityDependent {
                sigma_min,
                sigma_max,
            } => format!("eq. 1, σ from {sigma_min:.5} (darkest) to {sigma_max:.5} (brightest)"),
            NoiseModel::PoissonGaussian { a, b } => {
                format!("Poisson–Gaussian σ²(I) = {a:.3e}·I + {b:.3e}")
            }
        }
    }

    /// σ for a pixel of value `v` in an image with range `[min, max]`.
    pub fn sigma_at(&self, v: f32, min: f32, max: f32) -> f64 {
        match *self {
            NoiseModel::None => 0.0,
            NoiseModel::Fixed { sigma } => sigma,
            NoiseModel::IntensityDependent {
                sigma_min,
                sigma_max,
            } => {
                if max - min <= FLAT_CONTRAST {
                    0.5 * (sigma_min + sigma_max)
                } else {
                    sigma_min + (sigma_max - sigma_min) * f64::from(v - min) / f64::from(max - min)
                }
            }
            NoiseModel::PoissonGaussian { a, b } => (a * f64::from(v) + b).max(0.0).sqrt(),
        }
    }

    /// Add the noise for `seed` to `img` in place and clip to `[0, 1]`.
    /// With [`NoiseModel::None`] only clips.
    ///
    /// # Errors
    /// Invalid σ values; an empty image.
    pub fn apply(&self, img: ArrayViewMut2<'_, f32>, seed: u64) -> Result<()> {
        let mut z = Array2::zeros(img.dim());
        if !matches!(self, NoiseModel::None) {
            fill_standard_normals(z.view_mut(), seed);
        }
        self.apply_with_normals(img, z.view())
    }

    /// Add the noise `σ(I) · z` for a given field of standard normals `z`
    /// (from [`fill_standard_normals`]) and clip to `[0, 1]`: identical to
    /// [`NoiseModel::apply`] with the seed that made `z`. Lets a fit with
    /// common random numbers draw the normals once.
    ///
    /// # Errors
    /// Invalid σ values; an empty image; `z` of another shape.
    pub fn apply_with_normals(
        &self,
        mut img: ArrayViewMut2<'_, f32>,
        z: ArrayView2<'_, f32>,
    ) -> Result<()> {
        self.validate()?;
        if img.is_empty() {
            let (rows, cols) = img.dim();
            return Err(DegradeError::EmptyImage { rows, cols });
        }
        if z.dim() != img.dim() {
            return Err(DegradeError::ShapeMismatch {
                what: "noise field",
                expected: img.dim(),
                got: z.dim(),
            });
        }
        let (lo, hi) = min_max(img.view());
        // σ = a + b · v, one multiply-add per pixel.
        let (a, b) = match *self {
            NoiseModel::None => {
                img.mapv_inplace(|v| v.clamp(0.0, 1.0));
                return Ok(());
            }
            NoiseModel::PoissonGaussian { a, b } => {
                let (a, b) = (a as f32, b as f32);
                ndarray::Zip::from(&mut img).and(&z).for_each(|v, &zz| {
                    let s = (a * *v + b).max(0.0).sqrt();
                    *v = (*v + s * zz).clamp(0.0, 1.0);
                });
                return Ok(());
            }
            NoiseModel::Fixed { sigma } => (sigma as f32, 0.0f32),
            NoiseModel::IntensityDependent {
                sigma_min,
                sigma_max,
            } => {
                if hi - lo <= FLAT_CONTRAST {
                    ((0.5 * (sigma_min + sigma_max)) as f32, 0.0)
                } else {
                    let b = ((sigma_max - sigma_min) / f64::from(hi - lo)) as f32;
                    (sigma_min as f32 - b * lo, b)
                }
            }
        };
        match (img.as_slice_mut(), z.as_slice()) {
            (Some(img), Some(z)) => {
                for (v, &zz) in img.iter_mut().zip(z) {
                    *v = (*v + (a + b * *v) * zz).clamp(0.0, 1.0);
                }
            }
            _ => ndarray::Zip::from(&mut img).and(&z).for_each(|v, &zz| {
                *v = (*v + (a + b * *v) * zz).clamp(0.0, 1.0);
            }),
        }
        Ok(())
    }
}

/// The smallest and largest pixel (NaN pixels ignored), in eight independent lanes so that
/// the pass vectorises; the same two values as a sequential scan.
fn min_max(img: ArrayView2<'_, f32>) -> (f32, f32) {
    let Some(s) = img.as_slice() else {
        return img
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
    };
    let mut lo = [f32::INFINITY; 8];
    let mut hi = [f32::NEG_INFINITY; 8];
    let chunks = s.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..8 {
            lo[k] = if c[k] < lo[k] { c[k] } else { lo[k] };
            hi[k] = if c[k] > hi[k] { c[k] } else { hi[k] };
        }
    }
    let (mut l, mut h) = (f32::INFINITY, f32::NEG_INFINITY);
    for &v in lo.iter().chain(rest) {
        l = l.min(v);
    }
    for &v in hi.iter().chain(rest) {
        h = h.max(v);
    }
    (l, h)
}
