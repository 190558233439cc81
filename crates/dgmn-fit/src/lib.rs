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
//! The product's fit of a photograph builds on these:
//!
//! * [`camera`]: camera-adaptive ranges (sized by the photograph's measured edge width, θ over
//!   the half-circle centred on the measured blur direction) and measured noise;
//! * [`texture`]: the noise texture chosen by the photograph's evidence (the camera's JPEG
//!   coding, a kernel from the measured correlation, or white);
//! * [`settings`]: [`FitSettings`], everything that decides a fit (TOML, `fit.toml`);
//! * [`job`]: [`prepare`] (measure, derive the ideal, choose ranges and noise, build the
//!   problem) and [`run`];
//! * [`report`]: the outputs in memory — parameters that reproduce the synthetic image, the
//!   settings that rerun the fit, figures, `report.json`, the realism report — and parameters
//!   at a range end ([`bound_hits`]).
//!
//! No file I/O and no printing: progress crosses the boundary as a
//! [`dgmn_optim::Observer`]; outputs leave as bytes for the caller to write.

pub mod calibrate;
pub mod camera;
pub mod dgmn;
pub mod engine;
mod error;
pub mod job;
pub mod report;
pub mod settings;
pub mod texture;

pub use camera::{NoiseChoice, camera_ranges};
pub use dgmn::{DgmnForward, FitProblem, FitResult, MetricDistance, fit, render_once};
pub use engine::{BOX_HI, BOX_LO, Distance, FitObjective, FitOutcome, Forward, TimeSplit, run_fit};
pub use error::FitError;
pub use job::{CameraReport, FitInput, PreparedFit, prepare, run};
pub use report::{
    BoundHit, FitOutputs, FitReport, OUTPUT_FILES, RealismSummary, bound_hits, build_outputs,
    summary_lines,
};
pub use settings::{
    DEFAULT_ALGO, DEFAULT_FIT_METRIC, FitSettings, NoiseSetting, RangesName, RangesSetting,
    TextureSetting, score_label,
};
pub use texture::{JpegOrigin, TextureChoice, TextureDecision};
