//! SFO, the Sailfish Optimizer (S. Shadravan, H. R. Naji, V. K. Bardsiri,
//! "The Sailfish Optimizer: a novel nature-inspired metaheuristic algorithm
//! for solving constrained engineering optimization problems",
//! *Engineering Applications of Artificial Intelligence* 80:20–34, 2019).
//!
//! A population of `N` agents is split into `N_SF` sailfish and `N_S`
//! sardines. The split is not fixed across implementations (mealpy, for
//! example, keeps `N` sailfish and `N/pp` sardines); here
//! `N_SF = max(1, round(ρ·N))` and `N_S = N − N_SF` with the documented
//! parameter [`Sfo::sailfish_fraction`] `ρ = 0.3` by default (15 sailfish
//! and 35 sardines for N = 50), so that "population N" costs `N`
//! evaluations at initialisation like the other algorithms.
//!
//! Each iteration `t = 1, 2, …`:
//!
//! 1. `X_elite` = best sailfish found so far, `X_injured` = best sardine
//!    found so far.
//! 2. Every sailfish moves (eq. 6–7):
//!    `X_SF ← X_elite − λ·(U·(X_elite + X_injured)/2 − X_SF)`,
//!    `λ = 2·U·PD − PD`, `PD = 1 − N_SF/(N_SF + n_S)` with `n_S` the
//!    sardines still alive (`U` one uniform number per sailfish, as the
//!    paper's "random number"), then it is clamped and evaluated.
//! 3. Attack power `AP = A·(1 − 2·t·ε)` (eq. 10, A = 4, ε = 0.001). If
//!    `AP < 0.5`, only `α = ⌊n_S·AP⌋` randomly chosen sardines move, each in
//!    `β = ⌊D·AP⌋` randomly chosen variables (eq. 11–12; for `AP ≤ 0`,
//!    i.e. `t ≥ 1/(2ε) = 500`, none moves); otherwise every sardine moves
//!    in every variable. A move is `X_S ← U·(X_elite − X_S + AP)` (eq. 9,
//!    one `U` per sardine). Moved sardines are clamped and evaluated.
//! 4. While the best remaining sardine is better than the worst sailfish,
//!    it replaces that sailfish and leaves the sardine population (eq. 13).
//! 5. When no sardine is left, `N_S` new uniform sardines are drawn and
//!    evaluated (otherwise `PD = 0` freezes every sailfish onto the elite).
//!
//! Evaluations per iteration: `N_SF + (sardines moved) + (N_S if the
//! population was replenished)`; the exact number is in
//! [`OptResult::evaluations`]. The lens of the schedule is not used (AP
//! follows the absolute iteration count, as in the paper).
//!
//! Both [`EvalMode`]s give bit-identical results (SFO is generation-wise);
//! [`EvalMode::Parallel`] evaluates each batch with rayon.

use super::{argmin, uniform_init};
use crate::{
    Bounds, Budget, EvalMode, Evaluator, Objective, Observer, OptError, OptResult, Optimizer, Rng,
    rng_from_seed,
};
use rand::Rng as _;

/// The Sailfish Optimizer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sfo {
    /// Total population `N = N_SF + N_S` (≥ 2).
    pub population: usize,
    /// Fraction `ρ` of the population that are sailfish, in (0, 1).
    pub sailfish_fraction: f64,
    /// Attack-power amplitude `A` (4 in the paper).
    pub attack: f64,
    /// Attack-power decay `ε` (0.001 in the paper).
    pub epsilon: f64,
    /// Evaluation mode (sequential or rayon; same results).
    pub mode: EvalMode,
}

impl Sfo {
    /// SFO with population `population`, ρ = 0.3, A = 4, ε = 0.001.
    pub fn new(population: usize) -> Self {
        Self {
            population,
            sailfish_fraction: 0.3,
            attack: 4.0,
            epsilon: 0.001,
            mode: EvalMode::Faithful,
        }
    }

    /// Set the evaluation mode.
    pub fn mode(mut self, mode: EvalMode) -> Self {
        self.mode = mode;
        self
    }

