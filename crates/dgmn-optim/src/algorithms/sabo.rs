//! SABO (Subtraction-Average-Based Optimizer) and MISABO, as one
//! implementation with switches.
//!
//! # SABO (Trojovský & Dehghani, *Biomimetics* 8(2):149, 2023)
//!
//! Every agent `X_i` moves by the average of its "v-subtractions" from all
//! members and keeps the move only if it is strictly better.
//!
//! * [`SaboVariant::Released`] (default) — the authors' released MATLAB code:
//!   for every pair `(i, j)` one scalar `I_ij = round(1 + rand + rand)`
//!   (1, 2 or 3 with probabilities 1/8, 3/4, 1/8),
//!   `DX_i = Σ_j sign(f_i − f_j)·(X_j − I_ij·X_i)` (a move toward better
//!   members), candidate `X_i + rand(1, D) ⊙ DX_i / N` (uniform per
//!   dimension), clamped to the box, kept if `f(candidate) < f_i`.
//! * [`SaboVariant::Paper`] — the paper's eq. (3)–(4): `A −v B =
//!   sign(F(A) − F(B))·(A − v ⊙ B)` with `v` a vector whose components are
//!   drawn from {1, 2}, candidate `X_i + r_i ⊙ (1/N)·Σ_j (X_j −v X_i)` with
//!   `r_i` uniform per dimension, clamped, strictly-better selection.
//!   (Note the sign: the paper's form moves *away* from better members.)
//!
//! Both sums are computed with the identity
//! `Σ_j s_ij (X_j − I_ij X_i) = Σ_j s_ij X_j − (Σ_j s_ij I_ij) X_i`
//! (per dimension for the paper's vector `v`), so one agent's step costs
//! `N·D` additions and no multiplications inside the `j` loop. `I_ij` is
//! drawn from three random bits (`000` → 1, `111` → 3, otherwise 2), which
//! has exactly the distribution of `round(1 + U + U)`; the loop is
//! branch-free (`sign` as a number, so pairs with `sign = 0`, the agent
//! itself and ties, contribute exactly nothing).
//!
//! # MISABO (the DGMN-MISABO paper, Algorithm 1)
//!
//! SABO plus three strategies, each with its own switch:
//!
//! * **Sobol initialisation** ([`Sabo::sobol_init`]): the first `N` points
//!   of an Owen-scrambled Sobol sequence (`sobol_burley`), scramble seed
//!   derived from the run seed with [`super::splitmix64`].
//! * **LensOBL** ([`Sabo::lens_obl`], eq. 7, 9, 10): after the SABO
//!   selection, `x* = c + (c − x)/k` per dimension with `c = (lb + ub)/2`
//!   and `k = (1 + (t/T)^0.5)^10` (t = 1-based iteration, `T` =
//!   [`Budget::schedule_len`]; k grows from ≈1 to 1024), clamped, kept if
//!   `f(x*) ≤ f_i` (eq. 10 as printed).
//! * **DLH** ([`Sabo::dlh`], I-GWO of Nadimi-Shahraki, Taghian & Mirjalili,
//!   *Expert Syst. Appl.* 166:113917, 2021, eq. 11–13): radius
//!   `R_i = ‖X_i(t) − X_i,SABO candidate‖` (I-GWO's eq. 10: distance from the
//!   agent's position before the SABO step to its SABO candidate);
//!   neighbourhood `N_i = {X_j : ‖X_i − X_j‖ ≤ R_i}` (itself included),
//!   one random agent `r` of the whole population per agent, and per
//!   dimension a fresh random neighbour `n ∈ N_i`:
//!   `X_DLH,d = X_i,d + rand·(X_n,d − X_r,d)`. Out-of-box coordinates are
//!   handled as the I-GWO code (`boundConstraint`) does: the midpoint of the
//!   agent's coordinate and the violated bound. Kept if `f ≤ f_i` (eq. 13).
//!   Here `X_i` is the agent's current position, i.e. after its SABO and
//!   LensOBL selections (Algorithm 1 applies DLH after them).
//!
//! The ablation of the paper (Table 6) are four configurations of this one
//! type: [`Sabo::v1`] = SABO, [`Sabo::v2`] = +Sobol, [`Sabo::v3`] =
//! +Sobol+LensOBL, [`Sabo::v4`] = +DLH = MISABO.
//!
//! # Evaluations
//!
//! Initialisation costs `N`; every iteration costs `N` (SABO) plus `N` for
//! LensOBL and `N` for DLH when enabled:
//! `evaluations = N + T·N·(1 + [lens] + [dlh])`. SABO: `N + N·T`;
//! MISABO: `N + 3·N·T` (75 050 for N = 50, T = 500). With an evaluation cap
//! the run stops exactly at the cap (possibly inside an iteration).
//!
//! # Modes
//!
//! * [`EvalMode::Faithful`]: as the released code, agents are updated in
//!   place one after another (agent `i + 1` sees agent `i`'s new position
//!   and fitness), evaluations on the calling thread.
//! * [`EvalMode::Parallel`]: generation-wise. Each phase (SABO, LensOBL,
//!   DLH) generates all `N` candidates from the same population snapshot,
//!   evaluates them together with [`Evaluator::eval_batch`] (rayon), then
//!   applies the selections. Same evaluation count; a different (but
//!   equally deterministic) trajectory.

