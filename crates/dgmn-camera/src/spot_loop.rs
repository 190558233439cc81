//! The bright spot, closed in loop on renders of the record (what `dgmn synth --camera` draws).
//!
//! The fit measures the spot's profile in bins of the elliptical radius and fits the sharp
//! model through a Gaussian of the camera's blur ([`dgmn_droplet::spot`]). The bins average
//! over a spot that is neither exactly that ellipse nor centred on it, so the measured profile
//! is softer than the spot, and a render of the model — blurred by the fitted PSF, whose tails
//! the Gaussian lacks — is softer still: on the InkJetDroplet frames the fits' own renders had
//! 35–60 % of the photographs' clipped spot pixels and twice their pixels just below the clip.
//!
//! The loop renders the record's own scene as the camera samples are rendered (the scene of
//! [`CameraModel::scene`] with no spread in size, shape or level; its light unclipped, degraded
//! by the record's blur, sensor noise and texture, then clipped), counts the pixels inside the
//! main drop that reach the photograph's two levels ([`BrightCounts`]: the clip and the spot's
//! half height), and chooses on a grid the spot's level scale `s_l` (on `level − τ_d`) and
//! size scale `s_r` (on both ratios) whose counts are nearest the photograph's: the sum of
//! `ln((n_render + 1) / (n_photo + 1))²` over the two levels, averaged over
//! [`SPOT_LOOP_SEEDS`] noise seeds. The grid contains `(1, 1)`, so the loop never keeps a
//! spot whose counts are further from the photograph's than the fit's.
//!
//! **The flank.** Two counts fix a spot's size and level, not how its light falls off into
//! the dark ring: on the InkJetDroplet frames the camera samples' spots reached 2–3 px further
//! out than the photographs' at 12–20 grey levels (a Gaussian-like fitted profile, β ≈ 2–3,
//! clipped far above the sensor's white), and their interiors held 0.41 of the drop's pixels
//! at 8–12 grey levels against the photographs' 0.51. Where the report counts the spot's
//! **foot** too (`BrightCounts::foot_px`: pixels above [`dgmn_droplet::spot::FOOT_FRACTION`]
//! of the way from the dark level to the top, within ρ ≤ 0.8), its term joins the error and
//! the profile's exponent β joins the search, scaled by [`SHAPE_SCALES`]: a coarse level ×
//! size grid at each shape, then the full grid at the best shape. The fitted spot stays a
//! candidate, so the loop still never leaves the counts further from the photograph's.

use dgmn_degrade::{RenderOptions, Renderer};
use dgmn_droplet::SpotModel;
use dgmn_droplet::spot::{BRIGHT_CLIP_LEVEL, BrightCounts, Ellipse, count_bright, count_foot};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::model::Bandwidths;
use crate::{CameraError, CameraModel, PhotoRecord};

/// Level scales tried (on `level − τ_d`).
pub const LEVEL_SCALES: [f64; 10] = [0.9, 1.0, 1.1, 1.2, 1.35, 1.5, 1.7, 1.9, 2.2, 2.5];
/// Size scales tried (on both semi-axis ratios).
pub const SIZE_SCALES: [f64; 7] = [0.8, 0.87, 0.93, 1.0, 1.07, 1.14, 1.22];
/// Scales of the profile's exponent β tried where the foot is counted (the first pass).
pub const SHAPE_SCALES: [f64; 6] = [0.8, 1.0, 1.25, 1.6, 2.0, 2.5];
/// The first pass's coarse grid: these of [`LEVEL_SCALES`] and [`SIZE_SCALES`].
const COARSE_LEVELS: [usize; 5] = [0, 2, 4, 6, 8];
const COARSE_SIZES: [usize; 4] = [0, 2, 4, 6];
/// Noise seeds per grid point.
pub const SPOT_LOOP_SEEDS: u64 = 2;
/// Photographs with fewer pixels at the half level than this are left as fitted.
pub const MIN_HALF_PX: usize = 12;

/// What the loop did (`camera.toml`, each record's `spot_calibration`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpotCalibration {
    /// The photograph's counts.
    pub photo: BrightCounts,
    /// The render's `[half_px, clip_px]` with the fitted spot.
    pub before: [f64; 2],
    /// The same with the kept spot.
    pub after: [f64; 2],
    /// The render's foot count with the fitted spot, where the photograph's was counted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub foot_before: Option<f64>,
    /// The same with the kept spot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub foot_after: Option<f64>,
    /// The level scale kept.
    pub level_scale: f64,
    /// The size scale kept.
    pub size_scale: f64,
    /// The scale of the profile's exponent kept (1 where the foot was not counted).
    #[serde(default = "one")]
    pub shape_scale: f64,
    /// The loop's error with the fitted spot and with the kept one.
    pub error_before: f64,
    /// See `error_before`.
    pub error_after: f64,
}