    /// Set the sailfish fraction ρ.
    pub fn sailfish_fraction(mut self, rho: f64) -> Self {
        self.sailfish_fraction = rho;
        self
    }

    /// `(N_SF, N_S)` for this configuration.
    pub fn split(&self) -> (usize, usize) {
        let nsf = ((self.sailfish_fraction * self.population as f64).round() as usize)
            .clamp(1, self.population.saturating_sub(1).max(1));
        (nsf, self.population.saturating_sub(nsf))
    }
}

impl Default for Sfo {
    fn default() -> Self {
        Self::new(50)
    }
}

/// Partial Fisher–Yates: the first `k` entries of `idx` become a uniform
/// random `k`-subset of its entries.
fn choose(rng: &mut Rng, idx: &mut [usize], k: usize) {
    let n = idx.len();
    for a in 0..k.min(n) {
        let b = rng.random_range(a..n);
        idx.swap(a, b);
    }
}

impl Optimizer for Sfo {
    fn name(&self) -> String {
        "SFO".to_string()
    }

    fn validate(&self) -> Result<(), OptError> {
        if self.population < 2 {
            return Err(OptError::PopulationTooSmall {
                algorithm: "SFO",
                got: self.population,
                min: 2,
            });
        }
        let bad = |name: &'static str, reason: String| {
            Err(OptError::InvalidParameter {
                algorithm: "SFO",
                name,
                reason,
            })
        };
        if !(self.sailfish_fraction > 0.0 && self.sailfish_fraction < 1.0) {
            return bad(
                "sailfish_fraction",
                format!("must be in (0, 1), got {}", self.sailfish_fraction),
            );
        }
        if !(self.attack.is_finite() && self.attack > 0.0) {
            return bad(
                "attack",
                format!("must be finite and > 0, got {}", self.attack),
            );
        }
        if !(self.epsilon.is_finite() && self.epsilon >= 0.0) {
            return bad(
                "epsilon",
                format!("must be finite and >= 0, got {}", self.epsilon),
            );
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
        let d = bounds.dim();
        let (nsf, ns_max) = self.split();
        let mut rng = rng_from_seed(seed);

        // Sailfish and sardines share one initial batch of N points.
        let mut init = vec![0.0; (nsf + ns_max) * d];
        let mut init_f = vec![0.0; nsf + ns_max];
        uniform_init(&mut rng, bounds, &mut init);
        ev.eval_batch(&init, &mut init_f);
        let mut sf = init[..nsf * d].to_vec();
        let mut sf_f = init_f[..nsf].to_vec();
        let mut sd = init[nsf * d..].to_vec();
        let mut sd_f = init_f[nsf..].to_vec();
        let mut ns = ns_max;

        let mut elite = vec![0.0; d];
        let mut injured = vec![0.0; d];
        let e = argmin(&sf_f);
        elite.copy_from_slice(&sf[e * d..(e + 1) * d]);
        let mut elite_f = sf_f[e];
        let s = argmin(&sd_f);
        injured.copy_from_slice(&sd[s * d..(s + 1) * d]);
        let mut injured_f = sd_f[s];

        let mut sd_idx: Vec<usize> = (0..ns_max).collect();
        let mut dim_idx: Vec<usize> = (0..d).collect();
        let mut moved = vec![0.0; ns_max * d];
        let mut moved_f = vec![0.0; ns_max];
        let mut moved_who = vec![0usize; ns_max];

        'run: while ev.should_continue() {
            let t = (ev.iteration() + 1) as f64;
            // 2. Sailfish.
            let pd = 1.0 - nsf as f64 / (nsf + ns) as f64;
            for row in sf.chunks_exact_mut(d) {
                let lambda = 2.0 * rng.random::<f64>() * pd - pd;
                let u: f64 = rng.random();
                for k in 0..d {
                    row[k] = elite[k] - lambda * (u * 0.5 * (elite[k] + injured[k]) - row[k]);
                }
                bounds.clamp(row);
            }
            let m = ev.eval_batch(&sf, &mut sf_f);
            if m < nsf {
                ev.end_iteration();
                break 'run;
            }
            // 3. Sardines.
            let ap = self.attack * (1.0 - 2.0 * t * self.epsilon);
            let (alpha, beta) = if ap < 0.5 {
                let a = ap.max(0.0);
                (
                    ((ns as f64 * a).floor() as usize).min(ns),
                    ((d as f64 * a).floor() as usize).min(d),
                )
            } else {
                (ns, d)
            };
            let mut n_moved = 0;
            if alpha > 0 && beta > 0 {
                let idx = &mut sd_idx[..ns];
                for (a, v) in idx.iter_mut().enumerate() {
                    *v = a;
                }
                if alpha < ns {
                    choose(&mut rng, idx, alpha);
                }
                for &who in idx[..alpha].iter() {
                    let row = &mut sd[who * d..(who + 1) * d];
                    let u: f64 = rng.random();
                    if beta < d {
                        for (a, v) in dim_idx.iter_mut().enumerate() {
                            *v = a;
                        }
                        choose(&mut rng, &mut dim_idx, beta);
                        for &k in &dim_idx[..beta] {
                            row[k] = u * (elite[k] - row[k] + ap);
                        }
                    } else {
                        for k in 0..d {
                            row[k] = u * (elite[k] - row[k] + ap);
                        }
                    }
                    bounds.clamp(row);
                    moved[n_moved * d..(n_moved + 1) * d].copy_from_slice(row);
                    moved_who[n_moved] = who;
                    n_moved += 1;
                }
                let m = ev.eval_batch(&moved[..n_moved * d], &mut moved_f[..n_moved]);
                for q in 0..n_moved {
                    sd_f[moved_who[q]] = moved_f[q];
                }
                if m < n_moved {
                    ev.end_iteration();
                    break 'run;
                }
            }
            // Elite and injured memories.
            let e = argmin(&sf_f);
            if sf_f[e] < elite_f {
                elite_f = sf_f[e];
                elite.copy_from_slice(&sf[e * d..(e + 1) * d]);
            }
            if ns > 0 {
                let s = argmin(&sd_f[..ns]);
                if sd_f[s] < injured_f {
                    injured_f = sd_f[s];
                    injured.copy_from_slice(&sd[s * d..(s + 1) * d]);
                }
            }
            // 4. Hunting: better sardines replace the worst sailfish.
            while ns > 0 {
                let s = argmin(&sd_f[..ns]);
                let mut w = 0;
                for i in 1..nsf {
                    if sf_f[i] > sf_f[w] {
                        w = i;
                    }
                }
                if sd_f[s] < sf_f[w] {
                    sf[w * d..(w + 1) * d].copy_from_slice(&sd[s * d..(s + 1) * d]);
                    sf_f[w] = sd_f[s];
                    if sf_f[w] < elite_f {
                        elite_f = sf_f[w];
                        elite.copy_from_slice(&sf[w * d..(w + 1) * d]);
                    }
                    // Remove sardine s (move the last alive one into its slot).
                    let last = ns - 1;
                    if s != last {
                        sd.copy_within(last * d..(last + 1) * d, s * d);
                        sd_f[s] = sd_f[last];
                    }
                    ns -= 1;
                } else {
                    break;
                }
            }
            // 5. Replenish an exhausted sardine population.
            if ns == 0 {
                uniform_init(&mut rng, bounds, &mut sd);
                let m = ev.eval_batch(&sd, &mut sd_f);
                ns = m;
                let s = argmin(&sd_f[..ns.max(1)]);
                if ns > 0 && sd_f[s] < injured_f {
                    injured_f = sd_f[s];
                    injured.copy_from_slice(&sd[s * d..(s + 1) * d]);
                }
                if m < ns_max {
                    ev.end_iteration();
                    break 'run;
                }
            }
            if !ev.end_iteration() {
                break;
            }
        }
        Ok(ev.finish())
    }
}
