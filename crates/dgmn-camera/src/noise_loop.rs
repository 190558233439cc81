//! The noise's texture, closed in loop on renders of the record (what `dgmn synth --camera`
//! draws).
//!
//! A JPEG camera's noise is the sensor's noise coded by the camera's quantisation table. The
//! fit codes white sensor noise with the file's own table, adds an isotropic Gaussian kernel
//! before the coding when that alone falls short of the photograph's lag-1 correlation by more
//! than `dgmn_fit::texture::PRE_KERNEL_THRESHOLD`, and calibrates the sensor's noise level
//! function so that the coded σ matches. On the InkJetDroplet frames that leaves the texture
//! off in the two directions apart: the renders' horizontal correlation is ≈ 0.01 above the
//! photographs' and the vertical one ≈ 0.01 below. Small as that is, the frames' noise is so
//! alike from frame to frame that a classifier on the noise features told camera samples from
//! photographs with AUC 0.85 (grouped), against 0.32 for photographs of other frames.
//!
//! The loop measures the renders as the fit measured the photograph: on the background far
//! from the drops (`dgmn_measure::background_noise`, the fit report's `scene.noise`). Over the
//! whole window the photograph's unmodelled structure near the drop (its halo, dust) reads as
//! correlated noise: a first version of the loop that matched the whole window's correlation
//! overshot the background's by 0.014–0.018. The loop solves for the sensor's correlation
//! before coding, the separable kernel [`separable_pre_kernel`]`(t_x, t_y)`, which can differ
//! along rows and columns (demosaicing, crosstalk, a line-wise readout), and a scale `s` of
//! the sensor's σ (`a`, `b` by `s²`), so that the renders' horizontal and vertical lag-1
//! correlations and their noise σ are the photograph's. Each of the three responds to all
//! three (coding removes more of a weaker noise and decorrelates what it keeps), so the loop
//! takes Gauss–Newton steps with a forward-difference Jacobian, on common noise seeds
//! (`spot_loop::SPOT_LOOP_SEEDS`) so that the response is smooth. The best point seen is kept, the
//! fit's own among them: the loop never leaves a record further from its photograph, by the
//! error `((Δρ_h)² + (Δρ_v)² + (Δ ln σ)²) / 0.01²`; it stops after [`NOISE_LOOP_STEPS`]
//! steps or once that error is below [`NOISE_LOOP_TOLERANCE`]. On the eight InkJetDroplet
//! frames it takes that error from 0.4–22 to 0.00–0.70 (at most four steps; taps 0.00–0.03
//! along rows, 0.01–0.04 along columns, σ scaled by 0.95–1.01).
//!
//! The scenes are blurred once per record (`OwnRenders::blurred`); each trial only draws the
//! noise and codes it (`dgmn_degrade::Renderer::add_noise`), where the first version rebuilt
//! the renderer and blurred the scenes again for every trial.
//!
//! Only JPEG textures take part: a kernel texture is made from the photograph's own
//! autocorrelation, and white noise has none to match.

use dgmn_degrade::texture::separable_pre_kernel;
use dgmn_degrade::{NoiseModel, NoiseTexture};
use dgmn_measure::{BackgroundNoise, background_noise};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::spot_loop::OwnRenders;
use crate::{CameraError, PhotoRecord};

/// Gauss–Newton steps of the loop.
pub const NOISE_LOOP_STEPS: usize = 4;
/// The scale of the loop's error: a correlation off by this, or σ off by this fraction, adds 1.
pub const NOISE_LOOP_SCALE: f64 = 0.01;
/// The largest neighbour weight of the kernel before coding.
pub const MAX_PRE_TAP: f64 = 0.8;
/// The loop stops once its best error is below this: residuals of 0.005 in all (the
/// frame-to-frame spread of the correlations is 0.01–0.02).
pub const NOISE_LOOP_TOLERANCE: f64 = 0.25;

/// The photograph's or a render's noise, as the loop compares them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoiseTarget {
    /// `ρ(0, 1)`, between horizontal neighbours.
    pub horizontal: f64,
    /// `ρ(1, 0)`, between vertical neighbours.
    pub vertical: f64,
    /// The background noise σ.
    pub sigma: f64,
}

