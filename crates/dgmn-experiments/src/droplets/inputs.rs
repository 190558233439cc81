//! The inputs of the droplet studies' fits: reading an image pair, deriving an ideal, loading
//! ranges, preparing a problem. The product's own fit (`dgmn fit`) lives in `dgmn_fit::job`;
//! the paper-protocol studies use the pieces below with the paper's ideal, Table 3 and the
//! paper's noise, and the camera studies call `dgmn_fit::prepare` (see
//! [`crate::droplets::study::ImageSet::load_camera`]).

use crate::{ExpError, Result};
use dgmn_degrade::{Model, NoiseModel, ParamRanges, RenderOptions};
use dgmn_droplet::SegmentOptions;
use dgmn_fit::FitProblem;
use ndarray::Array2;
use std::path::{Path, PathBuf};

/// The images of a fit.
#[derive(Debug, Clone)]
pub struct FitInputs {
    /// The real image as read.
    pub real: Array2<f32>,
    /// The ideal image (given, or derived from the real one).
    pub ideal: Array2<f32>,
    /// Whether the ideal was derived by segmentation.
    pub ideal_derived: bool,
    /// Path of the real image.
    pub real_path: PathBuf,
    /// Path of the ideal image, if given.
    pub ideal_path: Option<PathBuf>,
}

/// Read the real image and the ideal, or derive the ideal with `segment`.
///
/// # Errors
/// Unreadable files, different sizes, or a failed segmentation, naming the file.
pub fn load_inputs(
    real: &Path,
    ideal: Option<&Path>,
    segment: &SegmentOptions,
) -> Result<FitInputs> {
    let read = |p: &Path, what: &'static str| {
        dgmn_io::read_gray(p).map_err(|e| ExpError::Invalid {
            name: what,
            reason: e.to_string(),
        })
    };
    let real_img = read(real, "real image")?;
    let (ideal_img, derived) = match ideal {
        Some(p) => (read(p, "ideal image")?, false),
        None => (
            dgmn_droplet::ideal_from_real(&real_img, segment)
                .map(|r| r.ideal)
                .map_err(|e| ExpError::Invalid {
                    name: "ideal from real",
                    reason: format!("{}: {e}", real.display()),
                })?,
            true,
        ),
    };
    if ideal_img.dim() != real_img.dim() {
        return Err(ExpError::Invalid {
            name: "ideal image",
            reason: format!(
                "its size {:?} differs from the real image's {:?}",
                ideal_img.dim(),
                real_img.dim()
            ),
        });
    }
    Ok(FitInputs {
        real: real_img,
        ideal: ideal_img,
        ideal_derived: derived,
        real_path: real.to_path_buf(),
        ideal_path: ideal.map(Path::to_path_buf),
    })
}

/// Load parameter ranges (the Table 3 layout) from a TOML file; keys left out keep Table 3's
/// values.
///
/// # Errors
/// I/O or parse errors naming the file, or invalid ranges.
pub fn load_ranges(path: &Path) -> Result<ParamRanges> {
    let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
    ParamRanges::from_toml_str(&text).map_err(|e| ExpError::Config {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Prepare the fitting problem of `inputs` (`noise = None`: the model's paper noise).
///
/// # Errors
/// Unknown metric, missing DISTS weights, renderer or metric failures.
pub fn prepare(
    inputs: &FitInputs,
    model: Model,
    ranges: &ParamRanges,
    metric: &str,
    dists_weights: Option<&Path>,
    noise_seed: u64,
    noise: Option<NoiseModel>,
) -> Result<FitProblem> {
    let m = dgmn_iqa::metric_by_name(metric, dists_weights).map_err(|e| ExpError::Invalid {
        name: "metric",
        reason: e.to_string(),
    })?;
    FitProblem::with_options(
        &inputs.ideal,
        &inputs.real,
        model,
        ranges,
        m.as_ref(),
        noise_seed,
        RenderOptions {
            noise,
            ..RenderOptions::default()
        },
    )
    .map_err(fit_err)
}

/// A fit error as an experiment error.
pub fn fit_err(e: dgmn_fit::FitError) -> ExpError {
    ExpError::Invalid {
        name: "fit",
        reason: e.to_string(),
    }
}

/// The file name of a path, for titles.
pub fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}
