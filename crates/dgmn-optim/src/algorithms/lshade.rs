//! L-SHADE: success-history adaptive differential evolution with linear
//! population size reduction.
//!
//! R. Tanabe and A. Fukunaga, "Improving the search performance of SHADE
//! using linear population size reduction", IEEE CEC 2014, pp. 1658–1665,
//! following the paper and the authors' released C++ code (`lshade.cc`):
//!
//! * Initial population of N_init = round(18·D) (or the given size) uniform
//!   in the box; memories M_CR = M_F = 0.5 of H = 6 slots; archive of at
//!   most round(2.6·N) parents; p = 0.11.
//! * For each individual i: a random slot r; CR_i = 0 if M_CR(r) is the
//!   terminal value ⊥, else N(M_CR(r), 0.1) clipped to [0, 1]; F_i drawn
//!   from Cauchy(M_F(r), 0.1), redrawn while ≤ 0, truncated to 1.
//! * current-to-pbest/1/bin with archive:
//!   v = x_i + F_i (x_pbest − x_i) + F_i (x_r1 − x̃_r2), x_pbest uniform
//!   among the max(2, round(p·N)) best, r1 ∈ P \ {i}, r2 ∈ P ∪ A \ {i, r1}
//!   (index test as in the released code), binomial crossover with one
//!   forced coordinate j_rand.
//! * Bounds as the paper: a coordinate below l becomes (l + x_i)/2, above
//!   u becomes (u + x_i)/2 (midpoint between the parent and the bound).
//! * Selection u_i replaces x_i when f(u_i) ≤ f(x_i); when strictly
//!   better, the parent enters the archive (a random member is overwritten
//!   when full) and (CR_i, F_i, |f(x_i) − f(u_i)|) is recorded.
//! * Memory update at slot k (cycling) when there was a success:
//!   M_F(k) = weighted Lehmer mean Σw F²/Σw F, with w ∝ |Δf|;
//!   M_CR(k) = ⊥ if M_CR(k) = ⊥ or max S_CR = 0 (the paper's terminal
//!   rule; the released code resets the slot first, so there ⊥ is not
//!   sticky), else the weighted Lehmer mean of S_CR. When some |Δf| are
//!   infinite (a parent whose value was NaN, i.e. `+inf`), those successes
//!   share the weight equally.
//! * Linear population size reduction after every generation:
//!   N_{G+1} = round(N_init + (N_min − N_init)·NFE/MAX_NFE), N_min = 4,
//!   deleting the worst individuals (first worst first, order kept) and
//!   trimming the archive at random to round(2.6·N).
//!
//! **Budget conversion.** With an evaluation budget, MAX_NFE is the cap
//! (the paper's rule). With an iteration budget of T generations alone the
//! reduction runs linearly in generations, N_g = round(N_init + (N_min −
//! N_init)·g/T), so the population reaches N_min at the last generation;
//! this is the NFE rule with MAX_NFE equal to the evaluations that T
//! generations spend. With both, the evaluation rule is used when the cap
//! is below those expected evaluations, N_init + T·(N_init + N_min)/2, and
//! the generation rule otherwise.
//!
//! **Evaluation mode.** The trial vectors of a generation are all built
//! from the same population (as in the released code) on the calling
//! thread before any is evaluated, so [`EvalMode::Faithful`] (sequential)
//! and [`EvalMode::Parallel`] (rayon through [`Evaluator::eval_batch`])
//! give bit-identical results.

use crate::{
    Bounds, Budget, EvalMode, Evaluator, Objective, Observer, OptError, OptResult, Optimizer,
    rng_from_seed,
};
use rand::Rng as _;
use rand_distr::StandardNormal;

const NAME: &str = "L-SHADE";

/// L-SHADE (Tanabe & Fukunaga, CEC 2014). See the [module docs](self).
///
/// ```
/// use dgmn_optim::{Bounds, Budget, Optimizer, algorithms::lshade::LShade};
/// // Rastrigin in 5-D, shifted to 1.5 in every coordinate.
/// let f = |x: &[f64]| {
///     x.iter()
///         .map(|v| {
///             let t = v - 1.5;
///             t * t - 10.0 * (2.0 * std::f64::consts::PI * t).cos() + 10.0
///         })
///         .sum::<f64>()
/// };
/// let bounds = Bounds::uniform(5, -5.12, 5.12).unwrap();
/// let res = LShade::with_population(0)
///     .minimize(&f, &bounds, Budget::evaluations(30_000), 1)
///     .unwrap();
/// assert!(res.best_f < 1e-8);
/// ```
#[derive(Debug, Clone)]
pub struct LShade {
    pop: usize,
    mode: EvalMode,
    memory_size: usize,
    archive_rate: f64,
    p_best: f64,
    min_pop: usize,
}

