//! A renderer for a new ideal image per sample, planned once per thread.
//!
//! [`dgmn_degrade::Renderer::new`] transforms one ideal image at
//! construction (right for fitting: one ideal, thousands of parameter
//! sets). The dataset generator needs a new ideal per sample, so a
//! [`SampleRenderer`] holds one renderer planned for the dataset's image
//! size and largest kernels ([`dgmn_degrade::Renderer::planned`]) and one
//! [`RenderScratch`], and per sample replaces the ideal's spectrum
//! ([`dgmn_degrade::Renderer::set_ideal`]: one forward FFT) before the
//! usual render. It is the same code path as `dgmn degrade` and `dgmn fit`,
//! so datasets match them bit for bit.

use dgmn_degrade::{
    DgmnParams, Model, NoiseModel, ParamRanges, RenderOptions, RenderScratch, Renderer,
};
use ndarray::{Array2, ArrayView2};

use crate::SynthError;

fn err(e: impl std::fmt::Display) -> SynthError {
    SynthError::Generate(e.to_string())
}

/// Plans and buffers for rendering `h × w` samples with kernels up to a
/// maximum (one per thread; not shared).
pub struct SampleRenderer {
    renderer: Renderer,
    scratch: RenderScratch,
}

impl std::fmt::Debug for SampleRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SampleRenderer")
            .field("fft", &self.renderer.fft_dim())
            .field("ranges", self.renderer.ranges())
            .finish()
    }
}

impl SampleRenderer {
    /// Plan for `h × w` images and kernels up to `max_kd`, `max_gk` and a
    /// motion length `max_kv` at flight angles in `theta` (degrees; `[0, 180]` for any
    /// direction).
    ///
    /// # Errors
    /// Empty size, even kernel sizes, a reversed or non-finite angle range, invalid
    /// options.
    pub fn new(
        h: usize,
        w: usize,
        max_kd: usize,
        max_gk: usize,
        max_kv: f64,
        theta: [f64; 2],
        options: RenderOptions,
    ) -> Result<Self, SynthError> {
        let ranges = ParamRanges {
            kd: [1, max_kd],
            gk: [1, max_gk],
            kv: [0.0, max_kv],
            theta,
            ..ParamRanges::table3()
        };
        let renderer = Renderer::planned(h, w, &ranges, options).map_err(err)?;
        let scratch = renderer.scratch();
        Ok(SampleRenderer { renderer, scratch })
    }

    /// [`SampleRenderer::new`] for `planner`'s image size, largest kernels
    /// ([`crate::Planner::max_kernels`]), θ envelope ([`crate::Planner::theta_range`]) and
    /// render options.
    ///
    /// # Errors
    /// As [`SampleRenderer::new`].
    pub fn for_planner(planner: &crate::Planner) -> Result<Self, SynthError> {
        let c = planner.config();
        let (kd, gk, kv) = planner.max_kernels();
        Self::new(
            c.size,
            c.size,
            kd,
            gk,
            kv,
            planner.theta_range(),
            c.render.clone(),
        )
    }

    /// The padded FFT grid.
    pub fn fft_dim(&self) -> (usize, usize) {
        self.renderer.fft_dim()
    }

    /// Degrade `ideal` with `p` under `model` and noise seed `noise_seed`
    /// into `out` (same size as `ideal`), clipped to `[0, 1]`.
    ///
    /// # Errors
    /// Invalid parameters, kernels larger than planned, wrong shapes.
    pub fn render(
        &mut self,
        ideal: ArrayView2<'_, f32>,
        p: &DgmnParams,
        model: Model,
        noise_seed: u64,
        out: &mut Array2<f32>,
    ) -> Result<(), SynthError> {
        self.renderer
            .set_ideal(ideal, &mut self.scratch)
            .map_err(err)?;
        self.renderer
            .render(p, model, Some(noise_seed), &mut self.scratch, out)
            .map_err(err)
    }

    /// The degradation of `ideal` without its noise (the blur alone, clipped to `[0, 1]`): the
    /// target of a network that should denoise without deblurring.
    ///
    /// # Errors
    /// As [`SampleRenderer::render`].
    pub fn render_noise_free(
        &mut self,
        ideal: ArrayView2<'_, f32>,
        p: &DgmnParams,
        model: Model,
        out: &mut Array2<f32>,
    ) -> Result<(), SynthError> {
        self.render_explicit(ideal, p, model, None, out)
    }

    /// [`SampleRenderer::render`] with an explicit noise model (`None` = the options' noise
    /// for `model`).
    ///
    /// # Errors
    /// As [`SampleRenderer::render`]; invalid noise σ.
    pub fn render_with_noise(
        &mut self,
        ideal: ArrayView2<'_, f32>,
        p: &DgmnParams,
        model: Model,
        noise: Option<NoiseModel>,
        noise_seed: u64,
        out: &mut Array2<f32>,
    ) -> Result<(), SynthError> {
        let Some(n) = noise else {
            return self.render(ideal, p, model, noise_seed, out);
        };
        self.render_explicit(ideal, p, model, Some((n, noise_seed)), out)
    }

    /// `ideal` degraded with an explicit noise model and seed, or none.
    fn render_explicit(
        &mut self,
        ideal: ArrayView2<'_, f32>,
        p: &DgmnParams,
        model: Model,
        noise: Option<(NoiseModel, u64)>,
        out: &mut Array2<f32>,
    ) -> Result<(), SynthError> {
        self.renderer
            .set_ideal(ideal, &mut self.scratch)
            .map_err(err)?;
        self.renderer
            .render_with_noise(p, model, noise, &mut self.scratch, out)
            .map_err(err)
    }
}
