//! Fraunhofer diffraction of a circular aperture: the Airy pattern.
//!
//! # Physical units
//!
//! The intensity point-spread function of an aberration-free lens with
//! numerical aperture `NA` at wavelength `λ` is `I(v) = [2 J1(v) / v]^2` with
//! `v = 2π · NA · r / λ`, `r` the radius in the **object plane** (µm).
//!
//! The kernel is sampled on a grid of `k_d × k_d` pixels. The paper's
//! *kernel scale* `k_s` is taken to be the **object-plane size of one kernel
//! pixel, in micrometres** (µm/pixel): the pixel at offset `(dx, dy)` from the
//! centre lies at `r_um = k_s · sqrt(dx² + dy²)`. Table 3's range
//! `k_s ∈ [0.08, 1]` µm/px matches this reading: inkjet-inspection optics
//! image a 20–50 µm droplet onto ~50–200 camera pixels, i.e. 0.1–1 µm per
//! pixel in the object plane. The first dark ring then lies at
//! `r = 0.61 · λ / NA` µm, i.e. `0.61 · λ / (NA · k_s)` pixels.
//!
//! Consequence worth knowing (for fitting): in pixel units the kernel
//! depends on `NA` and `k_s` **only through the product `NA · k_s`** (and
//! `λ`), so the two are not separately identifiable from an image.
//!
//! The wavelength defaults to [`DEFAULT_WAVELENGTH_UM`] = 0.55 µm (centre of
//! a white or green LED backlight) and is configurable through
//! [`AiryOptions`].
//!
//! # Pixel integration (anti-aliasing)
//!
//! A camera pixel integrates the intensity over its area. With `NA · k_s`
//! up to 0.151 the Airy core is only ~2 px in radius and point sampling
//! would alias the core and the rings; each kernel pixel is therefore the
//! mean of `s × s` sub-samples on a regular grid inside the pixel
//! (midpoint rule). [`Supersample::Auto`] picks `s` from the ring period
//! in pixels (`λ / (2 NA k_s)`) so that there are at least ~8 sub-samples
//! per ring period (clamped to `2..=12`); `Fixed(s)` forces it (`Fixed(1)`
//! is plain point sampling).
//!
//! # The resolution limit
//!
//! The sub-samples are `1/12` px apart at most, so an Airy core much
//! smaller than that falls between them and the kernel comes out wrong (a
//! spread-out pattern instead of a point). The kernel is therefore refused
//! ([`OpticsError::AiryUnresolved`]) when the first dark ring is below
//! [`MIN_AIRY_RADIUS_PX`] = 1/6 px (two sub-samples), i.e. when
//! `NA · k_s > 0.61 λ · 6` ([`max_na_ks`]; 2.01 at λ = 0.55 µm, far above
//! Table 3's 0.151). Measured against a 256×256-sub-sample reference
//! (scipy's `j1`, kd = 21): L1 error ≤ 3e-3 for first-ring radii from 6.7 px
//! down to 0.096 px, 2.2e-2 at 0.084 px and 0.17 at 0.067 px; at the
//! limit the central pixel already holds 95 % of the energy, so nothing a
//! camera could see is lost by the limit.
//!
//! # Speed
//!
//! `[2 J1(v)/v]^2` is read from a lazily built lookup table (step 1/128 in
//! `v`, linear interpolation, absolute error < 5e-6) and only one octant
//! of the kernel is evaluated (the pattern has the 8-fold symmetry of the
//! square grid).

use crate::error::{OpticsError, Result, check_kernel_size, check_positive};
use crate::kernel::Kernel;
use ndarray::{Array2, ArrayViewMut2};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// Default wavelength in micrometres (white/green LED backlight).
pub const DEFAULT_WAVELENGTH_UM: f64 = 0.55;

/// First zero of the Bessel function J1.
pub const J1_FIRST_ZERO: f64 = 3.831_705_970_207_512;

/// The most sub-samples per pixel axis [`Supersample::Auto`] uses.
pub const MAX_AUTO_SUPERSAMPLE: usize = 12;

/// The smallest first-dark-ring radius (pixels) a diffraction kernel may
/// have: two of the finest automatic sub-samples (see the module docs).
pub const MIN_AIRY_RADIUS_PX: f64 = 2.0 / MAX_AUTO_SUPERSAMPLE as f64;

