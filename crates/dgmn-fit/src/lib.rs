//! # dgmn-fit
//!
//! The fitting engine of the toolkit: find the degradation parameters whose
//! synthetic image matches a real droplet image best.
//!
//! * [`engine`]: model-independent — a [`Forward`] model (normalised point →
//!   image, per-thread scratch) and a prepared [`Distance`] make a
//!   [`FitObjective`] (an [`dgmn_optim::Objective`] over `(0, 100)^d`), and
//!   [`run_fit`] minimises it with any optimizer of `dgmn-optim`.
//! * [`dgmn`]: the DGMN problem — [`FitProblem`] (the cached renderer of
//!   `dgmn-degrade`, a metric of `dgmn-iqa` prepared on the real image, a
//!   pool of per-thread render buffers, a fixed noise seed) and [`fit`]
//!   (any [`dgmn_optim::algorithms::AlgoSpec`], agents, iterations, seed,
//!   evaluation mode, observer) → [`FitResult`].
//!
//! Per evaluation: decode the point, render with the fixed noise seed
//! (common random numbers), score against the prepared reference. Nothing
//! per evaluation plans an FFT, transforms the ideal image or prepares the
//! reference; render buffers are checked out of a pool (one per thread).
//!
//! No file I/O and no printing: progress crosses the boundary as a
//! [`dgmn_optim::Observer`].

pub mod dgmn;
pub mod engine;
mod error;

pub use dgmn::{DgmnForward, FitProblem, FitResult, MetricDistance, fit, render_once};
pub use engine::{BOX_HI, BOX_LO, Distance, FitObjective, FitOutcome, Forward, TimeSplit, run_fit};
pub use error::FitError;
