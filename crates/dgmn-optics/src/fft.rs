//! Planned 2-D FFT convolution with edge-replicate padding.
//!
//! # How it works
//!
//! An `H × W` image is convolved with a kernel of at most `K_r × K_c`
//! (odd) by a circular convolution of size `N_r × N_c`, with
//! `N ≥ H + 2R` (`R = (K − 1)/2`, rounded up to a fast 2·3·5·7-smooth even
//! length). The image is placed at offset `(R_r, R_c)` and every other
//! cell of the `N_r × N_c` buffer is filled with the nearest image pixel
//! (edge replication: the backlit background continues past the crop).
//! The kernel is placed with *wrap-around centring*: its centre at
//! `(0, 0)`, offset `(dy, dx)` at `(dy mod N_r, dx mod N_c)`. Because
//! `N ≥ H + 2R`, the output pixels `[R, R + H)` never see a wrapped
//! sample, so the circular result there equals the linear convolution of
//! the padded image, i.e. `scipy.ndimage.convolve(image, kernel,
//! mode="nearest")`. The output has the size of the input.
//!
//! # Caching and composition in the frequency domain
//!
//! The spectrum of the padded image ([`FftConvolver::image_spectrum`]) can
//! be kept, and kernel spectra ([`FftConvolver::kernel_spectrum`]) are
//! multiplied into it ([`Spectrum::mul_assign`]); one render then costs the
//! kernel transforms plus one inverse transform. Multiplying the spectra of
//! several kernels `A`, `B` is exact composition: by the convolution
//! theorem the product is the spectrum of the circular convolution `A ⊛ B`,
//! which equals the full linear convolution [`crate::compose()`]`(A, B)`
//! placed with wrap-around centring as long as its size
//! `K_A + K_B − 1` does not exceed the planned maximum. So the result is
//! `pad(I) * (A * B)`: the image is padded **once** and blurred by the
//! composite kernel, the physically right reading of eq. 2 (the scene
//! beyond the crop is background, and every blur acts on the whole scene).
//! Re-padding between sequential convolutions would differ near the
//! borders. The tests check both equivalences.
//!
//! Plans, buffers and scratch are made at construction; the `*_into`
//! methods do not allocate. The engine works in `f32` (images are `f32`;
//! the relative rounding error is ~1e-6), kernels are given as `f64` and
//! converted.

use crate::error::{OpticsError, Result};
use crate::kernel::Kernel;
use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use realfft::num_complex::Complex;

use crate::fft2::{Fft2, Fft2Work};

pub use crate::direct::{convolve_direct, convolve_sparse_into};

/// Whether every value is finite, in one branch-free pass over each row (an
/// `f32` is NaN or ±∞ exactly when its exponent bits are all set); the
/// caller looks for the first bad pixel only when this says there is one.
fn all_finite(image: ArrayView2<'_, f32>) -> bool {
    const EXP: u32 = 0x7f80_0000;
    let row_bad = |row: &[f32]| {
        row.iter()
            .fold(0u32, |acc, v| acc | u32::from(v.to_bits() & EXP == EXP))
    };
    image.rows().into_iter().all(|r| match r.as_slice() {
        Some(s) => row_bad(s) == 0,
        None => r.iter().all(|v| v.is_finite()),
    })
}