impl Default for LShade {
    fn default() -> Self {
        Self::with_population(0)
    }
}

/// Terminal value ⊥ of the CR memory.
const TERMINAL: f64 = -1.0;

impl LShade {
    /// L-SHADE with initial population `pop` (0 = the paper's
    /// round(18·D)), reduced linearly to 4.
    pub fn with_population(pop: usize) -> Self {
        Self {
            pop,
            mode: EvalMode::Faithful,
            memory_size: 6,
            archive_rate: 2.6,
            p_best: 0.11,
            min_pop: 4,
        }
    }

    /// Evaluation mode (results are identical in both modes; `Parallel`
    /// evaluates each generation with rayon).
    pub fn mode(mut self, mode: EvalMode) -> Self {
        self.mode = mode;
        self
    }

    /// Number H of success-history slots (default 6).
    pub fn memory_size(mut self, h: usize) -> Self {
        self.memory_size = h;
        self
    }

    /// Archive size relative to the population (default 2.6; 0 disables
    /// the archive).
    pub fn archive_rate(mut self, rate: f64) -> Self {
        self.archive_rate = rate;
        self
    }

    /// Fraction p of the population from which x_pbest is drawn
    /// (default 0.11).
    pub fn p_best(mut self, p: f64) -> Self {
        self.p_best = p;
        self
    }

    /// Final population size N_min of the linear reduction (default 4).
    pub fn min_population(mut self, n: usize) -> Self {
        self.min_pop = n;
        self
    }

    /// The initial population used for dimension `dim`.
    pub fn initial_population(&self, dim: usize) -> usize {
        if self.pop == 0 {
            ((18 * dim) as f64).round().max(self.min_pop as f64) as usize
        } else {
            self.pop
        }
    }
}

fn invalid(name: &'static str, reason: String) -> OptError {
    OptError::InvalidParameter {
        algorithm: NAME,
        name,
        reason,
    }
}

impl Optimizer for LShade {
    fn name(&self) -> String {
        NAME.to_string()
    }

