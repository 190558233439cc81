//! The noise texture of a fit, chosen by evidence from the photograph.
//!
//! The photograph's noise correlation is measured (`dgmn_measure::estimate_correlation`). When
//! it is not significant the noise stays white. Otherwise:
//!
//! * **The photograph is a JPEG** (its luminance table is known from the file): the synthetic
//!   image is coded with the same table ([`NoiseTexture::Jpeg`]). Coding removes part of the
//!   noise, so the measured noise level function (of the *coded* photograph) is mapped back to
//!   the sensor's: white noise of a range of σ is coded on a flat field and the coded σ
//!   measured (`dgmn_degrade::texture::jpeg_noise_gain`); each bin of the measured function
//!   is moved to the sensor σ that codes to it, and the Poisson–Gaussian law refitted. If
//!   white sensor noise, once coded, would still be less correlated than the photograph by
//!   more than [`PRE_KERNEL_THRESHOLD`] in lag 1, the sensor noise is correlated before coding
//!   by the Gaussian kernel whose coded lag-1 correlation comes closest (JPEG after a
//!   demosaicing or crosstalk kernel).
//! * **Otherwise** the normals are correlated by the kernel made from the measured
//!   autocorrelation ([`NoiseTexture::kernel_from_correlation`]); the kernel keeps the noise
//!   level function.
//!
//! On the JPEG frames of `../shared/droplets` white sensor noise coded with the files' own
//! table gives ρ(0, 1) = 0.51 and ρ(1, 0) = 0.44 on a flat field against the photographs'
//! 0.54 and 0.48 (README, "Noise texture"): the coding explains the texture by itself.

use dgmn_degrade::texture::{fill_textured_normals, jpeg_code, jpeg_noise_gain};
use dgmn_degrade::{NoiseModel, NoiseTexture};
use dgmn_measure::{NlfBin, NoiseCorrelation, NoiseEstimate};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::error::FitError;

/// A coded lag-1 correlation below the photograph's by more than this calls for a kernel
/// before coding.
pub const PRE_KERNEL_THRESHOLD: f64 = 0.08;

/// How the noise texture of a fit is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TextureChoice {
    /// By the evidence of the photograph (see the module docs; the default). With the paper's
    /// noise it is white.
    #[default]
    Auto,
    /// White noise (the paper's eq. 1 as printed).
    White,
    /// A kernel made from the measured correlation, even for a JPEG.
    Kernel,
    /// JPEG coding with the file's table (an error for a photograph that is not a JPEG).
    Jpeg,
}

impl std::str::FromStr for TextureChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "white" | "none" => Ok(Self::White),
            "kernel" => Ok(Self::Kernel),
            "jpeg" => Ok(Self::Jpeg),
            _ => Err(format!(
                "unknown noise texture `{s}` (expected auto, white, kernel or jpeg)"
            )),
        }
    }
}

impl std::fmt::Display for TextureChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Auto => "auto",
            Self::White => "white",
            Self::Kernel => "kernel",
            Self::Jpeg => "jpeg",
        })
    }
}

/// Where the photograph's pixels sit in the JPEG file that holds them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct JpegOrigin {
    /// The file's luminance quantisation table, natural order.
    pub table: Vec<u16>,
    /// Column and row (0–7) of the photograph's first pixel in the file's 8 × 8 block grid
    /// (`(x0 mod 8, y0 mod 8)` for a window at `(x0, y0)` of the frame).
    pub grid_offset: [usize; 2],
}

/// What was decided, for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextureDecision {
    /// The texture every render of the fit uses.
    pub texture: NoiseTexture,
    /// The choice as given.
    pub choice: TextureChoice,
    /// Why, in words.
    pub reason: String,
    /// Lag-1 correlation that white sensor noise of the calibrated σ shows after the coding,
    /// on a flat field at the background's level (JPEG only).
    pub coded_white_lag1: Option<f64>,
    /// σ of the Gaussian kernel before coding, px (JPEG with a pre-kernel only).
    pub pre_kernel_sigma: Option<f64>,
    /// The sensor noise level function before coding (JPEG only): `(a, b)`.
    pub sensor_nlf: Option<(f64, f64)>,
}

/// A Gaussian kernel of σ `s` px on a 5 × 5 support, `Σ k² = 1`.
pub fn gaussian_pre_kernel(s: f64) -> Vec<f32> {
    let mut taps = Vec::with_capacity(25);
    for y in -2i32..=2 {
        for x in -2i32..=2 {
            taps.push((-f64::from(x * x + y * y) / (2.0 * s * s)).exp());
        }
    }
    let e: f64 = taps.iter().map(|t| t * t).sum();
    taps.iter().map(|t| (t / e.sqrt()) as f32).collect()
}