/// The smallest even `m >= n` whose prime factors are 2, 3, 5 and 7, with at most one factor
/// of 5 or 7 in all (`m = 2^a·3^b·5^c·7^d`, `a ≥ 1`, `c + d ≤ 1`).
///
/// Sizes with two or more factors of 5 or 7 are the slow ones of rustfft's planner (measured
/// on a 2-core AMD EPYC with AVX2, `docs/fft_sizes.md`: a complex transform of 392 = 2³·7²
/// points takes 0.58 µs, of 432 = 2⁴·3³ 0.49 µs). So a grid that needs 386 points gets 432
/// instead of 392: 10 % larger and faster. Over every needed size from 200 to 1,000 the
/// chosen size's transform takes on average 1.08× the time of the fastest measured size that
/// would do (1.41× when any 2·3·5·7-smooth size was taken).
///
/// Found by enumerating the exponents (no search over the integers), so it is fast for any
/// `n`; `usize::MAX` when no such size fits in a `usize`.
pub fn good_fft_size(n: usize) -> usize {
    let n = n.max(2);
    let mut best = usize::MAX;
    for odd_part in [1usize, 5, 7] {
        // `p = odd_part · 3^b`; the smallest `2^a · p >= n` with `a >= 1` for each `b`.
        let mut p = odd_part;
        while let Some(mut m) = p.checked_mul(2) {
            while m < n {
                match m.checked_mul(2) {
                    Some(v) => m = v,
                    None => {
                        m = usize::MAX;
                        break;
                    }
                }
            }
            best = best.min(m);
            match p.checked_mul(3) {
                Some(v) if v < best => p = v,
                _ => break,
            }
        }
    }
    best
}

/// The largest FFT grid side a convolver plans (2^24 points): a grid above it is refused with
/// [`OpticsError::GridTooLarge`] before anything is allocated.
pub const MAX_GRID_SIDE: usize = 1 << 24;

/// A spectrum of the convolver's padded grid (opaque; made by
/// [`FftConvolver::new_spectrum`]).
#[derive(Clone)]
pub struct Spectrum {
    data: Vec<Complex<f32>>,
    nr: usize,
    nc: usize,
}

impl std::fmt::Debug for Spectrum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Spectrum({}x{} grid)", self.nr, self.nc)
    }
}

impl Spectrum {
    fn check_same(&self, other: &Spectrum) -> Result<()> {
        if self.nr != other.nr || self.nc != other.nc {
            return Err(OpticsError::ShapeMismatch {
                what: "spectra of different plans",
                expected: (self.nr, self.nc),
                got: (other.nr, other.nc),
            });
        }
        Ok(())
    }

    /// `self ← self · other` (composition of the two kernels / blur).
    ///
    /// # Errors
    /// Spectra of different plans.
    pub fn mul_assign(&mut self, other: &Spectrum) -> Result<()> {
        self.check_same(other)?;
        for (a, b) in self.data.iter_mut().zip(&other.data) {
            *a *= *b;
        }
        Ok(())
    }

    /// `self ← a · b`.
    ///
    /// # Errors
    /// Spectra of different plans.
    pub fn assign_product(&mut self, a: &Spectrum, b: &Spectrum) -> Result<()> {
        self.check_same(a)?;
        self.check_same(b)?;
        for ((o, x), y) in self.data.iter_mut().zip(&a.data).zip(&b.data) {
            *o = *x * *y;
        }
        Ok(())
    }

    /// `self ← self · Σ_m w_m · row_m[r] · col_m[c]`: multiply by the
    /// spectrum of a sum of separable symmetric kernels given by their
    /// factors from [`FftConvolver::profile_factors`] (the Gaussian
    /// mixture). `terms` are `(weight, col factors, row factors)`.
    ///
    /// # Errors
    /// Factor lengths not matching the plan.
    pub fn mul_separable_sum(&mut self, terms: &[(f32, &[f32], &[f32])]) -> Result<()> {
        self.separable_pass(None, terms)
    }

    /// Fused `self ← self · other · Σ_m w_m · row_m[r] · col_m[c]` (one
    /// memory pass instead of two; the renderer's kernel × ideal × Gaussian
    /// mixture product).
    ///
    /// # Errors
    /// Spectra of different plans; factor lengths not matching the plan.
    pub fn mul_product_separable(
        &mut self,
        other: &Spectrum,
        terms: &[(f32, &[f32], &[f32])],
    ) -> Result<()> {
        self.check_same(other)?;
        self.separable_pass(Some(other), terms)
    }

