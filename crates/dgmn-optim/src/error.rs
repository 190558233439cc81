//! Typed errors of the optimizer library.

/// Everything that can be wrong with an optimization request.
///
/// Errors are returned before any evaluation is spent: bounds, budgets and
/// algorithm parameters are validated up front.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptError {
    /// The bounds describe a zero-dimensional box.
    #[error("bounds are empty: the search box needs at least one dimension")]
    EmptyBounds,
    /// Lower and upper bound vectors have different lengths.
    #[error("bounds have different lengths: {lower} lower values but {upper} upper values")]
    BoundsLengthMismatch {
        /// Length of the lower-bound vector.
        lower: usize,
        /// Length of the upper-bound vector.
        upper: usize,
    },
    /// A bound is NaN or infinite.
    #[error("bound of dimension {index} is not finite (lower {lower}, upper {upper})")]
    NonFiniteBound {
        /// Dimension index.
        index: usize,
        /// Lower value.
        lower: f64,
        /// Upper value.
        upper: f64,
    },
    /// A bound is inverted or has zero width.
    #[error(
        "bound of dimension {index} is inverted or empty: lower {lower} must be < upper {upper}"
    )]
    InvertedBound {
        /// Dimension index.
        index: usize,
        /// Lower value.
        lower: f64,
        /// Upper value.
        upper: f64,
    },
    /// The objective declares a dimension that differs from the bounds'.
    #[error(
        "dimension mismatch: the objective expects {expected} variables but the bounds have {got}"
    )]
    DimensionMismatch {
        /// Dimension the objective expects.
        expected: usize,
        /// Dimension of the bounds.
        got: usize,
    },
    /// Population too small for the algorithm.
    #[error("population size {got} is too small for {algorithm}: it needs at least {min}")]
    PopulationTooSmall {
        /// Algorithm name.
        algorithm: &'static str,
        /// Requested population.
        got: usize,
        /// Minimum population.
        min: usize,
    },
    /// The budget allows no work at all.
    #[error("empty budget: at least one iteration and one evaluation are needed")]
    EmptyBudget,
    /// An algorithm parameter is out of its valid range.
    #[error("invalid parameter `{name}` of {algorithm}: {reason}")]
    InvalidParameter {
        /// Algorithm name.
        algorithm: &'static str,
        /// Parameter name.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
}
