//! The cached renderer: one ideal image, many parameter sets.
//!
//! `I_d = clip(V * (Σ α_m G_m) * D * pad(I_s) + N)` (eq. 2). The ideal image
//! is padded once by edge replication (the backlit background continues
//! past the crop) and its spectrum cached at construction; a render then
//! builds `D` (and `V`), transforms them, multiplies their spectra with
//! the separable Gaussian-mixture spectrum and the cached ideal spectrum,
//! and inverts once: the kernels are composed in the frequency domain
//! (see `dgmn_optics::fft`). No FFT is planned and nothing is allocated
//! per render; all buffers live in [`RenderScratch`].

use crate::budget;
use crate::error::{DegradeError, Result};
use crate::model::Model;
use crate::noise::{
    DEFAULT_FIXED_SIGMA, NoiseModel, PAPER_SIGMA_MAX, PAPER_SIGMA_MIN, fill_standard_normals,
};
use crate::params::{DgmnParams, ParamRanges};
use crate::space::ParamSpace;
use crate::texture::{NoiseTexture, apply_coding, fill_textured_normals};
use dgmn_optics::{
    AiryOptions, ConvWork, DefocusMixture, FftConvolver, Kernel, MotionModel, Spectrum,
    Supersample, airy_kernel_with, compose, convolve_sparse_into, defocus_kernel, fill_airy,
    fill_motion, gaussian_profile_into, max_motion_kernel_extent, max_motion_kernel_size,
    motion_kernel, motion_kernel_size,
};
use ndarray::{Array2, ArrayView2, Axis, Slice};
use serde::{Deserialize, Serialize};

/// Above this many multiply-adds, `D * V` is composed by a spectrum
/// product instead of a sparse spatial convolution.
const SPARSE_COMPOSE_MAX_MACS: usize = 6_000_000;

/// Settings of the pipeline that are not optimised.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderOptions {
    /// Wavelength of the Airy pattern, µm (default 0.55).
    pub wavelength_um: f64,
    /// Pixel-area integration of the Airy kernel.
    pub airy_supersample: Supersample,
    /// The Gaussian-mixture rule.
    pub mixture: DefocusMixture,
    /// Line (default) or the literal eq. 4–5.
    pub motion: MotionModel,
    /// σ of the fixed noise of M1/M2 (default 0.02 = (σ_min + σ_max)/2).
    pub fixed_sigma: f64,
    /// σ_min of eq. 1 (default 0.009).
    pub sigma_min: f64,
    /// σ_max of eq. 1 (default 0.031).
    pub sigma_max: f64,
    /// A noise model that replaces the model's own (fixed σ of M1/M2, eq. 1
    /// of M3/DGMN) for every model, e.g. a camera's measured
    /// Poisson–Gaussian noise; `None` (default) keeps the paper's noise.
    pub noise: Option<NoiseModel>,
    /// The noise's spatial texture (default white, the paper's; left out of files when
    /// white, so settings written before it existed read the same).
    #[serde(skip_serializing_if = "NoiseTexture::is_white")]
    pub texture: NoiseTexture,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            wavelength_um: dgmn_optics::DEFAULT_WAVELENGTH_UM,
            airy_supersample: Supersample::Auto,
            mixture: DefocusMixture::default(),
            motion: MotionModel::Line,
            fixed_sigma: DEFAULT_FIXED_SIGMA,
            sigma_min: PAPER_SIGMA_MIN,
            sigma_max: PAPER_SIGMA_MAX,
            noise: None,
            texture: NoiseTexture::White,
        }
    }
}

impl RenderOptions {
    /// The noise model `model` uses with these options: [`Self::noise`]
    /// when set, else the model's own.
    pub fn noise_for(&self, model: Model) -> NoiseModel {
        if let Some(n) = self.noise {
            return n;
        }
        if model.has_adaptive_noise() {
            NoiseModel::IntensityDependent {
                sigma_min: self.sigma_min,
                sigma_max: self.sigma_max,
            }
        } else {
            NoiseModel::Fixed {
                sigma: self.fixed_sigma,
            }
        }
    }

