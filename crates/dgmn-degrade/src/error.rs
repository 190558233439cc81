//! The error type of the crate.

use dgmn_optics::OpticsError;

/// Everything that can go wrong in the degradation pipeline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DegradeError {
    /// A parameter is NaN, infinite or physically impossible.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParam {
        /// Field name (`na`, `kd`, `ks`, `gk`, `gs`, `kv`, `theta`, …).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Why.
        reason: String,
    },
    /// A parameter lies outside its range.
    #[error("parameter `{name}` = {value} is outside its range [{lo}, {hi}]")]
    OutOfRange {
        /// Field name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Lower end of the range.
        lo: f64,
        /// Upper end of the range.
        hi: f64,
    },
    /// A kernel size is even (kernel sizes must be odd).
    #[error("kernel size `{name}` = {value} must be an odd integer")]
    EvenKernelSize {
        /// Field name.
        name: &'static str,
        /// The offending value.
        value: usize,
    },
    /// A `NAME=LO:HI` range override is malformed.
    #[error("invalid range override `{spec}`: {reason}")]
    InvalidOverride {
        /// The override as given.
        spec: String,
        /// Why.
        reason: String,
    },
    /// A parameter range is malformed.
    #[error("invalid range for `{name}`: [{lo}, {hi}] ({reason})")]
    InvalidRange {
        /// Field name.
        name: &'static str,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// Why.
        reason: &'static str,
    },
    /// A normalised vector has the wrong length.
    #[error("normalised vector has {got} coordinates, the {model} model needs {expected}")]
    Dimension {
        /// Needed length.
        expected: usize,
        /// Given length.
        got: usize,
        /// The model.
        model: String,
    },
    /// A normalised coordinate is NaN or outside the box (0, 100).
    #[error("normalised coordinate {index} (`{name}`) = {value} is not in [0, 100]")]
    OutsideBox {
        /// Coordinate index.
        index: usize,
        /// Parameter name.
        name: &'static str,
        /// The value.
        value: f64,
    },
    /// A kernel needed by these parameters exceeds what the renderer was
    /// planned for (its ranges).
    #[error(
        "`{name}` needs a {size}-pixel kernel but the renderer was planned for at most {max} (widen the ranges)"
    )]
    KernelTooLarge {
        /// Field name.
        name: &'static str,
        /// Needed kernel size.
        size: usize,
        /// Planned maximum.
        max: usize,
    },
    /// An unknown model name.
    #[error("unknown model `{0}` (expected m1, m2, m3, dgmn or m4)")]
    UnknownModel(String),
    /// TOML text could not be parsed.
    #[error("TOML: {0}")]
    Toml(String),
    /// An image is empty.
    #[error("empty image ({rows}x{cols})")]
    EmptyImage {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// An image or buffer has the wrong shape.
    #[error("shape mismatch for {what}: expected {expected:?}, got {got:?}")]
    ShapeMismatch {
        /// What was checked.
        what: &'static str,
        /// Expected shape.
        expected: (usize, usize),
        /// Actual shape.
        got: (usize, usize),
    },
    /// Invalid noise settings.
    #[error("invalid noise model: {0}")]
    InvalidNoise(String),
    /// An error of the optics layer.
    #[error(transparent)]
    Optics(#[from] OpticsError),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, DegradeError>;
