//! Camera-adaptive fitting defaults: parameter ranges sized by the photograph's own blur, and
//! the noise measured from the photograph instead of fitted.
//!
//! # The ranges ([`camera_ranges`]), and the physics behind each
//!
//! Let `W` be the photograph's 10–90 % edge width across the droplet outline (px, measured by
//! `dgmn-measure`), the whole blur the camera shows. No single blur component can be much wider
//! than the sum of all of them, so every upper end scales with `W`; the lower ends are "no blur
//! of this kind".
//!
//! | parameter | range | why |
//! |---|---|---|
//! | `na` | 0.02 – 0.30 | numerical apertures of droplet-inspection optics: long-working-distance objectives and telecentric lenses of 1×–10× have NA 0.02–0.3 |
//! | `ks` | 0.05 – 5 µm/px | object-plane pixel size = pixel pitch / magnification: 2–7 µm pixels at 1×–50× (the diffraction blur depends only on `na · ks`: Airy radius `0.61 λ/(na·ks)` from 0.2 px to 335 px) |
//! | `kd` | 1 – odd(6 W) (≥ 21) | the truncation of the Airy kernel; 1 = no diffraction blur; six edge widths hold the Airy core and its first rings for any blur the photograph can show (with 3 W the fits of sharp photographs ended at the upper end) |
//! | `gs` | 0.2 – max(2, 0.6 W) px | σ of the defocus mixture; its 10–90 width is ≈ 2.6 σ, so σ ≈ 0.4 W explains the whole edge by defocus, ×1.5 for margin |
//! | `gk` | 1 – odd(8 · 4/3 · gs_max) (≥ 15) | holds ±4σ of the widest mixture component (4/3 gs) |
//! | `kv` | 0 – max(10, 2.5 W) px | a line motion of length L has a 10–90 width 0.8 L, so L ≈ 1.25 W explains the edge by motion, ×2 for margin; 0 = no motion |
//! | `theta` | θ̂ − 90° – θ̂ + 90° | the whole half-circle of directions (a line kernel is symmetric), centred on the direction θ̂ of the largest edge blur (`BlurEllipse`), so a flight direction is never at a range end |
//!
//! Every upper end is capped at half the image's smaller side: a kernel larger than that
//! cannot change what the frame shows of the droplet. The paper's Table 3
//! ([`ParamRanges::table3`]) stays available as the named choice `paper`.
//!
//! # The noise ([`NoiseChoice`])
//!
//! The fitting metrics cannot fit noise (they score a candidate against an independent noise
//! realisation and reward less noise, see the README), so the noise is measured
//! (`dgmn_measure::estimate_noise`) and fixed. Two forms: `measured` — the camera's
//! Poisson–Gaussian noise level function `σ²(I) = a·I + b` in absolute intensity (the default,
//! chosen by the evidence in the README); `measured-eq1` — eq. 1 with σ_min and σ_max set to the
//! measured σ at the darkest and brightest level of the ideal image. `paper` keeps the paper's
//! σ 0.009–0.031 (eq. 1) or 0.02 (M1/M2).

use dgmn_degrade::{NoiseModel, PAPER_SIGMA_MAX, PAPER_SIGMA_MIN, ParamRanges};
use dgmn_measure::{BlurEllipse, NoiseEstimate};
use serde::{Deserialize, Serialize};

/// How the noise of a fit is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseChoice {
    /// The measured Poisson–Gaussian noise level function (default).
    #[default]
    Measured,
    /// Eq. 1 with σ_min/σ_max measured at the ideal's darkest and brightest levels.
    MeasuredEq1,
    /// The paper's fixed values.
    Paper,
}

impl std::str::FromStr for NoiseChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().replace('_', "-").as_str() {
            "measured" | "measured-pg" | "poisson-gaussian" => Ok(Self::Measured),
            "measured-eq1" | "eq1" => Ok(Self::MeasuredEq1),
            "paper" => Ok(Self::Paper),
            _ => Err(format!(
                "unknown noise choice `{s}` (expected measured, measured-eq1 or paper)"
            )),
        }
    }
}

impl std::fmt::Display for NoiseChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Measured => "measured",
            Self::MeasuredEq1 => "measured-eq1",
            Self::Paper => "paper",
        })
    }
}