    fn airy(&self) -> AiryOptions {
        AiryOptions {
            wavelength_um: self.wavelength_um,
            supersample: self.airy_supersample,
        }
    }

    /// Check the options.
    ///
    /// # Errors
    /// Non-positive wavelength; invalid noise σ values.
    pub fn validate(&self) -> Result<()> {
        if !(self.wavelength_um.is_finite() && self.wavelength_um > 0.0) {
            return Err(DegradeError::InvalidParam {
                name: "wavelength_um",
                value: self.wavelength_um,
                reason: "must be finite and > 0".into(),
            });
        }
        self.noise_for(Model::M1).validate()?;
        self.noise_for(Model::M3).validate()?;
        if let Some(n) = &self.noise {
            n.validate()?;
        }
        self.texture.validate()?;
        Ok(())
    }
}

/// The diffraction, defocus and motion kernels of one parameter set.
#[derive(Debug, Clone, PartialEq)]
pub struct PsfParts {
    /// `D`.
    pub diffraction: Kernel,
    /// `Σ α_m G_m`.
    pub defocus: Kernel,
    /// `V` (models with motion blur).
    pub motion: Option<Kernel>,
}

/// Per-thread buffers of a [`Renderer`] (from [`Renderer::scratch`]).
pub struct RenderScratch {
    work: ConvWork,
    spec: Spectrum,
    tmp: Spectrum,
    airy: Array2<f64>,
    motion: Array2<f64>,
    profile: Vec<f64>,
    col_f: Vec<Vec<f32>>,
    row_f: Vec<Vec<f32>>,
    dv: Array2<f64>,
    normals: Array2<f32>,
    /// The seed and texture `normals` were drawn for: a scratch may pass between renderers
    /// of one plan with other textures.
    normals_for: Option<(u64, NoiseTexture)>,
    /// The white normals of a kernel texture, grown by the kernel's radius.
    normals_pad: Array2<f32>,
    fft_dim: (usize, usize),
    image_dim: (usize, usize),
}

impl std::fmt::Debug for RenderScratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RenderScratch(fft {:?})", self.fft_dim)
    }
}

/// Renders degraded images of one ideal image for many parameter sets.
/// `Send + Sync`: share one renderer between threads, give each thread its
/// own [`RenderScratch`].
#[derive(Debug)]
pub struct Renderer {
    h: usize,
    w: usize,
    ranges: ParamRanges,
    options: RenderOptions,
    conv: FftConvolver,
    ideal_spec: Spectrum,
    max_kd: usize,
    max_gk: usize,
    max_mv: usize,
    /// Largest `(rows, columns)` band of a motion kernel in the ranges (the grid is planned
    /// axis by axis from it).
    max_mv_band: (usize, usize),
}

impl Renderer {
    /// Plan for `ideal` and kernels up to the largest of `ranges` (motion
    /// capacity is always included, so one renderer serves all models).
    ///
    /// # Errors
    /// Empty or non-finite image; invalid ranges or options.
    pub fn new(
        ideal: ArrayView2<'_, f32>,
        ranges: &ParamRanges,
        options: RenderOptions,
    ) -> Result<Self> {
        let (h, w) = ideal.dim();
        let mut r = Self::planned(h, w, ranges, options)?;
        let mut work = r.conv.new_work();
        r.conv.image_spectrum(ideal, &mut work, &mut r.ideal_spec)?;
        Ok(r)
    }