    fn separable_pass(
        &mut self,
        other: Option<&Spectrum>,
        terms: &[(f32, &[f32], &[f32])],
    ) -> Result<()> {
        let nfc = self.nc / 2 + 1;
        if terms.is_empty() || terms.len() > 16 {
            return Err(OpticsError::InvalidMixture(format!(
                "{} separable terms (need 1..=16)",
                terms.len()
            )));
        }
        for (_, cf, rf) in terms {
            if cf.len() != nfc || rf.len() != self.nr {
                return Err(OpticsError::ShapeMismatch {
                    what: "separable factors",
                    expected: (nfc, self.nr),
                    got: (cf.len(), rf.len()),
                });
            }
        }
        // Under `pulp`'s dispatch the loops are compiled for the best instruction set the CPU
        // has (AVX2 where present) with the same operations per value, so the same bits.
        pulp::Arch::new().dispatch(SeparableColumns {
            spec: self,
            other,
            terms,
        });
        Ok(())
    }

    /// The column loop of [`Spectrum::separable_pass`] (arguments checked there).
    #[inline(always)]
    fn separable_columns(&mut self, other: Option<&Spectrum>, terms: &[(f32, &[f32], &[f32])]) {
        let (nr, nfc) = (self.nr, self.nc / 2 + 1);
        let mut a = [0.0f32; 16];
        for c in 0..nfc {
            for (am, (w, cf, _)) in a.iter_mut().zip(terms) {
                *am = *w * cf[c];
            }
            let col = &mut self.data[c * nr..(c + 1) * nr];
            let oth: &[Complex<f32>] = match other {
                Some(o) => &o.data[c * nr..(c + 1) * nr],
                None => &[],
            };
            // In blocks of rows: the mixture's factor `g[r]` first (a loop over plain
            // slices), then the complex products; each value is computed by the same
            // operations in the same order as one loop over `r` would.
            const B: usize = 64;
            let mut g = [0.0f32; B];
            for r0 in (0..nr).step_by(B) {
                let n = B.min(nr - r0);
                let g = &mut g[..n];
                let rows = r0..r0 + n;
                match terms {
                    [(_, _, f0)] => {
                        for (g, &x) in g.iter_mut().zip(&f0[rows]) {
                            *g = a[0] * x;
                        }
                    }
                    [(_, _, f0), (_, _, f1)] => {
                        for ((g, &x), &y) in g.iter_mut().zip(&f0[rows.clone()]).zip(&f1[rows]) {
                            *g = a[0] * x + a[1] * y;
                        }
                    }
                    [(_, _, f0), (_, _, f1), (_, _, f2)] => {
                        for (((g, &x), &y), &z) in g
                            .iter_mut()
                            .zip(&f0[rows.clone()])
                            .zip(&f1[rows.clone()])
                            .zip(&f2[rows])
                        {
                            *g = a[0] * x + a[1] * y + a[2] * z;
                        }
                    }
                    _ => {
                        g.fill(0.0);
                        for (am, (_, _, rf)) in a.iter().zip(terms) {
                            for (g, &x) in g.iter_mut().zip(&rf[rows.clone()]) {
                                *g += *am * x;
                            }
                        }
                    }
                }
                let col = &mut col[r0..r0 + n];
                if oth.is_empty() {
                    for (v, &g) in col.iter_mut().zip(g.iter()) {
                        *v *= g;
                    }
                } else {
                    for ((v, o), &g) in col.iter_mut().zip(&oth[r0..r0 + n]).zip(g.iter()) {
                        *v = *v * *o * g;
                    }
                }
            }
        }
    }
}

/// [`Spectrum::separable_columns`] as a `pulp` operation (compiled once per instruction set).
struct SeparableColumns<'a, 'b> {
    spec: &'a mut Spectrum,
    other: Option<&'b Spectrum>,
    terms: &'b [(f32, &'b [f32], &'b [f32])],
}

impl pulp::WithSimd for SeparableColumns<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.spec.separable_columns(self.other, self.terms);
    }
}

/// Work buffers of an [`FftConvolver`] (one per thread).
pub struct ConvWork {
    inner: Fft2Work<f32>,
}

impl std::fmt::Debug for ConvWork {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ConvWork({} cols)", self.inner.row_real.len())
    }
}

