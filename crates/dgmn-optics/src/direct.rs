//! Direct (reference) convolutions: edge-replicated same-size, and a sparse kernel into a
//! buffer. Slow and simple: the oracle of the FFT path's tests, and the sparse composition of
//! a motion kernel with the diffraction–defocus kernel.

use crate::error::{OpticsError, Result};
use ndarray::{Array2, ArrayView2, ArrayViewMut2};

/// Direct (slow, reference) convolution with edge replication, output the
/// size of the input: `out[i, j] = Σ k[a, b] · I[clamp(i − (a − R_r)),
/// clamp(j − (b − R_c))]` — the same as `scipy.ndimage.convolve(I, k,
/// mode="nearest")`.
///
/// # Errors
/// Empty image; kernel with even dimensions.
pub fn convolve_direct(
    image: ArrayView2<'_, f32>,
    kernel: ArrayView2<'_, f64>,
) -> Result<Array2<f32>> {
    let (h, w) = image.dim();
    if h == 0 || w == 0 {
        return Err(OpticsError::EmptyImage { rows: h, cols: w });
    }
    let (kr, kc) = kernel.dim();
    if kr % 2 == 0 || kc % 2 == 0 {
        return Err(OpticsError::InvalidKernel(format!(
            "dimensions {kr}x{kc} must both be odd"
        )));
    }
    let (hr, hc) = ((kr / 2) as isize, (kc / 2) as isize);
    let mut out = Array2::zeros((h, w));
    for i in 0..h as isize {
        for j in 0..w as isize {
            let mut acc = 0.0f64;
            for a in 0..kr as isize {
                let si = (i - (a - hr)).clamp(0, h as isize - 1) as usize;
                for b in 0..kc as isize {
                    let sj = (j - (b - hc)).clamp(0, w as isize - 1) as usize;
                    acc += kernel[[a as usize, b as usize]] * image[[si, sj]] as f64;
                }
            }
            out[[i as usize, j as usize]] = acc as f32;
        }
    }
    Ok(out)
}

/// Full linear convolution of a dense array with a sparse one, into a
/// caller-provided buffer of size `(r1 + r2 − 1) × (c1 + c2 − 1)` (no
/// allocation): `out[i + k, j + l] += dense[i, j] · sparse[k, l]` over the
/// non-zero entries of `sparse`. Costs `nnz(sparse) · len(dense)`
/// multiply-adds, so it composes a thin motion line with the diffraction
/// kernel far cheaper than an extra 2-D FFT.
///
/// # Errors
/// `out` of the wrong shape.
pub fn convolve_sparse_into(
    dense: ArrayView2<'_, f64>,
    sparse: ArrayView2<'_, f64>,
    mut out: ArrayViewMut2<'_, f64>,
) -> Result<()> {
    let (r1, c1) = dense.dim();
    let (r2, c2) = sparse.dim();
    let want = (r1 + r2 - 1, c1 + c2 - 1);
    if out.dim() != want {
        return Err(OpticsError::ShapeMismatch {
            what: "sparse convolution output",
            expected: want,
            got: out.dim(),
        });
    }
    // Under `pulp`'s dispatch the row updates are compiled for the best instruction set the
    // CPU has (AVX2 where present): the same multiply and add per value, the same bits.
    pulp::Arch::new().dispatch(SparseAccumulate {
        dense,
        sparse,
        out: out.view_mut(),
    });
    Ok(())
}

/// [`sparse_accumulate`] as a `pulp` operation (compiled once per instruction set).
struct SparseAccumulate<'a, 'b> {
    dense: ArrayView2<'a, f64>,
    sparse: ArrayView2<'a, f64>,
    out: ArrayViewMut2<'b, f64>,
}

impl pulp::WithSimd for SparseAccumulate<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        sparse_accumulate(self.dense, self.sparse, self.out);
    }
}

/// The loop of [`convolve_sparse_into`] (shapes checked there).
#[inline(always)]
fn sparse_accumulate(
    dense: ArrayView2<'_, f64>,
    sparse: ArrayView2<'_, f64>,
    mut out: ArrayViewMut2<'_, f64>,
) {
    let (r1, c1) = dense.dim();
    out.fill(0.0);
    for ((k, l), &wgt) in sparse.indexed_iter() {
        if wgt == 0.0 {
            continue;
        }
        for i in 0..r1 {
            let src = dense.row(i);
            let mut dst = out.row_mut(i + k);
            match (src.as_slice(), dst.as_slice_mut()) {
                (Some(s), Some(d)) => {
                    for (d, s) in d[l..l + c1].iter_mut().zip(s) {
                        *d += wgt * *s;
                    }
                }
                _ => {
                    for j in 0..c1 {
                        dst[l + j] += wgt * src[j];
                    }
                }
            }
        }
    }
}