use super::sabo_kernels::{Neighbours, Transposed, signed_row_sum};
use super::{SOBOL_MAX_POINTS, sobol_init, uniform_init};
use crate::{
    Bounds, Budget, EvalMode, Evaluator, Objective, Observer, OptError, OptResult, Optimizer, Rng,
    rng_from_seed,
};
use rand::{Rng as _, RngCore};

/// Which form of the SABO move to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SaboVariant {
    /// The authors' released MATLAB code (scalar `I ∈ {1,2,3}` per pair,
    /// `sign(f_i − f_j)`); the default, and what our benchmark numbers use.
    #[default]
    Released,
    /// The paper's printed v-subtraction (`v ∈ {1,2}` per dimension,
    /// `sign(F(X_j) − F(X_i))`).
    Paper,
}

/// SABO with MISABO's optional strategies (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sabo {
    /// Population size `N` (≥ 2).
    pub population: usize,
    /// Form of the SABO move.
    pub variant: SaboVariant,
    /// Sobol-sequence initialisation instead of uniform random.
    pub sobol_init: bool,
    /// Lens opposition-based learning after each SABO step.
    pub lens_obl: bool,
    /// Dimension learning-based hunting after LensOBL.
    pub dlh: bool,
    /// Sequential in-place updates or generation-wise parallel evaluation.
    pub mode: EvalMode,
}

impl Sabo {
    fn base(population: usize, sobol_init: bool, lens_obl: bool, dlh: bool) -> Self {
        Self {
            population,
            variant: SaboVariant::Released,
            sobol_init,
            lens_obl,
            dlh,
            mode: EvalMode::Faithful,
        }
    }

    /// Plain SABO (ablation V1): uniform initialisation, no strategies.
    #[allow(clippy::self_named_constructors)]
    pub fn sabo(population: usize) -> Self {
        Self::base(population, false, false, false)
    }

    /// MISABO (ablation V4): Sobol + LensOBL + DLH.
    pub fn misabo(population: usize) -> Self {
        Self::base(population, true, true, true)
    }

    /// Ablation V1 = [`Sabo::sabo`].
    pub fn v1(population: usize) -> Self {
        Self::sabo(population)
    }

    /// Ablation V2: SABO + Sobol initialisation.
    pub fn v2(population: usize) -> Self {
        Self::base(population, true, false, false)
    }

    /// Ablation V3: SABO + Sobol + LensOBL.
    pub fn v3(population: usize) -> Self {
        Self::base(population, true, true, false)
    }

    /// Ablation V4 = [`Sabo::misabo`].
    pub fn v4(population: usize) -> Self {
        Self::misabo(population)
    }

    /// Set the SABO move variant.
    pub fn variant(mut self, variant: SaboVariant) -> Self {
        self.variant = variant;
        self
    }

    /// Set the evaluation mode.
    pub fn mode(mut self, mode: EvalMode) -> Self {
        self.mode = mode;
        self
    }

    /// Switch Sobol initialisation on or off.
    pub fn with_sobol(mut self, on: bool) -> Self {
        self.sobol_init = on;
        self
    }

    /// Switch LensOBL on or off.
    pub fn with_lens(mut self, on: bool) -> Self {
        self.lens_obl = on;
        self
    }

    /// Switch DLH on or off.
    pub fn with_dlh(mut self, on: bool) -> Self {
        self.dlh = on;
        self
    }

    /// Evaluations spent per full iteration: `N·(1 + [lens] + [dlh])`.
    pub fn evals_per_iteration(&self) -> u64 {
        self.population as u64 * (1 + u64::from(self.lens_obl) + u64::from(self.dlh))
    }

    /// Evaluations of a full run of `t` iterations without a cap:
    /// `N + t·evals_per_iteration()`.
    pub fn evaluations_for(&self, t: usize) -> u64 {
        self.population as u64 + t as u64 * self.evals_per_iteration()
    }
}

