//! CMA-ES with IPOP restarts and pycma's box transformation.
//!
//! The (μ/μ_w, λ) covariance matrix adaptation evolution strategy as in
//! N. Hansen, *The CMA Evolution Strategy: A Tutorial*, arXiv:1604.00772
//! (2016), with the default parameters of pycma 4.6 (which refine the
//! tutorial's Table 1 in c_σ, d_σ, c_1, c_μ and h_σ, as marked):
//!
//! * λ = 4 + ⌊3 ln D⌋, μ = ⌊λ/2⌋, raw weights w'_i = ln((λ+1)/2) − ln i for
//!   i = 1..λ; the positive ones are normalised to sum 1 and give
//!   μ_eff = (Σw⁺)²/Σ(w⁺)²; the negative ones (active CMA, as pycma's
//!   default `CMA_active`) are scaled by min(α_μ⁻, α_μeff⁻, α_posdef⁻)/Σ|w'⁻|.
//! * c_σ = min(1/2, (μ_eff + 2)/(D + μ_eff + 3)) (tutorial: + 5, no cap),
//!   d_σ = 1 + 2 max(0, a √((μ_eff − 1)/(D + 1)) − 1) + c_σ with
//!   a = max(1, 3(1 − 2^(−D/9))) (tutorial: a = 1),
//!   c_c = (4 + μ_eff/D)/(D + 4 + 2μ_eff/D),
//!   c_1 = min(1, λ/6)·2/((D + 1.3)² + μ_eff) (tutorial: no min(1, λ/6)),
//!   c_μ = min(1 − c_1, 2(1/4 + μ_eff − 2 + 1/μ_eff)/((D + 2)² + μ_eff))
//!   (tutorial: no 1/4), c_m = 1.
//! * Sampling y_k = B·diag(d)·z_k, z_k ~ N(0, I), x_k = m + σ y_k;
//!   mean m ← m + σ Σ_{i≤μ} w_i y_{i:λ};
//!   cumulative step-size adaptation
//!   p_σ ← (1 − c_σ) p_σ + √(c_σ(2 − c_σ)μ_eff) C^{-1/2}⟨y⟩_w,
//!   σ ← σ exp(clip₁((c_σ/d_σ)(‖p_σ‖/E‖N(0,I)‖ − 1))) (pycma clips the
//!   exponent to [−1, 1]);
//!   h_σ = [‖p_σ‖²/(1 − (1 − c_σ)^{2g})/D < 2 + 4/(D + 1)] (pycma's form);
//!   rank-one path p_c ← (1 − c_c) p_c + h_σ √(c_c(2 − c_c)μ_eff) ⟨y⟩_w;
//!   C ← (1 + c_1 δ(h_σ) − c_1 − c_μ Σw_j) C + c_1 p_c p_cᵀ +
//!   c_μ Σ_i w°_i y_{i:λ} y_{i:λ}ᵀ with w°_i = w_i·(1 if w_i ≥ 0 else
//!   D/‖C^{-1/2} y_{i:λ}‖²).
//! * The eigendecomposition C = B diag(d²) Bᵀ is refreshed every
//!   max(1, ⌊1/(10 D (c_1 + c_μ))⌋) generations (the tutorial's and
//!   pycma's lazy update) by Householder tridiagonalisation and implicit QL
//!   (EISPACK `tred2`/`tql2` as in JAMA; in this module, tested against a
//!   Jacobi solver): O(D³) per update, meant for D up to a few hundred.
//!
//! **Coordinates.** The search runs in the box mapped affinely onto
//! [0, 1]^D, so σ₀ = 0.3 (default, [`CmaEs::sigma0`]) is 0.3 of every
//! parameter's range and the initial mean is drawn uniformly in the box
//! from the run's seed.
//!
//! **Box handling: pycma's `BoundTransform`, resampling-free.** The
//! distribution lives on unconstrained ℝ^D; a sample is evaluated at its
//! image under pycma's `BoxConstraintsLinQuadTransformation`, applied to
//! every normalised coordinate with margins a = 0.05 (what pycma uses for
//! the box [0, 1]): periodic with period 2(1 + 2a), mirrored about −a and
//! 1 + a, the identity on [a, 1 − a] and quadratic, t ↦ (t + a)²/(4a)
//! (resp. 1 − (t − 1 − a)²/(4a)), near the bounds. The map is smooth and
//! flat at the bounds, so an optimum on a face of the box becomes a smooth
//! minimum of the transformed objective; there is no penalty term and every
//! evaluated (and returned) point lies in the box. The mean is moved by
//! whole periods (a symmetry of the map) when it leaves the domain
//! [−0.6, 1.6] that pycma keeps, so it never drifts far.
//!
//! **Restarts: IPOP** (Auger & Hansen, CEC 2005). A run ends when one of
//! pycma's termination criteria fires (in normalised coordinates):
//! `tolfun` (range of the best values of the last 10 + ⌈30D/λ⌉ generations
//! and of the current generation below [`CmaEs::tol_fun`], default 1e-11),
//! `tolx` (σ·max √C_ii and σ·max |p_c,i| below [`CmaEs::tol_x`], default
//! 1e-11), `noeffectaxis`, `noeffectcoord`, `conditioncov` (cond C > 1e14),
//! `tolupsigma` (σ/σ₀ > 1e20·max d), stagnation (Hansen's BBOB-2009 rule:
//! over the last 20% of generations, at least 120 + 30D/λ, the median of
//! the newest 30% of best and of median values is not better than of the
//! oldest 30%), or a numerical failure (non-finite C or a non-positive
//! eigenvalue). Then the strategy restarts from a new uniform mean with λ
//! doubled, until the budget ends; λ stops growing at 2⁹ times its initial
//! value (the nine restarts of the IPOP paper; later restarts keep it), so
//! memory stays bounded with very large budgets. Flat fitness (best equal to the
//! ⌈0.1 + λ/4⌉-th best) increases σ by exp(0.2 + c_σ/d_σ) as pycma does.
//!
//! **Budget.** One iteration is one generation (λ evaluations, λ growing at
//! each restart), so an iteration budget spends more evaluations after a
//! restart; give an evaluation budget ([`crate::Budget::evaluations`]) for
//! equal-cost comparisons. A generation cut by the evaluation cap is
//! evaluated partially (the Evaluator evaluates the first rows) and ends
//! the run.
//!
//! **Evaluation mode.** CMA-ES is generation-wise by construction: all λ
//! samples are drawn (on the calling thread) before any is evaluated, so
//! [`EvalMode::Faithful`] (sequential) and [`EvalMode::Parallel`] (rayon
//! through [`Evaluator::eval_batch`]) give bit-identical results.
//!
//! **Why not the `cmaes` crate.** `cmaes` 0.2.2 (crates.io) was inspected:
//! it has no box constraints (its restart search range only draws the
//! initial mean), uses its own ChaCha12 stream, evaluates the objective
//! itself (so our [`Evaluator`]'s exact evaluation cap, NaN policy, history
//! and observer cannot be applied per evaluation), documents that its
//! parallel update weakens determinism, and pulls nalgebra plus, by
//! default, plotters/FreeType. Writing the ~400 lines here was simpler
//! than working around all of that.