/// The lag-1 correlation (mean of horizontal and vertical) of JPEG-coded noise of sensor σ
/// `sigma` on a flat field at `level`, for white sensor noise or a pre-kernel.
pub fn coded_lag1(table: &[u16], pre_kernel: &[f32], level: f32, sigma: f64, seed: u64) -> f64 {
    const N: usize = 192;
    let mut z = Array2::<f32>::zeros((N, N));
    if pre_kernel.is_empty() {
        dgmn_degrade::normals::fill_standard_normals(z.view_mut(), seed);
    } else {
        let mut pad = Array2::zeros((0, 0));
        fill_textured_normals(z.view_mut(), seed, 5, pre_kernel, &mut pad);
    }
    let mut img = z.mapv(|v| (level + sigma as f32 * v).clamp(0.0, 1.0));
    if jpeg_code(img.view_mut(), table, [0, 0]).is_err() {
        return f64::NAN;
    }
    let n = (N * N) as f64;
    let mean = img.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = img
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    if var <= 0.0 {
        return 0.0;
    }
    let (mut sh, mut sv) = (0.0, 0.0);
    for r in 0..N {
        for c in 0..N {
            let v = f64::from(img[[r, c]]) - mean;
            if c + 1 < N {
                sh += v * (f64::from(img[[r, c + 1]]) - mean);
            }
            if r + 1 < N {
                sv += v * (f64::from(img[[r + 1, c]]) - mean);
            }
        }
    }
    let m = (N * (N - 1)) as f64;
    0.5 * (sh / m + sv / m) / var
}

/// Seed of the calibration renders (fixed: the decision depends only on the photograph).
const CALIBRATION_SEED: u64 = 0x7E87_0EE5;

/// Map each bin's coded σ back to the sensor σ through the gain curve of `table` and refit
/// the Poisson–Gaussian law.
fn sensor_nlf(
    table: &[u16],
    pre_kernel: &[f32],
    nlf: &NoiseEstimate,
) -> Result<(f64, f64), FitError> {
    let smax = nlf.bins.iter().map(|b| b.sigma).fold(nlf.sigma, f64::max);
    let smin = nlf
        .bins
        .iter()
        .map(|b| b.sigma)
        .fold(nlf.sigma, f64::min)
        .max(1e-4);
    // Sensor σ from a third of the smallest to four times the largest coded σ, geometric.
    let n = 10;
    let (lo, hi) = ((smin / 3.0).ln(), (smax * 4.0).ln());
    let sigmas: Vec<f64> = (0..n)
        .map(|k| (lo + (hi - lo) * k as f64 / (n - 1) as f64).exp())
        .collect();
    let curve =
        jpeg_noise_gain(table, pre_kernel, 0.5, &sigmas, CALIBRATION_SEED).map_err(|e| {
            FitError::Invalid {
                name: "noise texture",
                reason: e.to_string(),
            }
        })?;
    let invert = |coded: f64| -> f64 {
        // The curve increases; interpolate linearly, extrapolate by the end ratios.
        if coded <= curve[0].1 {
            return coded * curve[0].0 / curve[0].1.max(1e-12);
        }
        for w in curve.windows(2) {
            let ((s0, c0), (s1, c1)) = (w[0], w[1]);
            if coded <= c1 {
                let t = if c1 > c0 {
                    (coded - c0) / (c1 - c0)
                } else {
                    0.0
                };
                return s0 + t * (s1 - s0);
            }
        }
        let (s, c) = curve[curve.len() - 1];
        coded * s / c.max(1e-12)
    };
    let bins: Vec<NlfBin> = nlf
        .bins
        .iter()
        .map(|b| NlfBin {
            sigma: invert(b.sigma),
            ..*b
        })
        .collect();
    Ok(dgmn_measure::noise::fit_poisson_gaussian(&bins))
}

