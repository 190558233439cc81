//! The settings of one fit: everything that decides its result, loadable from TOML (a `[fit]`
//! table or top-level keys) and written back by every fit as `fit.toml`, so a fit can be rerun
//! from its own outputs.

use crate::camera::NoiseChoice;
use crate::error::FitError;
use crate::texture::TextureChoice;
use dgmn_degrade::{NoiseModel, NoiseTexture, ParamRanges};
use dgmn_droplet::{FrameOptions, SegmentOptions};
use serde::{Deserialize, Serialize};

/// The default optimizer of a fit: L-SHADE, chosen on the evidence of the droplet studies
/// (`cargo xtask table4`, `cargo xtask recovery`; see the README, "Which metric, which
/// algorithm"). At the paper's 15 agents × 50 iterations it spends about 500 evaluations,
/// against MISABO's 2,265, and reaches scores at least as good (paired by noise seed, better on
/// the fixtures, no different on the photographs); at equal evaluations it beats MISABO's
/// best-so-far on both image sets; its recovery of hidden parameters does not differ
/// significantly; and it shows no centre bias on the shifted benchmark functions, where MISABO
/// does. MISABO stays available as `--algo misabo`.
pub const DEFAULT_ALGO: &str = "lshade";

/// The most memory a fit's search (populations and history) may need: 4 GiB, as
/// `dgmn optimize`'s and the renderers' limit.
pub const MAX_SEARCH_BYTES: u64 = 4 << 30;

/// The most parameters a fit searches (na, kd, ks, gk, gs, kv, θ and a spare).
pub const SEARCH_DIMENSIONS: usize = 8;

/// Bytes of convergence history kept per iteration and pass (best score, mean, the
/// iteration's best parameters), rounded up.
pub const HISTORY_BYTES_PER_ITERATION: u64 = 128;

/// The default metric of a fit: MS-SSIM (as the distance 1 − MS-SSIM), chosen by the recovery
/// study (`cargo xtask recovery`): on the fixtures with hidden parameters it gave the lowest
/// noise-free render error of the fitted parameters (median RMSE 0.56 gray levels of 255,
/// against 1.09 for SSIM and 1.31 for the weight-free `sdists`), with every algorithm. Like
/// `sdists` it needs no download. The droplet tables (Tables 4–6) keep `sdists`, the
/// weight-free stand-in for the paper's DISTS.
pub const DEFAULT_FIT_METRIC: &str = "ms-ssim";

/// How the parameter ranges of a fit are chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RangesSetting {
    /// `"camera"` (default: sized by the photograph's own blur, see [`crate::camera`]) or
    /// `"paper"` (Table 3).
    Named(RangesName),
    /// Explicit ranges (Table 3 layout; keys left out keep Table 3's values).
    Explicit(ParamRanges),
}

/// The named range choices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RangesName {
    /// Sized by the photograph's blur.
    Camera,
    /// The paper's Table 3.
    Paper,
}

impl Default for RangesSetting {
    fn default() -> Self {
        Self::Named(RangesName::Camera)
    }
}

/// How the noise of a fit is chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum NoiseSetting {
    /// `"measured"` (default), `"measured-eq1"` or `"paper"` (see [`NoiseChoice`]).
    Named(NoiseChoice),
    /// An explicit noise model (`kind = "poisson_gaussian"`, `a`, `b`; `kind =
    /// "intensity_dependent"`, `sigma_min`, `sigma_max`; `kind = "fixed"`, `sigma`; `kind =
    /// "none"`).
    Explicit(NoiseModel),
}

impl Default for NoiseSetting {
    fn default() -> Self {
        Self::Named(NoiseChoice::Measured)
    }
}

/// How the noise texture of a fit is chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TextureSetting {
    /// `"auto"` (default: by the photograph's evidence), `"white"`, `"kernel"` or `"jpeg"` (see
    /// [`crate::texture`]).
    Named(TextureChoice),
    /// An explicit texture (`kind = "white"`, `"kernel"` with `size` and `taps`, or `"jpeg"`
    /// with `table`).
    Explicit(NoiseTexture),
}

impl Default for TextureSetting {
    fn default() -> Self {
        Self::Named(TextureChoice::Auto)
    }
}

