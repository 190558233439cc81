//! The error type of the crate.

use dgmn_optics::{OpticsError, num};

/// Everything that can go wrong in the degradation pipeline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DegradeError {
    /// A parameter is NaN, infinite or physically impossible.
    #[error("invalid parameter `{name}` = {}: {reason}", num(*value))]
    InvalidParam {
        /// Field name (`na`, `kd`, `ks`, `gk`, `gs`, `kv`, `theta`, …).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Why.
        reason: String,
    },
    /// A parameter lies outside its range.
    #[error(
        "parameter `{name}` = {} is outside its range [{}, {}]",
        num(*value), num(*lo), num(*hi)
    )]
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
    #[error("invalid range for `{name}`: [{}, {}] ({reason})", num(*lo), num(*hi))]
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
    #[error("normalised coordinate {index} (`{name}`) = {} is not in [0, 100]", num(*value))]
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
    /// A motion kernel spans more rows or columns than the renderer's grid was planned for:
    /// its flight angle lies outside the planned θ range.
    #[error(
        "the motion kernel at kv = {kv} px, theta = {theta}° spans {rows}×{cols} pixels, but the renderer was planned for at most {max_rows}×{max_cols} (theta {theta_lo}°–{theta_hi}°): widen the theta range"
    )]
    MotionBandTooLarge {
        /// Motion length.
        kv: f64,
        /// Flight angle, degrees.
        theta: f64,
        /// Rows and columns of the kernel's band.
        rows: usize,
        /// See `rows`.
        cols: usize,
        /// The planned maxima.
        max_rows: usize,
        /// See `max_rows`.
        max_cols: usize,
        /// The planned θ range.
        theta_lo: f64,
        /// See `theta_lo`.
        theta_hi: f64,
    },
    /// A `--set`-style override names no parameter.
    #[error("unknown parameter `{name}` (expected one of na, kd, ks, gk, gs, kv, theta)")]
    UnknownParam {
        /// The name given.
        name: String,
    },
    /// A parameter value that does not parse.
    #[error("parameter `{name}`: `{text}` is not {expected}")]
    BadValue {
        /// Field name.
        name: &'static str,
        /// The text given.
        text: String,
        /// What was expected.
        expected: &'static str,
    },
    /// An override item that is not `name=value`.
    #[error("`{item}` is not of the form name=value")]
    BadOverride {
        /// The item.
        item: String,
    },
    /// A parameter given twice in one set of overrides.
    #[error("parameter `{name}` is given twice (`{first}`, then `{second}`); give it once")]
    Duplicate {
        /// Field name.
        name: String,
        /// The first value.
        first: String,
        /// The second value.
        second: String,
    },
    /// A kernel far larger than the image it blurs.
    #[error(
        "`{name}` needs a {size}-pixel kernel, more than 4·max(rows, cols) + 1 = {limit} for a \
         {rows}×{cols} image: from every pixel such a kernel reaches more than an image width \
         past the edges, where it only averages the edge-replicated border (use a smaller \
         `{name}` or range, or a larger image)"
    )]
    KernelTooLargeForImage {
        /// Field name (`kd`, `gk`, or `kv` for the motion kernel).
        name: &'static str,
        /// The kernel side needed.
        size: usize,
        /// The limit for this image.
        limit: usize,
        /// Image rows.
        rows: usize,
        /// Image columns.
        cols: usize,
    },
    /// A job whose working memory, estimated before allocating, is above
    /// [`crate::MAX_WORKING_BYTES`].
    #[error(
        "{what} would need about {} of memory, more than the limit of {} (estimated before \
         allocating; use smaller kernels or images)",
        crate::budget::gib(*bytes), crate::budget::gib(*limit)
    )]
    TooMuchMemory {
        /// What was planned.
        what: String,
        /// Estimated bytes.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// The ranges allow parameters that fail a check.
    #[error("the ranges allow {what}: {cause}")]
    RangesAllow {
        /// Which corner of the ranges.
        what: String,
        /// Why it fails.
        cause: Box<DegradeError>,
    },
    /// An unknown model name.
    #[error("unknown model `{0}` (expected m1, m2, m3, dgmn or m4)")]
    UnknownModel(String),
    /// TOML text could not be parsed.
    #[error("TOML: {0}")]
    Toml(String),
    /// A noise texture (kernel, JPEG table) that cannot be used.
    #[error("invalid noise texture: {name}: {reason}")]
    InvalidTexture {
        /// What is wrong (`texture kernel`, `JPEG table`, …).
        name: &'static str,
        /// Why, with the value.
        reason: String,
    },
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