    /// Plan for `h × w` images and the kernels of `ranges` without an ideal
    /// image yet (its spectrum is zero until [`Renderer::set_ideal`]): for
    /// callers that render a new ideal per sample, such as the dataset
    /// generator, so that the plans are made once.
    ///
    /// # Errors
    /// Empty size; invalid ranges or options; ranges whose Airy pattern
    /// cannot be resolved ([`dgmn_optics::check_airy_resolved`] at the
    /// largest `na` and `ks`); kernels too large for the image
    /// ([`budget::kernel_side_limit`]) or for memory
    /// ([`budget::MAX_WORKING_BYTES`]).
    pub fn planned(
        h: usize,
        w: usize,
        ranges: &ParamRanges,
        options: RenderOptions,
    ) -> Result<Self> {
        if h == 0 || w == 0 {
            return Err(DegradeError::EmptyImage { rows: h, cols: w });
        }
        ranges.validate()?;
        options.validate()?;
        check_ranges_resolvable(ranges, &options)?;
        let max_kd = ranges.kd[1];
        let max_gk = ranges.gk[1];
        let max_mv = max_motion_kernel_size(ranges.kv[1], options.motion)?;
        for (name, size) in [("kd", max_kd), ("gk", max_gk), ("kv", max_mv)] {
            budget::check_kernel_for_image(name, size, h, w)?;
        }
        let bytes = budget::render_bytes(h, w, max_kd, max_gk, max_mv, options.mixture.len());
        budget::check_bytes(
            || {
                format!(
                    "a renderer for {h}×{w} images with kernels up to kd = {max_kd}, gk = {max_gk} and a {max_mv}-pixel motion kernel"
                )
            },
            bytes,
        )?;
        // Each axis is padded for the largest composite kernel along it: a line along θ
        // needs k_v·|sin θ| rows and k_v·|cos θ| columns, so a narrow range of flight
        // directions gets a narrower grid across the flight.
        let max_mv_band = max_motion_kernel_extent(ranges.kv[1], ranges.theta, options.motion)?;
        let conv = FftConvolver::new(
            h,
            w,
            max_kd + max_gk + max_mv_band.0 - 2,
            max_kd + max_gk + max_mv_band.1 - 2,
        )?;
        let ideal_spec = conv.new_spectrum();
        Ok(Self {
            h,
            w,
            ranges: *ranges,
            options,
            conv,
            ideal_spec,
            max_kd,
            max_gk,
            max_mv,
            max_mv_band,
        })
    }

    /// Replace the ideal image (same size), reusing the plans; `scratch`
    /// lends its FFT work buffer. Allocates nothing.
    ///
    /// # Errors
    /// A size other than the planned one, a non-finite image, scratch of
    /// another renderer.
    pub fn set_ideal(
        &mut self,
        ideal: ArrayView2<'_, f32>,
        scratch: &mut RenderScratch,
    ) -> Result<()> {
        if ideal.dim() != (self.h, self.w) {
            return Err(DegradeError::ShapeMismatch {
                what: "ideal image",
                expected: (self.h, self.w),
                got: ideal.dim(),
            });
        }
        self.check_scratch(scratch)?;
        self.conv
            .image_spectrum(ideal, &mut scratch.work, &mut self.ideal_spec)?;
        Ok(())
    }

    /// [`Renderer::new`] over a space's ranges.
    ///
    /// # Errors
    /// As [`Renderer::new`].
    pub fn from_space(
        ideal: ArrayView2<'_, f32>,
        space: &ParamSpace,
        options: RenderOptions,
    ) -> Result<Self> {
        Self::new(ideal, space.ranges(), options)
    }

    /// `(height, width)` of the images.
    pub fn dim(&self) -> (usize, usize) {
        (self.h, self.w)
    }

    /// The ranges the renderer was planned for.
    pub fn ranges(&self) -> &ParamRanges {
        &self.ranges
    }

    /// The options.
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    /// The padded FFT grid.
    pub fn fft_dim(&self) -> (usize, usize) {
        self.conv.fft_dim()
    }

