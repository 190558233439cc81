//! # dgmn-experiments
//!
//! The paper's experiments as a library (the I/O edge of the workspace):
//! `cargo xtask` and the tests drive it.
//!
//! Shared infrastructure, reusable by every study:
//! * [`protocol`]: study settings from TOML with command-line overrides;
//! * [`seed`]: per-run seeds from (base seed, algorithm, function, run) by a
//!   documented, version-stable hash;
//! * [`store`]: the append-only raw-results store (one JSON line per run)
//!   with resume and repair of a half-written last line;
//! * [`runner`]: runs the missing runs of a study in parallel with rayon,
//!   appending each result as it finishes, with a progress callback;
//! * [`stats`]: rank-sum, Friedman and descriptive statistics;
//! * [`mod@format`]: numbers in the paper's `1.23E-04` style;
//! * [`plot`]: figure helpers (embedded font, log-scale panels).
//!
//! Studies: [`mod@bench`] (the benchmark-function runs), [`table2`] (Table 2,
//! Figure 5, timing), [`bias`] (the centre-bias audit).

pub mod bench;
pub mod bias;
pub mod droplets;
pub mod error;
pub mod fig5;
pub mod format;
pub mod plot;
pub mod protocol;
pub mod report;
pub mod runner;
pub mod seed;
pub mod stats;
pub mod store;
pub mod table2;

pub use error::{ExpError, Result};
