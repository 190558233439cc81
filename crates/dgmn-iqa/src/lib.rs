//! Image-quality metrics for droplet images.
//!
//! Every metric implements [`Metric`]: [`Metric::prepare`] does the work that depends only on the
//! fixed reference (the real image of a fit) once, and the returned [`PreparedMetric`] scores
//! candidates in **distance form** (0 = identical, lower is better). The free functions give each
//! metric in its *standard orientation*:
//!
//! | metric | name | standard orientation | distance form |
//! | --- | --- | --- | --- |
//! | [`ssim()`] (Wang et al. 2004, scikit-image convention) | `ssim` | similarity, 1 = identical | 1 − SSIM |
//! | [`ms_ssim()`] (Wang, Simoncelli, Bovik 2003) | `ms-ssim` | similarity, 1 = identical | 1 − MS-SSIM |
//! | [`Dists`] (Ding et al. 2020, the `DISTS_pytorch` network) | `dists` | distance | itself |
//! | [`Sdists`] (weight-free structure-and-texture distance) | `sdists` | distance | itself |
//!
//! [`DEFAULT_METRIC`] is the weight-free [`Sdists`]: it needs no download, so a fit runs on a fresh
//! machine (the command line's fitting default is MS-SSIM, chosen by the recovery study). DISTS needs the VGG16 and alpha/beta weights in a safetensors file that
//! `tools/export_dists_weights.py` writes (see [`dists`]).
//!
//! Images are `Array2<f32>` indexed `[row, col]` with values nominally in [0, 1]. The two images of
//! a pair must have the same size (never cropped to fit), must not be empty and must be finite.
//! Grayscale images are repeated over three channels for DISTS, as its reference does.

pub mod dists;
mod filters;
pub mod ms_ssim;
pub mod sdists;
pub mod ssim;

use std::path::Path;

use ndarray::Array2;

pub use dists::{ConvPath, Dists, DistsWeights, PreparedDists};
pub use ms_ssim::{MsSsim, ms_ssim};
pub use sdists::{Sdists, sdists};
pub use ssim::{Ssim, ssim};

/// Name of the metric used when none is given: the weight-free [`Sdists`] (`"sdists"`).
///
/// Chosen because it needs no download and has DISTS's own form, so the droplet tables use it as
/// the stand-in for the paper's DISTS. The *fitting* default is a separate choice made by
/// evidence: the recovery study (`cargo xtask recovery`) found MS-SSIM recovers known
/// degradation parameters best, so `dgmn fit` and `dgmn metric` default to `ms-ssim`
/// (`dgmn_experiments::droplets::fitio::DEFAULT_FIT_METRIC`).
pub const DEFAULT_METRIC: &str = "sdists";

/// Names accepted by [`metric_by_name`] (case-insensitive; `msssim` and `ms_ssim` are aliases of
/// `ms-ssim`).
pub const METRIC_NAMES: [&str; 4] = ["sdists", "ssim", "ms-ssim", "dists"];

/// Errors of the image-quality metrics.
#[derive(Debug, thiserror::Error)]
pub enum IqaError {
    /// The two images of a pair differ in size.
    #[error(
        "image sizes differ: reference is {}x{} (rows x cols), candidate is {}x{}; images are compared at the same size, never cropped",
        reference.0, reference.1, candidate.0, candidate.1
    )]
    SizeMismatch {
        /// Reference size (rows, cols).
        reference: (usize, usize),
        /// Candidate size (rows, cols).
        candidate: (usize, usize),
    },
    /// An image has no pixels.
    #[error("the {which} image is empty ({rows}x{cols})")]
    Empty {
        /// `"reference"` or `"candidate"`.
        which: &'static str,
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// An image holds NaN or infinite values.
    #[error("the {which} image has a non-finite value ({value}) at row {row}, col {col}")]
    NonFinite {
        /// `"reference"` or `"candidate"`.
        which: &'static str,
        /// Row of the first bad pixel.
        row: usize,
        /// Column of the first bad pixel.
        col: usize,
        /// The value found.
        value: f32,
    },
    /// The image is smaller than the metric's window.
    #[error("{metric} needs images of at least {min}x{min} pixels, got {rows}x{cols}")]
    TooSmall {
        /// Metric name.
        metric: &'static str,
        /// Minimum side length.
        min: usize,
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// No metric of that name.
    #[error("unknown metric {0:?}; known metrics: ms-ssim, ssim, sdists, dists (needs weights)")]
    UnknownMetric(String),
    /// `dists` was asked for without a weights file.
    #[error(
        "the dists metric needs a weights file (--dists-weights FILE); make one with `python tools/export_dists_weights.py --out dists_vgg16.safetensors` on a machine with torch, torchvision and DISTS_pytorch"
    )]
    DistsWeightsRequired,
    /// The DISTS weights file is missing, unreadable or malformed.
    #[error(
        "DISTS weights {source_name}: {reason}; make the file with `python tools/export_dists_weights.py --out dists_vgg16.safetensors` (needs torch, torchvision and DISTS_pytorch)"
    )]
    Weights {
        /// The file (or `"<bytes>"` when loaded from memory).
        source_name: String,
        /// What is wrong.
        reason: String,
    },
}