impl NoiseTarget {
    /// The target of a background measurement (the fit report's `scene.noise`).
    pub fn of(n: &BackgroundNoise) -> Self {
        NoiseTarget {
            horizontal: n.horizontal,
            vertical: n.vertical,
            sigma: n.sigma,
        }
    }

    /// `(Δρ_h, Δρ_v, Δ ln σ)` against `photo`.
    fn residual(&self, photo: &NoiseTarget) -> [f64; 3] {
        [
            self.horizontal - photo.horizontal,
            self.vertical - photo.vertical,
            (self.sigma / photo.sigma).ln(),
        ]
    }

    pub(crate) fn error(&self, photo: &NoiseTarget) -> f64 {
        self.residual(photo).iter().map(|r| r * r).sum::<f64>() / NOISE_LOOP_SCALE.powi(2)
    }
}

/// What the loop did (`camera.toml`, each record's `texture_calibration`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TextureCalibration {
    /// The photograph's noise.
    pub photo: NoiseTarget,
    /// The renders' with the fitted texture and noise.
    pub before: NoiseTarget,
    /// The renders' with the kept ones.
    pub after: NoiseTarget,
    /// The kept kernel's neighbour weights `[t_x, t_y]` ([`separable_pre_kernel`]).
    pub pre_taps: [f64; 2],
    /// The kept scale of the sensor's σ.
    pub sigma_scale: f64,
    /// The loop's error before and after.
    pub error_before: f64,
    /// See `error_before`.
    pub error_after: f64,
}

/// The fitted pre-kernel's neighbour weights, read back: `(t, t)` for an isotropic Gaussian
/// kernel of odd side, `(0, 0)` for none or one of another shape.
fn fitted_taps(pre_kernel: &[f32]) -> [f64; 2] {
    let side = (pre_kernel.len() as f64).sqrt().round() as usize;
    if side < 3 || side * side != pre_kernel.len() || side % 2 == 0 {
        return [0.0, 0.0];
    }
    let c = side / 2;
    let centre = f64::from(pre_kernel[c * side + c]);
    if centre <= 0.0 {
        return [0.0, 0.0];
    }
    let tx = f64::from(pre_kernel[c * side + c + 1]) / centre;
    let ty = f64::from(pre_kernel[(c + 1) * side + c]) / centre;
    [tx.clamp(0.0, MAX_PRE_TAP), ty.clamp(0.0, MAX_PRE_TAP)]
}

/// The camera's kernel before coding from its records' JPEG textures: the separable kernel of
/// the median neighbour weights ([`separable_pre_kernel`]; a record's fitted isotropic kernel
/// counts with equal weights, one without a kernel with none); empty when those are zero.
pub fn pooled_pre_kernel(records: &[PhotoRecord]) -> Vec<f32> {
    let taps: Vec<[f64; 2]> = records
        .iter()
        .filter_map(|r| match &r.texture {
            NoiseTexture::Jpeg { pre_kernel, .. } => Some(fitted_taps(pre_kernel)),
            _ => None,
        })
        .collect();
    let median = |k: usize| {
        let mut v: Vec<f64> = taps.iter().map(|t| t[k]).collect();
        v.sort_by(f64::total_cmp);
        match v.len() {
            0 => 0.0,
            n if n % 2 == 1 => v[n / 2],
            n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
        }
    };
    let (tx, ty) = (median(0), median(1));
    if tx == 0.0 && ty == 0.0 {
        Vec::new()
    } else {
        separable_pre_kernel(tx, ty)
    }
}

/// `noise` with its σ scaled by `s` (`a`, `b` of a Poisson–Gaussian noise by `s²`).
fn scaled(noise: NoiseModel, s: f64) -> NoiseModel {
    let s2 = s * s;
    match noise {
        NoiseModel::None => NoiseModel::None,
        NoiseModel::Fixed { sigma } => NoiseModel::Fixed { sigma: sigma * s },
        NoiseModel::IntensityDependent {
            sigma_min,
            sigma_max,
        } => NoiseModel::IntensityDependent {
            sigma_min: sigma_min * s,
            sigma_max: sigma_max * s,
        },
        NoiseModel::PoissonGaussian { a, b } => NoiseModel::PoissonGaussian {
            a: a * s2,
            b: b * s2,
        },
    }
}

