//! The [`Kernel`] type: an odd-sized, centred, non-negative array summing to 1.

use crate::error::{OpticsError, Result};
use ndarray::{Array2, ArrayView2, Axis, Slice};

/// A blur kernel (point-spread function) on the pixel grid.
///
/// Invariants, checked by every constructor: both dimensions odd and
/// non-zero, the centre at `(rows / 2, cols / 2)`, all values finite and
/// `>= 0`, sum equal to 1 (constructors normalise). Indexing is `[row, col]`
/// = `[y, x]` like images.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    data: Array2<f64>,
}

/// First and second moments of a kernel about its centre pixel, with `x`
/// along columns and `y` along rows (pixel units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KernelMoments {
    /// Mean column offset.
    pub mean_x: f64,
    /// Mean row offset.
    pub mean_y: f64,
    /// Variance along x (about the mean).
    pub var_x: f64,
    /// Variance along y (about the mean).
    pub var_y: f64,
    /// Covariance of x and y.
    pub cov_xy: f64,
}

impl KernelMoments {
    /// Eigenvalues `(major, minor)` of the covariance matrix.
    pub fn principal_variances(&self) -> (f64, f64) {
        let tr = self.var_x + self.var_y;
        let det = self.var_x * self.var_y - self.cov_xy * self.cov_xy;
        let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
        (0.5 * tr + disc, 0.5 * tr - disc)
    }

    /// Direction of the major principal axis in degrees, in `[0, 180)`,
    /// measured from +x towards +y (the crate's angle convention).
    pub fn major_axis_deg(&self) -> f64 {
        let a = 0.5 * (2.0 * self.cov_xy).atan2(self.var_x - self.var_y);
        a.to_degrees().rem_euclid(180.0)
    }
}

impl Kernel {
    /// A kernel from raw non-negative weights, normalised to sum 1.
    ///
    /// # Errors
    /// Even or zero dimensions, non-finite or negative values, or a zero sum.
    pub fn new(data: Array2<f64>) -> Result<Self> {
        let (r, c) = data.dim();
        if r == 0 || c == 0 || r % 2 == 0 || c % 2 == 0 {
            return Err(OpticsError::InvalidKernel(format!(
                "dimensions {r}x{c} must both be odd and non-zero"
            )));
        }
        let mut sum = 0.0;
        for ((i, j), &v) in data.indexed_iter() {
            if !v.is_finite() || v < 0.0 {
                return Err(OpticsError::InvalidKernel(format!(
                    "value {v} at ({i}, {j}) is negative or not finite"
                )));
            }
            sum += v;
        }
        if sum <= 0.0 || !sum.is_finite() {
            return Err(OpticsError::InvalidKernel(format!(
                "sum {sum} must be positive and finite"
            )));
        }
        let mut data = data;
        data.mapv_inplace(|v| v / sum);
        Ok(Self { data })
    }

    /// Build from an array known to satisfy the invariants except exact
    /// normalisation (internal constructors); normalises.
    pub(crate) fn from_normalised_unchecked(mut data: Array2<f64>) -> Self {
        let sum: f64 = data.sum();
        data.mapv_inplace(|v| v / sum);
        Self { data }
    }

    /// The 1x1 identity kernel (a delta).
    pub fn identity() -> Self {
        Self {
            data: Array2::from_elem((1, 1), 1.0),
        }
    }

    /// The weights, `[row, col]`.
    pub fn array(&self) -> &Array2<f64> {
        &self.data
    }

    /// A view of the weights.
    pub fn view(&self) -> ArrayView2<'_, f64> {
        self.data.view()
    }

    /// The weights, consuming the kernel.
    pub fn into_array(self) -> Array2<f64> {
        self.data
    }

    /// `(rows, cols)`.
    pub fn dim(&self) -> (usize, usize) {
        self.data.dim()
    }

    /// `(rows / 2, cols / 2)`: the centre index and the half-size.
    pub fn radius(&self) -> (usize, usize) {
        let (r, c) = self.data.dim();
        (r / 2, c / 2)
    }

    /// Sum of the weights (1 up to rounding).
    pub fn sum(&self) -> f64 {
        self.data.sum()
    }

    /// Moments about the centre pixel (see [`KernelMoments`]).
    pub fn moments(&self) -> KernelMoments {
        moments_of(self.data.view())
    }

    /// Crop border rings whose total mass is below `tol` (kept symmetric,
    /// so the result stays odd and centred), then renormalise.
    pub fn crop_negligible(&self, tol: f64) -> Kernel {
        let (r, c) = self.data.dim();
        let (mr, mc) = (r / 2, c / 2);
        let total = self.data.sum();
        let window = |hr: usize, hc: usize| window_view(&self.data, mr, mc, hr, hc).sum();
        let (mut hr, mut hc) = (mr, mc);
        loop {
            let mut progressed = false;
            if hr > 0 && total - window(hr - 1, hc) < tol {
                hr -= 1;
                progressed = true;
            }
            if hc > 0 && total - window(hr, hc - 1) < tol {
                hc -= 1;
                progressed = true;
            }
            if !progressed {
                break;
            }
        }
        let sub = window_view(&self.data, mr, mc, hr, hc).to_owned();
        Kernel::from_normalised_unchecked(sub)
    }
}

/// The centred window of half-sizes `(hr, hc)` around `(mr, mc)`.
fn window_view(
    data: &Array2<f64>,
    mr: usize,
    mc: usize,
    hr: usize,
    hc: usize,
) -> ArrayView2<'_, f64> {
    data.slice_axis(Axis(0), Slice::from(mr - hr..mr + hr + 1))
        .slice_axis_move(Axis(1), Slice::from(mc - hc..mc + hc + 1))
}

/// Moments of an arbitrary odd array about its centre pixel.
pub fn moments_of(a: ArrayView2<'_, f64>) -> KernelMoments {
    let (r, c) = a.dim();
    let (cy, cx) = ((r / 2) as f64, (c / 2) as f64);
    let (mut s0, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for ((i, j), &w) in a.indexed_iter() {
        let y = i as f64 - cy;
        let x = j as f64 - cx;
        s0 += w;
        sx += w * x;
        sy += w * y;
        sxx += w * x * x;
        syy += w * y * y;
        sxy += w * x * y;
    }
    let mx = sx / s0;
    let my = sy / s0;
    KernelMoments {
        mean_x: mx,
        mean_y: my,
        var_x: sxx / s0 - mx * mx,
        var_y: syy / s0 - my * my,
        cov_xy: sxy / s0 - mx * my,
    }
}