/// Everything that decides a fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitSettings {
    /// Optimizer name (see `dgmn_optim::algorithms::AlgoSpec`).
    pub algo: String,
    /// Population size.
    pub agents: usize,
    /// Iterations.
    pub iters: usize,
    /// Metric name (see `dgmn_iqa::metric_by_name`).
    pub metric: String,
    /// Degradation model name (`m1`, `m2`, `m3`, `dgmn`).
    pub model: String,
    /// Optimizer seed.
    pub seed: u64,
    /// Noise seed, fixed during the fit (common random numbers).
    pub noise_seed: u64,
    /// `parallel` or `faithful`.
    pub mode: String,
    /// The parameter ranges.
    pub ranges: RangesSetting,
    /// `NAME=LO:HI` overrides applied to the ranges once they are resolved (so they work on
    /// camera ranges too), e.g. `["kd=1:33"]`.
    pub set_range: Vec<String>,
    /// The noise.
    pub noise: NoiseSetting,
    /// The noise's spatial texture (with `noise = "paper"`, `auto` is white).
    pub texture: TextureSetting,
    /// The window of the photograph to fit, `[x0, y0, width, height]` in its pixels. `None`
    /// (default): the whole photograph when neither side exceeds `window_max`, otherwise (a
    /// camera's whole frame) the window [`dgmn_droplet::fit_window`] chooses around the drop
    /// numbered `drop`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roi: Option<[usize; 4]>,
    /// The object of the frame to fit (its number in the frame's list, from 1; default the
    /// main drop).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drop: Option<usize>,
    /// Smallest side of a fit window in a frame (default 256 px).
    pub window_min: usize,
    /// Largest side of a fit window, and the largest photograph fitted whole (default 512 px).
    pub window_max: usize,
    /// How drops are found in a whole frame.
    pub frame: FrameOptions,
    /// How the ideal image is derived from the photograph (when none is given).
    pub ideal: SegmentOptions,
    /// Refine a derived ideal once (default true): deconvolve the photograph with the first
    /// fit's PSF (Richardson–Lucy), derive the ideal again from the sharpened photograph, fit
    /// again, and keep whichever fit scores better. A blurred photograph's half-way contour
    /// is not its droplet's outline where the droplet is thinner than the blur (tails,
    /// satellites); the sharpened photograph's is closer.
    pub refine_ideal: bool,
    /// Calibrate a Poisson–Gaussian sensor noise against the photograph after the fit, in
    /// closed loop ([`crate::calibrate`]). Unset (the default): when the noise is measured.
    /// `true`: also for an explicit noise model — a fit's resolved `fit.toml` records the
    /// noise the fit ran with, before its calibration, and `true`, so that a rerun from it
    /// calibrates the same way and gives the same fit; `false`: never.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibrate_noise: Option<bool>,
}

impl Default for FitSettings {
    fn default() -> Self {
        Self {
            algo: DEFAULT_ALGO.into(),
            agents: 15,
            iters: 50,
            metric: DEFAULT_FIT_METRIC.into(),
            model: "dgmn".into(),
            seed: 1,
            noise_seed: 0,
            mode: "parallel".into(),
            ranges: RangesSetting::default(),
            set_range: Vec::new(),
            noise: NoiseSetting::default(),
            texture: TextureSetting::default(),
            roi: None,
            drop: None,
            window_min: 256,
            window_max: 512,
            frame: FrameOptions::default(),
            ideal: SegmentOptions::default(),
            refine_ideal: true,
            calibrate_noise: None,
        }
    }
}

impl FitSettings {
    /// The settings of the paper's protocol: Table 3, the paper's noise, the paper's ideal
    /// (one background level, the spot filled dark).
    pub fn paper() -> Self {
        Self {
            ranges: RangesSetting::Named(RangesName::Paper),
            noise: NoiseSetting::Named(NoiseChoice::Paper),
            ideal: SegmentOptions::paper(),
            refine_ideal: false,
            ..Self::default()
        }
    }