/// The pre-kernel of taps `[t_x, t_y]` (none at `(0, 0)`).
fn pre_kernel_of(taps: [f64; 2]) -> Vec<f32> {
    if taps == [0.0, 0.0] {
        Vec::new()
    } else {
        separable_pre_kernel(taps[0], taps[1])
    }
}

/// The record's scenes blurred once, and its noise and coding tried on them.
struct NoiseRenders {
    renders: OwnRenders,
    blurred: Vec<(Array2<f32>, u64)>,
    /// The fitted texture, its kernel's taps and the fitted noise.
    texture: NoiseTexture,
    taps: [f64; 2],
    base: NoiseModel,
}

impl NoiseRenders {
    /// The renders' mean noise at `x = (t_x, t_y, ln s)`; `None` when a render's noise cannot
    /// be measured.
    fn measure(
        &mut self,
        rec: &PhotoRecord,
        x: [f64; 3],
    ) -> Result<Option<NoiseTarget>, CameraError> {
        // At the fitted taps the fitted kernel itself (an isotropic one is not separable).
        let mut texture = self.texture.clone();
        if let NoiseTexture::Jpeg { pre_kernel, .. } = &mut texture
            && [x[0], x[1]] != self.taps
        {
            *pre_kernel = pre_kernel_of([x[0], x[1]]);
        }
        let noise = scaled(self.base, x[2].exp());
        let outs = self
            .blurred
            .iter()
            .map(|(img, seed)| self.renders.add_noise(rec, img, noise, &texture, *seed))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(mean_background(&outs))
    }
}

/// The mean background noise of `renders` (`dgmn_measure::background_noise`, as the fit
/// report's `scene.noise`); `None` when one of them has none to measure.
pub(crate) fn mean_background(renders: &[Array2<f32>]) -> Option<NoiseTarget> {
    let mut sum = [0.0f64; 3];
    for out in renders {
        match background_noise(out) {
            Ok(Some(n)) if n.sigma > 0.0 => {
                sum[0] += n.horizontal;
                sum[1] += n.vertical;
                sum[2] += n.sigma;
            }
            _ => return None,
        }
    }
    let n = renders.len() as f64;
    Some(NoiseTarget {
        horizontal: sum[0] / n,
        vertical: sum[1] / n,
        sigma: sum[2] / n,
    })
}