    fn validate(&self) -> Result<(), OptError> {
        if self.min_pop < 4 {
            return Err(invalid(
                "min_population",
                format!(
                    "must be >= 4 (current-to-pbest/1 needs 4 members), got {}",
                    self.min_pop
                ),
            ));
        }
        if self.pop != 0 && self.pop < self.min_pop {
            return Err(OptError::PopulationTooSmall {
                algorithm: NAME,
                got: self.pop,
                min: self.min_pop,
            });
        }
        if self.memory_size == 0 {
            return Err(invalid("memory_size", "must be >= 1".to_string()));
        }
        if !(self.archive_rate.is_finite() && self.archive_rate >= 0.0) {
            return Err(invalid(
                "archive_rate",
                format!("must be finite and >= 0, got {}", self.archive_rate),
            ));
        }
        if !(self.p_best > 0.0 && self.p_best <= 1.0) {
            return Err(invalid(
                "p_best",
                format!("must be in (0, 1], got {}", self.p_best),
            ));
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
        let d = bounds.dim();
        let n_init = self.initial_population(d);
        if n_init < self.min_pop {
            return Err(OptError::PopulationTooSmall {
                algorithm: NAME,
                got: n_init,
                min: self.min_pop,
            });
        }
        let mut ev = Evaluator::new(objective, bounds, budget, self.mode, observer)?;
        let mut rng = rng_from_seed(seed);
        let (lo, hi) = (bounds.lower(), bounds.upper());
        let schedule = Schedule::new(budget, n_init, self.min_pop);

        // Initialisation.
        let mut np = n_init;
        let mut pop: Vec<f64> = (0..np * d)
            .map(|k| {
                let j = k % d;
                (lo[j] + rng.random::<f64>() * (hi[j] - lo[j])).clamp(lo[j], hi[j])
            })
            .collect();
        let mut fit = vec![0.0; np];
        let n = ev.eval_batch(&pop, &mut fit);
        if n < np {
            return Ok(ev.finish());
        }

        let h = self.memory_size;
        let mut m_cr = vec![0.5; h];
        let mut m_f = vec![0.5; h];
        let mut k_mem = 0usize;
        let arc_size = |np: usize| (np as f64 * self.archive_rate).round() as usize;
        let mut arc_cap = arc_size(np);
        let mut archive: Vec<f64> = Vec::with_capacity(arc_cap * d);
        let mut trials = vec![0.0; np * d];
        let mut tfit = vec![0.0; np];
        let mut crs = vec![0.0; np];
        let mut fs = vec![0.0; np];
        let mut order: Vec<usize> = (0..np).collect();
        let mut s_cr: Vec<f64> = Vec::new();
        let mut s_f: Vec<f64> = Vec::new();
        let mut s_df: Vec<f64> = Vec::new();
        let mut weights: Vec<f64> = Vec::new();
        let mut generation = 0usize;

        while ev.should_continue() {
            order.clear();
            order.extend(0..np);
            order.sort_unstable_by(|&a, &b| fit[a].total_cmp(&fit[b]).then(a.cmp(&b)));
            let p_num = ((np as f64 * self.p_best).round() as usize).clamp(2, np);
            let n_arc = archive.len() / d;
            for i in 0..np {
                let r = rng.random_range(0..h);
                let cr = if m_cr[r] == TERMINAL {
                    0.0
                } else {
                    let g: f64 = rng.sample(StandardNormal);
                    (m_cr[r] + 0.1 * g).clamp(0.0, 1.0)
                };
                let f = loop {
                    let u: f64 = rng.random();
                    let f = m_f[r] + 0.1 * (std::f64::consts::PI * (u - 0.5)).tan();
                    if f > 0.0 {
                        break f.min(1.0);
                    }
                };
                crs[i] = cr;
                fs[i] = f;
                let pbest = order[rng.random_range(0..p_num)];
                let r1 = loop {
                    let r1 = rng.random_range(0..np);
                    if r1 != i {
                        break r1;
                    }
                };
                let r2 = loop {
                    let r2 = rng.random_range(0..np + n_arc);
                    if r2 != i && r2 != r1 {
                        break r2;
                    }
                };
                let jrand = rng.random_range(0..d);
                let xi = &pop[i * d..(i + 1) * d];
                let xp = &pop[pbest * d..(pbest + 1) * d];
                let x1 = &pop[r1 * d..(r1 + 1) * d];
                let x2 = if r2 < np {
                    &pop[r2 * d..(r2 + 1) * d]
                } else {
                    &archive[(r2 - np) * d..(r2 - np + 1) * d]
                };
                let u = &mut trials[i * d..(i + 1) * d];
                for j in 0..d {
                    u[j] = if j == jrand || rng.random::<f64>() < cr {
                        let v = xi[j] + f * (xp[j] - xi[j]) + f * (x1[j] - x2[j]);
                        if v < lo[j] {
                            0.5 * (lo[j] + xi[j])
                        } else if v > hi[j] {
                            0.5 * (hi[j] + xi[j])
                        } else {
                            v
                        }
                    } else {
                        xi[j]
                    };
                }
            }
            let n = ev.eval_batch(&trials[..np * d], &mut tfit[..np]);
            if n < np {
                ev.end_iteration();
                break;
            }

            // Selection, archive, success records.
            s_cr.clear();
            s_f.clear();
            s_df.clear();
            for i in 0..np {
                if tfit[i] < fit[i] {
                    s_df.push((fit[i] - tfit[i]).abs());
                    s_cr.push(crs[i]);
                    s_f.push(fs[i]);
                    if arc_cap > 0 {
                        let parent = &pop[i * d..(i + 1) * d];
                        if archive.len() / d < arc_cap {
                            archive.extend_from_slice(parent);
                        } else {
                            let a = rng.random_range(0..arc_cap);
                            archive[a * d..(a + 1) * d].copy_from_slice(parent);
                        }
                    }
                }
                if tfit[i] <= fit[i] {
                    fit[i] = tfit[i];
                    pop[i * d..(i + 1) * d].copy_from_slice(&trials[i * d..(i + 1) * d]);
                }
            }

            // Success-history memory update.
            if !s_f.is_empty() {
                success_weights(&s_df, &mut weights);
                let (mut f2, mut f1, mut c2, mut c1) = (0.0, 0.0, 0.0, 0.0);
                for ((w, f), cr) in weights.iter().zip(&s_f).zip(&s_cr) {
                    f2 += w * f * f;
                    f1 += w * f;
                    c2 += w * cr * cr;
                    c1 += w * cr;
                }
                m_f[k_mem] = f2 / f1;
                let max_cr = s_cr.iter().cloned().fold(0.0, f64::max);
                m_cr[k_mem] = if m_cr[k_mem] == TERMINAL || max_cr == 0.0 {
                    TERMINAL
                } else {
                    c2 / c1
                };
                k_mem = (k_mem + 1) % h;
            }

            // Linear population size reduction.
            generation += 1;
            let plan = schedule
                .size_after(generation, ev.evaluations())
                .max(self.min_pop);
            while np > plan {
                let mut worst = 0;
                for j in 1..np {
                    if fit[j] > fit[worst] {
                        worst = j;
                    }
                }
                pop.drain(worst * d..(worst + 1) * d);
                fit.remove(worst);
                np -= 1;
            }
            arc_cap = arc_size(np);
            while archive.len() / d > arc_cap {
                let a = rng.random_range(0..archive.len() / d);
                archive.drain(a * d..(a + 1) * d);
            }

            if !ev.end_iteration() {
                break;
            }
        }
        Ok(ev.finish())
    }
}

/// Weights ∝ |Δf| of the successes; infinite improvements share the
/// weight equally.
fn success_weights(df: &[f64], w: &mut Vec<f64>) {
    w.clear();
    let n_inf = df.iter().filter(|v| v.is_infinite()).count();
    let sum: f64 = df.iter().sum();
    for &v in df {
        w.push(if n_inf > 0 {
            if v.is_infinite() {
                1.0 / n_inf as f64
            } else {
                0.0
            }
        } else if sum > 0.0 {
            v / sum
        } else {
            1.0 / df.len() as f64
        });
    }
}

/// The linear population size reduction plan (see the module docs).
enum Schedule {
    /// By evaluations: MAX_NFE.
    Evals {
        n_init: usize,
        n_min: usize,
        max_nfe: u64,
    },
    /// By generations: T.
    Gens {
        n_init: usize,
        n_min: usize,
        t: usize,
    },
}

impl Schedule {
    fn new(budget: Budget, n_init: usize, n_min: usize) -> Self {
        let gens = Self::Gens {
            n_init,
            n_min,
            t: budget.max_iters,
        };
        match budget.max_evals {
            None => gens,
            Some(max_nfe) if budget.max_iters == usize::MAX => Self::Evals {
                n_init,
                n_min,
                max_nfe,
            },
            Some(max_nfe) => {
                // Evaluations T generations spend under the generation rule
                // (the population falls linearly from N_init to N_min):
                // N_init + T·(N_init + N_min)/2.
                let t = budget.max_iters as f64;
                let expected = n_init as f64 + t * (n_init + n_min) as f64 / 2.0;
                if (max_nfe as f64) < expected {
                    Self::Evals {
                        n_init,
                        n_min,
                        max_nfe,
                    }
                } else {
                    gens
                }
            }
        }
    }

