//! # dgmn-fit
//!
//! The fitting engine of the toolkit: find the degradation parameters whose
//! synthetic image matches a real droplet image best.
//!
//! * [`engine`]: model-independent — a [`Forward`] model (normalised point →
//!   image, per-thread scratch) and a prepared [`Distance`] make a
//!   [`FitObjective`] (an [`dgmn_optim::Objective`] over `(0, 100)^d`), and
//!   [`run_fit`] minimises it with any optimizer of `dgmn-optim`.
//!
//! No file I/O and no printing: progress crosses the boundary as a
//! [`dgmn_optim::Observer`].

pub mod engine;
mod error;

pub use engine::{BOX_HI, BOX_LO, Distance, FitObjective, FitOutcome, Forward, TimeSplit, run_fit};
pub use error::FitError;