/// Solve the 3 × 3 system `j · x = r` (Gaussian elimination with partial pivoting); `None`
/// when it is singular.
fn solve3(mut j: [[f64; 3]; 3], mut r: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let p = (col..3).max_by(|&a, &b| j[a][col].abs().total_cmp(&j[b][col].abs()))?;
        if j[p][col].abs() < 1e-12 {
            return None;
        }
        j.swap(col, p);
        r.swap(col, p);
        for row in col + 1..3 {
            let f = j[row][col] / j[col][col];
            for k in col..3 {
                j[row][k] -= f * j[col][k];
            }
            r[row] -= f * r[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..3).rev() {
        let s: f64 = (row + 1..3).map(|k| j[row][k] * x[k]).sum();
        x[row] = (r[row] - s) / j[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Close the loop on `rec`'s noise texture against the photograph's `photo` noise (see the
/// module docs): `rec.texture`'s pre-kernel and `rec.noise` are replaced by the best point
/// the loop saw and the calibration returned; `None` (and `rec` unchanged) for a texture that
/// is not JPEG coding or renders whose noise cannot be measured.
///
/// # Errors
/// A record that cannot be rendered.
pub fn calibrate_texture(
    rec: &mut PhotoRecord,
    photo: &NoiseTarget,
) -> Result<Option<TextureCalibration>, CameraError> {
    let NoiseTexture::Jpeg { pre_kernel, .. } = &rec.texture else {
        return Ok(None);
    };
    if !(photo.sigma > 0.0 && photo.horizontal.is_finite() && photo.vertical.is_finite()) {
        return Ok(None);
    }
    let start_taps = fitted_taps(pre_kernel);
    let mut renders = OwnRenders::new(rec)?;
    let blurred = renders.blurred(rec)?;
    let mut nr = NoiseRenders {
        renders,
        blurred,
        texture: rec.texture.clone(),
        taps: start_taps,
        base: rec.noise,
    };
    // x = (t_x, t_y, ln s); the fitted record is the start (its own kernel and σ).
    let start = [start_taps[0], start_taps[1], 0.0];
    let Some(before) = nr.measure(rec, start)? else {
        return Ok(None);
    };
    let error_before = before.error(photo);
    let mut best = (error_before, start, before);
    let (mut x, mut at) = (start, before);
    const DT: f64 = 0.04;
    const DLS: f64 = 0.03;
    for _ in 0..NOISE_LOOP_STEPS {
        if best.0 < NOISE_LOOP_TOLERANCE {
            break;
        }
        let r0 = at.residual(photo);
        let mut jac = [[0.0; 3]; 3];
        for (k, h) in [DT, DT, DLS].into_iter().enumerate() {
            let mut xk = x;
            // Step inward at the upper bound.
            let h = if k < 2 && xk[k] + h > MAX_PRE_TAP {
                -h
            } else {
                h
            };
            xk[k] += h;
            let Some(m) = nr.measure(rec, xk)? else {
                return Ok(None);
            };
            let rk = m.residual(photo);
            for (row, jr) in jac.iter_mut().enumerate() {
                jr[k] = (rk[row] - r0[row]) / h;
            }
            let e = m.error(photo);
            if e < best.0 {
                best = (e, xk, m);
            }
        }
        let Some(dx) = solve3(jac, r0.map(|v| -v)) else {
            break;
        };
        // A trust region: at most 0.15 in a tap and 15 % in σ per step.
        let mut next = x;
        next[0] = (x[0] + dx[0].clamp(-0.15, 0.15)).clamp(0.0, MAX_PRE_TAP);
        next[1] = (x[1] + dx[1].clamp(-0.15, 0.15)).clamp(0.0, MAX_PRE_TAP);
        next[2] = x[2] + dx[2].clamp(-0.15, 0.15);
        let Some(m) = nr.measure(rec, next)? else {
            return Ok(None);
        };
        let e = m.error(photo);
        if e < best.0 {
            best = (e, next, m);
        }
        x = next;
        at = m;
    }
    let (error_after, xb, after) = best;
    if xb == start {
        // Nothing nearer: the fitted kernel and noise stand, bit for bit.
        return Ok(Some(TextureCalibration {
            photo: *photo,
            before,
            after: before,
            pre_taps: start_taps,
            sigma_scale: 1.0,
            error_before,
            error_after: error_before,
        }));
    }
    if let NoiseTexture::Jpeg { pre_kernel, .. } = &mut rec.texture
        && [xb[0], xb[1]] != start_taps
    {
        *pre_kernel = pre_kernel_of([xb[0], xb[1]]);
    }
    rec.noise = scaled(rec.noise, xb[2].exp());
    Ok(Some(TextureCalibration {
        photo: *photo,
        before,
        after,
        pre_taps: [xb[0], xb[1]],
        sigma_scale: xb[2].exp(),
        error_before,
        error_after,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve3_solves_a_known_system() {
        let j = [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]];
        let x = [1.0, -2.0, 0.5];
        let r = [0, 1, 2].map(|i| (0..3).map(|k| j[i][k] * x[k]).sum::<f64>());
        let got = solve3(j, r).unwrap();
        for k in 0..3 {
            assert!((got[k] - x[k]).abs() < 1e-12, "{got:?}");
        }
        assert!(
            solve3(
                [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]],
                [1.0; 3]
            )
            .is_none()
        );
    }

    #[test]
    fn the_fitted_isotropic_kernel_reads_back_as_equal_taps() {
        let k = separable_pre_kernel(0.3, 0.3);
        let t = fitted_taps(&k);
        assert!(
            (t[0] - 0.3).abs() < 1e-6 && (t[1] - 0.3).abs() < 1e-6,
            "{t:?}"
        );
        assert_eq!(fitted_taps(&[]), [0.0, 0.0]);
    }
}