/// The noise model of `choice` for a photograph with noise `estimate` and an ideal image whose
/// levels span `[ideal_min, ideal_max]`; `None` for the paper's (the model's own) noise.
pub fn noise_model(
    choice: NoiseChoice,
    estimate: &NoiseEstimate,
    ideal_min: f32,
    ideal_max: f32,
) -> Option<NoiseModel> {
    match choice {
        NoiseChoice::Paper => None,
        NoiseChoice::Measured => Some(NoiseModel::PoissonGaussian {
            a: estimate.a,
            b: estimate.b,
        }),
        NoiseChoice::MeasuredEq1 => {
            let lo = estimate.sigma_at(f64::from(ideal_min));
            let hi = estimate.sigma_at(f64::from(ideal_max)).max(lo);
            Some(NoiseModel::IntensityDependent {
                sigma_min: lo,
                sigma_max: hi,
            })
        }
    }
}

/// The paper's eq. 1 noise, as a model (what `paper` means for M3/DGMN).
pub fn paper_noise() -> NoiseModel {
    NoiseModel::IntensityDependent {
        sigma_min: PAPER_SIGMA_MIN,
        sigma_max: PAPER_SIGMA_MAX,
    }
}

fn odd_at_least(v: f64, floor: usize, cap: usize) -> usize {
    let n = (v.ceil() as usize).max(floor).min(cap.max(1));
    if n % 2 == 0 {
        n.saturating_sub(1).max(1)
    } else {
        n
    }
}

/// The camera-adaptive ranges (see the module docs) for a photograph of `shape` whose outline
/// has the 10–90 % edge width `edge_width_px` and the blur ellipse `blur`. A width that could
/// not be measured (NaN) counts as 10 px.
pub fn camera_ranges(
    edge_width_px: f64,
    blur: Option<&BlurEllipse>,
    shape: (usize, usize),
) -> ParamRanges {
    let w = if edge_width_px.is_finite() && edge_width_px > 0.0 {
        edge_width_px
    } else {
        10.0
    };
    let cap = (shape.0.min(shape.1) / 2).max(3);
    let capf = cap as f64;
    let gs_max = (0.6 * w).max(2.0).min(capf / 4.0).max(0.5);
    let theta0 = blur.map_or(90.0, |b| b.direction_deg);
    ParamRanges {
        na: [0.02, 0.30],
        kd: [1, odd_at_least(6.0 * w, 21, cap)],
        ks: [0.05, 5.0],
        gk: [1, odd_at_least(8.0 * 4.0 / 3.0 * gs_max, 15, cap)],
        gs: [0.2, gs_max],
        kv: [0.0, (2.5 * w).max(10.0).min(capf)],
        theta: [theta0 - 90.0, theta0 + 90.0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_scale_with_the_blur_and_stay_valid() {
        for (w, shape) in [
            (4.5, (230, 230)),
            (30.0, (230, 230)),
            (f64::NAN, (64, 80)),
            (500.0, (40, 40)),
        ] {
            let r = camera_ranges(w, None, shape);
            r.validate().unwrap();
            let cap = shape.0.min(shape.1) / 2;
            assert!(r.kd[1] <= cap.max(3) && r.gk[1] <= cap.max(3), "{w}: {r:?}");
            assert!(r.kv[1] <= cap as f64, "{w}: {r:?}");
            assert_eq!(r.theta[1] - r.theta[0], 180.0);
        }
        let sharp = camera_ranges(4.5, None, (230, 230));
        let blurred = camera_ranges(30.0, None, (230, 230));
        assert!(blurred.kd[1] > sharp.kd[1] && blurred.kv[1] > sharp.kv[1]);
        assert!(blurred.gs[1] > sharp.gs[1]);
        // Table 3's blurred droplets fit inside the ranges of their own edge width.
        let t3 = dgmn_degrade::DgmnParams::default();
        assert!(blurred.kv[1] >= 50.0 && blurred.gs[1] >= t3.gs);
    }

    #[test]
    fn noise_choice_names() {
        for c in [
            NoiseChoice::Measured,
            NoiseChoice::MeasuredEq1,
            NoiseChoice::Paper,
        ] {
            assert_eq!(c.to_string().parse::<NoiseChoice>().unwrap(), c);
        }
        assert!("loud".parse::<NoiseChoice>().is_err());
    }
}
