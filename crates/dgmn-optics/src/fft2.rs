//! A planned real 2-D FFT (`nr × nc`, spectra stored by columns) with its
//! work buffers: the engine under [`crate::fft::FftConvolver`]. Rows are
//! transformed with realfft, columns with rustfft; the spectrum is moved
//! between the two passes in blocks of rows (see `ROW_BLOCK`).

use crate::error::{OpticsError, Result};
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftNum, FftPlanner};
use std::sync::Arc;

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

    /// The work buffers and a spectrum buffer of this plan.
    fn check_buffers(&self, spec: &[Complex<T>], work: &Fft2Work<T>) -> Result<()> {
        self.check_work(work)?;
        if spec.len() != self.spec_len() {
            return Err(OpticsError::ShapeMismatch {
                what: "spectrum buffer",
                expected: (self.nfc, self.nr),
                got: (spec.len(), 1),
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
        self.check_buffers(spec, work)?;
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
        self.check_buffers(spec, work)?;
        let nr = self.nr;
        // Checked before the column pass, which destroys `spec`.
        if rows.start > rows.end || rows.end > nr {
            return Err(OpticsError::ShapeMismatch {
                what: "inverse row range",
                expected: (0, nr),
                got: (rows.start, rows.end),
            });
        }
        self.col_inv.process_with_scratch(
            spec,
            &mut work.scratch[..self.col_inv.get_inplace_scratch_len()],
        );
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

#[cfg(test)]
#[path = "fft2_tests.rs"]
mod tests;