use crate::{
    Bounds, Budget, EvalMode, Evaluator, Objective, Observer, OptError, OptResult, Optimizer, Rng,
    rng_from_seed,
};
use rand::Rng as _;
use rand_distr::StandardNormal;

const NAME: &str = "CMA-ES";

/// CMA-ES (pycma defaults, active covariance update) with IPOP restarts
/// and pycma's box transformation. See the [module docs](self).
///
/// ```
/// use dgmn_optim::{Bounds, Budget, Optimizer, algorithms::cmaes::CmaEs};
/// // Rosenbrock in 5-D, optimum (1, …, 1) away from the box centre.
/// let f = |x: &[f64]| {
///     x.windows(2)
///         .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
///         .sum::<f64>()
/// };
/// let bounds = Bounds::uniform(5, -5.0, 5.0).unwrap();
/// let res = CmaEs::with_population(0)
///     .minimize(&f, &bounds, Budget::evaluations(10_000), 1)
///     .unwrap();
/// assert!(res.best_f < 1e-8);
/// assert_eq!(res.evaluations, 10_000);
/// ```
#[derive(Debug, Clone)]
pub struct CmaEs {
    lambda: usize,
    mode: EvalMode,
    sigma0: f64,
    restarts: bool,
    tol_fun: f64,
    tol_x: f64,
}

