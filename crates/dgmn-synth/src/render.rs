//! A renderer for a new ideal image per sample, planned once per thread.
//!
//! [`dgmn_degrade::Renderer`] caches one ideal image's spectrum at
//! construction (right for fitting: one ideal, thousands of parameter
//! sets); building one per sample would re-plan the FFTs every time. This
//! is the same pipeline (eq. 2: `V * Σ α_m G_m * D * pad(I_s)`, composed in
//! the frequency domain, then the model's noise) with the plans, spectra and
//! kernel buffers made once and the ideal's spectrum recomputed per sample
//! ([`SampleRenderer::render`]): one forward FFT of the ideal, one per
//! Airy and motion kernel, one inverse. It is built from the public
//! `dgmn-optics` pieces in the order `dgmn_degrade::Renderer::blur_into`
//! uses, and the tests check that both give the same images, so the
//! datasets match `dgmn degrade` exactly.

use dgmn_degrade::{DgmnParams, Model, RenderOptions};
use dgmn_optics::{
    AiryOptions, ConvWork, FftConvolver, Spectrum, fill_airy, fill_motion, gaussian_profile_into,
    max_motion_kernel_size, motion_kernel_size,
};
use ndarray::{Array2, ArrayView2, Axis, Slice};

use crate::SynthError;

fn err(e: impl std::fmt::Display) -> SynthError {
    SynthError::Generate(e.to_string())
}

/// Plans and buffers for rendering `size × size` samples with kernels up to
/// a maximum (one per thread; not shared).
pub struct SampleRenderer {
    conv: FftConvolver,
    options: RenderOptions,
    airy_opts: AiryOptions,
    max_kd: usize,
    max_gk: usize,
    max_mv: usize,
    work: ConvWork,
    ideal_spec: Spectrum,
    spec: Spectrum,
    tmp: Spectrum,
    airy: Array2<f64>,
    motion: Array2<f64>,
    profile: Vec<f64>,
    col_f: Vec<Vec<f32>>,
    row_f: Vec<Vec<f32>>,
}

impl std::fmt::Debug for SampleRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SampleRenderer")
            .field("fft", &self.conv.fft_dim())
            .field("max_kd", &self.max_kd)
            .field("max_gk", &self.max_gk)
            .field("max_mv", &self.max_mv)
            .finish()
    }
}

impl SampleRenderer {
    /// Plan for `h × w` images and kernels up to `max_kd`, `max_gk` and a
    /// motion length `max_kv` (any angle).
    ///
    /// # Errors
    /// Empty size, even kernel sizes, invalid options.
    pub fn new(
        h: usize,
        w: usize,
        max_kd: usize,
        max_gk: usize,
        max_kv: f64,
        options: RenderOptions,
    ) -> Result<Self, SynthError> {
        options.validate().map_err(err)?;
        let max_mv = max_motion_kernel_size(max_kv, options.motion).map_err(err)?;
        let cmax = max_kd + max_gk + max_mv - 2;
        let conv = FftConvolver::new(h, w, cmax, cmax).map_err(err)?;
        let (nfc, nr) = conv.factor_lens();
        let m = options.mixture.len();
        let airy_opts = AiryOptions {
            wavelength_um: options.wavelength_um,
            supersample: options.airy_supersample,
        };
        Ok(SampleRenderer {
            work: conv.new_work(),
            ideal_spec: conv.new_spectrum(),
            spec: conv.new_spectrum(),
            tmp: conv.new_spectrum(),
            airy: Array2::zeros((max_kd, max_kd)),
            motion: Array2::zeros((max_mv, max_mv)),
            profile: vec![0.0; max_gk],
            col_f: vec![vec![0.0; nfc]; m],
            row_f: vec![vec![0.0; nr]; m],
            conv,
            options,
            airy_opts,
            max_kd,
            max_gk,
            max_mv,
        })
    }

    /// The padded FFT grid.
    pub fn fft_dim(&self) -> (usize, usize) {
        self.conv.fft_dim()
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
        p.validate().map_err(err)?;
        if p.kd > self.max_kd || p.gk > self.max_gk {
            return Err(SynthError::Generate(format!(
                "kernel sizes kd = {}, gk = {} exceed the planned {}, {}",
                p.kd, p.gk, self.max_kd, self.max_gk
            )));
        }
        let mv = if model.has_motion() {
            let n = motion_kernel_size(p.kv, p.theta, self.options.motion).map_err(err)?;
            if n > self.max_mv {
                return Err(SynthError::Generate(format!(
                    "motion kernel of {n} px exceeds the planned {}",
                    self.max_mv
                )));
            }
            Some(n)
        } else {
            None
        };
        self.conv
            .image_spectrum(ideal, &mut self.work, &mut self.ideal_spec)
            .map_err(err)?;
        // Diffraction.
        let airy = self
            .airy
            .slice_axis_mut(Axis(0), Slice::from(0..p.kd))
            .slice_axis_move(Axis(1), Slice::from(0..p.kd));
        fill_airy(airy, p.na, p.ks, &self.airy_opts).map_err(err)?;
        let airy = self
            .airy
            .slice_axis(Axis(0), Slice::from(0..p.kd))
            .slice_axis_move(Axis(1), Slice::from(0..p.kd));
        self.conv
            .kernel_spectrum(airy, &mut self.work, &mut self.spec)
            .map_err(err)?;
        // Motion.
        if let Some(n) = mv {
            let mot = self
                .motion
                .slice_axis_mut(Axis(0), Slice::from(0..n))
                .slice_axis_move(Axis(1), Slice::from(0..n));
            fill_motion(mot, p.kv, p.theta, self.options.motion).map_err(err)?;
            let mot = self
                .motion
                .slice_axis(Axis(0), Slice::from(0..n))
                .slice_axis_move(Axis(1), Slice::from(0..n));
            self.conv
                .kernel_spectrum(mot, &mut self.work, &mut self.tmp)
                .map_err(err)?;
            self.spec.mul_assign(&self.tmp).map_err(err)?;
        }
        self.spec.mul_assign(&self.ideal_spec).map_err(err)?;
        // Gaussian mixture: separable, spectrum from 1-D factors.
        let mix = &self.options.mixture;
        let prof = &mut self.profile[..p.gk];
        for (m, &scale) in mix.scales().iter().enumerate() {
            gaussian_profile_into(prof, p.gs * scale).map_err(err)?;
            self.conv
                .profile_factors(prof, &mut self.work, &mut self.col_f[m], &mut self.row_f[m])
                .map_err(err)?;
        }
        let empty: &[f32] = &[];
        let mut terms: [(f32, &[f32], &[f32]); 16] = [(0.0, empty, empty); 16];
        if mix.len() > terms.len() {
            return Err(SynthError::Generate(format!(
                "{} mixture components (at most {})",
                mix.len(),
                terms.len()
            )));
        }
        for (m, &wt) in mix.weights().iter().enumerate() {
            terms[m] = (wt as f32, &self.col_f[m], &self.row_f[m]);
        }
        self.spec
            .mul_separable_sum(&terms[..mix.len()])
            .map_err(err)?;
        self.conv
            .inverse(&mut self.spec, &mut self.work, out.view_mut())
            .map_err(err)?;
        self.options
            .noise_for(model)
            .apply(out.view_mut(), noise_seed)
            .map_err(err)?;
        Ok(())
    }
}