/// An image-quality metric that prepares a fixed reference once.
pub trait Metric: Send + Sync {
    /// The metric's name as accepted by [`metric_by_name`].
    fn name(&self) -> &str;
    /// Does the reference-only work (filtering, features) once.
    fn prepare(&self, reference: &Array2<f32>) -> Result<Box<dyn PreparedMetric>, IqaError>;
}

/// A metric bound to a prepared reference; scores candidates in distance form.
pub trait PreparedMetric: Send + Sync {
    /// Distance from the reference: 0 = identical, lower is better (SSIM and MS-SSIM: 1 − value).
    fn distance(&self, candidate: &Array2<f32>) -> Result<f64, IqaError>;

    /// Distances of many candidates (a generation of a fit), each equal to
    /// [`PreparedMetric::distance`] of that candidate. The default scores
    /// them in parallel with rayon; DISTS overrides it with batched forward
    /// passes.
    fn distance_batch(&self, candidates: &[&Array2<f32>]) -> Vec<Result<f64, IqaError>> {
        use rayon::prelude::*;
        candidates.par_iter().map(|c| self.distance(c)).collect()
    }
}

/// Builds a metric by name (see [`METRIC_NAMES`]). `dists` needs `dists_weights`, the safetensors
/// file written by `tools/export_dists_weights.py`; the other metrics ignore it.
pub fn metric_by_name(
    name: &str,
    dists_weights: Option<&Path>,
) -> Result<Box<dyn Metric>, IqaError> {
    match name.to_ascii_lowercase().as_str() {
        "sdists" => Ok(Box::new(Sdists::new())),
        "ssim" => Ok(Box::new(Ssim)),
        "ms-ssim" | "msssim" | "ms_ssim" => Ok(Box::new(MsSsim)),
        "dists" => match dists_weights {
            Some(p) => Ok(Box::new(Dists::load(p)?)),
            None => Err(IqaError::DistsWeightsRequired),
        },
        _ => Err(IqaError::UnknownMetric(name.to_string())),
    }
}

/// Whether a metric's standard orientation is a similarity (1 = identical) rather than a distance.
pub fn is_similarity(name: &str) -> bool {
    matches!(
        name.to_ascii_lowercase().as_str(),
        "ssim" | "ms-ssim" | "msssim" | "ms_ssim"
    )
}

/// Checks that an image is non-empty and finite.
pub(crate) fn check_image(img: &Array2<f32>, which: &'static str) -> Result<(), IqaError> {
    let (rows, cols) = img.dim();
    if rows == 0 || cols == 0 {
        return Err(IqaError::Empty { which, rows, cols });
    }
    if let Some(((row, col), &value)) = img.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(IqaError::NonFinite {
            which,
            row,
            col,
            value,
        });
    }
    Ok(())
}

/// Checks a candidate against the prepared reference's size, then non-empty and finite.
pub(crate) fn check_candidate(
    reference: (usize, usize),
    candidate: &Array2<f32>,
) -> Result<(), IqaError> {
    if candidate.dim() != reference {
        return Err(IqaError::SizeMismatch {
            reference,
            candidate: candidate.dim(),
        });
    }
    check_image(candidate, "candidate")
}

/// Checks a pair for the free functions: both valid, same size.
pub(crate) fn check_pair(a: &Array2<f32>, b: &Array2<f32>) -> Result<(), IqaError> {
    check_image(a, "reference")?;
    check_candidate(a.dim(), b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_resolve() {
        for n in ["sdists", "SSIM", "ms-ssim", "msssim"] {
            assert!(metric_by_name(n, None).is_ok(), "{n}");
        }
        assert!(matches!(
            metric_by_name("dists", None),
            Err(IqaError::DistsWeightsRequired)
        ));
        assert!(matches!(
            metric_by_name("psnr", None),
            Err(IqaError::UnknownMetric(_))
        ));
        assert_eq!(
            metric_by_name(DEFAULT_METRIC, None).unwrap().name(),
            "sdists"
        );
    }

    #[test]
    fn typed_errors() {
        let a = Array2::<f32>::zeros((20, 20));
        let b = Array2::<f32>::zeros((20, 21));
        for name in ["sdists", "ssim", "ms-ssim"] {
            let m = metric_by_name(name, None).unwrap();
            let p = m.prepare(&a).unwrap();
            assert!(matches!(p.distance(&b), Err(IqaError::SizeMismatch { .. })));
            let mut c = a.clone();
            c[[3, 4]] = f32::NAN;
            assert!(matches!(
                p.distance(&c),
                Err(IqaError::NonFinite { row: 3, col: 4, .. })
            ));
            assert!(matches!(
                m.prepare(&Array2::zeros((0, 5))),
                Err(IqaError::Empty { .. })
            ));
        }
    }
}
