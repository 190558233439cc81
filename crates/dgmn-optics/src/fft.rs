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
//! which equals the full linear convolution [`crate::compose`]`(A, B)`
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
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftNum, FftPlanner};
use std::sync::Arc;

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

/// The smallest even `m >= n` whose prime factors are 2, 3, 5 and 7.
pub fn good_fft_size(n: usize) -> usize {
    let mut m = n.max(2);
    loop {
        if m % 2 == 0 {
            let mut r = m;
            for p in [2, 3, 5, 7] {
                while r % p == 0 {
                    r /= p;
                }
            }
            if r == 1 {
                return m;
            }
        }
        m += 1;
    }
}

/// Plans of a real 2-D FFT of size `nr × nc`; spectra are stored
/// column-major: `spec[c * nr + r]`, `c < nc/2 + 1`.
pub(crate) struct Fft2<T: FftNum> {
    pub nr: usize,
    pub nc: usize,
    pub nfc: usize,
    r2c: Arc<dyn RealToComplex<T>>,
    c2r: Arc<dyn ComplexToReal<T>>,
    col_fwd: Arc<dyn Fft<T>>,
    col_inv: Arc<dyn Fft<T>>,
    scratch_len: usize,
}

/// Rows moved between the row transforms and the column-major spectrum at
/// a time: the spectrum is written and read in runs of `ROW_BLOCK` values
/// per column (a cache line of `Complex<f32>`) instead of one value per
/// column and row. Only the memory order changes, not a single operation.
const ROW_BLOCK: usize = 8;
const _: () = assert!(ROW_BLOCK <= 32, "zero rows are tracked in a u32");

/// Work buffers of an [`Fft2`].
pub(crate) struct Fft2Work<T: FftNum> {
    pub row_real: Vec<T>,
    pub row_cplx: Vec<Complex<T>>,
    pub col_cplx: Vec<Complex<T>>,
    /// `ROW_BLOCK` row spectra, row-major (`ROW_BLOCK × nfc`).
    row_block: Vec<Complex<T>>,
    scratch: Vec<Complex<T>>,
}

impl<T: FftNum> Fft2<T> {
    pub fn new(nr: usize, nc: usize) -> Self {
        let mut rp = RealFftPlanner::<T>::new();
        let r2c = rp.plan_fft_forward(nc);
        let c2r = rp.plan_fft_inverse(nc);
        let mut cp = FftPlanner::<T>::new();
        let col_fwd = cp.plan_fft_forward(nr);
        let col_inv = cp.plan_fft_inverse(nr);
        let scratch_len = r2c
            .get_scratch_len()
            .max(c2r.get_scratch_len())
            .max(col_fwd.get_inplace_scratch_len())
            .max(col_inv.get_inplace_scratch_len());
        Self {
            nr,
            nc,
            nfc: nc / 2 + 1,
            r2c,
            c2r,
            col_fwd,
            col_inv,
            scratch_len,
        }
    }

    pub fn work(&self) -> Fft2Work<T> {
        Fft2Work {
            row_real: vec![T::zero(); self.nc],
            row_cplx: vec![Complex::new(T::zero(), T::zero()); self.nfc],
            col_cplx: vec![Complex::new(T::zero(), T::zero()); self.nr],
            row_block: vec![Complex::new(T::zero(), T::zero()); ROW_BLOCK * self.nfc],
            scratch: vec![Complex::new(T::zero(), T::zero()); self.scratch_len],
        }
    }

    pub fn spec_len(&self) -> usize {
        self.nfc * self.nr
    }

    fn check_work(&self, work: &Fft2Work<T>) -> Result<()> {
        if work.row_real.len() != self.nc
            || work.row_cplx.len() != self.nfc
            || work.col_cplx.len() != self.nr
            || work.row_block.len() != ROW_BLOCK * self.nfc
            || work.scratch.len() < self.scratch_len
        {
            return Err(OpticsError::ShapeMismatch {
                what: "FFT work buffers (made for another plan)",
                expected: (self.nr, self.nc),
                got: (work.col_cplx.len(), work.row_real.len()),
            });
        }
        Ok(())
    }

