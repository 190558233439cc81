//! The profile across the outline, closed in loop on renders of the record (what `dgmn synth
//! --camera` draws).
//!
//! A flat drop blurred by a symmetric PSF crosses its outline symmetrically. The InkJetDroplet
//! frames do not: just inside the outline the drop lets through half again its interior's
//! light (1–4 px), and just outside a thin bright halo stands 2–3 % over the backlight
//! (3–6 px out), nearer the outline than the fit's rim ring, which is measured only beyond the
//! outline's blur (from 1.5 edge widths out). Both lie within the blur, so they are not read
//! off the photograph but found in loop.
//!
//! The fit's report records the photograph's profile across the main drop's outline
//! ([`EdgeProfile`]: the interquartile mean of `I/B` in 1-px bins of the signed distance, from 8 px inside to
//! 12 px outside). The loop renders the record's own scene as the spot loop does, measures each
//! render the same way (its own backlight, the same threshold ratio), and moves the scene's
//! sharp profile by the difference — a Van Cittert iteration: the inner rim's excess over
//! `τ_d` at the bins inside, the rim ring's excess at the bins outside (beyond 12 px the
//! fitted ring is kept), by `GAIN` × (photograph − render) per bin, smoothed by `[1 2 1]/4` on
//! each side of the outline apart, for `ITERATIONS` steps. The
//! step with the smallest RMS difference is kept; the fitted profile (no inner rim, the fitted
//! ring) is step 0, so the loop never keeps a profile further from the photograph's.

use dgmn_droplet::edge::edge_profile;
use dgmn_droplet::{EdgeProfile, rim_at};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::spot_loop::OwnRenders;
use crate::{CameraError, PhotoRecord};

/// The Van Cittert gain.
pub const GAIN: f32 = 0.7;
/// Steps of the iteration.
pub const ITERATIONS: usize = 8;

/// What the loop did (`camera.toml`, each record's `rim_calibration`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RimCalibration {
    /// The photograph's profile.
    pub photo: EdgeProfile,
    /// The renders' profile with the fitted scene.
    pub before: Vec<Option<f32>>,
    /// The same with the kept profile.
    pub after: Vec<Option<f32>>,
    /// RMS difference to the photograph's profile before and after.
    pub rms_before: f64,
    /// See `rms_before`.
    pub rms_after: f64,
    /// The step kept (0: the fitted profile).
    pub step: usize,
}

/// The sharp profile the loop moves: the inner rim at `0.5, 1.5, …` px inside, the ring at
/// `0.5, 1.5, …` px outside (then the fitted ring's points beyond).
#[derive(Debug, Clone)]
struct Profile {
    inner: Vec<f32>,
    outer: Vec<f32>,
    beyond: Vec<(f32, f32)>,
}

/// Table points at `0.5, 1.5, …` px for `values`.
fn nodes(values: &[f32]) -> impl Iterator<Item = (f32, f32)> + '_ {
    values.iter().enumerate().map(|(i, &v)| (i as f32 + 0.5, v))
}

impl Profile {
    fn inner_rim(&self) -> Vec<(f32, f32)> {
        if self.inner.iter().all(|&v| v == 0.0) {
            return Vec::new();
        }
        let end = (self.inner.len() as f32 + 0.5, 0.0);
        nodes(&self.inner).chain([end]).collect()
    }

    fn rim(&self) -> Vec<(f32, f32)> {
        nodes(&self.outer)
            .chain(self.beyond.iter().copied())
            .collect()
    }
}

/// Each scene's backlight alone (the field the renders are divided by).
fn fields(renders: &OwnRenders, rec: &PhotoRecord) -> Result<Vec<Array2<f32>>, CameraError> {
    renders
        .scenes()
        .map(|s| {
            let mut b = s.clone();
            b.bodies.clear();
            b.rim.clear();
            let mut out = Array2::zeros((s.height, s.width));
            b.render_radiance_into(&mut out)
                .map_err(|e| CameraError::Record {
                    name: rec.name.clone(),
                    reason: format!("rim loop: {e}"),
                })?;
            Ok(out)
        })
        .collect()
}

