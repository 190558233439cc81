//! Motion blur of a droplet flying during the exposure (eq. 3–5).
//!
//! # The two models
//!
//! * [`MotionModel::Line`] (default, the physically meant kernel): the
//!   droplet moves `k_v` pixels along the flight direction `θ` during the
//!   exposure at constant speed, so the PSF is a uniform line segment of
//!   length `k_v` centred on the kernel centre, direction
//!   `(cos θ, sin θ)` in `(x, y)` = (columns, rows; θ = 90° points down
//!   the image). It is anti-aliased by sampling the segment at 8 points per
//!   pixel of length (midpoint rule) and splatting each sample bilinearly
//!   into its 4 neighbouring pixels. `k_v` is a real length (not rounded);
//!   the kernel is the smallest odd square holding the segment plus one
//!   pixel of margin for the splat: `2·(⌈k_v/2 · max(|cos θ|, |sin θ|)⌉ + 1) + 1`.
//!   Its variance along `θ` is `k_v²/12` (plus < 1/4 px² from the splat);
//!   across it is < 1/4 px².
//! * [`MotionModel::Literal`]: eq. 4–5 of the paper taken literally, for
//!   comparison. `N = k_v` rounded to the nearest odd integer; with
//!   `x_i = i − (N−1)/2` the offset of the **first** index `i` (the row, as
//!   in a NumPy `V[i, j]`) and `y_j` that of the second (the column),
//!   `x' = round(x_i dx + y_j dy)`, `y' = round(y_j dy − x_i dx)`, and
//!   `V[i, j] = 1/N` where `0 <= x' <= N` and `0 <= y' <= N`, then
//!   normalised. Since `|x'|, |y'| < N` always, only the lower bounds act:
//!   the support is the intersection of two half-planes, a **wedge** of
//!   opening angle `2·min(θ, 180° − θ)` whose bisector is the column axis
//!   (`+x` for `0 < θ < 180°`). At θ = 0° (and 180°) it degenerates to the
//!   centre row, a horizontal line of length `N` (correct for θ = 0°); at
//!   45° it is a quarter of the square; at the paper's θ ≈ 80°–100° it is
//!   nearly the right half of the square: a broad, one-sided blur that
//!   also shifts the image by about `N/4` pixels. It is not a line along
//!   θ; the equations presumably meant the rotated-coordinate test
//!   `|y'| <= 1/2`, which is what `Line` implements (with anti-aliasing).

use crate::error::{OpticsError, Result};
use crate::kernel::Kernel;
use ndarray::{Array2, ArrayViewMut2};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which motion kernel to build (see module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MotionModel {
    /// Anti-aliased line segment of length `k_v` along θ (default).
    #[default]
    Line,
    /// The paper's eq. 4–5 taken literally (a wedge; see module docs).
    Literal,
}

impl FromStr for MotionModel {
    type Err = OpticsError;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "line" => Ok(Self::Line),
            "literal" => Ok(Self::Literal),
            _ => Err(OpticsError::InvalidKernel(format!(
                "unknown motion model `{s}` (expected `line` or `literal`)"
            ))),
        }
    }
}

impl fmt::Display for MotionModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Line => "line",
            Self::Literal => "literal",
        })
    }
}

fn check_motion_args(kv: f64, theta_deg: f64) -> Result<()> {
    if !kv.is_finite() || kv < 0.0 {
        return Err(OpticsError::InvalidParameter {
            name: "kv",
            value: kv,
            reason: "must be finite and >= 0",
        });
    }
    if kv > 4096.0 {
        return Err(OpticsError::InvalidParameter {
            name: "kv",
            value: kv,
            reason: "must be <= 4096 pixels",
        });
    }
    if !theta_deg.is_finite() {
        return Err(OpticsError::InvalidParameter {
            name: "theta",
            value: theta_deg,
            reason: "must be finite",
        });
    }
    Ok(())
}

