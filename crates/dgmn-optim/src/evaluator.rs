//! The shared bookkeeping every algorithm runs through: evaluation counting,
//! the evaluation cap, NaN handling, best-so-far tracking, convergence
//! history and the observer.

use crate::core::{
    Bounds, Budget, Control, EvalMode, IterationInfo, Objective, Observer, OptResult, StopReason,
};
use crate::error::OptError;
use rand::SeedableRng;

/// The random-number generator every algorithm uses (PCG 64-bit MCG).
pub type Rng = rand_pcg::Pcg64Mcg;

/// The algorithm's generator for a run seed.
pub fn rng_from_seed(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// Counts evaluations, enforces the budget, tracks the best point and the
/// history, and calls the observer. Algorithms (ours, or yours in another
/// crate) evaluate only through it, so that every algorithm is measured the
/// same way.
///
/// Typical loop:
/// ```ignore
/// let mut ev = Evaluator::new(objective, bounds, budget, mode, observer)?;
/// ev.eval_batch(&pop, &mut fit);            // initialisation
/// while ev.should_continue() {
///     // ... generate candidates, ev.eval(..) or ev.eval_batch(..) ...
///     ev.end_iteration();
/// }
/// Ok(ev.finish())
/// ```
pub struct Evaluator<'a> {
    objective: &'a dyn Objective,
    bounds: &'a Bounds,
    budget: Budget,
    mode: EvalMode,
    observer: &'a mut dyn Observer,
    evals: u64,
    nan_evals: u64,
    best_f: f64,
    best_x: Vec<f64>,
    iteration: usize,
    history: Vec<f64>,
    history_evals: Vec<u64>,
    stop: Option<StopReason>,
}

impl<'a> Evaluator<'a> {
    /// Validate the budget and the objective's dimension, and start counting.
    ///
    /// # Errors
    /// [`OptError::EmptyBudget`], [`OptError::DimensionMismatch`].
    pub fn new(
        objective: &'a dyn Objective,
        bounds: &'a Bounds,
        budget: Budget,
        mode: EvalMode,
        observer: &'a mut dyn Observer,
    ) -> Result<Self, OptError> {
        budget.validate()?;
        if let Some(expected) = objective.dim()
            && expected != bounds.dim()
        {
            return Err(OptError::DimensionMismatch {
                expected,
                got: bounds.dim(),
            });
        }
        Ok(Self {
            objective,
            bounds,
            budget,
            mode,
            observer,
            evals: 0,
            nan_evals: 0,
            best_f: f64::INFINITY,
            best_x: bounds
                .lower()
                .iter()
                .zip(bounds.upper())
                .map(|(l, u)| 0.5 * (l + u))
                .collect(),
            iteration: 0,
            history: Vec::new(),
            history_evals: Vec::new(),
            stop: None,
        })
    }

    /// Dimension of the problem.
    pub fn dim(&self) -> usize {
        self.bounds.dim()
    }

    /// The search box.
    pub fn bounds(&self) -> &'a Bounds {
        self.bounds
    }

    /// The budget of this run.
    pub fn budget(&self) -> Budget {
        self.budget
    }

    /// The evaluation mode requested by the algorithm's configuration.
    pub fn mode(&self) -> EvalMode {
        self.mode
    }

    /// Evaluations spent so far.
    pub fn evaluations(&self) -> u64 {
        self.evals
    }

    /// Iterations completed so far.
    pub fn iteration(&self) -> usize {
        self.iteration
    }

    /// Best value found so far.
    pub fn best_f(&self) -> f64 {
        self.best_f
    }

    /// Point of the best value found so far.
    pub fn best_x(&self) -> &[f64] {
        &self.best_x
    }

    /// Evaluations left before the cap (`None`: no cap).
    pub fn remaining_evals(&self) -> Option<u64> {
        self.budget.max_evals.map(|m| m.saturating_sub(self.evals))
    }

    /// Whether the evaluation cap is reached.
    pub fn evals_exhausted(&self) -> bool {
        self.remaining_evals() == Some(0)
    }

    fn record(&mut self, x: &[f64], f: f64) -> f64 {
        self.evals += 1;
        let f = if f.is_nan() {
            self.nan_evals += 1;
            f64::INFINITY
        } else {
            f
        };
        if f < self.best_f {
            self.best_f = f;
            self.best_x.copy_from_slice(x);
        }
        f
    }

    /// Evaluate one point (on the calling thread). Returns `None`, without
    /// evaluating, once the evaluation cap is reached. NaN becomes `+inf`.
    pub fn eval(&mut self, x: &[f64]) -> Option<f64> {
        debug_assert_eq!(x.len(), self.dim());
        if self.evals_exhausted() {
            return None;
        }
        let f = self.objective.evaluate(x);
        Some(self.record(x, f))
    }

    /// Evaluate `n = out.len()` points stored row-major in `xs`
    /// (`xs.len() == n * dim`) with one [`Objective::evaluate_batch`] call.
    /// In [`EvalMode::Parallel`] the values are computed with rayon; bookkeeping is always done in row order, so the
    /// result does not depend on the thread count. If the cap leaves room
    /// for only `k < n` evaluations, the first `k` rows are evaluated and
    /// the others get `+inf`. Returns the number evaluated.
    pub fn eval_batch(&mut self, xs: &[f64], out: &mut [f64]) -> usize {
        let d = self.dim();
        assert_eq!(
            xs.len(),
            out.len() * d,
            "eval_batch: xs must hold out.len() rows of dim values"
        );
        let n = match self.remaining_evals() {
            Some(r) => out.len().min(r as usize),
            None => out.len(),
        };
        self.objective
            .evaluate_batch(&xs[..n * d], &mut out[..n], self.mode == EvalMode::Parallel);
        for i in 0..n {
            out[i] = self.record(&xs[i * d..(i + 1) * d], out[i]);
        }
        for o in &mut out[n..] {
            *o = f64::INFINITY;
        }
        n
    }

    /// Whether another iteration may start: iterations and evaluations
    /// left, and the observer has not asked to stop.
    pub fn should_continue(&mut self) -> bool {
        if self.stop.is_some() {
            return false;
        }
        if self.evals_exhausted() {
            self.stop = Some(StopReason::MaxEvaluations);
            return false;
        }
        if self.iteration >= self.budget.max_iters {
            self.stop = Some(StopReason::MaxIterations);
            return false;
        }
        true
    }

    /// Close an iteration: record the history and ask the observer.
    /// Returns `true` if the run may go on.
    pub fn end_iteration(&mut self) -> bool {
        self.iteration += 1;
        self.history.push(self.best_f);
        self.history_evals.push(self.evals);
        let info = IterationInfo {
            iteration: self.iteration,
            evaluations: self.evals,
            best_f: self.best_f,
            best_x: &self.best_x,
        };
        if self.observer.observe(&info) == Control::Stop {
            self.stop = Some(StopReason::Observer);
        }
        self.should_continue()
    }

    /// The result of the run.
    pub fn finish(mut self) -> OptResult {
        let stop_reason = match self.stop {
            Some(s) => s,
            None => {
                if self.evals_exhausted() {
                    StopReason::MaxEvaluations
                } else {
                    StopReason::MaxIterations
                }
            }
        };
        self.bounds.clamp(&mut self.best_x);
        OptResult {
            best_x: self.best_x,
            best_f: self.best_f,
            evaluations: self.evals,
            iterations: self.iteration,
            history: self.history,
            history_evals: self.history_evals,
            nan_evaluations: self.nan_evals,
            stop_reason,
        }
    }
}