/// The record's own scenes (one per noise seed, drawn once) and one renderer planned once for
/// its blur: a trial spot only changes the scenes' spot and the renderer's ideal.
pub(crate) struct OwnRenders {
    scenes: Vec<(dgmn_droplet::SharpScene, Ellipse, u64)>,
    renderer: Renderer,
    scratch: dgmn_degrade::RenderScratch,
    light: Array2<f32>,
    out: Array2<f32>,
}

impl OwnRenders {
    pub(crate) fn new(rec: &PhotoRecord) -> Result<Self, CameraError> {
        let side = rec.roi[2].max(rec.roi[3]).max(64);
        let mut model = CameraModel::from_records(vec![rec.clone()])?;
        model.bandwidths = Bandwidths::NONE;
        let scenes = (0..SPOT_LOOP_SEEDS)
            .map(|k| {
                let seed = 0x5907_1009 + k;
                let (scene, info) = model.scene(0, seed, side)?;
                let drop = Ellipse {
                    cx: info.cx,
                    cy: info.cy,
                    ..rec.main
                };
                Ok((scene, drop, seed))
            })
            .collect::<Result<Vec<_>, CameraError>>()?;
        let options = RenderOptions {
            noise: Some(rec.noise),
            texture: rec.texture.clone(),
            ..RenderOptions::default()
        };
        let light = Array2::zeros((side, side));
        let renderer = Renderer::new(
            light.view(),
            &dgmn_degrade::planning_ranges(&rec.params, rec.model),
            options,
        )
        .map_err(|e| loop_err(rec, e))?;
        let scratch = renderer.scratch();
        Ok(Self {
            scenes,
            renderer,
            scratch,
            out: light.clone(),
            light,
        })
    }

    /// The record's scenes, one per noise seed.
    pub(crate) fn scenes(&self) -> impl Iterator<Item = &dgmn_droplet::SharpScene> {
        self.scenes.iter().map(|(s, _, _)| s)
    }

    /// Change every scene by `set`, render it and call `f` on the render (unclipped), the
    /// scene's light before the camera, the main drop's ellipse and the scene.
    pub(crate) fn render_with(
        &mut self,
        rec: &PhotoRecord,
        set: impl Fn(&mut dgmn_droplet::SharpScene),
        mut f: impl FnMut(&Array2<f32>, &Array2<f32>, &Ellipse, &dgmn_droplet::SharpScene),
    ) -> Result<(), CameraError> {
        for (scene, drop, seed) in &mut self.scenes {
            set(scene);
            scene
                .render_radiance_into(&mut self.light)
                .map_err(|e| loop_err(rec, e))?;
            self.renderer
                .set_ideal(self.light.view(), &mut self.scratch)
                .and_then(|()| {
                    self.renderer.render(
                        &rec.params,
                        rec.model,
                        Some(*seed),
                        &mut self.scratch,
                        &mut self.out,
                    )
                })
                .map_err(|e| loop_err(rec, e))?;
            f(&self.out, &self.light, drop, scene);
        }
        Ok(())
    }

    /// Each scene blurred by the record's PSF, before its noise (not clipped), with the
    /// scene's noise seed: for loops that try several noises on the same scenes
    /// ([`crate::noise_loop`]) with [`OwnRenders::add_noise`].
    pub(crate) fn blurred(
        &mut self,
        rec: &PhotoRecord,
    ) -> Result<Vec<(Array2<f32>, u64)>, CameraError> {
        let mut out = Vec::with_capacity(self.scenes.len());
        for (scene, _, seed) in &self.scenes {
            scene
                .render_radiance_into(&mut self.light)
                .map_err(|e| loop_err(rec, e))?;
            let mut img = Array2::zeros(self.light.dim());
            self.renderer
                .set_ideal(self.light.view(), &mut self.scratch)
                .and_then(|()| {
                    self.renderer
                        .blur_into(&rec.params, rec.model, &mut self.scratch, &mut img)
                })
                .map_err(|e| loop_err(rec, e))?;
            out.push((img, *seed));
        }
        Ok(out)
    }

    /// `noise` with `texture`'s coding on a copy of a blurred image of
    /// [`OwnRenders::blurred`], clipped to `[0, 1]`: what [`OwnRenders::render_with`] renders
    /// for a record with that noise and texture.
    pub(crate) fn add_noise(
        &mut self,
        rec: &PhotoRecord,
        blurred: &Array2<f32>,
        noise: dgmn_degrade::NoiseModel,
        texture: &dgmn_degrade::NoiseTexture,
        seed: u64,
    ) -> Result<Array2<f32>, CameraError> {
        if &self.renderer.options().texture != texture {
            self.renderer
                .set_texture(texture.clone(), &mut self.scratch)
                .map_err(|e| loop_err(rec, e))?;
        }
        let mut out = blurred.clone();
        self.renderer
            .add_noise(noise, seed, &mut self.scratch, &mut out)
            .map_err(|e| loop_err(rec, e))?;
        Ok(out)
    }

