//! The drops' transmission, closed in loop on renders of the record (what `dgmn synth
//! --camera` draws).
//!
//! The fit's `τ_d` is the 5 % quantile of the photograph's smoothed dark core
//! (`dgmn_droplet::SegmentOptions::droplet_quantile`): a blurred small drop's core is never
//! darker than its true level, so a low quantile is right there. A large sharp drop's core is
//! its level plus noise, and its 5 % quantile is dark by the noise's reach: on the
//! InkJetDroplet frames the fits' renders put the interior 3–12 % below the photographs', and
//! camera samples showed three times the photographs' pixels in the darkest bins.
//!
//! The loop measures the photograph's interior as the fit's report records it
//! ([`CoreLevel`]: the trimmed mean of the pixel values in the annulus `ρ ∈ [0.6, 0.85]` of the main drop's
//! ellipse, clear of the spot and of the outline's blur), renders the record's own scene as the
//! spot loop does (its blur, noise, texture; [`SPOT_LOOP_SEEDS`] seeds), measures the renders
//! the same way, and solves for the `τ_d` whose renders match: the interior is affine in `τ_d`
//! (`τ = τ_d (1 − w) + level · w` under a linear blur; the noise and the coding only add
//! spread), so two renders give the line and a third checks the answer. The answer is kept
//! only if it is nearer the photograph than the fitted `τ_d`, and only within a factor of two
//! of it. A record whose blur moves the annulus's level by more than [`BLUR_TOLERANCE`] of the
//! sharp light's is left as fitted: its interior lies within the outline's blur.

use dgmn_droplet::CoreLevel;
use dgmn_droplet::spot::{CORE_MIN_PX, core_level};
use serde::{Deserialize, Serialize};

use crate::spot_loop::{OwnRenders, SPOT_LOOP_SEEDS};
use crate::{CameraError, PhotoRecord};

/// The loop runs only where the renders' interior is within this fraction of the sharp
/// light's: where the annulus lies clear of the outline's blur. Within the blur the level is
/// the PSF's as much as the drop's (the paper's blurred X1–X9), and the fit's 5 % quantile,
/// right for a blurred drop, stands.
pub const BLUR_TOLERANCE: f32 = 0.05;

/// What the loop did (`camera.toml`, each record's `transmission_calibration`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TransmissionCalibration {
    /// The photograph's interior.
    pub photo: CoreLevel,
    /// The fitted `τ_d`.
    pub fitted: f32,
    /// The `τ_d` kept.
    pub kept: f32,
    /// The renders' interior level with the fitted `τ_d`.
    pub before: f32,
    /// The same with the kept one.
    pub after: f32,
}

/// The renders' mean interior level with `tau_d`, and the sharp light's; `None` when a
/// render's drop has no interior.
fn render_core(
    renders: &mut OwnRenders,
    rec: &PhotoRecord,
    tau_d: f32,
) -> Result<Option<(f32, f32)>, CameraError> {
    let (mut sum, mut sharp) = (0.0f64, 0.0f64);
    let mut all = true;
    renders.render_with(
        rec,
        |s| s.transmission = tau_d,
        |out, light, drop, _| match (core_level(out, drop), core_level(light, drop)) {
            (Some(c), Some(l)) => {
                sum += f64::from(c.level);
                sharp += f64::from(l.level);
            }
            _ => all = false,
        },
    )?;
    let n = SPOT_LOOP_SEEDS as f64;
    Ok(all.then(|| ((sum / n) as f32, (sharp / n) as f32)))
}

/// Close the loop on `rec`'s transmission against the photograph's interior `photo` (see the
/// module docs): `rec.transmission` is replaced by the solved `τ_d` when that is nearer, and
/// the calibration returned; `None` (and `rec` unchanged) for an interior of too few pixels in
/// the photograph or in the renders, an interior within the blur, or a render that does not
/// respond to `τ_d`.
///
/// # Errors
/// A record that cannot be rendered.
pub fn calibrate_transmission(
    rec: &mut PhotoRecord,
    photo: &CoreLevel,
) -> Result<Option<TransmissionCalibration>, CameraError> {
    if photo.px < CORE_MIN_PX || !(photo.level.is_finite() && photo.level > 0.0) {
        return Ok(None);
    }
    let fitted = rec.transmission;
    let mut renders = OwnRenders::new(rec)?;
    let Some((m0, sharp)) = render_core(&mut renders, rec, fitted)? else {
        return Ok(None);
    };
    // Clear of the blur: the camera leaves the annulus's level as the sharp scene's.
    if ((m0 / sharp.max(1e-9)) - 1.0).abs() > BLUR_TOLERANCE {
        return Ok(None);
    }
    // A second point on the line, toward the photograph.
    let t1 = if photo.level > m0 {
        fitted * 1.2
    } else {
        fitted * 0.8
    };
    let Some((m1, _)) = render_core(&mut renders, rec, t1)? else {
        return Ok(None);
    };
    let slope = (m1 - m0) / (t1 - fitted);
    if !(slope.is_finite() && slope > 0.0) {
        return Ok(None);
    }
    let solved = (fitted + (photo.level - m0) / slope)
        .clamp(0.5 * fitted, 2.0 * fitted)
        .clamp(1e-4, 0.95);
    let Some((m, _)) = render_core(&mut renders, rec, solved)? else {
        return Ok(None);
    };
    let (kept, after) = if (m - photo.level).abs() < (m0 - photo.level).abs() {
        (solved, m)
    } else {
        (fitted, m0)
    };
    rec.transmission = kept;
    Ok(Some(TransmissionCalibration {
        photo: *photo,
        fitted,
        kept,
        before: m0,
        after,
    }))
}
