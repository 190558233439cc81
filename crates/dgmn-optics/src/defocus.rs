//! Defocus blur: a mixture of `M` Gaussian kernels `Σ α_m G_m` (eq. 2).
//!
//! # The mixture rule
//!
//! The paper parameterises the mixture by one size `G_k` and one sigma
//! `G_s` but does not say how the `M` sigmas and weights follow from them.
//! We use a **depth-slice rule**: a droplet of diameter `d` spans the depth
//! `d` along the optical axis, and each depth slice is defocused by a
//! different amount; for a geometric blur the blur width grows linearly
//! with the distance from the focal plane. With the droplet centre at
//! defocus `Δz₀` (blur sigma `G_s`), the slice at normalised depth
//! `z ∈ [−1, 1]` has sigma `G_s · (1 + τ z)`, `τ = d / (2 Δz₀)` the
//! *spread*. The sphere is cut into `M` slabs of equal thickness; slab `m`
//! has its mid-depth `z_m` and the weight `α_m` is its volume fraction
//! (`∝ Δz − Δ(z³)/3`). The default, [`DefocusMixture::default`], is
//! `M = 3`, `τ = 0.5`: sigmas `(2/3, 1, 4/3) · G_s`, weights
//! `(7/27, 13/27, 7/27) ≈ (0.2593, 0.4815, 0.2593)` (the slabs
//! `[−1, −1/3]`, `[−1/3, 1/3]`, `[1/3, 1]` of the unit sphere hold
//! `28/81`, `52/81`, `28/81` of its `4/3`; checked against a numerical
//! integration of the slab volumes in `tests/kernels.rs`). The mixture's second moment per axis is
//! `G_s² · Σ α_m (1 + τ z_m)²`, available as
//! [`DefocusMixture::variance_factor`]. Any other `M`, scales and weights
//! can be given with [`DefocusMixture::new`]; [`DefocusMixture::single`]
//! is one Gaussian of sigma `G_s`.
//!
//! Each component is the **pixel-integrated** Gaussian (differences of the
//! normal CDF over each pixel, so a sigma below one pixel is still
//! represented faithfully), truncated to `G_k × G_k` and normalised
//! individually, so that `α_m` is exactly its share of the mass (an
//! untruncated pixel-integrated Gaussian has per-axis variance
//! `σ² + 1/12`: the pixel box adds `1/12`). The 2-D
//! Gaussian is separable: the kernel is `Σ α_m g_m(y) g_m(x)`.

use crate::error::{OpticsError, Result, check_odd, check_positive};
use crate::kernel::Kernel;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// The Gaussian mixture: relative sigmas and weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DefocusMixture {
    scales: Vec<f64>,
    weights: Vec<f64>,
}

impl Default for DefocusMixture {
    fn default() -> Self {
        Self::sphere_slices(3, 0.5).expect("valid default mixture")
    }
}

impl DefocusMixture {
    /// A mixture with component sigmas `scales[m] · G_s` and weights
    /// `weights[m]` (normalised to sum 1).
    ///
    /// # Errors
    /// Empty or different lengths, more than 16 components, non-finite or
    /// non-positive scales, negative or all-zero weights.
    pub fn new(scales: Vec<f64>, weights: Vec<f64>) -> Result<Self> {
        if scales.is_empty() || scales.len() != weights.len() {
            return Err(OpticsError::InvalidMixture(format!(
                "need as many scales as weights and at least one ({} scales, {} weights)",
                scales.len(),
                weights.len()
            )));
        }
        if scales.len() > 16 {
            return Err(OpticsError::InvalidMixture(format!(
                "at most 16 components, got {}",
                scales.len()
            )));
        }
        if let Some(s) = scales.iter().find(|s| !s.is_finite() || **s <= 0.0) {
            return Err(OpticsError::InvalidMixture(format!(
                "scale {s} must be finite and > 0"
            )));
        }
        if let Some(w) = weights.iter().find(|w| !w.is_finite() || **w < 0.0) {
            return Err(OpticsError::InvalidMixture(format!(
                "weight {w} must be finite and >= 0"
            )));
        }
        let sum: f64 = weights.iter().sum();
        if sum <= 0.0 {
            return Err(OpticsError::InvalidMixture(
                "weights sum to zero".to_string(),
            ));
        }
        let weights = weights.into_iter().map(|w| w / sum).collect();
        Ok(Self { scales, weights })
    }

    /// A single Gaussian of sigma `G_s`.
    pub fn single() -> Self {
        Self {
            scales: vec![1.0],
            weights: vec![1.0],
        }
    }

