//! # dgmn-optim
//!
//! Seeded, box-bounded, population-based metaheuristic optimizers behind one
//! small API, usable from any Rust project (this crate knows nothing of
//! images).
//!
//! * [`Objective`]: a `Sync` function of `&[f64]` to `f64` (closures qualify).
//! * [`Bounds`]: the search box, validated on construction.
//! * [`Budget`]: iterations, optionally capped by function evaluations
//!   (or evaluations alone, for equal-cost comparisons).
//! * [`Observer`]: sees every iteration (best so far, evaluations used) and
//!   may stop the run.
//! * [`Optimizer`]: the algorithms implement it; [`Optimizer::minimize`] runs
//!   one seeded run and returns an [`OptResult`].
//!
//! ```
//! use dgmn_optim::{Bounds, Budget, Optimizer, algorithms::Sca};
//! let sphere = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
//! let bounds = Bounds::uniform(5, -10.0, 10.0).unwrap();
//! let res = Sca::new(20).minimize(&sphere, &bounds, Budget::iterations(100), 7).unwrap();
//! assert!(res.best_f < 1.0);
//! assert!(bounds.contains(&res.best_x));
//! ```
//!
//! Determinism: every random draw comes from one PCG stream seeded by the
//! run's seed and is made on the calling thread; parallel evaluation
//! ([`EvalMode::Parallel`]) only computes objective values, which are
//! written back in population order. The same seed therefore gives
//! bit-identical results with any number of rayon threads.

pub mod algorithms;
mod core;
mod error;
mod evaluator;
pub mod trig;

pub use crate::core::{
    Bounds, Budget, Control, EvalMode, IterationInfo, NoObserver, Objective, Observer, OptResult,
    Optimizer, StopReason,
};
pub use crate::error::OptError;
pub use crate::evaluator::{Evaluator, Rng, rng_from_seed};