/// `theta_deg` reduced exactly into `[0°, 360°)` when it lies outside `(−360°, 360°)`
/// (`rem_euclid` of finite floats is exact: `1e20` becomes exactly `280`, so
/// `theta = 1e20` draws the same kernel as `theta = 280`); angles inside are kept as they
/// are, so their kernels do not change by a bit.
pub fn reduce_degrees(theta_deg: f64) -> f64 {
    if theta_deg.abs() < 360.0 {
        theta_deg
    } else {
        theta_deg.rem_euclid(360.0)
    }
}

/// `kv` rounded to the nearest odd integer (at least 1).
pub fn round_to_odd(kv: f64) -> usize {
    let n = kv.round().max(1.0) as usize;
    if n % 2 == 0 { n + 1 } else { n }
}

/// Side of the square motion kernel for these arguments.
///
/// # Errors
/// `kv` negative, not finite or above 4096; `theta_deg` not finite.
pub fn motion_kernel_size(kv: f64, theta_deg: f64, model: MotionModel) -> Result<usize> {
    check_motion_args(kv, theta_deg)?;
    Ok(match model {
        MotionModel::Line => {
            let t = reduce_degrees(theta_deg).to_radians();
            band(0.5 * kv * t.cos().abs().max(t.sin().abs()))
        }
        MotionModel::Literal => round_to_odd(kv),
    })
}

/// The largest motion kernel side over all angles, for planning.
///
/// # Errors
/// As [`motion_kernel_size`].
pub fn max_motion_kernel_size(kv: f64, model: MotionModel) -> Result<usize> {
    motion_kernel_size(kv, 0.0, model)
}

/// `2·(⌈ext⌉ + 1) + 1`: the odd side that holds a half-extent `ext` plus one pixel of
/// margin for the bilinear splat (the rule of [`motion_kernel_size`]).
fn band(ext: f64) -> usize {
    2 * ((ext - 1e-9).ceil().max(0.0) as usize + 1) + 1
}

/// `(rows, columns)` of the band of the motion kernel that can hold non-zero values, both
/// odd and centred on the kernel centre, for planning FFT grids axis by axis: a line at
/// angle θ spans `k_v·|sin θ|` rows and `k_v·|cos θ|` columns (each with the one-pixel
/// margin of [`motion_kernel_size`], which is the larger of the two). `Literal` kernels
/// fill their square.
///
/// # Errors
/// As [`motion_kernel_size`].
pub fn motion_kernel_extent(kv: f64, theta_deg: f64, model: MotionModel) -> Result<(usize, usize)> {
    let n = motion_kernel_size(kv, theta_deg, model)?;
    Ok(match model {
        MotionModel::Line => {
            let t = reduce_degrees(theta_deg).to_radians();
            (
                band(0.5 * kv * t.sin().abs()).min(n),
                band(0.5 * kv * t.cos().abs()).min(n),
            )
        }
        MotionModel::Literal => (n, n),
    })
}

/// The largest [`motion_kernel_extent`] for lengths up to `kv` and angles in
/// `theta_deg = [lo, hi]` (degrees, `lo ≤ hi`): `|sin θ|` and `|cos θ|` are maximised over
/// the interval (1 where it holds a multiple of 90° at which they peak), with a margin of
/// 1e-12 for the rounding of `sin` and `cos`.
///
/// # Errors
/// As [`motion_kernel_size`]; a reversed or non-finite interval.
pub fn max_motion_kernel_extent(
    kv: f64,
    theta_deg: [f64; 2],
    model: MotionModel,
) -> Result<(usize, usize)> {
    let [lo, hi] = theta_deg;
    check_motion_args(kv, lo)?;
    check_motion_args(kv, hi)?;
    if lo > hi {
        return Err(OpticsError::InvalidParameter {
            name: "theta",
            value: lo,
            reason: "range start must not exceed its end",
        });
    }
    let n = max_motion_kernel_size(kv, model)?;
    if model == MotionModel::Literal {
        return Ok((n, n));
    }
    // Multiples of 90° inside [lo, hi]: odd ones are peaks of |sin|, even ones of |cos|.
    // A range of half a turn or more holds both; otherwise its start is reduced to
    // [0°, 180°) (exactly: `rem_euclid` of floats is exact) and the multiples below 360°
    // are looked at, with no loop over the range (any finite angle answers at once).
    let (peak_sin, peak_cos) = if hi - lo >= 180.0 {
        (true, true)
    } else {
        let l = lo.rem_euclid(180.0);
        let h = l + (hi - lo);
        let has = |m: f64| l <= m && m <= h;
        (has(90.0) || has(270.0), l == 0.0 || has(180.0))
    };
    let (tl, th) = (lo.to_radians(), hi.to_radians());
    let sin_max = if peak_sin {
        1.0
    } else {
        (tl.sin().abs().max(th.sin().abs()) + 1e-12).min(1.0)
    };
    let cos_max = if peak_cos {
        1.0
    } else {
        (tl.cos().abs().max(th.cos().abs()) + 1e-12).min(1.0)
    };
    Ok((
        band(0.5 * kv * sin_max).min(n),
        band(0.5 * kv * cos_max).min(n),
    ))
}

