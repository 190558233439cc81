//! The realism report: how a synthetic image compares with a photograph on statistics that no
//! fitting metric optimises.
//!
//! * **Background noise σ**, real and synthetic, by [`estimate_noise`] over the background
//!   (pixels farther than `3 + 2 ×` the edge width from any droplet, less when that leaves
//!   fewer than 3000 pixels), and their ratio; the
//!   **noise level functions** of both over the whole frame; the **lag-1 and lag-2
//!   correlation** of the background noise ([`crate::texture`]; white DGMN noise has 0, a
//!   JPEG photograph's lag 1 is ≈ 0.5).
//! * **Edge width** (10–90 %) across the outline, real and synthetic, measured at the same
//!   outline points of the photograph's sharp scene ([`crate::edges`]), and their ratio; the
//!   median edge profiles of both.
//! * **Low-pass structure error**: both images smoothed with a Gaussian of σ =
//!   `lowpass_sigma` (2 px: it removes ~90 % of white pixel noise but keeps the droplet's
//!   shape, edge, spot, rim and the backlight), the RMS difference over the droplet's region
//!   (its bounding box grown by half its size on every side, clipped to the frame) divided by
//!   the droplet's contrast (median backlight − droplet level). 0 = the same picture; a
//!   droplet misplaced by its own size gives about 1. The whole-frame value is reported too.
//!
//! The noise statistics use the same estimator that sets up a camera fit; the estimator is
//! validated on images with known noise (see `tests/noise.rs`), so a ratio of 1 says that the
//! render chain (noise model, clipping, quantisation) reproduces the measured noise, not that
//! the estimator is right. The edge and structure statistics are independent of both the
//! estimator and the fitting metric.

use crate::edges::{EdgeFrame, EdgeOptions, EdgeStats, edge_frame, edge_stats};
use crate::noise::{NoiseEstimate, NoiseOptions, estimate_noise};
use crate::texture::{NoiseCorrelation, estimate_correlation};
use crate::{MeasureError, Result, check_image};
use dgmn_droplet::{IdealFromReal, SegmentOptions, gaussian_smooth, ideal_from_real};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// Options of the realism report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealismOptions {
    /// σ (px) of the smoothing before the structure error (default 2).
    pub lowpass_sigma: f64,
    /// Noise estimation.
    pub noise: NoiseOptions,
    /// Edge measurements.
    pub edges: EdgeOptions,
}

impl Default for RealismOptions {
    fn default() -> Self {
        Self {
            lowpass_sigma: 2.0,
            noise: NoiseOptions::default(),
            edges: EdgeOptions::default(),
        }
    }
}

/// The statistics of one image.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageStats {
    /// Noise σ over the background.
    pub background_sigma: f64,
    /// Lag-1 correlation of the background noise (mean of horizontal and vertical neighbours,
    /// [`crate::texture`]; the first-difference estimate of [`NoiseEstimate`] when the
    /// background is too small for it).
    pub noise_correlation: f64,
    /// Lag-2 correlation of the background noise (mean of `ρ(0, 2)` and `ρ(2, 0)`), when it
    /// could be measured.
    #[serde(default)]
    pub noise_lag2: Option<f64>,
    /// The background noise's autocorrelation at lags up to 2 px, when it could be measured.
    #[serde(default)]
    pub noise_texture: Option<NoiseCorrelation>,
    /// The noise level function over the whole frame.
    pub nlf: NoiseEstimate,
    /// Edge measurements at the photograph's outline.
    pub edge: EdgeStats,
}

/// The realism report of a synthetic image against a photograph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealismReport {
    /// The photograph.
    pub real: ImageStats,
    /// The synthetic image.
    pub synthetic: ImageStats,
    /// Synthetic / real background noise σ (1 = the same).
    pub noise_ratio: f64,
    /// Synthetic / real 10–90 % edge width (1 = the same).
    pub edge_width_ratio: f64,
    /// Low-pass structure error over the droplet region, relative to the contrast.
    pub lowpass_error: f64,
    /// The same over the whole frame.
    pub lowpass_error_frame: f64,
    /// Droplet contrast used (median backlight − droplet level).
    pub contrast: f64,
    /// σ of the low-pass smoothing (px).
    pub lowpass_sigma: f64,
    /// The droplet region `[row0, col0, row1, col1)` of the structure error.
    pub region: [usize; 4],
}

/// The background region of a scene: farther than `3 + k × edge width` px from any droplet,
/// with the largest `k` of 2, 1.5, 1, 0.5, 0 that leaves at least 3000 pixels (a heavily
/// blurred droplet in a small frame leaves little background far from it).
fn background_region(scene: &IdealFromReal, edge_width: f64) -> Array2<bool> {
    let w = if edge_width.is_finite() {
        edge_width
    } else {
        5.0
    };
    let (h, wd) = scene.mask.dim();
    let need = 3000.min(h * wd / 4);
    let dist = dgmn_droplet::distance_to_mask(&scene.mask);
    let mut last = None;
    for k in [2.0, 1.5, 1.0, 0.5, 0.0] {
        let margin = (3.0 + k * w) as f32;
        let region = dist.mapv(|d| d > margin);
        if region.iter().filter(|v| **v).count() >= need {
            return region;
        }
        last = Some(region);
    }
    last.unwrap_or_else(|| Array2::from_elem((h, wd), true))
}