/// FFT convolution planned for one image size and a maximum kernel size
/// (see module docs). `Send + Sync`; per-thread state lives in
/// [`ConvWork`] and [`Spectrum`].
pub struct FftConvolver {
    h: usize,
    w: usize,
    max_kr: usize,
    max_kc: usize,
    pad_r: usize,
    pad_c: usize,
    fft: Fft2<f32>,
}

impl std::fmt::Debug for FftConvolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FftConvolver")
            .field("image", &(self.h, self.w))
            .field("max_kernel", &(self.max_kr, self.max_kc))
            .field("fft", &(self.fft.nr, self.fft.nc))
            .finish()
    }
}

impl FftConvolver {
    /// Plan for `height × width` images and kernels up to
    /// `max_kernel_rows × max_kernel_cols` (odd).
    ///
    /// # Errors
    /// Empty image size, even or zero maximum kernel size.
    pub fn new(
        height: usize,
        width: usize,
        max_kernel_rows: usize,
        max_kernel_cols: usize,
    ) -> Result<Self> {
        if height == 0 || width == 0 {
            return Err(OpticsError::EmptyImage {
                rows: height,
                cols: width,
            });
        }
        crate::error::check_odd("max kernel rows", max_kernel_rows)?;
        crate::error::check_odd("max kernel cols", max_kernel_cols)?;
        let pad_r = max_kernel_rows / 2;
        let pad_c = max_kernel_cols / 2;
        let nr = good_fft_size(height.saturating_add(pad_r.saturating_mul(2)));
        let nc = good_fft_size(width.saturating_add(pad_c.saturating_mul(2)));
        if nr > MAX_GRID_SIDE || nc > MAX_GRID_SIDE {
            return Err(OpticsError::GridTooLarge {
                rows: height,
                cols: width,
                kernel_rows: max_kernel_rows,
                kernel_cols: max_kernel_cols,
                max: MAX_GRID_SIDE,
            });
        }
        Ok(Self {
            h: height,
            w: width,
            max_kr: max_kernel_rows,
            max_kc: max_kernel_cols,
            pad_r,
            pad_c,
            fft: Fft2::new(nr, nc),
        })
    }

    /// `(height, width)` of the images.
    pub fn image_dim(&self) -> (usize, usize) {
        (self.h, self.w)
    }

    /// The maximum kernel `(rows, cols)`.
    pub fn max_kernel_dim(&self) -> (usize, usize) {
        (self.max_kr, self.max_kc)
    }

    /// The padded FFT grid `(N_r, N_c)`.
    pub fn fft_dim(&self) -> (usize, usize) {
        (self.fft.nr, self.fft.nc)
    }

    /// A zero spectrum of this plan.
    pub fn new_spectrum(&self) -> Spectrum {
        Spectrum {
            data: vec![Complex::new(0.0, 0.0); self.fft.spec_len()],
            nr: self.fft.nr,
            nc: self.fft.nc,
        }
    }

    /// Work buffers for this plan.
    pub fn new_work(&self) -> ConvWork {
        ConvWork {
            inner: self.fft.work(),
        }
    }

    fn check_spec(&self, s: &Spectrum) -> Result<()> {
        if s.nr != self.fft.nr || s.nc != self.fft.nc {
            return Err(OpticsError::ShapeMismatch {
                what: "spectrum (made for another plan)",
                expected: (self.fft.nr, self.fft.nc),
                got: (s.nr, s.nc),
            });
        }
        Ok(())
    }