    /// Forward transform. `fill(p, row)` writes padded row `p` into `row`
    /// (length `nc`) and returns `false` if the row is all zero (then
    /// `row` is ignored).
    pub fn forward(
        &self,
        spec: &mut [Complex<T>],
        work: &mut Fft2Work<T>,
        fill: impl FnMut(usize, &mut [T]) -> bool,
    ) -> Result<()> {
        self.forward_replicated(spec, work, 0..self.nr, fill)
    }

    /// [`Fft2::forward`] of a grid whose rows above `rows` all equal its first row and
    /// whose rows below it all equal its last (edge replication): only `rows` are filled
    /// and transformed, the others are copies of their row spectra, which are the same
    /// numbers the transform of the copied rows would give.
    pub fn forward_replicated(
        &self,
        spec: &mut [Complex<T>],
        work: &mut Fft2Work<T>,
        rows: std::ops::Range<usize>,
        mut fill: impl FnMut(usize, &mut [T]) -> bool,
    ) -> Result<()> {
        self.check_work(work)?;
        if spec.len() != self.spec_len() {
            return Err(OpticsError::ShapeMismatch {
                what: "spectrum buffer",
                expected: (self.nfc, self.nr),
                got: (spec.len(), 1),
            });
        }
        let nr = self.nr;
        if rows.is_empty() || rows.end > nr {
            return Err(OpticsError::ShapeMismatch {
                what: "replicated row range",
                expected: (0, nr),
                got: (rows.start, rows.end),
            });
        }
        let (nfc, zero) = (self.nfc, Complex::new(T::zero(), T::zero()));
        let mut p0 = rows.start;
        while p0 < rows.end {
            let b = (rows.end - p0).min(ROW_BLOCK);
            let block = &mut work.row_block[..b * nfc];
            // Bit `k` set: row `p0 + k` is zero (its block row is cleared only if another
            // row of the block is not, so all-zero blocks of a kernel's grid cost no clearing).
            let mut zero_rows = 0u32;
            for (k, out) in block.chunks_exact_mut(nfc).enumerate() {
                if fill(p0 + k, &mut work.row_real) {
                    self.r2c
                        .process_with_scratch(&mut work.row_real, out, &mut work.scratch)
                        .map_err(|e| OpticsError::Fft(e.to_string()))?;
                } else {
                    zero_rows |= 1 << k;
                }
            }
            let any = zero_rows != (1u32 << b) - 1;
            if any && zero_rows != 0 {
                for (k, out) in block.chunks_exact_mut(nfc).enumerate() {
                    if zero_rows & (1 << k) != 0 {
                        out.fill(zero);
                    }
                }
            }
            for (c, col) in spec.chunks_exact_mut(nr).enumerate() {
                let dst = &mut col[p0..p0 + b];
                if any {
                    for (k, d) in dst.iter_mut().enumerate() {
                        *d = block[k * nfc + c];
                    }
                } else {
                    dst.fill(zero);
                }
            }
            p0 += b;
        }
        if rows.start > 0 || rows.end < nr {
            for col in spec.chunks_exact_mut(nr) {
                let (first, last) = (col[rows.start], col[rows.end - 1]);
                col[..rows.start].fill(first);
                col[rows.end..].fill(last);
            }
        }
        self.col_fwd.process_with_scratch(
            spec,
            &mut work.scratch[..self.col_fwd.get_inplace_scratch_len()],
        );
        Ok(())
    }

