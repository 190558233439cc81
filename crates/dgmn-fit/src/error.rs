//! The errors of the fitting engine.

use dgmn_optim::OptError;

/// Everything that can go wrong while preparing or running a fit.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The optimizer rejected its parameters, the bounds or the budget.
    #[error("optimizer: {0}")]
    Optim(#[from] OptError),
    /// A normalised point could not be decoded into model parameters.
    #[error("decoding parameters: {0}")]
    Decode(String),
    /// The forward model failed to render.
    #[error("rendering: {0}")]
    Render(String),
    /// The metric failed (preparing the reference or scoring).
    #[error("metric: {0}")]
    Metric(String),
    /// The ideal and real images differ in size.
    #[error("image sizes differ: ideal is {ideal_h}×{ideal_w}, real is {real_h}×{real_w}")]
    ShapeMismatch {
        /// Ideal height.
        ideal_h: usize,
        /// Ideal width.
        ideal_w: usize,
        /// Real height.
        real_h: usize,
        /// Real width.
        real_w: usize,
    },
    /// An argument of the fit is invalid (agents, iterations, ranges).
    #[error("invalid {name}: {reason}")]
    Invalid {
        /// The argument.
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// No evaluation gave a finite score.
    #[error("no evaluation produced a finite score")]
    NoFiniteScore,
}