    /// Fresh buffers for one thread.
    pub fn scratch(&self) -> RenderScratch {
        let (nfc, nr) = self.conv.factor_lens();
        let m = self.options.mixture.len();
        RenderScratch {
            work: self.conv.new_work(),
            spec: self.conv.new_spectrum(),
            tmp: self.conv.new_spectrum(),
            airy: Array2::zeros((self.max_kd, self.max_kd)),
            motion: Array2::zeros((self.max_mv, self.max_mv)),
            profile: vec![0.0; self.max_gk],
            col_f: vec![vec![0.0; nfc]; m],
            row_f: vec![vec![0.0; nr]; m],
            dv: Array2::zeros((self.max_kd + self.max_mv - 1, self.max_kd + self.max_mv - 1)),
            normals: Array2::zeros((self.h, self.w)),
            normals_for: None,
            normals_pad: Array2::zeros((0, 0)),
            fft_dim: self.conv.fft_dim(),
            image_dim: (self.h, self.w),
        }
    }

    /// A scratch made by a renderer of another plan is refused: its buffers may be of other
    /// sizes (two image sizes can share a grid, so the grid alone does not tell).
    fn check_scratch(&self, s: &RenderScratch) -> Result<()> {
        if s.fft_dim != self.conv.fft_dim()
            || s.image_dim != (self.h, self.w)
            || s.normals.dim() != (self.h, self.w)
            || s.airy.nrows() < self.max_kd
            || s.motion.nrows() < self.max_mv
            || s.profile.len() < self.max_gk
            || s.col_f.len() != self.options.mixture.len()
        {
            return Err(DegradeError::ShapeMismatch {
                what: "render scratch (made by another renderer): its image size",
                expected: (self.h, self.w),
                got: s.image_dim,
            });
        }
        Ok(())
    }

    fn check(&self, p: &DgmnParams, model: Model) -> Result<Option<usize>> {
        p.validate()?;
        if p.kd > self.max_kd {
            return Err(DegradeError::KernelTooLarge {
                name: "kd",
                size: p.kd,
                max: self.max_kd,
            });
        }
        if p.gk > self.max_gk {
            return Err(DegradeError::KernelTooLarge {
                name: "gk",
                size: p.gk,
                max: self.max_gk,
            });
        }
        if model.has_motion() {
            let n = motion_kernel_size(p.kv, p.theta, self.options.motion)?;
            if n > self.max_mv {
                return Err(DegradeError::KernelTooLarge {
                    name: "kv",
                    size: n,
                    max: self.max_mv,
                });
            }
            Ok(Some(n))
        } else {
            Ok(None)
        }
    }

    /// Render `params` under `model` into `out` (image size): the blur of
    /// eq. 2, then the model's noise for `noise_seed` (`None` = noise-free,
    /// only clipped to `[0, 1]`).
    ///
    /// # Errors
    /// Invalid parameters (by name), kernels beyond the planned ranges,
    /// scratch of another renderer, wrong output shape.
    pub fn render(
        &self,
        params: &DgmnParams,
        model: Model,
        noise_seed: Option<u64>,
        scratch: &mut RenderScratch,
        out: &mut Array2<f32>,
    ) -> Result<()> {
        let noise = self.options.noise_for(model);
        self.render_with_noise(params, model, noise_seed.map(|s| (noise, s)), scratch, out)
    }

    /// [`Renderer::render`] with an explicit noise model (or none).
    ///
    /// # Errors
    /// As [`Renderer::render`]; invalid noise σ.
    pub fn render_with_noise(
        &self,
        params: &DgmnParams,
        model: Model,
        noise: Option<(NoiseModel, u64)>,
        scratch: &mut RenderScratch,
        out: &mut Array2<f32>,
    ) -> Result<()> {
        self.blur_into(params, model, scratch, out)?;
        match noise {
            Some((n, seed)) => self.add_noise(n, seed, scratch, out),
            None => {
                out.mapv_inplace(|v| v.clamp(0.0, 1.0));
                Ok(())
            }
        }
    }

    /// Replace the noise texture, reusing the plans: for callers that try several textures
    /// on the same blurred images (`dgmn-camera`'s noise loop). The normals `scratch` keeps
    /// are keyed by seed and texture, so they are drawn again for the new texture.
    ///
    /// # Errors
    /// An invalid texture; scratch of another renderer.
    pub fn set_texture(
        &mut self,
        texture: NoiseTexture,
        scratch: &mut RenderScratch,
    ) -> Result<()> {
        texture.validate()?;
        self.check_scratch(scratch)?;
        self.options.texture = texture;
        Ok(())
    }