/// The motion kernel `V` for length `kv` pixels and flight angle
/// `theta_deg` (degrees; 0 = +x, 90 = +y).
///
/// # Errors
/// As [`motion_kernel_size`].
pub fn motion_kernel(kv: f64, theta_deg: f64, model: MotionModel) -> Result<Kernel> {
    let n = motion_kernel_size(kv, theta_deg, model)?;
    let mut a = Array2::zeros((n, n));
    fill_motion(a.view_mut(), kv, theta_deg, model)?;
    Ok(Kernel::from_normalised_unchecked(a))
}

/// Fill a view of exactly [`motion_kernel_size`] with the normalised
/// motion kernel (no allocation).
///
/// # Errors
/// As [`motion_kernel_size`]; a view of another size.
pub fn fill_motion(
    mut out: ArrayViewMut2<'_, f64>,
    kv: f64,
    theta_deg: f64,
    model: MotionModel,
) -> Result<()> {
    let n = motion_kernel_size(kv, theta_deg, model)?;
    if out.dim() != (n, n) {
        return Err(OpticsError::ShapeMismatch {
            what: "motion kernel buffer",
            expected: (n, n),
            got: out.dim(),
        });
    }
    out.fill(0.0);
    let t = reduce_degrees(theta_deg).to_radians();
    let (dx, dy) = (t.cos(), t.sin());
    let h = (n / 2) as f64;
    match model {
        MotionModel::Line => {
            if kv <= 0.0 {
                out[[n / 2, n / 2]] = 1.0;
                return Ok(());
            }
            let ns = ((kv * 8.0).ceil() as usize).max(1);
            let w = 1.0 / ns as f64;
            for s in 0..ns {
                let u = -0.5 * kv + (s as f64 + 0.5) * kv * w;
                let x = h + u * dx;
                let y = h + u * dy;
                let (x0, y0) = (x.floor(), y.floor());
                let (fx, fy) = (x - x0, y - y0);
                let (j, i) = (x0 as usize, y0 as usize);
                // Indices stay inside: |u·d| <= ext <= h - 1.
                out[[i, j]] += w * (1.0 - fx) * (1.0 - fy);
                out[[i, j + 1]] += w * fx * (1.0 - fy);
                out[[i + 1, j]] += w * (1.0 - fx) * fy;
                out[[i + 1, j + 1]] += w * fx * fy;
            }
        }
        MotionModel::Literal => {
            let nf = n as f64;
            let c = (nf - 1.0) / 2.0;
            let mut count = 0usize;
            for i in 0..n {
                let xi = i as f64 - c;
                for j in 0..n {
                    let yj = j as f64 - c;
                    let xp = (xi * dx + yj * dy).round();
                    let yp = (yj * dy - xi * dx).round();
                    if (0.0..=nf).contains(&xp) && (0.0..=nf).contains(&yp) {
                        out[[i, j]] = 1.0 / nf;
                        count += 1;
                    }
                }
            }
            if count == 0 {
                // Cannot happen (the centre always qualifies); keep a delta.
                out[[n / 2, n / 2]] = 1.0;
            }
        }
    }
    let sum: f64 = out.sum();
    out.mapv_inplace(|v| v / sum);
    Ok(())
}
