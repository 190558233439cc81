//! The error type of the crate.

/// Everything that can go wrong when building a kernel or convolving.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OpticsError {
    /// A scalar parameter is NaN, infinite or outside its physical domain.
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name (as in the paper's Table 3 where it has one).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// Why it was rejected.
        reason: &'static str,
    },
    /// A kernel size is not a positive odd integer.
    #[error("kernel size `{name}` = {value} must be a positive odd integer")]
    EvenKernelSize {
        /// Parameter name.
        name: &'static str,
        /// The offending size.
        value: usize,
    },
    /// A kernel array does not satisfy the kernel contract.
    #[error("invalid kernel: {0}")]
    InvalidKernel(String),
    /// A kernel is larger than the convolver was planned for.
    #[error("kernel of {rows}x{cols} exceeds the planned maximum {max_rows}x{max_cols}")]
    KernelTooLarge {
        /// Kernel rows.
        rows: usize,
        /// Kernel columns.
        cols: usize,
        /// Planned maximum rows.
        max_rows: usize,
        /// Planned maximum columns.
        max_cols: usize,
    },
    /// An image, spectrum or buffer has the wrong shape.
    #[error("shape mismatch for {what}: expected {expected:?}, got {got:?}")]
    ShapeMismatch {
        /// What was checked.
        what: &'static str,
        /// The expected shape.
        expected: (usize, usize),
        /// The actual shape.
        got: (usize, usize),
    },
    /// An image has no pixels.
    #[error("empty image ({rows}x{cols})")]
    EmptyImage {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// An image contains NaN or infinite values.
    #[error("image contains a non-finite value at (row {row}, col {col})")]
    NonFiniteImage {
        /// Row of the first offending pixel.
        row: usize,
        /// Column of the first offending pixel.
        col: usize,
    },
    /// A defocus mixture description is invalid.
    #[error("invalid defocus mixture: {0}")]
    InvalidMixture(String),
    /// The FFT library reported an error (should not happen: lengths are checked).
    #[error("FFT failure: {0}")]
    Fft(String),
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, OpticsError>;

/// Check that a size is a positive odd integer.
pub(crate) fn check_odd(name: &'static str, value: usize) -> Result<()> {
    if value % 2 == 1 {
        Ok(())
    } else {
        Err(OpticsError::EvenKernelSize { name, value })
    }
}

/// Check that a value is finite and strictly positive.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<()> {
    if !value.is_finite() {
        return Err(OpticsError::InvalidParameter {
            name,
            value,
            reason: "must be finite",
        });
    }
    if value <= 0.0 {
        return Err(OpticsError::InvalidParameter {
            name,
            value,
            reason: "must be > 0",
        });
    }
    Ok(())
}