/// The largest `NA · k_s` (µm per pixel) whose Airy pattern the kernel
/// resolves at `wavelength_um`: first dark ring at [`MIN_AIRY_RADIUS_PX`].
pub fn max_na_ks(wavelength_um: f64) -> f64 {
    J1_FIRST_ZERO / (2.0 * std::f64::consts::PI) * wavelength_um / MIN_AIRY_RADIUS_PX
}

/// Check that the Airy pattern of `na`, `ks` at `wavelength_um` is
/// resolved by the kernel's pixel integration.
///
/// # Errors
/// Non-finite or non-positive arguments; [`OpticsError::AiryUnresolved`].
pub fn check_airy_resolved(na: f64, ks: f64, wavelength_um: f64) -> Result<()> {
    check_positive("na", na)?;
    check_positive("ks", ks)?;
    check_positive("wavelength_um", wavelength_um)?;
    let radius_px = airy_first_zero_um(na, wavelength_um) / ks;
    // NaN (0/0 cannot happen here, but overflow to inf·0 could) fails too.
    if radius_px.is_nan() || radius_px < MIN_AIRY_RADIUS_PX {
        return Err(OpticsError::AiryUnresolved {
            na,
            ks,
            wavelength_um,
            radius_px,
            max_na_ks: max_na_ks(wavelength_um),
        });
    }
    Ok(())
}

/// How each kernel pixel integrates the Airy intensity over its area.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Supersample {
    /// Choose `s` from the ring period in pixels (see module docs).
    #[default]
    Auto,
    /// Exactly `s × s` sub-samples per pixel (`s >= 1`).
    Fixed(usize),
}

/// Options of the diffraction kernel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AiryOptions {
    /// Wavelength in micrometres.
    pub wavelength_um: f64,
    /// Pixel-area integration.
    pub supersample: Supersample,
}

impl Default for AiryOptions {
    fn default() -> Self {
        Self {
            wavelength_um: DEFAULT_WAVELENGTH_UM,
            supersample: Supersample::Auto,
        }
    }
}

/// The normalised Airy intensity `[2 J1(v) / v]^2` (1 at `v = 0`), computed
/// exactly with `libm::j1`.
pub fn airy_intensity(v: f64) -> f64 {
    let v = v.abs();
    if v < 1e-8 {
        return 1.0;
    }
    let a = 2.0 * libm::j1(v) / v;
    a * a
}

/// Radius of the first dark ring in micrometres: `3.8317/(2π) · λ/NA ≈
/// 0.61 λ/NA`.
pub fn airy_first_zero_um(na: f64, wavelength_um: f64) -> f64 {
    J1_FIRST_ZERO / (2.0 * std::f64::consts::PI) * wavelength_um / na
}

/// Fraction of the (untruncated) Airy energy inside radius `v`:
/// `1 − J0(v)² − J1(v)²` (Rayleigh). About 0.838 at the first dark ring.
pub fn airy_encircled_energy(v: f64) -> f64 {
    let j0 = libm::j0(v);
    let j1 = libm::j1(v);
    1.0 - j0 * j0 - j1 * j1
}

const LUT_STEP_INV: f64 = 128.0;
const LUT_VMAX: f64 = 512.0;

fn lut() -> &'static [f64] {
    static LUT: OnceLock<Vec<f64>> = OnceLock::new();
    LUT.get_or_init(|| {
        let n = (LUT_VMAX * LUT_STEP_INV) as usize + 2;
        (0..n)
            .map(|i| airy_intensity(i as f64 / LUT_STEP_INV))
            .collect()
    })
}

/// Fast `[2 J1(v)/v]^2` for `v >= 0` from the lookup table (exact beyond it).
#[inline]
fn airy_fast(table: &[f64], v: f64) -> f64 {
    let t = v * LUT_STEP_INV;
    // Compared as floats: `t as usize` saturates for huge `v`, and `i + 1`
    // would then wrap.
    if t < (table.len() - 1) as f64 {
        let i = t as usize;
        let f = t - i as f64;
        table[i] + f * (table[i + 1] - table[i])
    } else {
        airy_intensity(v)
    }
}

/// Sub-samples per pixel axis that [`Supersample::Auto`] picks.
pub fn auto_supersample(na: f64, ks: f64, wavelength_um: f64) -> usize {
    let period_px = wavelength_um / (2.0 * na * ks);
    let s = (8.0 / period_px).ceil();
    if s.is_finite() {
        s.clamp(2.0, MAX_AUTO_SUPERSAMPLE as f64) as usize
    } else {
        MAX_AUTO_SUPERSAMPLE
    }
}