    /// The depth-slice rule of the module docs with `m` slabs and spread
    /// `τ` (`0 <= τ < 1`).
    ///
    /// # Errors
    /// `m == 0` or `m > 16`, `τ` outside `[0, 1)`.
    pub fn sphere_slices(m: usize, spread: f64) -> Result<Self> {
        if m == 0 || m > 16 {
            return Err(OpticsError::InvalidMixture(format!(
                "number of components {m} must be in 1..=16"
            )));
        }
        if !(0.0..1.0).contains(&spread) {
            return Err(OpticsError::InvalidMixture(format!(
                "spread {spread} must be in [0, 1)"
            )));
        }
        let mut scales = Vec::with_capacity(m);
        let mut weights = Vec::with_capacity(m);
        for j in 0..m {
            let a = -1.0 + 2.0 * j as f64 / m as f64;
            let b = -1.0 + 2.0 * (j + 1) as f64 / m as f64;
            let z = 0.5 * (a + b);
            scales.push(1.0 + spread * z);
            weights.push((b - a) - (b * b * b - a * a * a) / 3.0);
        }
        Self::new(scales, weights)
    }

    /// Number of components `M`.
    pub fn len(&self) -> usize {
        self.scales.len()
    }

    /// Always false (a mixture has at least one component).
    pub fn is_empty(&self) -> bool {
        self.scales.is_empty()
    }

    /// Relative sigmas (multiples of `G_s`).
    pub fn scales(&self) -> &[f64] {
        &self.scales
    }

    /// Weights `α_m` (sum 1).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `Σ α_m s_m²`: the mixture's per-axis variance in units of `G_s²`
    /// (untruncated).
    pub fn variance_factor(&self) -> f64 {
        self.scales
            .iter()
            .zip(&self.weights)
            .map(|(s, w)| w * s * s)
            .sum()
    }
}

/// The largest Gaussian sigma (pixels) a profile may have. Far below it a
/// truncated Gaussian is already a box filter of its kernel; at it, the
/// per-pixel CDF differences (≈ 4e-7) are still resolved to ~1e-10 in double
/// precision (at 1e15 they would be rounding noise, at 1e300 zero).
pub const MAX_SIGMA_PX: f64 = 1e6;

/// Standard normal CDF.
fn phi(x: f64) -> f64 {
    0.5 * libm::erfc(-x * std::f64::consts::FRAC_1_SQRT_2)
}

/// Fill `out` (odd length, centred) with the pixel-integrated 1-D Gaussian
/// of standard deviation `sigma` pixels, normalised to sum 1 (no
/// allocation).
///
/// # Errors
/// Even or empty `out`; `sigma` not finite and positive, or above
/// [`MAX_SIGMA_PX`].
pub fn gaussian_profile_into(out: &mut [f64], sigma: f64) -> Result<()> {
    check_odd("gaussian profile length", out.len())?;
    check_positive("gs", sigma)?;
    if sigma > MAX_SIGMA_PX {
        return Err(OpticsError::InvalidParameter {
            name: "gs",
            value: sigma,
            reason: "a Gaussian sigma must be <= 1e6 pixels (wider, it is a flat box that \
                     double precision cannot resolve)",
        });
    }
    let h = (out.len() / 2) as isize;
    let inv = 1.0 / sigma;
    let mut sum = 0.0;
    for (k, o) in out.iter_mut().enumerate() {
        let x = (k as isize - h) as f64;
        let v = phi((x + 0.5) * inv) - phi((x - 0.5) * inv);
        *o = v;
        sum += v;
    }
    for o in out.iter_mut() {
        *o /= sum;
    }
    Ok(())
}

/// One pixel-integrated isotropic Gaussian kernel `gk × gk`.
///
/// # Errors
/// `gk` even; `sigma` not finite and positive.
pub fn gaussian_kernel(gk: usize, sigma: f64) -> Result<Kernel> {
    defocus_kernel(gk, sigma, &DefocusMixture::single())
}

/// The defocus kernel `Σ α_m G_m` of size `gk × gk` with central sigma
/// `gs` pixels and the given mixture (see module docs).
///
/// # Errors
/// `gk` even, zero or above [`crate::MAX_KERNEL_SIZE`]; `gs` not finite and
/// positive, or a component sigma above [`MAX_SIGMA_PX`].
pub fn defocus_kernel(gk: usize, gs: f64, mixture: &DefocusMixture) -> Result<Kernel> {
    crate::error::check_kernel_size("gk", gk)?;
    check_positive("gs", gs)?;
    let mut k = Array2::<f64>::zeros((gk, gk));
    let mut prof = vec![0.0; gk];
    for (&s, &w) in mixture.scales().iter().zip(mixture.weights()) {
        gaussian_profile_into(&mut prof, gs * s)?;
        for i in 0..gk {
            let pi = w * prof[i];
            for j in 0..gk {
                k[[i, j]] += pi * prof[j];
            }
        }
    }
    Ok(Kernel::from_normalised_unchecked(k))
}