impl Default for Sabo {
    fn default() -> Self {
        Self::misabo(50)
    }
}

/// A pool of random bits, refilled from the run's generator.
struct Bits {
    word: u64,
    left: u32,
}

impl Bits {
    fn new() -> Self {
        Self { word: 0, left: 0 }
    }

    /// `round(1 + U + U)` in distribution: 1 (p = 1/8), 2 (3/4), 3 (1/8).
    #[inline]
    fn draw_i(&mut self, rng: &mut Rng) -> i64 {
        if self.left < 3 {
            self.word = rng.next_u64();
            self.left = 63;
        }
        let b = self.word & 7;
        self.word >>= 3;
        self.left -= 3;
        2 + i64::from(b == 7) - i64::from(b == 0)
    }

    /// One fair bit as 0.0 or 1.0.
    #[inline]
    fn bit(&mut self, rng: &mut Rng) -> f64 {
        if self.left == 0 {
            self.word = rng.next_u64();
            self.left = 64;
        }
        let b = self.word & 1;
        self.word >>= 1;
        self.left -= 1;
        b as f64
    }
}

/// Per-run work buffers (allocated once).
struct Work {
    acc: Vec<f64>,
    /// The rows of the SABO sum (non-zero signs) and their signs.
    rows: Vec<usize>,
    signs: Vec<f64>,
    coef: Vec<f64>,
    center: Vec<f64>,
    neighbours: Vec<usize>,
    /// The transposed population, maintained only with DLH.
    pop_t: Option<Transposed>,
    bits: Bits,
}

impl Work {
    /// Agent `i` of `pop` (`d` columns) moves to `x`.
    #[inline]
    fn set_row(&mut self, pop: &mut [f64], d: usize, i: usize, x: &[f64]) {
        pop[i * d..(i + 1) * d].copy_from_slice(x);
        if let Some(t) = &mut self.pop_t {
            t.set_row(i, x);
        }
    }
}

