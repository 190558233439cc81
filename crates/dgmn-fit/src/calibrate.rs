//! Closed-loop calibration of the sensor noise after the fit.
//!
//! A measured Poisson–Gaussian noise level function (NLF) is the photograph's, seen through
//! everything that came after the sensor: the camera's JPEG coding, its demosaicing, the
//! clipping at black. [`crate::texture`] inverts the coding's noise gain from a flat field at
//! one level, which leaves the synthetic image's NLF a few per cent off the photograph's, and
//! off by more in the dark drop interior (on the InkJetDroplet frames the fitted renders' slope
//! `a` came out 3–7 % low, and their dark σ up to 14 % high).
//!
//! The calibration closes the loop on the render itself. With the fitted parameters, it renders
//! the scene with the current sensor NLF `(a, b)` and a noise seed of its own
//! ([`CALIBRATION_SEED_MIX`], so that the fit's `synthetic.png`, which uses the fit's seed,
//! stays a check on a realisation the calibration never saw), measures [`CALIBRATION_REALISATIONS`] renders with the same
//! estimator as the photograph ([`dgmn_measure::estimate_noise`]), and compares the two bin by
//! bin: at each photograph bin `k` of at least [`MIN_BIN_COUNT`] residuals, `r_k = σ_photo(I_k) /
//! σ_render(I_k)` (the renders' bins interpolated linearly in intensity, averaged over the
//! realisations). The sensor σ at `I_k`
//! is multiplied by `r_k` and `(a, b)` is refitted to the corrected points
//! ([`dgmn_measure::noise::fit_poisson_gaussian`]). [`CALIBRATION_ROUNDS`] rounds are made and
//! the round with the smallest error — the count-weighted root mean square of `ln r_k` — is
//! kept, so the calibration never makes the match worse than the fit left it.

use crate::error::FitError;
use crate::job::PreparedFit;
use dgmn_degrade::{DgmnParams, NoiseModel};
use dgmn_measure::noise::{NlfBin, fit_poisson_gaussian};
use dgmn_measure::{NoiseEstimate, NoiseOptions, estimate_noise};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// Rounds of render → measure → correct.
pub const CALIBRATION_ROUNDS: usize = 3;
/// Noise realisations rendered per round (seeds `fit seed ^ CALIBRATION_SEED_MIX + k`).
pub const CALIBRATION_REALISATIONS: usize = 3;
/// Bins of fewer residuals (in the photograph or the render) are not compared.
pub const MIN_BIN_COUNT: usize = 200;
/// The calibration renders use the fit's noise seed XOR this constant (`"calib"`).
pub const CALIBRATION_SEED_MIX: u64 = 0x0063_616c_6962;

/// What the calibration did (`report.json`, `camera.noise_calibration`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseCalibration {
    /// The sensor NLF `(a, b)` the fit rendered with.
    pub before: (f64, f64),
    /// The sensor NLF kept (equal to `before` when no round improved the match).
    pub after: (f64, f64),
    /// RMS of `ln(σ_photo / σ_render)` over the compared bins, with `before`.
    pub error_before: f64,
    /// The same with `after`.
    pub error_after: f64,
    /// Photograph bins compared.
    pub bins: usize,
    /// Rounds made.
    pub rounds: usize,
    /// The fit's score with `before` and with `after` (the fitted parameters, the fit's own
    /// noise seed).
    pub score_before: f64,
    /// See `score_before`.
    pub score_after: f64,
}

/// The render's σ at intensity `i`, its bins interpolated linearly (`None` beyond its bins by
/// more than 0.02).
fn sigma_at(rb: &[&NlfBin], i: f64) -> Option<f64> {
    match rb {
        [] => None,
        [only] => ((only.intensity - i).abs() < 0.02).then_some(only.sigma),
        _ => {
            let j = rb.partition_point(|b| b.intensity < i);
            if j == 0 {
                ((rb[0].intensity - i) < 0.02).then_some(rb[0].sigma)
            } else if j == rb.len() {
                ((i - rb[j - 1].intensity) < 0.02).then_some(rb[j - 1].sigma)
            } else {
                let (l, h) = (rb[j - 1], rb[j]);
                let t = (i - l.intensity) / (h.intensity - l.intensity).max(1e-12);
                Some(l.sigma + t * (h.sigma - l.sigma))
            }
        }
    }
}

/// Compared bins: `(intensity, σ_photo / σ_render, photo residuals)`.
type Ratios = Vec<(f64, f64, usize)>;