    /// Add `noise` for `seed` and the texture's coding to a noise-free blurred image `out`
    /// (from [`Renderer::blur_into`]) in place, then clip to `[0, 1]`: the last stages of
    /// [`Renderer::render_with_noise`], for callers that blur once and try several noises.
    ///
    /// # Errors
    /// Invalid noise σ; scratch of another renderer; `out` of another shape.
    pub fn add_noise(
        &self,
        noise: NoiseModel,
        seed: u64,
        scratch: &mut RenderScratch,
        out: &mut Array2<f32>,
    ) -> Result<()> {
        self.check_scratch(scratch)?;
        if out.dim() != (self.h, self.w) {
            return Err(DegradeError::ShapeMismatch {
                what: "blurred image",
                expected: (self.h, self.w),
                got: out.dim(),
            });
        }
        match noise {
            NoiseModel::None => NoiseModel::None.apply(out.view_mut(), 0),
            n => {
                // The normals of the last seed and texture are kept: fits with common
                // random numbers draw them once.
                let texture = &self.options.texture;
                if !matches!(&scratch.normals_for, Some((s, t)) if *s == seed && t == texture) {
                    match &self.options.texture {
                        NoiseTexture::Kernel { size, taps } => fill_textured_normals(
                            scratch.normals.view_mut(),
                            seed,
                            *size,
                            taps,
                            &mut scratch.normals_pad,
                        ),
                        NoiseTexture::Jpeg { pre_kernel, .. } if !pre_kernel.is_empty() => {
                            let size = (pre_kernel.len() as f64).sqrt().round() as usize;
                            fill_textured_normals(
                                scratch.normals.view_mut(),
                                seed,
                                size,
                                pre_kernel,
                                &mut scratch.normals_pad,
                            )
                        }
                        _ => fill_standard_normals(scratch.normals.view_mut(), seed),
                    }
                    scratch.normals_for = Some((seed, texture.clone()));
                }
                n.apply_with_normals(out.view_mut(), scratch.normals.view())?;
                apply_coding(out.view_mut(), &self.options.texture)
            }
        }
    }