fn check_airy_args(na: f64, ks: f64, opts: &AiryOptions) -> Result<usize> {
    check_airy_resolved(na, ks, opts.wavelength_um)?;
    Ok(match opts.supersample {
        Supersample::Auto => auto_supersample(na, ks, opts.wavelength_um),
        Supersample::Fixed(s) if s == 0 || s > 16 => {
            return Err(OpticsError::InvalidParameter {
                name: "supersample",
                value: s as f64,
                reason: "must be in 1..=16",
            });
        }
        Supersample::Fixed(s) => s,
    })
}

/// The diffraction kernel `D`: a `kd × kd` Airy pattern for lens `na`,
/// kernel scale `ks` (µm per kernel pixel, see module docs) and
/// wavelength `wavelength_um`, pixel-integrated with automatic
/// supersampling, normalised to sum 1.
///
/// # Errors
/// `kd` even, zero or above [`crate::MAX_KERNEL_SIZE`]; `na`, `ks` or the
/// wavelength not finite and positive; an unresolvable pattern
/// ([`check_airy_resolved`]).
pub fn airy_kernel(na: f64, kd: usize, ks: f64, wavelength_um: f64) -> Result<Kernel> {
    airy_kernel_with(
        na,
        kd,
        ks,
        &AiryOptions {
            wavelength_um,
            supersample: Supersample::Auto,
        },
    )
}

/// [`airy_kernel`] with explicit options.
///
/// # Errors
/// As [`airy_kernel`], plus `Fixed(s)` with `s` outside `1..=16`.
pub fn airy_kernel_with(na: f64, kd: usize, ks: f64, opts: &AiryOptions) -> Result<Kernel> {
    check_kernel_size("kd", kd)?;
    check_airy_args(na, ks, opts)?;
    let mut a = Array2::zeros((kd, kd));
    fill_airy(a.view_mut(), na, ks, opts)?;
    Ok(Kernel::from_normalised_unchecked(a))
}

/// Fill a square odd view with the normalised Airy kernel (no allocation;
/// the hot path of the renderer).
///
/// # Errors
/// As [`airy_kernel_with`]; a non-square or even view.
pub fn fill_airy(
    mut out: ArrayViewMut2<'_, f64>,
    na: f64,
    ks: f64,
    opts: &AiryOptions,
) -> Result<()> {
    let (r, c) = out.dim();
    if r != c {
        return Err(OpticsError::ShapeMismatch {
            what: "Airy kernel buffer (must be square)",
            expected: (r, r),
            got: (r, c),
        });
    }
    check_kernel_size("kd", r)?;
    let s = check_airy_args(na, ks, opts)?;
    let table = lut();
    let vpp = 2.0 * std::f64::consts::PI * na * ks / opts.wavelength_um; // v per pixel
    let h = r / 2;
    // Sub-sample offsets inside a pixel, in pixel units, symmetric about 0.
    let mut offs = [0.0f64; 16];
    let inv_s = 1.0 / s as f64;
    let s_used = s;
    for (a, o) in offs.iter_mut().enumerate().take(s_used) {
        *o = (a as f64 + 0.5) * inv_s - 0.5;
    }
    let offs = &offs[..s_used];
    let norm = 1.0 / (s_used * s_used) as f64;
    let mut total = 0.0;
    for dy in 0..=h {
        for dx in dy..=h {
            let mut acc = 0.0;
            for &oy in offs {
                let y = dy as f64 + oy;
                let y2 = y * y;
                for &ox in offs {
                    let x = dx as f64 + ox;
                    acc += airy_fast(table, vpp * (x * x + y2).sqrt());
                }
            }
            let v = acc * norm;
            // Place at the 8 symmetric positions (fewer on the axes/diagonal).
            let (yp, ym, xp, xm) = (h + dy, h - dy, h + dx, h - dx);
            let mut put = |i: usize, j: usize| {
                out[[i, j]] = v;
            };
            put(yp, xp);
            put(yp, xm);
            put(ym, xp);
            put(ym, xm);
            put(xp, yp);
            put(xp, ym);
            put(xm, yp);
            put(xm, ym);
            let mult = match (dx == 0, dy == 0, dx == dy) {
                (true, true, _) => 1.0,
                (false, true, _) | (_, _, true) => 4.0,
                _ => 8.0,
            };
            total += mult * v;
        }
    }
    let inv = 1.0 / total;
    out.mapv_inplace(|v| v * inv);
    Ok(())
}
