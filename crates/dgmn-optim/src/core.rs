//! The public vocabulary of the library: objectives, bounds, budgets,
//! observers, results and the [`Optimizer`] trait.

use crate::error::OptError;
use serde::{Deserialize, Serialize};

/// A function to minimise.
///
/// It must be `Sync` so that a population can be evaluated in parallel.
/// Any `Fn(&[f64]) -> f64 + Sync` closure is an objective. A NaN result is
/// treated as the worst possible value (`+inf`), counted, and never becomes
/// the best point.
pub trait Objective: Sync {
    /// Evaluate the objective at `x` (its length is the bounds' dimension).
    fn evaluate(&self, x: &[f64]) -> f64;

    /// The dimension this objective expects, if it has a fixed one.
    ///
    /// When `Some(d)`, runs with bounds of another dimension are rejected
    /// with [`OptError::DimensionMismatch`] before any evaluation.
    fn dim(&self) -> Option<usize> {
        None
    }

    /// Evaluate the `out.len()` points stored row-major in `xs` (a
    /// generation) into `out`, on rayon when `parallel`. The default calls
    /// [`Objective::evaluate`] per row; an objective that can score many
    /// points faster at once (a batched image metric) overrides it. It must
    /// give each row the value `evaluate` would, whatever the thread count.
    fn evaluate_batch(&self, xs: &[f64], out: &mut [f64], parallel: bool) {
        let Some(d) = xs.len().checked_div(out.len()) else {
            return;
        };
        if parallel && out.len() > 1 {
            use rayon::prelude::*;
            out.par_iter_mut()
                .zip(xs.par_chunks_exact(d))
                .for_each(|(o, x)| *o = self.evaluate(x));
        } else {
            for (o, x) in out.iter_mut().zip(xs.chunks_exact(d)) {
                *o = self.evaluate(x);
            }
        }
    }
}

impl<F> Objective for F
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    fn evaluate(&self, x: &[f64]) -> f64 {
        self(x)
    }
}

/// An axis-aligned search box `lower[i] <= x[i] <= upper[i]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Bounds {
    /// A box from explicit lower and upper vectors.
    ///
    /// # Errors
    /// Empty vectors, different lengths, non-finite values, or any
    /// `lower[i] >= upper[i]`.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, OptError> {
        if lower.len() != upper.len() {
            return Err(OptError::BoundsLengthMismatch {
                lower: lower.len(),
                upper: upper.len(),
            });
        }
        if lower.is_empty() {
            return Err(OptError::EmptyBounds);
        }
        for (index, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if !lo.is_finite() || !hi.is_finite() {
                return Err(OptError::NonFiniteBound {
                    index,
                    lower: lo,
                    upper: hi,
                });
            }
            if lo >= hi {
                return Err(OptError::InvertedBound {
                    index,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(Self { lower, upper })
    }

    /// The same interval `[lo, hi]` in every one of `dim` dimensions.
    ///
    /// # Errors
    /// As [`Bounds::new`].
    pub fn uniform(dim: usize, lo: f64, hi: f64) -> Result<Self, OptError> {
        Self::new(vec![lo; dim], vec![hi; dim])
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Width `upper[i] - lower[i]` of dimension `i`.
    pub fn width(&self, i: usize) -> f64 {
        self.upper[i] - self.lower[i]
    }

    /// Centre `(lower[i] + upper[i]) / 2` of dimension `i`.
    pub fn center(&self, i: usize) -> f64 {
        0.5 * (self.lower[i] + self.upper[i])
    }

    /// Whether `x` has the box's dimension and lies inside it (closed box).
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim()
            && x.iter()
                .zip(self.lower.iter().zip(&self.upper))
                .all(|(&v, (&lo, &hi))| v >= lo && v <= hi)
    }

    /// Clamp every coordinate of `x` into the box (NaN goes to the lower bound).
    pub fn clamp(&self, x: &mut [f64]) {
        for ((v, &lo), &hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            *v = if v.is_nan() { lo } else { v.clamp(lo, hi) };
        }
    }
}

/// How long a run may go on: iterations, evaluations, or both (whichever
/// ends first).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Budget {
    /// Maximum number of iterations (generations); `usize::MAX` for none.
    pub max_iters: usize,
    /// Optional cap on objective evaluations, initialisation included.
    pub max_evals: Option<u64>,
}

impl Budget {
    /// A budget of `t` iterations and no evaluation cap.
    pub fn iterations(t: usize) -> Self {
        Self {
            max_iters: t,
            max_evals: None,
        }
    }

    /// A budget of `e` evaluations and no iteration limit (equal-cost
    /// comparisons between algorithms).
    pub fn evaluations(e: u64) -> Self {
        Self {
            max_iters: usize::MAX,
            max_evals: Some(e),
        }
    }

    /// Add (or replace) an evaluation cap.
    pub fn with_max_evals(mut self, e: u64) -> Self {
        self.max_evals = Some(e);
        self
    }

    /// The iteration count an algorithm should use for schedules that depend
    /// on `t / T` (SCA's `r1`, MISABO's lens factor, SFO's attack power),
    /// given how many evaluations one iteration costs. With an iteration
    /// budget this is `max_iters`; with an evaluation budget alone it is the
    /// number of whole iterations that fit after `init_evals`.
    pub fn schedule_len(&self, init_evals: u64, evals_per_iter: u64) -> usize {
        if self.max_iters != usize::MAX {
            return self.max_iters;
        }
        match self.max_evals {
            Some(e) => {
                let per = evals_per_iter.max(1);
                (e.saturating_sub(init_evals) / per).max(1) as usize
            }
            None => usize::MAX,
        }
    }

    /// Validate: at least one iteration and, if capped, one evaluation.
    ///
    /// # Errors
    /// [`OptError::EmptyBudget`].
    pub fn validate(&self) -> Result<(), OptError> {
        if self.max_iters == 0 || self.max_evals == Some(0) {
            return Err(OptError::EmptyBudget);
        }
        if self.max_iters == usize::MAX && self.max_evals.is_none() {
            return Err(OptError::EmptyBudget);
        }
        Ok(())
    }
}

/// How a population is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EvalMode {
    /// The behaviour of the algorithm's original code (for SABO: agents
    /// updated one after another, each seeing its predecessors' new
    /// positions). Evaluations happen on the calling thread.
    #[default]
    Faithful,
    /// Generation-wise: all candidates of a phase are generated from the
    /// same population snapshot and evaluated together in parallel with
    /// rayon. Meant for expensive objectives (image fitting); results are
    /// still deterministic for a seed.
    Parallel,
}