    /// Spectrum of the edge-replicate padded image.
    ///
    /// # Errors
    /// Wrong image shape, non-finite pixels, buffers of another plan.
    pub fn image_spectrum(
        &self,
        image: ArrayView2<'_, f32>,
        work: &mut ConvWork,
        out: &mut Spectrum,
    ) -> Result<()> {
        if image.dim() != (self.h, self.w) {
            return Err(OpticsError::ShapeMismatch {
                what: "image",
                expected: (self.h, self.w),
                got: image.dim(),
            });
        }
        if !all_finite(image) {
            if let Some(((row, col), _)) = image.indexed_iter().find(|(_, v)| !v.is_finite()) {
                return Err(OpticsError::NonFiniteImage { row, col });
            }
        }
        self.check_spec(out)?;
        let (h, w, pr, pc) = (self.h, self.w, self.pad_r, self.pad_c);
        // Rows above and below the image are copies of its first and last rows: only the
        // image's own rows are transformed.
        self.fft
            .forward_replicated(&mut out.data, &mut work.inner, pr..pr + h, |p, row| {
                let img_row = image.row(p - pr);
                let (left, rest) = row.split_at_mut(pc);
                let (mid, right) = rest.split_at_mut(w);
                left.fill(img_row[0]);
                match img_row.as_slice() {
                    Some(src) => mid.copy_from_slice(src),
                    None => mid
                        .iter_mut()
                        .zip(img_row.iter())
                        .for_each(|(d, s)| *d = *s),
                }
                right.fill(img_row[w - 1]);
                true
            })
    }

    /// Spectrum of a kernel (any odd array up to the planned maximum,
    /// wrap-around centred). The array need not sum to 1 (it is used as
    /// given).
    ///
    /// # Errors
    /// Even dimensions, larger than planned, buffers of another plan.
    pub fn kernel_spectrum(
        &self,
        kernel: ArrayView2<'_, f64>,
        work: &mut ConvWork,
        out: &mut Spectrum,
    ) -> Result<()> {
        let (kr, kc) = kernel.dim();
        if kr % 2 == 0 || kc % 2 == 0 {
            return Err(OpticsError::InvalidKernel(format!(
                "dimensions {kr}x{kc} must both be odd"
            )));
        }
        if kr > self.max_kr || kc > self.max_kc {
            return Err(OpticsError::KernelTooLarge {
                rows: kr,
                cols: kc,
                max_rows: self.max_kr,
                max_cols: self.max_kc,
            });
        }
        self.check_spec(out)?;
        let (nr, nc) = (self.fft.nr, self.fft.nc);
        let (hr, hc) = (kr / 2, kc / 2);
        self.fft.forward(&mut out.data, &mut work.inner, |p, row| {
            let a = if p <= hr {
                p + hr
            } else if p >= nr - hr {
                p + hr - nr
            } else {
                return false;
            };
            row.iter_mut().for_each(|v| *v = 0.0);
            let krow = kernel.row(a);
            // Offsets 0..=hc go to the start, −hc..−1 to the end of the row.
            for (dst, &kv) in row[..=hc].iter_mut().zip(krow.iter().skip(hc)) {
                *dst = kv as f32;
            }
            for (dst, &kv) in row[nc - hc..].iter_mut().zip(krow.iter()) {
                *dst = kv as f32;
            }
            true
        })
    }

    /// DFT factors of a symmetric odd 1-D profile (see
    /// [`Spectrum::mul_separable_sum`]): `col_out` has `N_c/2 + 1` values,
    /// `row_out` `N_r`.
    ///
    /// # Errors
    /// Profile even or larger than the planned maximum kernel; wrong
    /// buffer lengths.
    pub fn profile_factors(
        &self,
        profile: &[f64],
        work: &mut ConvWork,
        col_out: &mut [f32],
        row_out: &mut [f32],
    ) -> Result<()> {
        if profile.len() > self.max_kr.min(self.max_kc) {
            return Err(OpticsError::KernelTooLarge {
                rows: profile.len(),
                cols: profile.len(),
                max_rows: self.max_kr,
                max_cols: self.max_kc,
            });
        }
        self.fft
            .profile_factors(profile, &mut work.inner, col_out, row_out)
    }

    /// Lengths `(cols, rows)` of the separable factor buffers.
    pub fn factor_lens(&self) -> (usize, usize) {
        (self.fft.nfc, self.fft.nr)
    }

