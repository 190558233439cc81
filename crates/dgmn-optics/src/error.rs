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
    /// A kernel size above [`crate::MAX_KERNEL_SIZE`].
    #[error(
        "kernel size `{name}` = {value} is above the limit of {max} pixels (twice the largest \
         image side dgmn generates, 4096 pixels: a kernel that size centred on any pixel already \
         covers the whole image)"
    )]
    KernelSizeLimit {
        /// Parameter name.
        name: &'static str,
        /// The offending size.
        value: usize,
        /// The limit.
        max: usize,
    },
    /// The Airy pattern is too small for the kernel's pixel integration to
    /// resolve (see [`crate::airy::MIN_AIRY_RADIUS_PX`]).
    #[error(
        "`ks` = {} µm/px with `na` = {} puts the Airy first dark ring at {} px, below the \
         {} px the kernel's pixel integration resolves (1/{} px sub-samples); at this NA and \
         λ = {} µm use ks <= {} (NA·ks <= {}): the diffraction pattern is then a point \
         within one pixel anyway",
        num(*ks), num(*na), sig(*radius_px), sig(crate::airy::MIN_AIRY_RADIUS_PX),
        crate::airy::MAX_AUTO_SUPERSAMPLE, num(*wavelength_um), sig(*max_na_ks / *na),
        sig(*max_na_ks)
    )]
    AiryUnresolved {
        /// Numerical aperture.
        na: f64,
        /// Kernel scale, µm per pixel.
        ks: f64,
        /// Wavelength, µm.
        wavelength_um: f64,
        /// First-dark-ring radius in pixels.
        radius_px: f64,
        /// The largest `NA · ks` at this wavelength.
        max_na_ks: f64,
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
    /// The padded FFT grid of an image and its kernels would be larger than
    /// [`crate::fft::MAX_GRID_SIDE`] on a side.
    #[error(
        "a {rows}×{cols} image with kernels up to {kernel_rows}×{kernel_cols} needs an FFT grid \
         side above {max} points; use a smaller image or smaller kernels"
    )]
    GridTooLarge {
        /// Image rows.
        rows: usize,
        /// Image columns.
        cols: usize,
        /// Largest kernel rows.
        kernel_rows: usize,
        /// Largest kernel columns.
        kernel_cols: usize,
        /// The largest grid side allowed.
        max: usize,
    },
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

/// Check that a kernel size is a positive odd integer no larger than
/// [`crate::MAX_KERNEL_SIZE`].
///
/// # Errors
/// [`OpticsError::EvenKernelSize`], [`OpticsError::KernelSizeLimit`].
pub fn check_kernel_size(name: &'static str, value: usize) -> Result<()> {
    check_odd(name, value)?;
    if value > crate::MAX_KERNEL_SIZE {
        return Err(OpticsError::KernelSizeLimit {
            name,
            value,
            max: crate::MAX_KERNEL_SIZE,
        });
    }
    Ok(())
}

/// A derived number for a message, to 4 significant digits (`2.221e-20`,
/// `0.1667`, `13.33`).
pub fn sig(v: f64) -> String {
    if !v.is_finite() || v == 0.0 {
        return format!("{v}");
    }
    let a = v.abs();
    if (1e-4..1e9).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.3e}")
    }
}

/// A number for an error message: as it is, except that very large or very
/// small magnitudes use scientific notation (`1e308`, not 309 digits).
pub fn num(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && v != 0.0 && !(1e-4..1e9).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_for_messages() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(100001.0), "100001");
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(1e-20), "1e-20");
        assert_eq!(sig(2.2212531132337007e-308), "2.221e-308");
        assert_eq!(sig(1.0 / 6.0), "0.1667");
        assert_eq!(sig(13.327518679402203), "13.33");
        assert_eq!(sig(2.0124553205897326), "2.012");
        assert_eq!(sig(1234.7), "1235");
        assert_eq!(sig(f64::NAN), "NaN");
    }
}
