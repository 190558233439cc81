//! The DGMN degradation pipeline of the paper (Section 3.1, eq. 1–2):
//! an ideal (sharp) droplet image `I_s` is blurred by diffraction `D`, a
//! Gaussian mixture `Σ α_m G_m` and motion `V`, then receives
//! intensity-dependent noise (eq. 1).
//!
//! * [`Model`]: the ablation's M1 (BDDF), M2, M3 and DGMN (M4).
//! * [`DgmnParams`]: Table 3's parameters in physical units (TOML).
//! * [`ParamRanges`]: their ranges (Table 3 by default, overridable;
//!   `configs/dgmn_ranges.toml`).
//! * [`ParamSpace`]: the one mapping between the optimizer's box
//!   `[0, 100]^d` and [`DgmnParams`].
//! * [`ParamsFile`]: `params.toml` — the parameters with the model, noise
//!   model and noise seed that reproduce a render.
//! * [`NoiseModel`]: fixed, intensity-dependent (eq. 1) or Poisson–Gaussian
//!   Gaussian noise, seeded.
//! * [`NoiseTexture`]: white, kernel-correlated or JPEG-coded noise (a camera's noise
//!   texture).
//! * [`Renderer`]: plans and the ideal image's spectrum cached once;
//!   renders without allocating; `Send + Sync`.
//!
//! Physics and unit choices are documented in `dgmn_optics` (k_s = µm per
//! kernel pixel, λ = 0.55 µm, the Gaussian-mixture rule, line vs literal
//! motion kernel) and in [`noise`] (the fixed σ of M1 and the flat-image
//! rule of eq. 1).

pub mod budget;
pub mod error;
pub mod model;
pub mod noise;
pub mod normals;
pub mod params;
pub mod params_file;
pub mod render;
pub mod space;
pub mod texture;

pub use budget::{MAX_WORKING_BYTES, kernel_side_limit};
pub use dgmn_optics::{DefocusMixture, Kernel, MotionModel, Supersample};
pub use error::{DegradeError, Result};
pub use model::Model;
pub use noise::{DEFAULT_FIXED_SIGMA, NoiseModel, PAPER_SIGMA_MAX, PAPER_SIGMA_MIN};
pub use params::{DgmnParams, MAX_BLUR_PX, PARAM_NAMES, ParamRanges, parse_overrides};
pub use params_file::ParamsFile;
pub use render::{
    PsfParts, RenderOptions, RenderScratch, Renderer, check_ranges_resolvable, degrade,
    planning_ranges, psf, psf_parts,
};
pub use space::{BOX_HI, BOX_LO, ParamSpace};
pub use texture::NoiseTexture;

/// The revision of the rendering arithmetic: it changes whenever a render of the same ideal,
/// parameters and seed can change bits (an FFT grid rule, a noise stream, an operation
/// order). Stores of results made by renders (a dataset's `dataset.toml`, the droplet studies'
/// run keys) record it, so work of another revision is never mixed in.
///
/// * 1: the grids of `dgmn_optics::good_fft_size` with any powers of 5 and 7.
/// * 2: at most one factor of 5 or 7 in a grid side (2026-12-18).
/// * 3: grids planned axis by axis from the band of the motion kernel over the θ range, and
///   the noise field's normals by a vectorised Box–Muller transform of the same words
///   instead of `rand_distr`'s ziggurat (see [`normals`]).
pub const RENDER_REVISION: u32 = 3;

#[cfg(test)]
mod send_sync {
    fn assert_send_sync<T: Send + Sync>() {}
    #[test]
    fn renderer_is_send_sync() {
        assert_send_sync::<super::Renderer>();
        assert_send_sync::<super::RenderScratch>();
    }
}
