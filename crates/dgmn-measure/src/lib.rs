//! # dgmn-measure
//!
//! Measurements of a photograph that do not depend on any fitting metric:
//!
//! * [`noise`]: the **noise level function** σ(I) of a photograph from the photograph alone
//!   (lagged second differences over flat regions, binned by intensity, a Poisson–Gaussian
//!   `σ²(I) = a·I + b` fitted to the bins), valid for white and for spatially correlated
//!   (JPEG-like) noise;
//! * [`edges`]: **edge profiles** across a droplet's outline, their 10–90 % width, the width per
//!   direction of the outline's normal, and from it the **blur ellipse** (the flight direction
//!   and a motion-length estimate);
//! * [`texture`]: the **spatial correlation** of the noise (its texture) at lags up to 2 px,
//!   from second differences at short and long lags;
//! * [`realism`]: the **realism report** of a synthetic image against a photograph: background
//!   noise σ, noise level functions, noise correlation, edge widths and profiles, and a low-pass
//!   structure error relative to the droplet's contrast;
//! * [`twosample`]: generic **two-sample tests** on feature vectors (Kolmogorov–Smirnov, ROC
//!   AUC, logistic regression, random forest, grouped cross-validation and the classifier
//!   two-sample test with a group-level permutation p-value), to judge whether synthetic
//!   images can be told apart from photographs;
//! * [`dataset`]: the **dataset realism test**: a folder of synthetic images against a camera's
//!   photographs (crops or whole frames), per scene statistic and by classifiers with
//!   cross-validation grouped by source frame and a real-vs-real floor.
//!
//! Images are `Array2<f32>` in `[0, 1]`, `[row, col]`; angles in degrees, 0° along +x
//! (columns), 90° along +y (rows, downward), as everywhere in the toolkit. The crate is pure:
//! no file I/O, no printing.

pub mod dataset;
pub mod edges;
pub mod noise;
pub mod realism;
mod stats;
pub mod texture;
pub mod twosample;

pub use dataset::{
    BackgroundNoise, DatasetComparison, DatasetOptions, FeatureSet, LabelledImage, SceneStats,
    background_noise, compare_datasets, scene_stats,
};
pub use edges::{
    BlurEllipse, EdgeFrame, EdgeOptions, EdgeProfile, EdgeStats, SectorWidth, edge_frame,
    edge_stats,
};
pub use noise::{NlfBin, NoiseEstimate, NoiseOptions, estimate_noise};
pub use realism::{
    ImageStats, RealismOptions, RealismReport, compare, compare_images, lowpass_error,
};
pub use stats::{clipped_sigma, median};
pub use texture::{CORRELATION_RADIUS, NoiseCorrelation, estimate_correlation};

/// Errors of the measurements.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeasureError {
    /// An image with zero rows or columns.
    #[error("empty image ({rows}×{cols})")]
    EmptyImage {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// An image containing NaN or infinity.
    #[error("{what} has a non-finite value {value} at [{row}, {col}]")]
    NonFinite {
        /// Which image.
        what: &'static str,
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// The value.
        value: f32,
    },
    /// Two images (or an image and a mask) of different sizes.
    #[error("{what} is {got:?}, expected {expected:?}")]
    ShapeMismatch {
        /// What was compared.
        what: &'static str,
        /// Its shape.
        got: (usize, usize),
        /// The shape required.
        expected: (usize, usize),
    },
    /// Too little usable image to measure something.
    #[error("cannot measure {what}: {reason}")]
    TooFewSamples {
        /// What was to be measured.
        what: &'static str,
        /// Why not, with the counts.
        reason: String,
    },
    /// An invalid option.
    #[error("invalid option `{name}`: {reason}")]
    InvalidOption {
        /// Its name.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// The droplet of the photograph could not be segmented.
    #[error(transparent)]
    Droplet(#[from] dgmn_droplet::DropletError),
    /// A two-sample test refused its input.
    #[error(transparent)]
    TwoSample(#[from] twosample::TwoSampleError),
    /// A dataset comparison refused its input.
    #[error(transparent)]
    Dataset(#[from] dataset::DatasetError),
}

/// Result alias of this crate.
pub type Result<T, E = MeasureError> = std::result::Result<T, E>;

pub(crate) fn check_image(img: &ndarray::Array2<f32>, what: &'static str) -> Result<()> {
    let (rows, cols) = img.dim();
    if rows == 0 || cols == 0 {
        return Err(MeasureError::EmptyImage { rows, cols });
    }
    if let Some((i, &v)) = img.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(MeasureError::NonFinite {
            what,
            row: i / cols,
            col: i % cols,
            value: v,
        });
    }
    Ok(())
}
