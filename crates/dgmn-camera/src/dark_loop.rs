//! The noise in the drop's dark interior, closed in loop on renders of the record (what
//! `dgmn synth --camera` draws).
//!
//! The fit calibrates the sensor's noise level function `σ²(I) = a·I + b` bin by bin on its
//! own render of the photograph (`dgmn-fit`'s `calibrate` module): the fitted scene, whose dark
//! interior is the fit's ideal, not the camera's modelled drop. The camera's scene differs
//! there (its transmission is closed in loop afterwards, [`crate::core_loop`]), and the JPEG
//! coding removes a dark region's noise nonlinearly, so the intercept `b` the fit leaves does
//! not give the camera samples the photograph's dark noise. On the InkJetDroplet frames the
//! camera samples of one record (`b` = 3.2e-5) showed 0.84–1.02 grey levels of noise in the
//! drop's flat interior (lag-6 second differences), against its photograph's 0.61; across the
//! camera's samples the fitted intercept of the noise level function (`dgmn compare`'s
//! `nlf_b`) sat at 5.1e-6 where every photograph's crop measured 0 to 9e-7 (per-feature AUC
//! 0.81).
//!
//! The loop measures the renders as the fit measured the photograph
//! ([`dgmn_measure::estimate_noise`], lag 6), at the photograph's darkest well-filled bin below
//! [`DARK_MAX_LEVEL`] of the backlight (the drop's interior): `σ_p` at `I_p`. It moves the
//! sensor's variance at `I_p` by the factors [`DARK_FACTORS`]² while holding the variance at
//! the backlight level `L` (so the background's noise, which [`crate::noise_loop`] matched, is
//! kept): `a' = (V(L) − v') / (L − I_p)`, `b' = v' − a'·I_p`, and tries the line through 0
//! (`b' = 0`) as well. Points with `a' ≤ 0` or `b' < 0` are skipped. A negative intercept, a
//! pedestal (light in the signal that carries no noise: a black-level offset, flare; Foi et
//! al. 2008; `NoiseModel::PoissonGaussian` accepts one), is not taken: on four of the eight
//! InkJetDroplet frames the records with `b = 0` still rendered 19–61 % more noise in the
//! interior than their photographs, but taking their sensor's σ there down to 0.35–0.46× (with
//! a pedestal) lowered the renders' by only 6–19 %: that excess is the coding's artefacts at
//! the spot's soft flank, not sensor noise, and a pedestal would have stripped the interior of
//! its noise for it. It
//! searches by the interior's term `(ln(σ_r / σ_p) / DARK_SCALE)²` alone (a refinement by
//! `2^(±1/8)` about the best factor of the grid), over
//! [`crate::spot_loop::SPOT_LOOP_SEEDS`] common noise seeds, and keeps the best point only if
//! that term plus the noise loop's background error is below the record's own: the loop never
//! leaves the record further from its photograph by that error. (The background is measured
//! for the record's noise and the best point only: it is the costlier measurement, and the
//! held variance keeps it nearly still; a first version that measured it at every point made
//! `dgmn camera` of the eight frames take 56 s against 35 s.)
//!
//! Only Poisson–Gaussian noise takes part.

use dgmn_degrade::NoiseModel;
use dgmn_measure::{NoiseEstimate, NoiseOptions, estimate_noise};
use serde::{Deserialize, Serialize};

use crate::noise_loop::{NoiseTarget, mean_background};
use crate::spot_loop::OwnRenders;
use crate::{CameraError, PhotoRecord};

/// Factors tried on the sensor's σ at the interior's level, `2^(k/4)` for `k = −6 … 6` (1 =
/// the record's own noise); the best is refined by `2^(±1/8)`.
pub const DARK_FACTORS: [f64; 13] = [
    0.354, 0.42, 0.5, 0.595, 0.707, 0.841, 1.0, 1.189, 1.414, 1.682, 2.0, 2.378, 2.828,
];
/// The interior's bin lies below this fraction of the backlight level.
pub const DARK_MAX_LEVEL: f64 = 0.25;
/// Residuals the photograph's and a render's interior bin need.
pub const DARK_MIN_COUNT: usize = 200;
/// The scale of the interior's term: σ off by this fraction (in `ln`) adds 1.
pub const DARK_SCALE: f64 = 0.05;
/// A render's bin counts as the interior's within this of `I_p`.
const BIN_TOLERANCE: f64 = 0.03;

