//! Composition of blur kernels by full linear convolution.

use crate::fft::convolve_full;
use crate::kernel::Kernel;

/// The composite kernel `k_1 * k_2 * … * k_n` (full linear convolution, so
/// its size is `Σ k_i − (n − 1)` per axis; odd and centred because every
/// factor is). The empty list gives the identity. FFT rounding below zero
/// (~1e-17) is clamped to 0 and the result renormalised.
pub fn compose(kernels: &[&Kernel]) -> Kernel {
    let mut it = kernels.iter();
    let Some(first) = it.next() else {
        return Kernel::identity();
    };
    let mut acc = first.array().clone();
    for k in it {
        acc = convolve_full(acc.view(), k.view());
    }
    acc.mapv_inplace(|v| if v > 0.0 { v } else { 0.0 });
    Kernel::from_normalised_unchecked(acc)
}

/// [`compose`], then crop border rings of total mass below `tol` (see
/// [`Kernel::crop_negligible`]).
pub fn compose_cropped(kernels: &[&Kernel], tol: f64) -> Kernel {
    compose(kernels).crop_negligible(tol)
}
