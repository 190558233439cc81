//! Shared helpers: Gaussian windows, per-thread scratch buffers, moment sums.

use std::cell::RefCell;

/// The 1-D Gaussian window of `scipy.ndimage.gaussian_filter` (radius `int(truncate·σ + 0.5)`,
/// weights `exp(−x²/(2σ²))` normalised to sum 1).
pub(crate) fn gaussian_window(sigma: f64, truncate: f64) -> Vec<f64> {
    let radius = (truncate * sigma + 0.5) as i64;
    let w: Vec<f64> = (-radius..=radius)
        .map(|x| (-0.5 / (sigma * sigma) * (x * x) as f64).exp())
        .collect();
    let s: f64 = w.iter().sum();
    w.into_iter().map(|v| v / s).collect()
}

thread_local! {
    static SCRATCH_F64: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    static SCRATCH_F32: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` with a per-thread `f64` scratch buffer of at least `len` zeroed elements (the buffer is
/// reused across calls, so hot paths do not allocate after the first call on a thread). Not
/// re-entrant: `f` must not call `with_scratch_f64` again.
pub(crate) fn with_scratch_f64<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    SCRATCH_F64.with(|cell| {
        let mut v = cell.borrow_mut();
        if v.len() < len {
            v.resize(len, 0.0);
        }
        let buf = &mut v[..len];
        buf.fill(0.0);
        f(buf)
    })
}

/// `f32` twin of [`with_scratch_f64`].
pub(crate) fn with_scratch_f32<R>(len: usize, f: impl FnOnce(&mut [f32]) -> R) -> R {
    SCRATCH_F32.with(|cell| {
        let mut v = cell.borrow_mut();
        if v.len() < len {
            v.resize(len, 0.0);
        }
        let buf = &mut v[..len];
        buf.fill(0.0);
        f(buf)
    })
}

/// Sums `Σy`, `Σy²` and `Σx·y` of two equally long slices with eight-lane `f32` accumulators
/// (vectorisable), returned in `f64`. The order of operations depends only on the length, so the
/// same inputs always give the same bits, and swapping `x` and `y` leaves `Σx·y` unchanged.
pub(crate) fn moments_f32(y: &[f32], x: &[f32]) -> (f64, f64, f64) {
    debug_assert_eq!(x.len(), y.len());
    let mut sy = [0f32; 8];
    let mut syy = [0f32; 8];
    let mut sxy = [0f32; 8];
    let yc = y.chunks_exact(8);
    let xc = x.chunks_exact(8);
    let (yr, xr) = (yc.remainder(), xc.remainder());
    for (a, b) in yc.zip(xc) {
        for l in 0..8 {
            sy[l] += a[l];
            syy[l] += a[l] * a[l];
            sxy[l] += a[l] * b[l];
        }
    }
    for (l, (&a, &b)) in yr.iter().zip(xr).enumerate() {
        sy[l] += a;
        syy[l] += a * a;
        sxy[l] += a * b;
    }
    let fold = |s: [f32; 8]| s.iter().map(|&v| v as f64).sum::<f64>();
    (fold(sy), fold(syy), fold(sxy))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_matches_scipy_shape() {
        let w = gaussian_window(1.5, 3.5);
        assert_eq!(w.len(), 11);
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!((w[5] - 0.266_011_724_861_794_36).abs() < 1e-12);
    }

    #[test]
    fn moments_symmetric() {
        let x: Vec<f32> = (0..37).map(|i| (i as f32 * 0.37).sin()).collect();
        let y: Vec<f32> = (0..37).map(|i| (i as f32 * 0.11).cos()).collect();
        assert_eq!(moments_f32(&y, &x).2, moments_f32(&x, &y).2);
    }
}