impl Sabo {
    fn algo_name(&self) -> &'static str {
        if self.sobol_init && self.lens_obl && self.dlh {
            "MISABO"
        } else {
            "SABO"
        }
    }

    /// SABO candidate of agent `i` into `out` (clamped). Returns the
    /// squared distance between the agent and its candidate (DLH radius²).
    #[allow(clippy::too_many_arguments)]
    fn candidate(
        &self,
        i: usize,
        pop: &[f64],
        fit: &[f64],
        d: usize,
        bounds: &Bounds,
        rng: &mut Rng,
        w: &mut Work,
        out: &mut [f64],
    ) -> f64 {
        let n = fit.len();
        let fi = fit[i];
        let xi = &pop[i * d..(i + 1) * d];
        let inv_n = 1.0 / n as f64;
        w.acc.fill(0.0);
        match self.variant {
            SaboVariant::Released => {
                // Σ_j sign(f_i − f_j)·X_j and Σ_j sign(f_i − f_j)·I_ij,
                // branch-free (the comparisons are unpredictable).
                // `c` is a sum of small integers (|c| ≤ 3N), exact in any
                // order, so it is summed as an integer (a 1-cycle chain
                // instead of a 4-cycle one); it is never −0 as a float sum
                // starting at +0 with round-to-nearest, so the conversion
                // gives the very same bits.
                // Only the rows with a non-zero sign enter the row sum
                // (exactly the same sum, see `signed_row_sum`): all of
                // them but the agent itself normally, none when every
                // fitness ties (a collapsed population).
                let mut c = 0i64;
                let mut m = 0;
                for (j, &fj) in fit.iter().enumerate() {
                    let si = i64::from(fj < fi) - i64::from(fj > fi);
                    c += si * w.bits.draw_i(rng);
                    w.rows[m] = j;
                    w.signs[m] = si as f64;
                    m += usize::from(si != 0);
                }
                let c = c as f64;
                signed_row_sum(pop, &w.rows[..m], &w.signs[..m], d, &mut w.acc);
                for k in 0..d {
                    let u: f64 = rng.random();
                    out[k] = xi[k] + u * (w.acc[k] - c * xi[k]) * inv_n;
                }
            }
            SaboVariant::Paper => {
                // Σ_j sign(f_j − f_i)·X_j and, per dimension, Σ_j sign·v_ijd.
                w.coef.fill(0.0);
                for j in 0..n {
                    let fj = fit[j];
                    let s = if fj > fi {
                        1.0
                    } else if fj < fi {
                        -1.0
                    } else {
                        continue;
                    };
                    let row = &pop[j * d..(j + 1) * d];
                    for ((a, cf), x) in w.acc.iter_mut().zip(w.coef.iter_mut()).zip(row) {
                        *a += s * *x;
                        *cf += s * (1.0 + w.bits.bit(rng));
                    }
                }
                for k in 0..d {
                    let u: f64 = rng.random();
                    out[k] = xi[k] + u * (w.acc[k] - w.coef[k] * xi[k]) * inv_n;
                }
            }
        }
        bounds.clamp(out);
        xi.iter()
            .zip(out.iter())
            .map(|(a, b)| (a - b) * (a - b))
            .sum()
    }

    /// LensOBL image of `x` (eq. 7) with factor `k`.
    fn lens(x: &[f64], k: f64, bounds: &Bounds, w: &Work, out: &mut [f64]) {
        let inv_k = 1.0 / k;
        for ((o, &xv), &c) in out.iter_mut().zip(x).zip(&w.center) {
            *o = c + (c - xv) * inv_k;
        }
        bounds.clamp(out);
    }

    /// DLH candidate of agent `i` (eq. 11–12) with squared radius `r2`.
    fn dlh_candidate(
        i: usize,
        pop: &[f64],
        d: usize,
        r2: f64,
        bounds: &Bounds,
        rng: &mut Rng,
        w: &mut Work,
        out: &mut [f64],
    ) {
        let n = pop.len() / d;
        let xi = &pop[i * d..(i + 1) * d];
        let pt = w
            .pop_t
            .as_ref()
            .expect("DLH keeps the transposed population");
        pulp::Arch::new().dispatch(Neighbours {
            xi,
            pt,
            n,
            i,
            r2,
            out: &mut w.neighbours,
        });
        let r = rng.random_range(0..n);
        let xr = &pop[r * d..(r + 1) * d];
        let m = w.neighbours.len();
        let (lo, hi) = (bounds.lower(), bounds.upper());
        for k in 0..d {
            let nb = w.neighbours[rng.random_range(0..m)];
            let u: f64 = rng.random();
            let mut v = xi[k] + u * (pop[nb * d + k] - xr[k]);
            // I-GWO's boundConstraint: midpoint of the old value and the bound.
            if v < lo[k] {
                v = 0.5 * (xi[k] + lo[k]);
            } else if v > hi[k] {
                v = 0.5 * (xi[k] + hi[k]);
            }
            out[k] = v;
        }
        bounds.clamp(out);
    }

    /// Lens factor `k = (1 + (t/T)^0.5)^10` of eq. (9).
    pub fn lens_factor(t: usize, schedule: usize) -> f64 {
        let ratio = (t as f64 / schedule.max(1) as f64).min(1.0);
        (1.0 + ratio.sqrt()).powi(10)
    }

    /// One in-place (faithful) iteration. Returns `false` if the
    /// evaluation cap stopped it.
    #[allow(clippy::too_many_arguments)]
    fn faithful_iteration(
        &self,
        ev: &mut Evaluator<'_>,
        pop: &mut [f64],
        fit: &mut [f64],
        cand: &mut [f64],
        k: f64,
        rng: &mut Rng,
        w: &mut Work,
    ) -> bool {
        let d = ev.dim();
        let bounds = ev.bounds();
        let n = fit.len();
        for i in 0..n {
            let r2 = self.candidate(i, pop, fit, d, bounds, rng, w, cand);
            let Some(f) = ev.eval(cand) else { return false };
            if f < fit[i] {
                w.set_row(pop, d, i, cand);
                fit[i] = f;
            }
            if self.lens_obl {
                Self::lens(&pop[i * d..(i + 1) * d], k, bounds, w, cand);
                let Some(f) = ev.eval(cand) else { return false };
                if f <= fit[i] {
                    w.set_row(pop, d, i, cand);
                    fit[i] = f;
                }
            }
            if self.dlh {
                Self::dlh_candidate(i, pop, d, r2, bounds, rng, w, cand);
                let Some(f) = ev.eval(cand) else { return false };
                if f <= fit[i] {
                    w.set_row(pop, d, i, cand);
                    fit[i] = f;
                }
            }
        }
        true
    }

    /// Copy accepted batch candidates into the population.
    fn select_batch(
        w: &mut Work,
        pop: &mut [f64],
        fit: &mut [f64],
        cands: &[f64],
        cfit: &[f64],
        m: usize,
        d: usize,
        ties: bool,
    ) {
        for i in 0..m {
            let better = if ties {
                cfit[i] <= fit[i]
            } else {
                cfit[i] < fit[i]
            };
            if better {
                w.set_row(pop, d, i, &cands[i * d..(i + 1) * d]);
                fit[i] = cfit[i];
            }
        }
    }

    /// One generation-wise (parallel) iteration. Returns `false` if the
    /// evaluation cap stopped it.
    #[allow(clippy::too_many_arguments)]
    fn parallel_iteration(
        &self,
        ev: &mut Evaluator<'_>,
        pop: &mut [f64],
        fit: &mut [f64],
        cands: &mut [f64],
        cfit: &mut [f64],
        radius2: &mut [f64],
        k: f64,
        rng: &mut Rng,
        w: &mut Work,
    ) -> bool {
        let d = ev.dim();
        let bounds = ev.bounds();
        let n = fit.len();
        for i in 0..n {
            radius2[i] = self.candidate(
                i,
                pop,
                fit,
                d,
                bounds,
                rng,
                w,
                &mut cands[i * d..(i + 1) * d],
            );
        }
        let m = ev.eval_batch(cands, cfit);
        Self::select_batch(w, pop, fit, cands, cfit, m, d, false);
        if m < n {
            return false;
        }
        if self.lens_obl {
            for i in 0..n {
                Self::lens(
                    &pop[i * d..(i + 1) * d],
                    k,
                    bounds,
                    w,
                    &mut cands[i * d..(i + 1) * d],
                );
            }
            let m = ev.eval_batch(cands, cfit);
            Self::select_batch(w, pop, fit, cands, cfit, m, d, true);
            if m < n {
                return false;
            }
        }
        if self.dlh {
            for i in 0..n {
                Self::dlh_candidate(
                    i,
                    pop,
                    d,
                    radius2[i],
                    bounds,
                    rng,
                    w,
                    &mut cands[i * d..(i + 1) * d],
                );
            }
            let m = ev.eval_batch(cands, cfit);
            Self::select_batch(w, pop, fit, cands, cfit, m, d, true);
            if m < n {
                return false;
            }
        }
        true
    }
}