impl Default for CmaEs {
    fn default() -> Self {
        Self::with_population(0)
    }
}

impl CmaEs {
    /// CMA-ES with initial population λ = `pop` (0 = the default
    /// 4 + ⌊3 ln D⌋). IPOP doubles λ at every restart.
    pub fn with_population(pop: usize) -> Self {
        Self {
            lambda: pop,
            mode: EvalMode::Faithful,
            sigma0: 0.3,
            restarts: true,
            tol_fun: 1e-11,
            tol_x: 1e-11,
        }
    }

    /// Evaluation mode (results are identical in both modes; `Parallel`
    /// evaluates each generation with rayon).
    pub fn mode(mut self, mode: EvalMode) -> Self {
        self.mode = mode;
        self
    }

    /// Initial step size as a fraction of every parameter's range
    /// (default 0.3).
    pub fn sigma0(mut self, sigma0: f64) -> Self {
        self.sigma0 = sigma0;
        self
    }

    /// Whether to restart (IPOP) when a termination criterion fires
    /// (default `true`). Without restarts the run goes on with the
    /// converged distribution until the budget ends.
    pub fn restarts(mut self, on: bool) -> Self {
        self.restarts = on;
        self
    }

    /// `tolfun` termination threshold, absolute in objective units
    /// (default 1e-11, pycma's).
    pub fn tol_fun(mut self, tol: f64) -> Self {
        self.tol_fun = tol;
        self
    }

    /// `tolx` termination threshold, in normalised coordinates
    /// (fraction of the range; default 1e-11).
    pub fn tol_x(mut self, tol: f64) -> Self {
        self.tol_x = tol;
        self
    }

    /// The initial λ used for dimension `dim`.
    pub fn initial_lambda(&self, dim: usize) -> usize {
        if self.lambda == 0 {
            default_lambda(dim)
        } else {
            self.lambda
        }
    }
}

/// λ = 4 + ⌊3 ln D⌋.
fn default_lambda(dim: usize) -> usize {
    4 + (3.0 * (dim.max(1) as f64).ln()).floor() as usize
}

fn invalid(name: &'static str, reason: String) -> OptError {
    OptError::InvalidParameter {
        algorithm: NAME,
        name,
        reason,
    }
}

impl Optimizer for CmaEs {
    fn name(&self) -> String {
        NAME.to_string()
    }