/// The count-weighted RMS of `ln(σ_photo / σ_render)` and the per-bin `(intensity, ratio,
/// weight)`, over the photograph's bins that every render's bins cover (`σ_render` is the mean
/// over the renders: several noise realisations, so that one realisation's luck in a small dark
/// region is not calibrated in).
fn compare_bins(photo: &NoiseEstimate, renders: &[NoiseEstimate]) -> (f64, Ratios) {
    let rbs: Vec<Vec<&NlfBin>> = renders
        .iter()
        .map(|r| {
            r.bins
                .iter()
                .filter(|b| b.count >= MIN_BIN_COUNT && b.sigma > 0.0)
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    for p in photo
        .bins
        .iter()
        .filter(|b| b.count >= MIN_BIN_COUNT && b.sigma > 0.0)
    {
        let sigmas: Option<Vec<f64>> = rbs.iter().map(|rb| sigma_at(rb, p.intensity)).collect();
        let Some(sigmas) = sigmas.filter(|v| !v.is_empty()) else {
            continue;
        };
        let s = sigmas.iter().sum::<f64>() / sigmas.len() as f64;
        if s > 0.0 {
            out.push((p.intensity, p.sigma / s, p.count));
        }
    }
    let w: f64 = out.iter().map(|o| o.2 as f64).sum();
    let err = if w > 0.0 {
        (out.iter()
            .map(|o| o.2 as f64 * o.1.ln().powi(2))
            .sum::<f64>()
            / w)
            .sqrt()
    } else {
        f64::NAN
    };
    (err, out)
}

fn render(
    prep: &PreparedFit,
    params: &DgmnParams,
    noise: NoiseModel,
    seed: u64,
) -> Result<Array2<f32>, FitError> {
    let f = prep.problem.forward();
    let mut s = f.renderer().scratch();
    let mut out = Array2::zeros(f.renderer().dim());
    f.renderer()
        .render_with_noise(params, f.model(), Some((noise, seed)), &mut s, &mut out)
        .map_err(|e| FitError::Render(e.to_string()))?;
    Ok(out)
}

/// Calibrate the fit's Poisson–Gaussian sensor noise against the photograph (see the module
/// docs). `None` when there is nothing to calibrate: the noise is not a measured
/// Poisson–Gaussian one, the photograph's noise was not measured, or fewer than two bins can be
/// compared.
///
/// # Errors
/// Rendering failures.
pub fn calibrate_noise(
    prep: &PreparedFit,
    params: &DgmnParams,
) -> Result<Option<(NoiseModel, NoiseCalibration)>, FitError> {
    let NoiseModel::PoissonGaussian { a, b } = prep.noise else {
        return Ok(None);
    };
    let Some(photo) = prep.camera.noise.as_ref() else {
        return Ok(None);
    };
    let seed = prep.settings.noise_seed ^ CALIBRATION_SEED_MIX;
    let opts = NoiseOptions::default();
    let measure = |ab: (f64, f64)| -> Result<Option<(f64, Ratios)>, FitError> {
        let noise = NoiseModel::PoissonGaussian { a: ab.0, b: ab.1 };
        let mut estimates = Vec::with_capacity(CALIBRATION_REALISATIONS);
        for k in 0..CALIBRATION_REALISATIONS as u64 {
            let img = render(prep, params, noise, seed.wrapping_add(k))?;
            match estimate_noise(&img, None, &opts) {
                Ok(e) => estimates.push(e),
                Err(_) => return Ok(None),
            }
        }
        Ok(Some(compare_bins(photo, &estimates)))
    };
    let Some((err0, mut ratios)) = measure((a, b))? else {
        return Ok(None);
    };
    if ratios.len() < 2 || !err0.is_finite() {
        return Ok(None);
    }
    let bins = ratios.len();
    let (mut best, mut best_err) = ((a, b), err0);
    let mut cur = (a, b);
    let mut rounds = 0;
    for _ in 0..CALIBRATION_ROUNDS {
        let corrected: Vec<NlfBin> = ratios
            .iter()
            .map(|&(i, r, n)| NlfBin {
                intensity: i,
                sigma: (cur.0 * i + cur.1).max(0.0).sqrt() * r,
                count: n,
            })
            .collect();
        let next = fit_poisson_gaussian(&corrected);
        if !(next.0.is_finite() && next.1.is_finite()) || next.0 + next.1 <= 0.0 {
            break;
        }
        if next.0 + next.1 > 1.0 {
            break;
        }
        rounds += 1;
        cur = next;
        let Some((err, r)) = measure(cur)? else {
            break;
        };
        if err < best_err {
            best = cur;
            best_err = err;
        }
        ratios = r;
        if ratios.len() < 2 {
            break;
        }
    }
    let score_before = prep.problem.score(params)?;
    let score_after = if best == (a, b) {
        score_before
    } else {
        let img = render(
            prep,
            params,
            NoiseModel::PoissonGaussian {
                a: best.0,
                b: best.1,
            },
            prep.settings.noise_seed,
        )?;
        prep.problem.distance(&img)?
    };
    Ok(Some((
        NoiseModel::PoissonGaussian {
            a: best.0,
            b: best.1,
        },
        NoiseCalibration {
            before: (a, b),
            after: best,
            error_before: err0,
            error_after: best_err,
            bins,
            rounds,
            score_before,
            score_after,
        },
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn est(bins: &[(f64, f64)]) -> NoiseEstimate {
        NoiseEstimate {
            method: String::new(),
            lag: 1,
            sigma: 0.01,
            bins: bins
                .iter()
                .map(|&(intensity, sigma)| NlfBin {
                    intensity,
                    sigma,
                    count: 1000,
                })
                .collect(),
            a: 0.0,
            b: 0.0,
            lag1_correlation: 0.0,
            flat_fraction: 1.0,
            samples: 1000,
        }
    }

    #[test]
    fn bins_are_compared_by_interpolated_intensity() {
        let photo = est(&[(0.05, 0.002), (0.5, 0.011), (0.9, 0.02)]);
        let render = est(&[(0.04, 0.001), (0.06, 0.003), (0.4, 0.008), (0.6, 0.012)]);
        let (err, r) = compare_bins(&photo, &[render]);
        // 0.05 is between 0.04 and 0.06: σ 0.002, ratio 1; 0.5: σ 0.010, ratio 1.1; 0.9 is
        // beyond the render's bins and not compared.
        assert_eq!(r.len(), 2);
        assert!((r[0].1 - 1.0).abs() < 1e-9);
        assert!((r[1].1 - 1.1).abs() < 1e-9);
        let want = (0.5 * 1.1f64.ln().powi(2)).sqrt();
        assert!((err - want).abs() < 1e-9, "{err} vs {want}");
    }
}