    /// Inverse transform of `spec` (destroyed) into `out` (image size),
    /// normalised: the convolution result.
    ///
    /// # Errors
    /// Wrong output shape, buffers of another plan.
    pub fn inverse(
        &self,
        spec: &mut Spectrum,
        work: &mut ConvWork,
        mut out: ArrayViewMut2<'_, f32>,
    ) -> Result<()> {
        if out.dim() != (self.h, self.w) {
            return Err(OpticsError::ShapeMismatch {
                what: "output image",
                expected: (self.h, self.w),
                got: out.dim(),
            });
        }
        self.check_spec(spec)?;
        let scale = 1.0 / (self.fft.nr as f32 * self.fft.nc as f32);
        let (pr, pc, w) = (self.pad_r, self.pad_c, self.w);
        self.fft.inverse(
            &mut spec.data,
            &mut work.inner,
            pr..pr + self.h,
            |p, row| {
                let mut o = out.row_mut(p - pr);
                let src = &row[pc..pc + w];
                match o.as_slice_mut() {
                    // Slices: a vectorised loop (the same products).
                    Some(d) => d.iter_mut().zip(src).for_each(|(d, s)| *d = *s * scale),
                    None => o.iter_mut().zip(src).for_each(|(d, s)| *d = *s * scale),
                }
            },
        )
    }

    /// Convenience (allocating): `image * kernel` with edge replication.
    ///
    /// # Errors
    /// As the steps it runs.
    pub fn convolve(&self, image: ArrayView2<'_, f32>, kernel: &Kernel) -> Result<Array2<f32>> {
        let mut work = self.new_work();
        let mut a = self.new_spectrum();
        let mut b = self.new_spectrum();
        self.image_spectrum(image, &mut work, &mut a)?;
        self.kernel_spectrum(kernel.view(), &mut work, &mut b)?;
        a.mul_assign(&b)?;
        let mut out = Array2::zeros((self.h, self.w));
        self.inverse(&mut a, &mut work, out.view_mut())?;
        Ok(out)
    }
}

/// Full linear convolution of two arrays (`(r1 + r2 − 1) × (c1 + c2 − 1)`),
/// by FFT in `f64` for large sizes and directly for small ones.
pub fn convolve_full(a: ArrayView2<'_, f64>, b: ArrayView2<'_, f64>) -> Array2<f64> {
    let (r1, c1) = a.dim();
    let (r2, c2) = b.dim();
    let (ro, co) = (r1 + r2 - 1, c1 + c2 - 1);
    if a.len().saturating_mul(b.len()) <= 1 << 20 {
        let mut out = Array2::zeros((ro, co));
        for ((i, j), &x) in a.indexed_iter() {
            if x == 0.0 {
                continue;
            }
            for ((k, l), &y) in b.indexed_iter() {
                out[[i + k, j + l]] += x * y;
            }
        }
        return out;
    }
    let nr = good_fft_size(ro);
    let nc = good_fft_size(co);
    let fft = Fft2::<f64>::new(nr, nc);
    let mut work = fft.work();
    let mut sa = vec![Complex::new(0.0, 0.0); fft.spec_len()];
    let mut sb = sa.clone();
    fn fill_from(arr: ArrayView2<'_, f64>, p: usize, row: &mut [f64]) -> bool {
        if p >= arr.nrows() {
            return false;
        }
        row.iter_mut().for_each(|v| *v = 0.0);
        for (d, s) in row.iter_mut().zip(arr.row(p)) {
            *d = *s;
        }
        true
    }
    // Lengths are consistent by construction: these cannot fail.
    let _ = fft.forward(&mut sa, &mut work, |p, row| fill_from(a, p, row));
    let _ = fft.forward(&mut sb, &mut work, |p, row| fill_from(b, p, row));
    for (x, y) in sa.iter_mut().zip(&sb) {
        *x *= *y;
    }
    let mut out = Array2::zeros((ro, co));
    let scale = 1.0 / (nr * nc) as f64;
    let _ = fft.inverse(&mut sa, &mut work, 0..ro, |p, row| {
        for (dst, src) in out.row_mut(p).iter_mut().zip(&row[..co]) {
            *dst = *src * scale;
        }
    });
    out
}

#[cfg(test)]
#[path = "fft_tests.rs"]
mod tests;