impl Optimizer for Sabo {
    fn name(&self) -> String {
        let mut s = String::from(self.algo_name());
        if self.algo_name() == "SABO" {
            for (on, tag) in [
                (self.sobol_init, "+Sobol"),
                (self.lens_obl, "+LensOBL"),
                (self.dlh, "+DLH"),
            ] {
                if on {
                    s.push_str(tag);
                }
            }
        }
        if self.variant == SaboVariant::Paper {
            s.push_str("(paper)");
        }
        s
    }

    fn validate(&self) -> Result<(), OptError> {
        if self.population < 2 {
            return Err(OptError::PopulationTooSmall {
                algorithm: self.algo_name(),
                got: self.population,
                min: 2,
            });
        }
        if self.sobol_init && self.population > SOBOL_MAX_POINTS {
            return Err(OptError::InvalidParameter {
                algorithm: self.algo_name(),
                name: "population",
                reason: format!(
                    "Sobol initialisation supports at most {SOBOL_MAX_POINTS} agents, got {}",
                    self.population
                ),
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
        if self.sobol_init {
            sobol_init(seed, bounds, &mut pop);
        } else {
            uniform_init(&mut rng, bounds, &mut pop);
        }
        ev.eval_batch(&pop, &mut fit);

        let schedule = budget.schedule_len(n as u64, self.evals_per_iteration());
        let mut w = Work {
            acc: vec![0.0; d],
            rows: vec![0; n],
            signs: vec![0.0; n],
            coef: vec![0.0; d],
            center: (0..d).map(|k| bounds.center(k)).collect(),
            neighbours: Vec::with_capacity(n),
            pop_t: self.dlh.then(|| {
                let mut t = Transposed::new(n, d);
                t.load(&pop, d);
                t
            }),
            bits: Bits::new(),
        };
        let parallel = self.mode == EvalMode::Parallel;
        let mut cands = vec![0.0; if parallel { n * d } else { d }];
        let mut cfit = vec![0.0; if parallel { n } else { 0 }];
        let mut radius2 = vec![0.0; if parallel { n } else { 0 }];

        while ev.should_continue() {
            let t = ev.iteration() + 1;
            let k = Self::lens_factor(t, schedule);
            let complete = if parallel {
                self.parallel_iteration(
                    &mut ev,
                    &mut pop,
                    &mut fit,
                    &mut cands,
                    &mut cfit,
                    &mut radius2,
                    k,
                    &mut rng,
                    &mut w,
                )
            } else {
                self.faithful_iteration(
                    &mut ev, &mut pop, &mut fit, &mut cands, k, &mut rng, &mut w,
                )
            };
            if !ev.end_iteration() || !complete {
                break;
            }
        }
        Ok(ev.finish())
    }
}