    /// The mean `[half_px, clip_px, foot_px]` of renders with `spot` (see the module docs;
    /// the foot 0 without a `foot` level).
    fn counts(
        &mut self,
        rec: &PhotoRecord,
        spot: SpotModel,
        levels: [f32; 2],
        foot: Option<f32>,
    ) -> Result<[f64; 3], CameraError> {
        let mut sum = [0.0f64; 3];
        self.render_with(
            rec,
            |s| s.spot = Some(spot),
            |out, _, drop, _| {
                // Counted at levels ≤ 1, so values above the clip need no clamping.
                let (n, _) = count_bright(out, drop, levels);
                sum[0] += n[0] as f64;
                sum[1] += n[1] as f64;
                if let Some(l) = foot {
                    sum[2] += count_foot(out, drop, l) as f64;
                }
            },
        )?;
        Ok(sum.map(|s| s / SPOT_LOOP_SEEDS as f64))
    }
}

fn loop_err(rec: &PhotoRecord, e: impl std::fmt::Display) -> CameraError {
    CameraError::Record {
        name: rec.name.clone(),
        reason: format!("spot loop: {e}"),
    }
}

fn one() -> f64 {
    1.0
}

/// The loop's error of a render's counts: the foot's term where the photograph's foot was
/// counted.
fn loop_error(render: [f64; 3], photo: &BrightCounts) -> f64 {
    let e = |r: f64, p: usize| ((r + 1.0) / (p as f64 + 1.0)).ln().powi(2);
    let foot = match (photo.foot_level, photo.foot_px) {
        (Some(_), Some(n)) => e(render[2], n),
        _ => 0.0,
    };
    e(render[0], photo.half_px) + e(render[1], photo.clip_px) + foot
}

/// Close the loop on `rec`'s spot against the photograph's `photo` counts (see the module
/// docs): `rec.spot` is replaced by the best spot of the grid and the calibration returned;
/// `None` (and `rec` unchanged) without a spot or with too small a spot in the photograph.
///
/// # Errors
/// A record that cannot be rendered.
pub fn calibrate_spot(
    rec: &mut PhotoRecord,
    photo: &BrightCounts,
) -> Result<Option<SpotCalibration>, CameraError> {
    let Some(fitted) = rec.spot else {
        return Ok(None);
    };
    if !rec.main_spot || photo.half_px < MIN_HALF_PX {
        return Ok(None);
    }
    let levels = [photo.half_level, BRIGHT_CLIP_LEVEL];
    let foot = photo.foot_level.filter(|_| photo.foot_px.is_some());
    let td = f64::from(rec.transmission);
    let scaled = |sl: f64, sr: f64, sb: f64| SpotModel {
        level: (td + (f64::from(fitted.level) - td) * sl) as f32,
        ratio_major: (fitted.ratio_major * sr).clamp(0.01, 0.99),
        ratio_minor: (fitted.ratio_minor * sr).clamp(0.01, 0.99),
        shape: (fitted.shape * sb).clamp(0.5, 20.0),
        ..fitted
    };
    let mut renders = OwnRenders::new(rec)?;
    let before = renders.counts(rec, fitted, levels, foot)?;
    let error_before = loop_error(before, photo);
    let mut best = (error_before, 1.0, 1.0, 1.0, before);
    let try_point = |renders: &mut OwnRenders,
                     best: &mut (f64, f64, f64, f64, [f64; 3]),
                     sl: f64,
                     sr: f64,
                     sb: f64|
     -> Result<(), CameraError> {
        if sl == 1.0 && sr == 1.0 && sb == 1.0 {
            return Ok(());
        }
        let counts = renders.counts(rec, scaled(sl, sr, sb), levels, foot)?;
        let e = loop_error(counts, photo);
        if e < best.0 {
            *best = (e, sl, sr, sb, counts);
        }
        Ok(())
    };
    // With the foot counted, the exponent first, on a coarse grid of level and size.
    let shape = if foot.is_some() {
        for &sb in &SHAPE_SCALES {
            for &i in &COARSE_LEVELS {
                for &j in &COARSE_SIZES {
                    try_point(&mut renders, &mut best, LEVEL_SCALES[i], SIZE_SCALES[j], sb)?;
                }
            }
        }
        best.3
    } else {
        1.0
    };
    for (i, &sl) in LEVEL_SCALES.iter().enumerate() {
        for (j, &sr) in SIZE_SCALES.iter().enumerate() {
            // The coarse pass rendered these already at every exponent.
            if foot.is_some() && COARSE_LEVELS.contains(&i) && COARSE_SIZES.contains(&j) {
                continue;
            }
            try_point(&mut renders, &mut best, sl, sr, shape)?;
        }
    }
    let (error_after, level_scale, size_scale, shape_scale, after) = best;
    rec.spot = Some(scaled(level_scale, size_scale, shape_scale));
    Ok(Some(SpotCalibration {
        photo: *photo,
        before: [before[0], before[1]],
        after: [after[0], after[1]],
        foot_before: foot.map(|_| before[2]),
        foot_after: foot.map(|_| after[2]),
        level_scale,
        size_scale,
        shape_scale,
        error_before,
        error_after,
    }))
}