/// The droplet region of a scene: the bounding box of all kept droplets grown by half its
/// size on every side.
fn droplet_region(scene: &IdealFromReal) -> [usize; 4] {
    let (h, w) = scene.mask.dim();
    let mut bb = [usize::MAX, usize::MAX, 0, 0];
    for c in &scene.components {
        bb[0] = bb[0].min(c.bbox[0]);
        bb[1] = bb[1].min(c.bbox[1]);
        bb[2] = bb[2].max(c.bbox[2]);
        bb[3] = bb[3].max(c.bbox[3]);
    }
    if bb[0] == usize::MAX {
        return [0, 0, h, w];
    }
    let (gh, gw) = ((bb[2] - bb[0]).div_ceil(2), (bb[3] - bb[1]).div_ceil(2));
    [
        bb[0].saturating_sub(gh),
        bb[1].saturating_sub(gw),
        (bb[2] + gh).min(h),
        (bb[3] + gw).min(w),
    ]
}

/// RMS of the difference of `a` and `b` after smoothing with σ (px), over `region`, divided by
/// `contrast`.
///
/// # Errors
/// Images of different sizes, an empty region, a non-positive contrast.
pub fn lowpass_error(
    a: &Array2<f32>,
    b: &Array2<f32>,
    sigma: f64,
    region: [usize; 4],
    contrast: f64,
) -> Result<f64> {
    if a.dim() != b.dim() {
        return Err(MeasureError::ShapeMismatch {
            what: "synthetic image",
            got: b.dim(),
            expected: a.dim(),
        });
    }
    let [r0, c0, r1, c1] = region;
    if r1 <= r0 || c1 <= c0 || r1 > a.nrows() || c1 > a.ncols() {
        return Err(MeasureError::InvalidOption {
            name: "region",
            reason: format!("{region:?} in a {:?} image", a.dim()),
        });
    }
    if !(contrast.is_finite() && contrast > 0.0) {
        return Err(MeasureError::InvalidOption {
            name: "contrast",
            reason: format!("{contrast} (must be > 0)"),
        });
    }
    // The kernel of the smoothing grows with σ: one wider than the image only
    // takes its mean (and at 1e308 its length would overflow).
    let side = a.nrows().max(a.ncols()) as f64;
    if !(sigma.is_finite() && sigma > 0.0 && sigma <= side) {
        return Err(MeasureError::InvalidOption {
            name: "lowpass_sigma",
            reason: format!("{sigma} (must be > 0 and at most the image's larger side, {side} px)"),
        });
    }
    let (sa, sb) = (gaussian_smooth(a, sigma), gaussian_smooth(b, sigma));
    let mut s = 0.0;
    for r in r0..r1 {
        for c in c0..c1 {
            s += (f64::from(sa[[r, c]]) - f64::from(sb[[r, c]])).powi(2);
        }
    }
    Ok((s / ((r1 - r0) * (c1 - c0)) as f64).sqrt() / contrast)
}

fn image_stats(
    img: &Array2<f32>,
    frame: &EdgeFrame,
    background: &Array2<bool>,
    opts: &RealismOptions,
) -> Result<ImageStats> {
    let bg = estimate_noise(img, Some(background), &opts.noise)?;
    let nlf = estimate_noise(img, None, &opts.noise)?;
    let texture = estimate_correlation(img, Some(background), &bg, &opts.noise).ok();
    Ok(ImageStats {
        background_sigma: bg.sigma,
        noise_correlation: texture.as_ref().map_or(bg.lag1_correlation, |t| t.lag1),
        noise_lag2: texture.as_ref().map(|t| t.lag2),
        noise_texture: texture,
        nlf,
        edge: edge_stats(img, frame)?,
    })
}

/// Compare `synthetic` with the photograph `real` whose sharp scene is `scene` (from
/// [`ideal_from_real`] on `real`).
///
/// # Errors
/// Images of different sizes or with non-finite values, too little background or outline to
/// measure.
pub fn compare(
    real: &Array2<f32>,
    synthetic: &Array2<f32>,
    scene: &IdealFromReal,
    opts: &RealismOptions,
) -> Result<RealismReport> {
    check_image(real, "real image")?;
    check_image(synthetic, "synthetic image")?;
    if real.dim() != synthetic.dim() || real.dim() != scene.mask.dim() {
        return Err(MeasureError::ShapeMismatch {
            what: "synthetic image",
            got: synthetic.dim(),
            expected: real.dim(),
        });
    }
    let frame = edge_frame(scene, &opts.edges)?;
    let real_edges = edge_stats(real, &frame)?;
    let background = background_region(scene, real_edges.width_px);
    let r = image_stats(real, &frame, &background, opts)?;
    let s = image_stats(synthetic, &frame, &background, opts)?;
    let contrast = f64::from(scene.background) * (1.0 - f64::from(scene.transmission));
    let region = droplet_region(scene);
    let (h, w) = real.dim();
    Ok(RealismReport {
        noise_ratio: s.background_sigma / r.background_sigma,
        edge_width_ratio: s.edge.width_px / r.edge.width_px,
        lowpass_error: lowpass_error(real, synthetic, opts.lowpass_sigma, region, contrast)?,
        lowpass_error_frame: lowpass_error(
            real,
            synthetic,
            opts.lowpass_sigma,
            [0, 0, h, w],
            contrast,
        )?,
        contrast,
        lowpass_sigma: opts.lowpass_sigma,
        region,
        real: r,
        synthetic: s,
    })
}

/// [`compare`] for any pair: the photograph's scene is derived with `segment` options.
///
/// # Errors
/// As [`compare`], and a photograph in which no droplet can be segmented.
pub fn compare_images(
    real: &Array2<f32>,
    synthetic: &Array2<f32>,
    segment: &SegmentOptions,
    opts: &RealismOptions,
) -> Result<(RealismReport, IdealFromReal)> {
    check_image(real, "real image")?;
    let scene = ideal_from_real(real, segment)?;
    Ok((compare(real, synthetic, &scene, opts)?, scene))
}