    /// The noise-free blurred image `I_m` (not clipped).
    ///
    /// # Errors
    /// As [`Renderer::render`].
    pub fn blur_into(
        &self,
        p: &DgmnParams,
        model: Model,
        s: &mut RenderScratch,
        out: &mut Array2<f32>,
    ) -> Result<()> {
        let mv = self.check(p, model)?;
        if out.dim() != (self.h, self.w) {
            return Err(DegradeError::ShapeMismatch {
                what: "output image",
                expected: (self.h, self.w),
                got: out.dim(),
            });
        }
        self.check_scratch(s)?;
        // Diffraction.
        let airy = s
            .airy
            .slice_axis_mut(Axis(0), Slice::from(0..p.kd))
            .slice_axis_move(Axis(1), Slice::from(0..p.kd));
        fill_airy(airy, p.na, p.ks, &self.options.airy())?;
        let airy = s
            .airy
            .slice_axis(Axis(0), Slice::from(0..p.kd))
            .slice_axis_move(Axis(1), Slice::from(0..p.kd));
        // Motion: compose with D spatially when V is sparse (a thin line:
        // ~3 k_v non-zeros), else multiply spectra.
        match mv {
            None => self.conv.kernel_spectrum(airy, &mut s.work, &mut s.spec)?,
            Some(n) => {
                let mot = s
                    .motion
                    .slice_axis_mut(Axis(0), Slice::from(0..n))
                    .slice_axis_move(Axis(1), Slice::from(0..n));
                fill_motion(mot, p.kv, p.theta, self.options.motion)?;
                // The band of rows and columns that holds the line (centred): the rest of
                // the square is zero and is left out, so the kernel fits the grid planned
                // axis by axis.
                let c = n / 2;
                let (mut nnz, mut hr, mut hc) = (0usize, 0usize, 0usize);
                let square = s
                    .motion
                    .slice_axis(Axis(0), Slice::from(0..n))
                    .slice_axis_move(Axis(1), Slice::from(0..n));
                for ((i, j), v) in square.indexed_iter() {
                    if *v != 0.0 {
                        nnz += 1;
                        hr = hr.max(i.abs_diff(c));
                        hc = hc.max(j.abs_diff(c));
                    }
                }
                let (mr, mc) = (2 * hr + 1, 2 * hc + 1);
                if mr > self.max_mv_band.0 || mc > self.max_mv_band.1 {
                    return Err(DegradeError::MotionBandTooLarge {
                        kv: p.kv,
                        theta: p.theta,
                        rows: mr,
                        cols: mc,
                        max_rows: self.max_mv_band.0,
                        max_cols: self.max_mv_band.1,
                        theta_lo: self.ranges.theta[0],
                        theta_hi: self.ranges.theta[1],
                    });
                }
                let mot = s
                    .motion
                    .slice_axis(Axis(0), Slice::from(c - hr..c + hr + 1))
                    .slice_axis_move(Axis(1), Slice::from(c - hc..c + hc + 1));
                if nnz * p.kd * p.kd <= SPARSE_COMPOSE_MAX_MACS {
                    let (m_r, m_c) = (p.kd + mr - 1, p.kd + mc - 1);
                    let dv =
                        s.dv.slice_axis_mut(Axis(0), Slice::from(0..m_r))
                            .slice_axis_move(Axis(1), Slice::from(0..m_c));
                    convolve_sparse_into(airy, mot, dv)?;
                    let dv =
                        s.dv.slice_axis(Axis(0), Slice::from(0..m_r))
                            .slice_axis_move(Axis(1), Slice::from(0..m_c));
                    self.conv.kernel_spectrum(dv, &mut s.work, &mut s.spec)?;
                } else {
                    self.conv.kernel_spectrum(airy, &mut s.work, &mut s.spec)?;
                    self.conv.kernel_spectrum(mot, &mut s.work, &mut s.tmp)?;
                    s.spec.mul_assign(&s.tmp)?;
                }
            }
        }
        // Gaussian mixture: separable, spectrum from 1-D factors.
        let mix = &self.options.mixture;
        let prof = &mut s.profile[..p.gk];
        for (m, &scale) in mix.scales().iter().enumerate() {
            gaussian_profile_into(prof, p.gs * scale)?;
            self.conv
                .profile_factors(prof, &mut s.work, &mut s.col_f[m], &mut s.row_f[m])?;
        }
        let empty: &[f32] = &[];
        let mut terms: [(f32, &[f32], &[f32]); 16] = [(0.0, empty, empty); 16];
        for (m, &wt) in mix.weights().iter().enumerate() {
            terms[m] = (wt as f32, &s.col_f[m], &s.row_f[m]);
        }
        s.spec
            .mul_product_separable(&self.ideal_spec, &terms[..mix.len()])?;
        self.conv
            .inverse(&mut s.spec, &mut s.work, out.view_mut())?;
        Ok(())
    }

    /// The diffraction, defocus and (if the model has it) motion kernels.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn psf_parts(&self, p: &DgmnParams, model: Model) -> Result<PsfParts> {
        psf_parts(p, model, &self.options)
    }

    /// The composite PSF `V * (Σ α_m G_m) * D` (full size), for comparing
    /// fitted and true blurs.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn psf(&self, p: &DgmnParams, model: Model) -> Result<Kernel> {
        psf(p, model, &self.options)
    }
}

/// Check that every parameter set of `ranges` has a resolvable Airy
/// pattern at the options' wavelength: the worst case is the largest `na`
/// with the largest `ks`.
///
/// # Errors
/// [`DegradeError::RangesAllow`] wrapping the optics error.
pub fn check_ranges_resolvable(ranges: &ParamRanges, options: &RenderOptions) -> Result<()> {
    dgmn_optics::check_airy_resolved(ranges.na[1], ranges.ks[1], options.wavelength_um).map_err(
        |e| DegradeError::RangesAllow {
            what: format!(
                "na = {} with ks = {}",
                dgmn_optics::num(ranges.na[1]),
                dgmn_optics::num(ranges.ks[1])
            ),
            cause: Box::new(e.into()),
        },
    )
}