/// What the loop did (`camera.toml`, each record's `dark_noise_calibration`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DarkNoiseCalibration {
    /// The photograph's interior bin: its intensity `I_p`.
    pub intensity: f64,
    /// The photograph's σ there.
    pub photo_sigma: f64,
    /// The renders' σ there with the record's noise.
    pub sigma_before: f64,
    /// The same with the kept noise.
    pub sigma_after: f64,
    /// The sensor's `(a, b)` before.
    pub before: (f64, f64),
    /// The `(a, b)` kept.
    pub after: (f64, f64),
    /// The factor kept on the sensor's σ at `I_p`.
    pub factor: f64,
    /// The loop's error before (interior and background terms).
    pub error_before: f64,
    /// The same with the kept noise.
    pub error_after: f64,
}

/// The photograph's interior bin `(I_p, σ_p)`: its darkest bin of at least [`DARK_MIN_COUNT`]
/// residuals below [`DARK_MAX_LEVEL`] of the backlight level.
fn interior_bin(photo: &NoiseEstimate, backlight: f64) -> Option<(f64, f64)> {
    photo
        .bins
        .iter()
        .filter(|b| {
            b.count >= DARK_MIN_COUNT
                && b.sigma > 0.0
                && b.intensity > 0.0
                && b.intensity < DARK_MAX_LEVEL * backlight
        })
        .map(|b| (b.intensity, b.sigma))
        .next()
}

/// A render's σ at `i`: its nearest bin of enough residuals within [`BIN_TOLERANCE`].
fn render_sigma_at(e: &NoiseEstimate, i: f64) -> Option<f64> {
    e.bins
        .iter()
        .filter(|b| b.count >= DARK_MIN_COUNT && b.sigma > 0.0)
        .min_by(|x, y| (x.intensity - i).abs().total_cmp(&(y.intensity - i).abs()))
        .filter(|b| (b.intensity - i).abs() < BIN_TOLERANCE)
        .map(|b| b.sigma)
}

/// The sensor noise whose variance at `i_p` is `v` and at `level` is `v_bg`; `None` where that
/// needs `a ≤ 0` or `b < 0` (a pedestal, see the module docs).
fn through(i_p: f64, v: f64, level: f64, v_bg: f64) -> Option<(f64, f64)> {
    let a = (v_bg - v) / (level - i_p);
    let b = v - a * i_p;
    (a > 0.0 && a.is_finite() && b >= -1e-15).then_some((a, b.max(0.0)))
}