    /// Inverse transform (destroys `spec`), unnormalised; `emit(p, row)`
    /// receives padded rows `p` in `rows`.
    pub fn inverse(
        &self,
        spec: &mut [Complex<T>],
        work: &mut Fft2Work<T>,
        rows: std::ops::Range<usize>,
        mut emit: impl FnMut(usize, &[T]),
    ) -> Result<()> {
        self.check_work(work)?;
        if spec.len() != self.spec_len() {
            return Err(OpticsError::ShapeMismatch {
                what: "spectrum buffer",
                expected: (self.nfc, self.nr),
                got: (spec.len(), 1),
            });
        }
        let nr = self.nr;
        self.col_inv.process_with_scratch(
            spec,
            &mut work.scratch[..self.col_inv.get_inplace_scratch_len()],
        );
        if rows.end > nr {
            return Err(OpticsError::ShapeMismatch {
                what: "inverse row range",
                expected: (0, nr),
                got: (rows.start, rows.end),
            });
        }
        let nfc = self.nfc;
        let mut p0 = rows.start;
        while p0 < rows.end {
            let b = (rows.end - p0).min(ROW_BLOCK);
            let block = &mut work.row_block[..b * nfc];
            for (c, col) in spec.chunks_exact(nr).enumerate() {
                for (k, &v) in col[p0..p0 + b].iter().enumerate() {
                    block[k * nfc + c] = v;
                }
            }
            for (k, row) in block.chunks_exact_mut(nfc).enumerate() {
                // The row spectrum of a real row has real DC and Nyquist terms.
                row[0].im = T::zero();
                if self.nc % 2 == 0 {
                    row[nfc - 1].im = T::zero();
                }
                self.c2r
                    .process_with_scratch(row, &mut work.row_real, &mut work.scratch)
                    .map_err(|e| OpticsError::Fft(e.to_string()))?;
                emit(p0 + k, &work.row_real);
            }
            p0 += b;
        }
        Ok(())
    }

    /// Real DFT factors of a centred odd 1-D profile, wrap-placed: along
    /// the columns (`nfc` values) and along the rows (`nr` values). The
    /// profile must be symmetric for the factors to be real (they are
    /// returned as the real parts).
    pub fn profile_factors(
        &self,
        profile: &[f64],
        work: &mut Fft2Work<T>,
        col_out: &mut [T],
        row_out: &mut [T],
    ) -> Result<()> {
        self.check_work(work)?;
        let h = profile.len() / 2;
        if profile.len() % 2 == 0 || h >= self.nr.min(self.nc) {
            return Err(OpticsError::InvalidKernel(format!(
                "profile of length {} does not fit the plan {}x{}",
                profile.len(),
                self.nr,
                self.nc
            )));
        }
        if col_out.len() != self.nfc || row_out.len() != self.nr {
            return Err(OpticsError::ShapeMismatch {
                what: "profile factor buffers",
                expected: (self.nfc, self.nr),
                got: (col_out.len(), row_out.len()),
            });
        }
        let conv = |v: f64| T::from_f64(v).unwrap_or_else(T::zero);
        work.row_real.iter_mut().for_each(|v| *v = T::zero());
        for (k, &g) in profile.iter().enumerate() {
            let off = k as isize - h as isize;
            work.row_real[off.rem_euclid(self.nc as isize) as usize] = conv(g);
        }
        self.r2c
            .process_with_scratch(&mut work.row_real, &mut work.row_cplx, &mut work.scratch)
            .map_err(|e| OpticsError::Fft(e.to_string()))?;
        for (o, v) in col_out.iter_mut().zip(&work.row_cplx) {
            *o = v.re;
        }
        let zero = Complex::new(T::zero(), T::zero());
        work.col_cplx.iter_mut().for_each(|v| *v = zero);
        for (k, &g) in profile.iter().enumerate() {
            let off = k as isize - h as isize;
            work.col_cplx[off.rem_euclid(self.nr as isize) as usize] =
                Complex::new(conv(g), T::zero());
        }
        self.col_fwd.process_with_scratch(
            &mut work.col_cplx,
            &mut work.scratch[..self.col_fwd.get_inplace_scratch_len()],
        );
        for (o, v) in row_out.iter_mut().zip(&work.col_cplx) {
            *o = v.re;
        }
        Ok(())
    }
}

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
        let nr = good_fft_size(height + 2 * pad_r);
        let nc = good_fft_size(width + 2 * pad_c);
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