/// The renders' mean profile with `p`; a bin is `None` unless every render measured it.
fn render_profile(
    renders: &mut OwnRenders,
    rec: &PhotoRecord,
    fields: &[Array2<f32>],
    ratio: f32,
    p: &Profile,
) -> Result<Vec<Option<f32>>, CameraError> {
    let (inner, rim) = (p.inner_rim(), p.rim());
    let mut profiles: Vec<Option<EdgeProfile>> = Vec::new();
    let mut k = 0usize;
    renders.render_with(
        rec,
        |s| {
            s.inner_rim = inner.clone();
            s.rim = rim.clone();
        },
        |out, _, _, _| {
            profiles.push(edge_profile(out, &fields[k], ratio));
            k += 1;
        },
    )?;
    let n = profiles
        .first()
        .and_then(|p| p.as_ref())
        .map_or(0, |p| p.mean.len());
    Ok((0..n)
        .map(|i| {
            let mut s = 0.0f32;
            for p in &profiles {
                s += p.as_ref()?.mean.get(i).copied().flatten()?;
            }
            Some(s / profiles.len() as f32)
        })
        .collect())
}

fn rms(photo: &EdgeProfile, render: &[Option<f32>]) -> f64 {
    let (mut s, mut n) = (0.0f64, 0usize);
    for (p, r) in photo.mean.iter().zip(render) {
        if let (Some(p), Some(r)) = (p, r) {
            s += f64::from(p - r).powi(2);
            n += 1;
        }
    }
    if n == 0 {
        f64::INFINITY
    } else {
        (s / n as f64).sqrt()
    }
}

/// Close the loop on `rec`'s profile across the outline against the photograph's `photo` (see
/// the module docs): `rec.inner_rim` and `rec.rim` are replaced by the best step's and the
/// calibration returned; `None` (and `rec` unchanged) when the renders cannot be measured.
///
/// # Errors
/// A record that cannot be rendered.
pub fn calibrate_rim(
    rec: &mut PhotoRecord,
    photo: &EdgeProfile,
) -> Result<Option<RimCalibration>, CameraError> {
    let from = photo.from;
    let bins = photo.mean.len();
    if from >= 0 || from + bins as i32 <= 0 || photo.mean.iter().all(Option::is_none) {
        return Ok(None);
    }
    let n_in = (-from) as usize;
    let n_out = bins - n_in;
    let mut p = Profile {
        inner: vec![0.0; n_in],
        outer: (0..n_out)
            .map(|i| rim_at(&rec.rim, i as f32 + 0.5))
            .collect(),
        beyond: rec
            .rim
            .iter()
            .copied()
            .filter(|&(d, _)| d > n_out as f32 - 0.5)
            .collect(),
    };
    let mut renders = OwnRenders::new(rec)?;
    let fields = fields(&renders, rec)?;
    let ratio = photo.threshold_ratio;
    let tau_d = rec.transmission;
    let before = render_profile(&mut renders, rec, &fields, ratio, &p)?;
    let rms_before = rms(photo, &before);
    if !rms_before.is_finite() {
        return Ok(None);
    }
    let mut best = (rms_before, 0usize, p.clone(), before.clone());
    let mut current = before.clone();
    for step in 1..=ITERATIONS {
        // The update, smoothed by [1 2 1]/4 on each side of the outline apart: the blur
        // leaves the profile's finest detail undetermined, and unsmoothed steps would grow it
        // into rings of alternating sign.
        let raw: Vec<f32> = (0..bins)
            .map(|k| match (photo.mean[k], current[k]) {
                (Some(ph), Some(r)) => GAIN * (ph - r),
                _ => 0.0,
            })
            .collect();
        let side = |k: usize| k < n_in;
        let e: Vec<f32> = (0..bins)
            .map(|k| {
                let at = |j: usize| if side(j) == side(k) { raw[j] } else { raw[k] };
                let l = if k > 0 { at(k - 1) } else { raw[k] };
                let r = if k + 1 < bins { at(k + 1) } else { raw[k] };
                0.25 * l + 0.5 * raw[k] + 0.25 * r
            })
            .collect();
        for (k, &e) in e.iter().enumerate() {
            if k < n_in {
                // Bin k's centre is n_in − k − 0.5 px inside.
                let i = n_in - 1 - k;
                p.inner[i] = (p.inner[i] + e).clamp(-tau_d, 1.0 - tau_d);
            } else {
                let i = k - n_in;
                p.outer[i] = (p.outer[i] + e).clamp(-0.5, 0.5);
            }
        }
        current = render_profile(&mut renders, rec, &fields, ratio, &p)?;
        let e = rms(photo, &current);
        if e < best.0 {
            best = (e, step, p.clone(), current.clone());
        }
    }
    let (rms_after, step, kept, after) = best;
    if step > 0 {
        rec.inner_rim = kept.inner_rim();
        rec.rim = kept.rim();
    }
    Ok(Some(RimCalibration {
        photo: photo.clone(),
        before,
        after,
        rms_before,
        rms_after,
        step,
    }))
}