/// The kernels of `p` under `model` with `options` (allocating).
///
/// # Errors
/// Invalid parameters; kernels whose memory (estimated first) is above
/// [`budget::MAX_WORKING_BYTES`].
pub fn psf_parts(p: &DgmnParams, model: Model, options: &RenderOptions) -> Result<PsfParts> {
    p.validate()?;
    dgmn_optics::check_airy_resolved(p.na, p.ks, options.wavelength_um)?;
    let mv = if model.has_motion() {
        Some(motion_kernel_size(p.kv, p.theta, options.motion)?)
    } else {
        None
    };
    budget::check_bytes(
        || {
            format!(
                "the kernels kd = {}, gk = {} and their composite",
                p.kd, p.gk
            )
        },
        budget::psf_bytes(p.kd, p.gk, mv),
    )?;
    Ok(PsfParts {
        diffraction: airy_kernel_with(p.na, p.kd, p.ks, &options.airy())?,
        defocus: defocus_kernel(p.gk, p.gs, &options.mixture)?,
        motion: if model.has_motion() {
            Some(motion_kernel(p.kv, p.theta, options.motion)?)
        } else {
            None
        },
    })
}

/// The composite PSF of `p` under `model` (full linear convolution of the
/// parts).
///
/// # Errors
/// Invalid parameters.
pub fn psf(p: &DgmnParams, model: Model, options: &RenderOptions) -> Result<Kernel> {
    let parts = psf_parts(p, model, options)?;
    Ok(match &parts.motion {
        Some(v) => compose(&[&parts.diffraction, &parts.defocus, v]),
        None => compose(&[&parts.diffraction, &parts.defocus]),
    })
}

/// The ranges [`degrade`] plans its renderer for: Table 3 widened to
/// contain `p`, with kernel capacities exactly those `p` needs (no motion
/// capacity without motion blur). A renderer planned with
/// [`Renderer::planned`] for these ranges renders bit for bit what
/// [`degrade`] returns (the Python `dgmn.Renderer` relies on it). `na` and
/// `ks` are `p`'s own (they do not change the plan), so that the planning
/// checks of the Airy pattern judge these parameters, not Table 3's corner.
pub fn planning_ranges(p: &DgmnParams, model: Model) -> ParamRanges {
    let mut ranges = ParamRanges::table3().including(p);
    ranges.na = [p.na, p.na];
    ranges.ks = [p.ks, p.ks];
    ranges.kd[1] = p.kd;
    ranges.gk[1] = p.gk;
    ranges.kd[0] = ranges.kd[0].min(p.kd);
    ranges.gk[0] = ranges.gk[0].min(p.gk);
    ranges.kv = if model.has_motion() {
        [p.kv.min(ranges.kv[0]), p.kv]
    } else {
        [0.0, 0.0]
    };
    ranges
}

/// One-off convenience (allocating, plans a renderer for exactly these
/// parameters): degrade `ideal` with `p` under `model`; `seed = None` for
/// noise-free.
///
/// # Errors
/// As [`Renderer::new`] and [`Renderer::render`].
pub fn degrade(
    ideal: ArrayView2<'_, f32>,
    p: &DgmnParams,
    model: Model,
    options: &RenderOptions,
    seed: Option<u64>,
) -> Result<Array2<f32>> {
    p.validate()?;
    dgmn_optics::check_airy_resolved(p.na, p.ks, options.wavelength_um)?;
    let ranges = planning_ranges(p, model);
    let r = Renderer::new(ideal, &ranges, options.clone())?;
    let mut s = r.scratch();
    let mut out = Array2::zeros(r.dim());
    r.render(p, model, seed, &mut s, &mut out)?;
    Ok(out)
}