/// Close the loop on `rec`'s dark noise against the photograph's noise level function
/// `photo_nlf` and background noise `photo_bg` (see the module docs): `rec.noise` is replaced
/// by the best point and the calibration returned; `None` (and `rec` unchanged) for noise that
/// is not Poisson–Gaussian, a photograph without an interior bin, or renders whose interior or
/// background noise cannot be measured.
///
/// # Errors
/// A record that cannot be rendered.
pub fn calibrate_dark_noise(
    rec: &mut PhotoRecord,
    photo_nlf: &NoiseEstimate,
    photo_bg: &NoiseTarget,
) -> Result<Option<DarkNoiseCalibration>, CameraError> {
    let NoiseModel::PoissonGaussian { a, b } = rec.noise else {
        return Ok(None);
    };
    let level = f64::from(rec.backlight.level);
    let Some((i_p, s_p)) = interior_bin(photo_nlf, level) else {
        return Ok(None);
    };
    if !(level > i_p && photo_bg.sigma > 0.0) {
        return Ok(None);
    }
    let mut renders = OwnRenders::new(rec)?;
    let blurred = renders.blurred(rec)?;
    let texture = rec.texture.clone();
    let opts = NoiseOptions::default();
    // The renders' mean interior σ with sensor noise (a, b), and their background noise
    // when asked (the measurement of the whole scene, the costlier one).
    let mut measure = |ab: (f64, f64),
                       with_bg: bool|
     -> Result<Option<(f64, Option<NoiseTarget>)>, CameraError> {
        let noise = NoiseModel::PoissonGaussian { a: ab.0, b: ab.1 };
        let mut outs = Vec::with_capacity(blurred.len());
        let mut s = 0.0;
        for (img, seed) in &blurred {
            let out = renders.add_noise(rec, img, noise, &texture, *seed)?;
            let Some(si) = estimate_noise(&out, None, &opts)
                .ok()
                .and_then(|e| render_sigma_at(&e, i_p))
            else {
                return Ok(None);
            };
            s += si;
            outs.push(out);
        }
        let s = s / blurred.len() as f64;
        if !with_bg {
            return Ok(Some((s, None)));
        }
        Ok(mean_background(&outs).map(|bg| (s, Some(bg))))
    };
    let dark_term = |s: f64| (s / s_p).ln().powi(2) / DARK_SCALE.powi(2);
    let Some((s0, Some(bg0))) = measure((a, b), true)? else {
        return Ok(None);
    };
    let error_before = dark_term(s0) + bg0.error(photo_bg);
    let (v0, v_bg) = (a * i_p + b, a * level + b);
    // The search by the interior's term alone (the background's variance is held).
    let mut best = (dark_term(s0), 1.0, (a, b), s0);
    // The factors, the line through 0, then the best one's neighbours.
    let f_zero = (v_bg * i_p / level / v0).sqrt();
    let mut try_factor = |f: f64, best: &mut (f64, f64, (f64, f64), f64)| {
        if f == 1.0 || !f.is_finite() {
            return Ok(());
        }
        let Some(ab) = through(i_p, v0 * f * f, level, v_bg) else {
            return Ok(());
        };
        if let Some((s, _)) = measure(ab, false)? {
            let e = dark_term(s);
            if e < best.0 {
                *best = (e, f, ab, s);
            }
        }
        Ok::<(), CameraError>(())
    };
    for f in DARK_FACTORS.into_iter().chain([f_zero]) {
        try_factor(f, &mut best)?;
    }
    let coarse = best.1;
    for k in [-1.0, 1.0] {
        try_factor(coarse * 2f64.powf(k / 8.0), &mut best)?;
    }
    // Kept only if nearer by both terms together.
    if best.1 != 1.0 {
        let total = match measure(best.2, true)? {
            Some((_, Some(bg))) => best.0 + bg.error(photo_bg),
            _ => f64::INFINITY,
        };
        best = if total < error_before {
            (total, best.1, best.2, best.3)
        } else {
            (error_before, 1.0, (a, b), s0)
        };
    } else {
        best.0 = error_before;
    }
    let (error_after, factor, after, sigma_after) = best;
    rec.noise = NoiseModel::PoissonGaussian {
        a: after.0,
        b: after.1,
    };
    Ok(Some(DarkNoiseCalibration {
        intensity: i_p,
        photo_sigma: s_p,
        sigma_before: s0,
        sigma_after,
        before: (a, b),
        after,
        factor,
        error_before,
        error_after,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_through_two_variances_holds_both() {
        let (a, b) = through(0.04, 1e-5, 0.6, 1e-4).unwrap();
        assert!(b > 0.0 && (a * 0.04 + b - 1e-5).abs() < 1e-15);
        assert!((a * 0.6 + b - 1e-4).abs() < 1e-15);
        // Less variance in the dark than the line through 0 gives: a pedestal, not taken.
        assert!(through(0.04, 3e-6, 0.6, 1e-4).is_none());
        // The line through 0 itself.
        let (_, b) = through(0.04, 1e-4 * 0.04 / 0.6, 0.6, 1e-4).unwrap();
        assert!(b.abs() < 1e-15);
    }
}