/// Decide the texture (see the module docs) and the noise model that goes with it: for a JPEG
/// texture the sensor's Poisson–Gaussian noise replaces the measured one when `noise` is
/// Poisson–Gaussian (eq. 1 noise keeps its σ values, scaled by the gain at the photograph's
/// median σ).
///
/// # Errors
/// `jpeg` asked for a photograph without a JPEG table; an invalid table.
pub fn choose_texture(
    choice: TextureChoice,
    noise: NoiseModel,
    nlf: Option<&NoiseEstimate>,
    corr: Option<&NoiseCorrelation>,
    jpeg: Option<&JpegOrigin>,
) -> Result<(TextureDecision, NoiseModel), FitError> {
    let white = |reason: String| {
        Ok((
            TextureDecision {
                texture: NoiseTexture::White,
                choice,
                reason,
                coded_white_lag1: None,
                pre_kernel_sigma: None,
                sensor_nlf: None,
            },
            noise,
        ))
    };
    if choice == TextureChoice::White {
        return white("white noise, as asked".into());
    }
    let (Some(nlf), Some(corr)) = (nlf, corr) else {
        return match choice {
            TextureChoice::Auto => {
                white("white: the noise correlation could not be measured".into())
            }
            _ => Err(FitError::Invalid {
                name: "noise texture",
                reason: format!(
                    "`{choice}` needs the photograph's noise correlation, which could not be measured"
                ),
            }),
        };
    };
    if choice == TextureChoice::Auto && !corr.significant {
        return white(format!(
            "white: the photograph's noise is not significantly correlated (lag-1 ρ {:.3} ± {:.3})",
            corr.lag1, corr.standard_error
        ));
    }
    let use_jpeg = match (choice, jpeg) {
        (TextureChoice::Jpeg, None) => {
            return Err(FitError::Invalid {
                name: "noise texture",
                reason: "`jpeg` needs a JPEG photograph (its quantisation table); this one is not \
                         a JPEG file: use `kernel` or `auto`"
                    .into(),
            });
        }
        (TextureChoice::Kernel, _) => None,
        (_, j) => j,
    };
    let Some(j) = use_jpeg else {
        let texture =
            NoiseTexture::kernel_from_correlation(&corr.map).map_err(|e| FitError::Invalid {
                name: "noise texture",
                reason: e.to_string(),
            })?;
        return Ok((
            TextureDecision {
                texture,
                choice,
                reason: format!(
                    "a 5×5 kernel from the measured correlation (lag-1 ρ {:.2}, lag-2 ρ {:.2}): the \
                     photograph is not a JPEG file",
                    corr.lag1, corr.lag2
                ),
                coded_white_lag1: None,
                pre_kernel_sigma: None,
                sensor_nlf: None,
            },
            noise,
        ));
    };
    // The background: the noise level function's most populated bin.
    let (level, _) = nlf
        .bins
        .iter()
        .max_by_key(|b| b.count)
        .map_or((0.5f32, nlf.sigma), |b| (b.intensity as f32, b.sigma));
    let level = level.clamp(0.05, 0.95);
    let sigma_at = |(a, b): (f64, f64)| (a * f64::from(level) + b).max(0.0).sqrt();
    // White sensor noise of the σ that codes to the photograph's, coded: its correlation.
    let (mut a, mut b) = sensor_nlf(&j.table, &[], nlf)?;
    let white_lag1 = coded_lag1(&j.table, &[], level, sigma_at((a, b)), CALIBRATION_SEED);
    let mut pre: Vec<f32> = Vec::new();
    let mut pre_sigma = None;
    if corr.lag1 - white_lag1 > PRE_KERNEL_THRESHOLD {
        let mut best = (corr.lag1 - white_lag1, 0.0, (a, b));
        for s in [0.4, 0.55, 0.7, 0.85, 1.0, 1.2] {
            let k = gaussian_pre_kernel(s);
            let ab = sensor_nlf(&j.table, &k, nlf)?;
            let l = coded_lag1(&j.table, &k, level, sigma_at(ab), CALIBRATION_SEED);
            if (corr.lag1 - l).abs() < best.0.abs() {
                best = (corr.lag1 - l, s, ab);
            }
        }
        if best.1 > 0.0 {
            pre = gaussian_pre_kernel(best.1);
            pre_sigma = Some(best.1);
            (a, b) = best.2;
        }
    }
    let i = f64::from(level);
    let (measured, sensor) = (nlf.sigma_at(i), sigma_at((a, b)));
    let gain = if measured > 0.0 && sensor > 0.0 {
        sensor / measured
    } else {
        1.0
    };
    let sensor_noise = match noise {
        NoiseModel::PoissonGaussian { .. } => NoiseModel::PoissonGaussian { a, b },
        NoiseModel::IntensityDependent {
            sigma_min,
            sigma_max,
        } => NoiseModel::IntensityDependent {
            sigma_min: sigma_min * gain,
            sigma_max: sigma_max * gain,
        },
        NoiseModel::Fixed { sigma } => NoiseModel::Fixed {
            sigma: sigma * gain,
        },
        NoiseModel::None => NoiseModel::None,
    };
    let texture = NoiseTexture::Jpeg {
        table: j.table.clone(),
        grid_offset: j.grid_offset,
        pre_kernel: pre,
    };
    let reason = match pre_sigma {
        None => format!(
            "JPEG coding with the file's table: white sensor noise coded gives lag-1 ρ {white_lag1:.2} \
             against the photograph's {:.2}",
            corr.lag1
        ),
        Some(s) => format!(
            "JPEG coding with the file's table after a Gaussian kernel of σ {s} px: white sensor \
             noise coded gives lag-1 ρ {white_lag1:.2}, the photograph {:.2}",
            corr.lag1
        ),
    };
    Ok((
        TextureDecision {
            texture,
            choice,
            reason,
            coded_white_lag1: Some(white_lag1),
            pre_kernel_sigma: pre_sigma,
            sensor_nlf: Some((a, b)),
        },
        sensor_noise,
    ))
}