    fn validate(&self) -> Result<(), OptError> {
        if self.lambda != 0 && self.lambda < 4 {
            return Err(OptError::PopulationTooSmall {
                algorithm: NAME,
                got: self.lambda,
                min: 4,
            });
        }
        if !(self.sigma0.is_finite() && self.sigma0 > 0.0) {
            return Err(invalid(
                "sigma0",
                format!("must be finite and > 0, got {}", self.sigma0),
            ));
        }
        if !(self.tol_fun.is_finite() && self.tol_fun >= 0.0) {
            return Err(invalid(
                "tol_fun",
                format!("must be finite and >= 0, got {}", self.tol_fun),
            ));
        }
        if !(self.tol_x.is_finite() && self.tol_x >= 0.0) {
            return Err(invalid(
                "tol_x",
                format!("must be finite and >= 0, got {}", self.tol_x),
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
        let mut ev = Evaluator::new(objective, bounds, budget, self.mode, observer)?;
        let d = bounds.dim();
        let mut rng = rng_from_seed(seed);
        let mut lambda = self.initial_lambda(d);
        let lambda_max = lambda.saturating_mul(1 << 9);
        let mut xs = Vec::new();
        let mut fit = Vec::new();
        'runs: while ev.should_continue() {
            let mut st = State::new(d, lambda, self.sigma0, &mut rng);
            xs.resize(lambda * d, 0.0);
            fit.resize(lambda, 0.0);
            loop {
                st.sample(&mut rng, bounds, &mut xs);
                let n = ev.eval_batch(&xs, &mut fit);
                if n < lambda {
                    ev.end_iteration();
                    break 'runs;
                }
                let stop = st.tell(&fit, self);
                if !ev.end_iteration() {
                    break 'runs;
                }
                match stop {
                    Tell::Go => {}
                    Tell::Converged if !self.restarts => {}
                    Tell::Converged | Tell::Failed => break,
                }
            }
            lambda = lambda.saturating_mul(2).min(lambda_max);
        }
        Ok(ev.finish())
    }
}

/// Outcome of one generation's update.
enum Tell {
    /// Go on.
    Go,
    /// A termination criterion fired (restart if restarts are on).
    Converged,
    /// Numerical failure: always restart.
    Failed,
}

/// Strategy parameters and state of one (re)start.
struct State {
    d: usize,
    lambda: usize,
    mu: usize,
    weights: Vec<f64>,
    mueff: f64,
    cs: f64,
    damps: f64,
    cc: f64,
    c1: f64,
    cmu: f64,
    chi_n: f64,
    eigen_every: usize,
    sigma0: f64,
    // state
    mean: Vec<f64>,
    sigma: f64,
    c: Vec<f64>,
    b: Vec<f64>,
    diag: Vec<f64>,
    pc: Vec<f64>,
    ps: Vec<f64>,
    gen_count: usize,
    last_eigen: usize,
    // per-generation buffers: z (standard normal), y = B·diag·z, genotypes
    z: Vec<f64>,
    y: Vec<f64>,
    order: Vec<usize>,
    ymean: Vec<f64>,
    zmean: Vec<f64>,
    tmp: Vec<f64>,
    // eigendecomposition buffers
    mat_v: Vec<f64>,
    vals: Vec<f64>,
    // histories for the termination criteria
    best_hist: Vec<f64>,
    median_hist: Vec<f64>,
    med_buf: Vec<f64>,
}

impl State {
    fn new(d: usize, lambda: usize, sigma0: f64, rng: &mut Rng) -> Self {
        let df = d as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=lambda)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let pos_sum: f64 = raw.iter().filter(|&&w| w > 0.0).sum();
        let pos_sq: f64 = raw.iter().filter(|&&w| w > 0.0).map(|w| w * w).sum();
        let mueff = pos_sum * pos_sum / pos_sq;
        let neg_sum: f64 = raw.iter().filter(|&&w| w < 0.0).map(|w| -w).sum();
        let neg_sq: f64 = raw.iter().filter(|&&w| w < 0.0).map(|w| w * w).sum();
        // pycma 4.6 defaults (see the module docs for the differences
        // from the tutorial's Table 1).
        let cs = ((mueff + 2.0) / (df + mueff + 3.0)).min(0.5);
        let damp_in = (3.0 * (1.0 - 0.5f64.powf(df / 9.0))).max(1.0);
        let damps = 1.0 + 2.0 * (damp_in * ((mueff - 1.0) / (df + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let cc = (4.0 + mueff / df) / (df + 4.0 + 2.0 * mueff / df);
        let c1 = (lambda as f64 / 6.0).min(1.0) * 2.0 / ((df + 1.3).powi(2) + mueff);
        let cmu =
            (1.0 - c1).min(2.0 * (0.25 + mueff + 1.0 / mueff - 2.0) / ((df + 2.0).powi(2) + mueff));
        let weights: Vec<f64> = if neg_sum > 0.0 && cmu > 0.0 {
            let mueff_neg = neg_sum * neg_sum / neg_sq;
            let alpha_mu = 1.0 + c1 / cmu;
            let alpha_mueff = 1.0 + 2.0 * mueff_neg / (mueff + 2.0);
            let alpha_posdef = (1.0 - c1 - cmu) / (df * cmu);
            let neg_scale = alpha_mu.min(alpha_mueff).min(alpha_posdef) / neg_sum;
            raw.iter()
                .map(|&w| if w >= 0.0 { w / pos_sum } else { w * neg_scale })
                .collect()
        } else {
            raw.iter().map(|&w| (w / pos_sum).max(0.0)).collect()
        };
        let chi_n = df.sqrt() * (1.0 - 1.0 / (4.0 * df) + 1.0 / (21.0 * df * df));
        let eigen_every = ((1.0 / (10.0 * df * (c1 + cmu))).floor() as usize).max(1);
        let mean: Vec<f64> = (0..d).map(|_| rng.random::<f64>()).collect();
        let mut c = vec![0.0; d * d];
        let mut b = vec![0.0; d * d];
        for i in 0..d {
            c[i * d + i] = 1.0;
            b[i * d + i] = 1.0;
        }
        Self {
            d,
            lambda,
            mu,
            weights,
            mueff,
            cs,
            damps,
            cc,
            c1,
            cmu,
            chi_n,
            eigen_every,
            sigma0,
            mean,
            sigma: sigma0,
            c,
            b,
            diag: vec![1.0; d],
            pc: vec![0.0; d],
            ps: vec![0.0; d],
            gen_count: 0,
            last_eigen: 0,
            z: vec![0.0; lambda * d],
            y: vec![0.0; lambda * d],
            order: (0..lambda).collect(),
            ymean: vec![0.0; d],
            zmean: vec![0.0; d],
            tmp: vec![0.0; d],
            mat_v: vec![0.0; d * d],
            vals: vec![0.0; d],
            best_hist: Vec::new(),
            median_hist: Vec::new(),
            med_buf: Vec::new(),
        }
    }

    /// Draw λ samples; write their phenotypes (box coordinates)
    /// row-major into `xs`.
    fn sample(&mut self, rng: &mut Rng, bounds: &Bounds, xs: &mut [f64]) {
        let d = self.d;
        let (lo, hi) = (bounds.lower(), bounds.upper());
        for k in 0..self.lambda {
            let zk = &mut self.z[k * d..(k + 1) * d];
            for v in zk.iter_mut() {
                *v = rng.sample(StandardNormal);
            }
            for j in 0..d {
                self.tmp[j] = self.diag[j] * zk[j];
            }
            let yk = &mut self.y[k * d..(k + 1) * d];
            for i in 0..d {
                let row = &self.b[i * d..(i + 1) * d];
                yk[i] = row.iter().zip(&self.tmp).map(|(a, b)| a * b).sum();
            }
            let xk = &mut xs[k * d..(k + 1) * d];
            for i in 0..d {
                let t = box_transform(self.mean[i] + self.sigma * yk[i]);
                xk[i] = (lo[i] + t * (hi[i] - lo[i])).clamp(lo[i], hi[i]);
            }
        }
    }

    /// Update the distribution from the values of the last samples and
    /// check the termination criteria.
    fn tell(&mut self, fit: &[f64], opts: &CmaEs) -> Tell {
        let d = self.d;
        let df = d as f64;
        self.gen_count += 1;
        for (i, o) in self.order.iter_mut().enumerate() {
            *o = i;
        }
        self.order
            .sort_unstable_by(|&a, &b| fit[a].total_cmp(&fit[b]).then(a.cmp(&b)));

        // Weighted means of the selected steps.
        self.ymean.iter_mut().for_each(|v| *v = 0.0);
        self.zmean.iter_mut().for_each(|v| *v = 0.0);
        for r in 0..self.mu {
            let k = self.order[r];
            let w = self.weights[r];
            for j in 0..d {
                self.ymean[j] += w * self.y[k * d + j];
                self.zmean[j] += w * self.z[k * d + j];
            }
        }
        for j in 0..d {
            self.mean[j] += self.sigma * self.ymean[j];
        }

        // Step-size path: C^{-1/2} <y>_w = B <z>_w.
        let csn = (self.cs * (2.0 - self.cs) * self.mueff).sqrt();
        for i in 0..d {
            let row = &self.b[i * d..(i + 1) * d];
            let bz: f64 = row.iter().zip(&self.zmean).map(|(a, b)| a * b).sum();
            self.ps[i] = (1.0 - self.cs) * self.ps[i] + csn * bz;
        }
        let ps_norm = self.ps.iter().map(|v| v * v).sum::<f64>().sqrt();
        let denom = (1.0 - (1.0 - self.cs).powi(2 * self.gen_count as i32)).sqrt();
        let ps_sq = ps_norm * ps_norm;
        let hsig = ps_sq / (denom * denom).max(1e-300) / df < 2.0 + 4.0 / (df + 1.0);
        let ccn = (self.cc * (2.0 - self.cc) * self.mueff).sqrt();
        for i in 0..d {
            self.pc[i] =
                (1.0 - self.cc) * self.pc[i] + if hsig { ccn * self.ymean[i] } else { 0.0 };
        }

        // Covariance update (rank one + active rank mu).
        let delta = if hsig { 0.0 } else { self.cc * (2.0 - self.cc) };
        let wsum: f64 = self.weights.iter().sum();
        let decay = 1.0 + self.c1 * delta - self.c1 - self.cmu * wsum;
        for i in 0..d {
            for j in 0..=i {
                let v = decay * self.c[i * d + j] + self.c1 * self.pc[i] * self.pc[j];
                self.c[i * d + j] = v;
            }
        }
        for r in 0..self.lambda {
            let w = self.weights[r];
            if w == 0.0 {
                continue;
            }
            let k = self.order[r];
            let wo = if w >= 0.0 {
                w
            } else {
                let zn2: f64 = self.z[k * d..(k + 1) * d].iter().map(|v| v * v).sum();
                w * df / zn2.max(1e-300)
            };
            let coef = self.cmu * wo;
            let yk = &self.y[k * d..(k + 1) * d];
            for i in 0..d {
                let a = coef * yk[i];
                let row = &mut self.c[i * d..i * d + i + 1];
                for (cij, yj) in row.iter_mut().zip(yk) {
                    *cij += a * yj;
                }
            }
        }
        for i in 0..d {
            for j in 0..i {
                self.c[j * d + i] = self.c[i * d + j];
            }
        }

        // Step size.
        self.sigma *= ((self.cs / self.damps) * (ps_norm / self.chi_n - 1.0))
            .clamp(-1.0, 1.0)
            .exp();
        let kth = ((0.1 + self.lambda as f64 / 4.0).ceil() as usize).min(self.lambda - 1);
        if fit[self.order[0]] == fit[self.order[kth]] {
            self.sigma *= (0.2 + self.cs / self.damps).exp();
        }

        // Keep the mean in the domain pycma keeps (shift by whole periods).
        for m in &mut self.mean {
            *m = shift_into_domain(*m);
        }

        // Eigendecomposition (lazy).
        let mut failed = !self.c.iter().all(|v| v.is_finite()) || !self.sigma.is_finite();
        if !failed && self.gen_count - self.last_eigen >= self.eigen_every {
            self.last_eigen = self.gen_count;
            self.mat_v.copy_from_slice(&self.c);
            let ok = sym_eigen(&mut self.mat_v, d, &mut self.vals, &mut self.tmp);
            std::mem::swap(&mut self.b, &mut self.mat_v);
            if !ok || self.vals.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
                failed = true;
            } else {
                for (di, v) in self.diag.iter_mut().zip(&self.vals) {
                    *di = v.sqrt();
                }
            }
        }

        // Histories and termination criteria.
        self.best_hist.push(fit[self.order[0]]);
        self.median_hist.push(fit[self.order[self.lambda / 2]]);
        if failed {
            Tell::Failed
        } else if self.should_stop(fit, opts) {
            Tell::Converged
        } else {
            Tell::Go
        }
    }

    fn should_stop(&mut self, fit: &[f64], opts: &CmaEs) -> bool {
        let d = self.d;
        let df = d as f64;
        let g = self.gen_count;
        // tolfun
        let hist_len = 10 + (30.0 * df / self.lambda as f64).ceil() as usize;
        if g >= hist_len {
            let recent = &self.best_hist[g - hist_len..];
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for &v in recent.iter().chain(fit) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
            if hi - lo < opts.tol_fun {
                return true;
            }
        }
        // tolx
        let max_sd = (0..d).map(|i| self.c[i * d + i].sqrt()).fold(0.0, f64::max);
        let max_pc = self.pc.iter().map(|v| v.abs()).fold(0.0, f64::max);
        if self.sigma * max_sd < opts.tol_x && self.sigma * max_pc < opts.tol_x {
            return true;
        }
        // conditioncov
        let (dmin, dmax) = self
            .diag
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        if (dmax / dmin).powi(2) > 1e14 {
            return true;
        }
        // tolupsigma
        if self.sigma / self.sigma0 > 1e20 * dmax {
            return true;
        }
        // noeffectcoord
        if (0..d)
            .any(|i| self.mean[i] == self.mean[i] + 0.2 * self.sigma * self.c[i * d + i].sqrt())
        {
            return true;
        }
        // noeffectaxis
        let ax = g % d;
        if (0..d).all(|j| {
            self.mean[j] == self.mean[j] + 0.1 * self.sigma * self.diag[ax] * self.b[j * d + ax]
        }) {
            return true;
        }
        // stagnation (BBOB 2009)
        let min_len = 120 + (30.0 * df / self.lambda as f64).ceil() as usize;
        if g > min_len {
            let w = (((0.2 * g as f64).ceil() as usize).max(min_len))
                .min(20000)
                .min(g);
            let k = ((0.3 * w as f64).ceil() as usize).max(1);
            let buf = &mut self.med_buf;
            let mut stagnant = |h: &[f64]| {
                let win = &h[g - w..];
                let old = median_in(buf, &win[..k]);
                old <= median_in(buf, &win[w - k..])
            };
            if stagnant(&self.best_hist) && stagnant(&self.median_hist) {
                return true;
            }
        }
        false
    }
}

/// Median of `v`, sorted in the reusable buffer `s`.
fn median_in(s: &mut Vec<f64>, v: &[f64]) -> f64 {
    s.clear();
    s.extend_from_slice(v);
    s.sort_unstable_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Margin of the lin-quad box transformation (normalised units).
const MARGIN: f64 = 0.05;
/// Start of the periodic domain, lb − 2a − (ub − lb)/2.
const DOMAIN_START: f64 = -2.0 * MARGIN - 0.5;
/// Period of the transformation, 2(ub − lb + 2a).
const PERIOD: f64 = 2.0 * (1.0 + 2.0 * MARGIN);

/// Shift `t` by whole periods into [−0.6, 1.6) when it is outside
/// [−0.6, 1.6] (pycma's `_shift_or_mirror_into_invertible_i`, first step).
fn shift_into_domain(t: f64) -> f64 {
    if !(DOMAIN_START..=DOMAIN_START + PERIOD).contains(&t) && t.is_finite() {
        t - PERIOD * ((t - DOMAIN_START) / PERIOD).floor()
    } else {
        t
    }
}

/// pycma's `BoxConstraintsLinQuadTransformation` of a normalised
/// coordinate into [0, 1] (margins a = 0.05; see the module docs).
fn box_transform(t: f64) -> f64 {
    if !t.is_finite() {
        return 0.5;
    }
    let a = MARGIN;
    let mut x = shift_into_domain(t);
    if x > 1.0 + a {
        x -= 2.0 * (x - 1.0 - a);
    }
    if x < -a {
        x += 2.0 * (-a - x);
    }
    let y = if x < a {
        (x + a) * (x + a) / (4.0 * a)
    } else if x < 1.0 - a {
        x
    } else {
        1.0 - (x - 1.0 - a) * (x - 1.0 - a) / (4.0 * a)
    };
    y.clamp(0.0, 1.0)
}

mod eigen;
pub(crate) use eigen::sym_eigen;

#[cfg(test)]
mod tests;
