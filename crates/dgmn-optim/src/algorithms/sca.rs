//! SCA, the Sine Cosine Algorithm (S. Mirjalili, "SCA: A Sine Cosine
//! Algorithm for solving optimization problems", *Knowledge-Based Systems*
//! 96:120–133, 2016), as in the author's released MATLAB code.
//!
//! Every iteration `t = 1..T`, with the destination `P` = best point found
//! so far (taken at the start of the iteration) and `r1 = a − t·a/T`
//! (a = 2, eq. 3.4), every coordinate of every agent moves (eq. 3.3):
//!
//! ```text
//! r2 = 2π·U, r3 = 2·U, r4 = U            (fresh per agent and dimension)
//! x ← x + r1·sin(r2)·|r3·P − x|   if r4 < 0.5
//! x ← x + r1·cos(r2)·|r3·P − x|   otherwise
//! ```
//!
//! then the agent is clamped to the box and evaluated. Every move is
//! accepted: the original has no greedy selection (mealpy's version adds
//! one; we do not). `T` is [`crate::Budget::schedule_len`].
//!
//! `sin(r2)` and `cos(r2)` are [`crate::trig`]'s `sin(π·2U)` and
//! `cos(π·2U)`: exact argument reduction, the same bits on every platform,
//! and one vectorised loop per agent. Up to revision 1
//! ([`crate::algorithms::AlgoSpec::revision`]) they were libm's `sin`/`cos`
//! of the rounded `2π·U`, which differ from these in the last bit now and
//! then, so runs of revision 2 differ from earlier ones (with the same
//! statistics). The draws of an iteration are made first, in the order of
//! the original loop, so the move itself is one loop without calls.
//!
//! Evaluations: `N + N·T`. Both [`EvalMode`]s give bit-identical results
//! (all agents move from the same destination before any is evaluated);
//! [`EvalMode::Parallel`] only evaluates the population with rayon.

use super::uniform_init;
use crate::{
    Bounds, Budget, EvalMode, Evaluator, Objective, Observer, OptError, OptResult, Optimizer,
    rng_from_seed,
};
use rand::Rng as _;

/// The Sine Cosine Algorithm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sca {
    /// Population size `N` (≥ 1).
    pub population: usize,
    /// Initial amplitude `a` of `r1` (2 in the paper; > 0).
    pub a: f64,
    /// Evaluation mode (sequential or rayon; same results).
    pub mode: EvalMode,
}

impl Sca {
    /// SCA with population `population`, `a = 2`, faithful mode.
    pub fn new(population: usize) -> Self {
        Self {
            population,
            a: 2.0,
            mode: EvalMode::Faithful,
        }
    }

    /// Set the evaluation mode.
    pub fn mode(mut self, mode: EvalMode) -> Self {
        self.mode = mode;
        self
    }

    /// Set the amplitude `a`.
    pub fn amplitude(mut self, a: f64) -> Self {
        self.a = a;
        self
    }
}

impl Default for Sca {
    fn default() -> Self {
        Self::new(50)
    }
}

impl Optimizer for Sca {
    fn name(&self) -> String {
        "SCA".to_string()
    }

    fn validate(&self) -> Result<(), OptError> {
        if self.population < 1 {
            return Err(OptError::PopulationTooSmall {
                algorithm: "SCA",
                got: self.population,
                min: 1,
            });
        }
        if !(self.a.is_finite() && self.a > 0.0) {
            return Err(OptError::InvalidParameter {
                algorithm: "SCA",
                name: "a",
                reason: format!("must be a finite positive number, got {}", self.a),
            });
        }
        Ok(())
    }

