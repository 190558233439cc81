//! Optics of backlit in-flight droplet imaging: the blur kernels of the
//! DGMN model (paper eq. 2–5) and a planned FFT convolver.
//!
//! * [`airy_kernel`]: Fraunhofer diffraction of the lens aperture (Airy
//!   pattern) parameterised by `NA`, the kernel size `k_d` and the kernel
//!   scale `k_s` (µm per kernel pixel; see [`airy`] for the units).
//! * [`defocus_kernel`]: the mixture of `M` Gaussians `Σ α_m G_m` from
//!   `G_k`, `G_s` and a [`DefocusMixture`] rule (see [`defocus`]).
//! * [`motion_kernel`]: motion blur of length `k_v` along the flight angle
//!   θ, as the physically meant line ([`MotionModel::Line`]) or the
//!   paper's eq. 4–5 taken literally ([`MotionModel::Literal`]; see
//!   [`motion`]).
//! * [`compose()`]: composite kernel by full linear convolution.
//! * [`FftConvolver`]: FFT convolution planned once for an image size and
//!   a maximum kernel size, edge-replicate padding, cached spectra and
//!   composition in the frequency domain (see [`fft`]).
//!
//! Every [`Kernel`] is odd-sized, centred, non-negative and sums to 1.
//! Angles are in degrees, θ = 0° along +x (columns), 90° along +y (rows).

pub mod airy;
pub mod compose;
pub mod deconv;
pub mod defocus;
pub mod direct;
pub mod error;
pub mod fft;
mod fft2;
pub mod kernel;
pub mod motion;

pub use airy::{
    AiryOptions, DEFAULT_WAVELENGTH_UM, MAX_AUTO_SUPERSAMPLE, MIN_AIRY_RADIUS_PX, Supersample,
    airy_encircled_energy, airy_first_zero_um, airy_intensity, airy_kernel, airy_kernel_with,
    auto_supersample, check_airy_resolved, fill_airy, max_na_ks,
};
pub use compose::{compose, compose_cropped};
pub use deconv::richardson_lucy;
pub use defocus::{
    DefocusMixture, MAX_SIGMA_PX, defocus_kernel, gaussian_kernel, gaussian_profile_into,
};
pub use error::{OpticsError, Result, check_kernel_size, num, sig};

/// The largest kernel side (pixels) any kernel of this crate may have:
/// `2 · 4096 − 1`, a kernel that, centred on any pixel of a 4096-pixel image
/// (the largest `dgmn synth` makes), covers the whole image. Renderers
/// bound kernels by their image too (see `dgmn_degrade`); this limit keeps
/// image-free uses (`dgmn kernel`) from asking for gigabytes.
pub const MAX_KERNEL_SIZE: usize = 8191;
pub use fft::{
    ConvWork, FftConvolver, MAX_GRID_SIDE, Spectrum, convolve_direct, convolve_full,
    convolve_sparse_into, good_fft_size,
};
pub use kernel::{Kernel, KernelMoments, moments_of};
pub use motion::{
    MotionModel, fill_motion, max_motion_kernel_extent, max_motion_kernel_size, motion_kernel,
    motion_kernel_extent, motion_kernel_size, reduce_degrees, round_to_odd,
};