    /// Parse TOML: either a `[fit]` table (other top-level tables are ignored, so a fit's
    /// `fit.toml` and a study's protocol can share a file) or the keys at the top level.
    ///
    /// # Errors
    /// TOML syntax, unknown keys and wrong types, naming them.
    pub fn from_toml_str(text: &str) -> Result<Self, FitError> {
        let bad = |reason: String| FitError::Invalid {
            name: "fit settings",
            reason,
        };
        let mut table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| bad(e.to_string()))?;
        let body = match table.remove("fit") {
            Some(toml::Value::Table(t)) => t,
            Some(other) => {
                return Err(bad(format!(
                    "`fit` must be a table ([fit]), found a {}",
                    other.type_str()
                )));
            }
            None => table,
        };
        let s: Self = body
            .try_into()
            .map_err(|e: toml::de::Error| bad(e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// The settings as a `[fit]` table.
    pub fn to_toml_string(&self) -> String {
        #[derive(Serialize)]
        struct Wrap<'a> {
            fit: &'a FitSettings,
        }
        toml::to_string(&Wrap { fit: self }).unwrap_or_default()
    }

    /// Refuse a population or iteration count whose memory would pass [`MAX_SEARCH_BYTES`],
    /// estimated before anything is allocated as `dgmn optimize --pop` does: 8 copies of the
    /// population (archives, trial vectors, scores) of at most [`SEARCH_DIMENSIONS`] `f64`
    /// parameters each, and [`HISTORY_BYTES_PER_ITERATION`] of convergence history per
    /// iteration and pass.
    ///
    /// # Errors
    /// [`FitError::Invalid`] naming `agents` or `iterations`, the estimate and the limit.
    pub fn check_memory(&self) -> Result<(), FitError> {
        let gib = |b: u128| b as f64 / (1u64 << 30) as f64;
        let pop = 8 * 8 * self.agents as u128 * SEARCH_DIMENSIONS as u128;
        if pop > MAX_SEARCH_BYTES as u128 {
            return Err(FitError::Invalid {
                name: "agents",
                reason: format!(
                    "{} agents would need about {:.1} GiB for the populations (limit 4 GiB, \
                     estimated before allocating; at most {} agents)",
                    self.agents,
                    gib(pop),
                    MAX_SEARCH_BYTES / (8 * 8 * SEARCH_DIMENSIONS as u64)
                ),
            });
        }
        let hist = 2 * HISTORY_BYTES_PER_ITERATION as u128 * self.iters as u128;
        if pop + hist > MAX_SEARCH_BYTES as u128 {
            return Err(FitError::Invalid {
                name: "iterations",
                reason: format!(
                    "{} iterations with {} agents would need about {:.1} GiB (limit 4 GiB, \
                     estimated before allocating)",
                    self.iters,
                    self.agents,
                    gib(pop + hist)
                ),
            });
        }
        Ok(())
    }

    /// Check what can be checked without the images.
    ///
    /// # Errors
    /// Zero agents or iterations, invalid explicit ranges, noise or ideal options.
    pub fn validate(&self) -> Result<(), FitError> {
        if self.agents == 0 {
            return Err(FitError::Invalid {
                name: "agents",
                reason: "must be at least 1 (the default is 15)".into(),
            });
        }
        if self.iters == 0 {
            return Err(FitError::Invalid {
                name: "iterations",
                reason: "must be at least 1 (the default is 50)".into(),
            });
        }
        self.check_memory()?;
        if let RangesSetting::Explicit(r) = &self.ranges {
            r.validate().map_err(|e| FitError::Invalid {
                name: "ranges",
                reason: e.to_string(),
            })?;
        }
        let mut seen = std::collections::HashSet::new();
        for spec in &self.set_range {
            let name = spec
                .split('=')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_lowercase();
            if !seen.insert(name.clone()) {
                return Err(FitError::Invalid {
                    name: "set_range",
                    reason: format!("`{name}` is overridden twice ({:?})", self.set_range),
                });
            }
            // Syntax and names now; the values against the resolved ranges in `prepare`.
            ParamRanges::table3()
                .apply_set_range(spec)
                .or_else(|e| match e {
                    dgmn_degrade::DegradeError::InvalidOverride { .. } => Err(e),
                    _ => Ok(()),
                })
                .map_err(|e| FitError::Invalid {
                    name: "set_range",
                    reason: e.to_string(),
                })?;
        }
        if self.window_min < 16 || self.window_min > self.window_max || self.window_max > 4096 {
            return Err(FitError::Invalid {
                name: "window_min / window_max",
                reason: format!(
                    "{} / {} (need 16 ≤ window_min ≤ window_max ≤ 4096 px)",
                    self.window_min, self.window_max
                ),
            });
        }
        if let Some([_, _, w, h]) = self.roi
            && (w < 16 || h < 16)
        {
            return Err(FitError::Invalid {
                name: "roi",
                reason: format!("{w}×{h} (a fit needs at least 16×16 pixels)"),
            });
        }
        if self.drop == Some(0) {
            return Err(FitError::Invalid {
                name: "drop",
                reason: "objects are numbered from 1 (the summary of a frame lists them)".into(),
            });
        }
        self.frame.validate().map_err(|e| FitError::Invalid {
            name: "frame",
            reason: e.to_string(),
        })?;
        if let TextureSetting::Explicit(t) = &self.texture {
            t.validate().map_err(|e| FitError::Invalid {
                name: "texture",
                reason: e.to_string(),
            })?;
        }
        if let NoiseSetting::Explicit(n) = &self.noise {
            n.validate().map_err(|e| FitError::Invalid {
                name: "noise",
                reason: e.to_string(),
            })?;
        }
        self.ideal.validate().map_err(|e| FitError::Invalid {
            name: "ideal",
            reason: e.to_string(),
        })?;
        Ok(())
    }
}

/// What a fit's score means, for people: `"1 − MS-SSIM"` for the similarity metrics (the fit
/// minimises the distance), the metric's name for the distances. Lower is better for all.
pub fn score_label(metric: &str) -> String {
    match metric
        .trim()
        .to_ascii_lowercase()
        .replace('_', "-")
        .as_str()
    {
        "ms-ssim" | "msssim" => "1 − MS-SSIM".into(),
        "ssim" => "1 − SSIM".into(),
        "dists" => "DISTS".into(),
        "sdists" => "sDISTS".into(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_both_layouts() {
        let s = FitSettings {
            ranges: RangesSetting::Explicit(ParamRanges::table3()),
            noise: NoiseSetting::Explicit(NoiseModel::PoissonGaussian { a: 1e-4, b: 1e-6 }),
            ..FitSettings::default()
        };
        let text = s.to_toml_string();
        assert_eq!(FitSettings::from_toml_str(&text).unwrap(), s, "{text}");
        let top = FitSettings::from_toml_str("algo = \"misabo\"\nranges = \"paper\"\n").unwrap();
        assert_eq!(top.algo, "misabo");
        assert_eq!(top.ranges, RangesSetting::Named(RangesName::Paper));
        assert_eq!(
            FitSettings::from_toml_str("").unwrap(),
            FitSettings::default()
        );
        let paper = FitSettings::paper();
        assert_eq!(
            FitSettings::from_toml_str(&paper.to_toml_string()).unwrap(),
            paper
        );
    }

    #[test]
    fn bad_settings_name_the_key() {
        let e = FitSettings::from_toml_str("agnets = 3")
            .unwrap_err()
            .to_string();
        assert!(e.contains("agnets"), "{e}");
        let e = FitSettings::from_toml_str("agents = 0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("agents"), "{e}");
        let e = FitSettings::from_toml_str("ranges = \"wide\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("ranges") || e.contains("wide"), "{e}");
        let e = FitSettings::from_toml_str("fit = 3")
            .unwrap_err()
            .to_string();
        assert!(e.contains("table"), "{e}");
    }

    #[test]
    fn score_labels() {
        assert_eq!(score_label("ms-ssim"), "1 − MS-SSIM");
        assert_eq!(score_label("SSIM"), "1 − SSIM");
        assert_eq!(score_label("dists"), "DISTS");
    }
}

#[cfg(test)]
mod config_file {
    /// `configs/fit.toml` says what the defaults are.
    #[test]
    fn configs_fit_toml_is_the_defaults() {
        let text = include_str!("../../../configs/fit.toml");
        assert_eq!(
            super::FitSettings::from_toml_str(text).unwrap(),
            super::FitSettings::default()
        );
    }
}