    fn run(
        &self,
        objective: &dyn Objective,
        bounds: &Bounds,
        budget: Budget,
        seed: u64,
        observer: &mut dyn Observer,
    ) -> Result<OptResult, OptError> {
        self.validate()?;
        let mut ev = Evaluator::new(objective, bounds, budget, self.mode, observer)?;
        let n = self.population;
        let d = bounds.dim();
        let mut rng = rng_from_seed(seed);
        let mut pop = vec![0.0; n * d];
        let mut fit = vec![0.0; n];
        uniform_init(&mut rng, bounds, &mut pop);
        ev.eval_batch(&pop, &mut fit);
        let schedule = budget.schedule_len(n as u64, n as u64) as f64;
        let mut dest = vec![0.0; d];
        // (U₂, U₃, U₄) per coordinate of every agent, in the order of the
        // original loop (agent by agent, coordinate by coordinate).
        let mut draws = vec![0.0; 3 * n * d];
        let arch = pulp::Arch::new();
        while ev.should_continue() {
            let t = (ev.iteration() + 1) as f64;
            let r1 = self.a - t * self.a / schedule;
            dest.copy_from_slice(ev.best_x());
            for u in draws.iter_mut() {
                *u = rng.random::<f64>();
            }
            for (row, u) in pop.chunks_exact_mut(d).zip(draws.chunks_exact(3 * d)) {
                arch.dispatch(MoveRow {
                    row,
                    dest: &dest,
                    draws: u,
                    r1,
                });
                bounds.clamp(row);
            }
            let m = ev.eval_batch(&pop, &mut fit);
            if !ev.end_iteration() || m < n {
                break;
            }
        }
        Ok(ev.finish())
    }
}

/// Eq. 3.3 for one agent: `x += r1·trig·|r3·p − x|` with `r2 = 2π·U₂`,
/// `r3 = 2·U₃`, `trig = sin(r2)` if `U₄ < ½` else `cos(r2)`, the draws laid
/// out as `(U₂, U₃, U₄)` per coordinate. `sin(2π·U₂)` is
/// [`crate::trig::sin_pi`]`(2·U₂)`: the same angle without rounding `2π·U₂`,
/// branch-free, so the loop vectorises (`pulp` dispatches it with the best
/// instruction set; the bits do not depend on it).
struct MoveRow<'a> {
    row: &'a mut [f64],
    dest: &'a [f64],
    draws: &'a [f64],
    r1: f64,
}

impl pulp::WithSimd for MoveRow<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            row,
            dest,
            draws,
            r1,
        } = self;
        for ((x, &p), u) in row.iter_mut().zip(dest).zip(draws.chunks_exact(3)) {
            let trig = crate::trig::sin_or_cos_pi(2.0 * u[0], u[2] >= 0.5);
            let r3 = 2.0 * u[1];
            *x += r1 * trig * (r3 * p - *x).abs();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The dispatched (vectorised) move gives the bits of the scalar one and
    /// of the plain loop it replaces, for any row length.
    #[test]
    fn move_row_is_the_same_on_every_instruction_set() {
        let mut g = rand_pcg::Pcg64Mcg::seed_from_u64(11);
        for d in [1usize, 2, 3, 4, 5, 7, 8, 13, 30, 31, 64, 100] {
            for _ in 0..20 {
                let x0: Vec<f64> = (0..d).map(|_| g.random_range(-100.0..100.0)).collect();
                let dest: Vec<f64> = (0..d).map(|_| g.random_range(-100.0..100.0)).collect();
                let draws: Vec<f64> = (0..3 * d).map(|_| g.random::<f64>()).collect();
                let r1 = g.random_range(0.0..2.0);
                let mut a = x0.clone();
                pulp::Arch::new().dispatch(MoveRow {
                    row: &mut a,
                    dest: &dest,
                    draws: &draws,
                    r1,
                });
                let mut b = x0.clone();
                pulp::WithSimd::with_simd(
                    MoveRow {
                        row: &mut b,
                        dest: &dest,
                        draws: &draws,
                        r1,
                    },
                    pulp::Scalar::new(),
                );
                let plain: Vec<f64> = x0
                    .iter()
                    .zip(&dest)
                    .zip(draws.chunks_exact(3))
                    .map(|((&x, &p), u)| {
                        let trig = if u[2] < 0.5 {
                            crate::trig::sin_pi(2.0 * u[0])
                        } else {
                            crate::trig::cos_pi(2.0 * u[0])
                        };
                        x + r1 * trig * (2.0 * u[1] * p - x).abs()
                    })
                    .collect();
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "dispatched vs scalar, d = {d}");
                assert_eq!(bits(&a), bits(&plain), "dispatched vs plain loop, d = {d}");
            }
        }
    }
}