/// What an observer sees after every iteration.
#[derive(Debug, Clone, Copy)]
pub struct IterationInfo<'a> {
    /// 1-based index of the iteration just finished.
    pub iteration: usize,
    /// Objective evaluations spent so far, initialisation included.
    pub evaluations: u64,
    /// Best objective value found so far.
    pub best_f: f64,
    /// Point where `best_f` was found.
    pub best_x: &'a [f64],
}

/// An observer's answer: go on or stop now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Control {
    /// Continue the run.
    Continue,
    /// Stop after this iteration (e.g. Ctrl-C); the result is still returned.
    Stop,
}

/// Sees every iteration of a run (convergence logging, progress bars,
/// interruption).
pub trait Observer {
    /// Called once after every iteration.
    fn observe(&mut self, info: &IterationInfo<'_>) -> Control;
}

impl<F> Observer for F
where
    F: FnMut(&IterationInfo<'_>) -> Control,
{
    fn observe(&mut self, info: &IterationInfo<'_>) -> Control {
        self(info)
    }
}

/// An observer that does nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _info: &IterationInfo<'_>) -> Control {
        Control::Continue
    }
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// The iteration budget was used up.
    MaxIterations,
    /// The evaluation cap was reached.
    MaxEvaluations,
    /// An observer asked to stop.
    Observer,
}

/// The outcome of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OptResult {
    /// Best point found (always inside the bounds).
    pub best_x: Vec<f64>,
    /// Objective value at `best_x` (`+inf` if every evaluation was NaN).
    pub best_f: f64,
    /// Objective evaluations spent, initialisation included.
    pub evaluations: u64,
    /// Iterations completed (a final partial one included).
    pub iterations: usize,
    /// Best-so-far value after each iteration (non-increasing).
    pub history: Vec<f64>,
    /// Evaluations spent at the end of each iteration.
    pub history_evals: Vec<u64>,
    /// Evaluations whose objective value was NaN (treated as `+inf`).
    pub nan_evaluations: u64,
    /// Why the run ended.
    pub stop_reason: StopReason,
}

/// A seeded, bounded minimiser.
pub trait Optimizer {
    /// Short, stable name used in tables and on the command line
    /// (for example `"MISABO"` or `"SABO+Sobol"`).
    fn name(&self) -> String;

    /// Check the algorithm's own parameters (population size, rates, …).
    ///
    /// # Errors
    /// [`OptError::PopulationTooSmall`] or [`OptError::InvalidParameter`].
    fn validate(&self) -> Result<(), OptError>;

    /// One run with an observer. Implementations validate everything
    /// (their parameters, the bounds against the objective, the budget)
    /// before the first evaluation.
    ///
    /// # Errors
    /// Any [`OptError`] from validation; nothing fails once the run started.
    fn run(
        &self,
        objective: &dyn Objective,
        bounds: &Bounds,
        budget: Budget,
        seed: u64,
        observer: &mut dyn Observer,
    ) -> Result<OptResult, OptError>;

    /// One run without an observer.
    ///
    /// # Errors
    /// As [`Optimizer::run`].
    fn minimize<O: Objective>(
        &self,
        objective: &O,
        bounds: &Bounds,
        budget: Budget,
        seed: u64,
    ) -> Result<OptResult, OptError>
    where
        Self: Sized,
    {
        self.run(objective, bounds, budget, seed, &mut NoObserver)
    }
}