    /// Planned population after `generation` generations and `nfe`
    /// evaluations.
    fn size_after(&self, generation: usize, nfe: u64) -> usize {
        let (n_init, n_min, frac) = match *self {
            Self::Evals {
                n_init,
                n_min,
                max_nfe,
            } => (n_init, n_min, nfe as f64 / max_nfe as f64),
            Self::Gens { n_init, n_min, t } => (n_init, n_min, generation as f64 / t as f64),
        };
        let frac = frac.min(1.0);
        ((n_min as f64 - n_init as f64) * frac + n_init as f64).round() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_reaches_the_minimum() {
        let s = Schedule::new(Budget::iterations(100), 180, 4);
        assert_eq!(s.size_after(0, 0), 180);
        assert_eq!(s.size_after(50, 0), 92);
        assert_eq!(s.size_after(100, 0), 4);
        let s = Schedule::new(Budget::evaluations(10_000), 180, 4);
        assert_eq!(s.size_after(3, 5_000), 92);
        assert_eq!(s.size_after(7, 10_000), 4);
        // An evaluation cap below what 100 generations would spend wins.
        let s = Schedule::new(Budget::iterations(100).with_max_evals(1_000), 180, 4);
        assert_eq!(s.size_after(1, 1_000), 4);
        // A generous cap: the generation rule.
        let s = Schedule::new(Budget::iterations(10).with_max_evals(1_000_000), 180, 4);
        assert_eq!(s.size_after(10, 2_000), 4);
    }

    #[test]
    fn weights_handle_infinite_improvements() {
        let mut w = Vec::new();
        success_weights(&[1.0, 3.0], &mut w);
        assert_eq!(w, vec![0.25, 0.75]);
        success_weights(&[f64::INFINITY, 3.0], &mut w);
        assert_eq!(w, vec![1.0, 0.0]);
        success_weights(&[0.0, 0.0], &mut w);
        assert_eq!(w, vec![0.5, 0.5]);
    }
}
