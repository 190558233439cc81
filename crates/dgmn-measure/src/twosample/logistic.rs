//! Feature standardisation and L2-regularised logistic regression.

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use super::{Result, TwoSampleError, check_features, check_labels};

/// Per-feature standardisation `(x − mean) / scale`, sklearn's `StandardScaler` with its
/// defaults: the mean and the population standard deviation (`ddof = 0`) of the rows it is
/// fitted on; a feature that is constant there (sklearn's test: variance at most
/// `n ε var + (n ε mean)²`, or a standard deviation below `10 ε`) gets scale 1, so it is 0 on
/// those rows.
#[derive(Debug, Clone, PartialEq)]
pub struct Standardizer {
    /// The mean of each feature.
    pub mean: Vec<f64>,
    /// The divisor of each feature (its standard deviation, or 1 for a constant feature).
    pub scale: Vec<f64>,
}

impl Standardizer {
    /// Fits the means and scales on `x` (rows of equal length, finite values).
    pub fn fit(x: &[Vec<f64>]) -> Result<Self> {
        let d = check_features(x, None)?;
        let n = x.len() as f64;
        let mut mean = vec![0.0; d];
        for r in x {
            for (m, v) in mean.iter_mut().zip(r) {
                *m += v;
            }
        }
        mean.iter_mut().for_each(|m| *m /= n);
        // Two passes with the correction term, as sklearn's `_incremental_mean_and_var`.
        let mut ss = vec![0.0; d];
        let mut s = vec![0.0; d];
        for r in x {
            for j in 0..d {
                let t = r[j] - mean[j];
                ss[j] += t * t;
                s[j] += t;
            }
        }
        let eps = f64::EPSILON;
        let scale = (0..d)
            .map(|j| {
                let var = (ss[j] - s[j] * s[j] / n) / n;
                let bound = n * eps * var + (n * mean[j] * eps).powi(2);
                let sd = var.sqrt();
                if var <= bound || sd < 10.0 * eps {
                    1.0
                } else {
                    sd
                }
            })
            .collect();
        Ok(Self { mean, scale })
    }

    /// The number of features.
    pub fn features(&self) -> usize {
        self.mean.len()
    }

    /// Standardises one row in place. Panics if its length is not [`Self::features`].
    pub fn transform_row(&self, row: &mut [f64]) {
        assert_eq!(row.len(), self.mean.len(), "row length");
        for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.scale) {
            *v = (*v - m) / s;
        }
    }

    /// Standardised copies of the rows of `x` (each of [`Self::features`] finite values).
    pub fn transform(&self, x: &[Vec<f64>]) -> Result<Vec<Vec<f64>>> {
        check_width(x, self.features())?;
        Ok(x.iter()
            .map(|r| {
                let mut r = r.clone();
                self.transform_row(&mut r);
                r
            })
            .collect())
    }
}

/// Checks that every row of `x` has `d` finite values.
pub(crate) fn check_width(x: &[Vec<f64>], d: usize) -> Result<()> {
    if x.is_empty() {
        return Ok(());
    }
    if x[0].len() != d {
        return Err(TwoSampleError::InvalidParameter {
            name: "x",
            reason: format!("rows have {} features, the model has {d}", x[0].len()),
        });
    }
    check_features(x, None).map(|_| ())
}

/// L2-regularised logistic regression with an unpenalised intercept, the model of sklearn's
/// `LogisticRegression(C=c)` (`l1_ratio=0`, `fit_intercept=True`): it minimises
///
/// ```text
/// C · Σᵢ log(1 + exp(−sᵢ (w·xᵢ + b))) + ½ ‖w‖²,   sᵢ = ±1,
/// ```
///
/// by Newton's method (the exact Hessian as one single-threaded `faer` GEMM, `faer`'s Cholesky
/// solve, a backtracking Armijo line search) from `w = 0, b = 0`, until the largest gradient
/// component of the objective divided by `C n` is at most `tol`. The objective is strictly
/// convex, so the minimiser is unique and any solver that converges gives the same
/// coefficients (sklearn's `lbfgs` to its tolerance). A step costs `O(n d² + d³)`: about 4 ms
/// for 400 rows of 300 features.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogisticRegression {
    /// The inverse regularisation strength (sklearn's `C`), finite and positive.
    pub c: f64,
    /// At most this many Newton steps.
    pub max_iter: usize,
    /// The convergence threshold on the largest component of the gradient of the mean log-loss
    /// plus `‖w‖² / (2 C n)`.
    pub tol: f64,
}

impl Default for LogisticRegression {
    fn default() -> Self {
        Self {
            c: 1.0,
            max_iter: 100,
            tol: 1e-10,
        }
    }
}

/// A fitted [`LogisticRegression`].
#[derive(Debug, Clone, PartialEq)]
pub struct LogisticModel {
    /// The coefficient of each feature (sklearn's `coef_[0]`).
    pub coef: Vec<f64>,
    /// The intercept (sklearn's `intercept_[0]`).
    pub intercept: f64,
    /// The Newton steps taken.
    pub iterations: usize,
    /// Whether the gradient reached `tol` within `max_iter` steps.
    pub converged: bool,
}

impl LogisticRegression {
    /// Fits the model to rows `x` (equal lengths, finite values) with labels `y` (`true` is the
    /// positive class), which must hold both classes.
    pub fn fit(&self, x: &[Vec<f64>], y: &[bool]) -> Result<LogisticModel> {
        if !(self.c.is_finite() && self.c > 0.0) {
            return Err(TwoSampleError::InvalidParameter {
                name: "c",
                reason: format!("{} is not a finite positive number", self.c),
            });
        }
        if self.tol.is_nan() || self.tol < 0.0 {
            return Err(TwoSampleError::InvalidParameter {
                name: "tol",
                reason: format!("{} is not a non-negative number", self.tol),
            });
        }
        let d = check_features(x, None)?;
        check_labels(y, x.len(), "logistic regression labels")?;
        Ok(newton(x, y, d, self))
    }
}

/// The mean log-loss plus `λ ‖w‖² / 2` at `theta = (w, b)`, with the margins `z` written out.
fn objective(x: &[Vec<f64>], y: &[bool], theta: &[f64], lambda: f64, z: &mut [f64]) -> f64 {
    let d = theta.len() - 1;
    let mut loss = 0.0;
    for (i, r) in x.iter().enumerate() {
        let zi = dot(r, &theta[..d]) + theta[d];
        z[i] = zi;
        // log(1 + exp(−s z)) stably.
        let m = if y[i] { -zi } else { zi };
        loss += m.max(0.0) + (-m.abs()).exp().ln_1p();
    }
    let w2: f64 = theta[..d].iter().map(|w| w * w).sum();
    loss / x.len() as f64 + 0.5 * lambda * w2
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn sigmoid(z: f64) -> f64 {
    if z >= 0.0 {
        1.0 / (1.0 + (-z).exp())
    } else {
        let e = z.exp();
        e / (1.0 + e)
    }
}

fn newton(x: &[Vec<f64>], y: &[bool], d: usize, opts: &LogisticRegression) -> LogisticModel {
    let n = x.len();
    let nf = n as f64;
    let lambda = 1.0 / (opts.c * nf);
    let dim = d + 1;
    let mut theta = vec![0.0; dim];
    let mut z = vec![0.0; n];
    let mut f = objective(x, y, &theta, lambda, &mut z);
    let mut grad = vec![0.0; dim];
    let mut hess = vec![0.0; dim * dim];
    let mut ysw = vec![0.0; n * dim];
    let mut factor = Vec::with_capacity(dim * dim);
    let mut step = vec![0.0; dim];
    let mut trial = vec![0.0; dim];
    let mut z_trial = vec![0.0; n];
    let mut iterations = 0;
    let mut converged = false;
    loop {
        // Gradient and Hessian of the scaled objective. The Hessian (1/n) X̃ᵀ W X̃ of the
        // features with a column of ones is one GEMM Yᵀ Y of Y = W^½ X̃ (column-major).
        grad.fill(0.0);
        for (i, r) in x.iter().enumerate() {
            let p = sigmoid(z[i]);
            let resid = p - if y[i] { 1.0 } else { 0.0 };
            let sw = (p * (1.0 - p)).sqrt();
            for a in 0..d {
                grad[a] += resid * r[a];
                ysw[a * n + i] = sw * r[a];
            }
            grad[d] += resid;
            ysw[d * n + i] = sw;
        }
        grad.iter_mut().for_each(|g| *g /= nf);
        {
            let yv = MatRef::from_column_major_slice(&ysw, n, dim);
            let hv = MatMut::from_column_major_slice_mut(&mut hess, dim, dim);
            matmul(hv, Accum::Replace, yv.transpose(), yv, 1.0 / nf, Par::Seq);
        }
        for a in 0..d {
            grad[a] += lambda * theta[a];
            hess[a * dim + a] += lambda;
        }
        let gmax = grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
        if gmax <= opts.tol {
            converged = true;
            break;
        }
        if iterations >= opts.max_iter {
            break;
        }
        iterations += 1;
        // Newton direction; a saturated fit (Hessian singular in the intercept) gets a ridge.
        let mut ridge = 0.0;
        loop {
            if solve_spd(&hess, dim, ridge, &grad, &mut step, &mut factor) {
                break;
            }
            ridge = if ridge == 0.0 { 1e-12 } else { ridge * 100.0 };
        }
        step.iter_mut().for_each(|s| *s = -*s);
        let slope = dot(&grad, &step);
        // Armijo backtracking, with an allowance of a few ulps of f so that the last Newton
        // steps (whose decrease is below f's rounding) are still taken.
        let allowance = 4.0 * f64::EPSILON * f.abs();
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..50 {
            for k in 0..dim {
                trial[k] = theta[k] + t * step[k];
            }
            let ft = objective(x, y, &trial, lambda, &mut z_trial);
            if ft <= f + 1e-4 * t * slope + allowance {
                theta.copy_from_slice(&trial);
                z.copy_from_slice(&z_trial);
                f = ft;
                accepted = true;
                break;
            }
            t *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    LogisticModel {
        coef: theta[..d].to_vec(),
        intercept: theta[d],
        iterations,
        converged,
    }
}

/// Solves `(H + ridge I) s = g` for the symmetric `dim × dim` matrix `H` (its lower triangle in
/// column-major order is read) by Cholesky (faer's, single-threaded) into `s`, with `work` as
/// scratch for the factor; `false` if the matrix is not numerically positive definite.
/// Not [`dgmn_droplet::linalg::solve`] (Gaussian elimination, which solves indefinite systems
/// too): the Newton loop needs the positive-definiteness test for its ridge, and reuses its
/// column-major buffers on every iteration.
fn solve_spd(
    h: &[f64],
    dim: usize,
    ridge: f64,
    g: &[f64],
    s: &mut [f64],
    work: &mut Vec<f64>,
) -> bool {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt;
    work.clear();
    work.extend_from_slice(h);
    for i in 0..dim {
        work[i * dim + i] += ridge;
    }
    let mut factor = MatMut::from_column_major_slice_mut(work, dim, dim);
    let params = Default::default();
    let mut buf = MemBuffer::new(llt::factor::cholesky_in_place_scratch::<f64>(
        dim,
        Par::Seq,
        params,
    ));
    let no_regularization = llt::factor::LltRegularization {
        dynamic_regularization_delta: 0.0,
        dynamic_regularization_epsilon: 0.0,
    };
    if llt::factor::cholesky_in_place(
        factor.as_mut(),
        no_regularization,
        Par::Seq,
        MemStack::new(&mut buf),
        params,
    )
    .is_err()
    {
        return false;
    }
    s.copy_from_slice(g);
    let rhs = MatMut::from_column_major_slice_mut(s, dim, 1);
    llt::solve::solve_in_place(factor.as_ref(), rhs, Par::Seq, MemStack::new(&mut []));
    s.iter().all(|v| v.is_finite())
}

impl LogisticModel {
    /// The number of features.
    pub fn features(&self) -> usize {
        self.coef.len()
    }

    /// The margin `w·x + b` of one row. Panics if its length is not [`Self::features`].
    pub fn decision_row(&self, row: &[f64]) -> f64 {
        assert_eq!(row.len(), self.coef.len(), "row length");
        dot(row, &self.coef) + self.intercept
    }

    /// The margins `w·x + b` of the rows of `x` (sklearn's `decision_function`).
    pub fn decision_function(&self, x: &[Vec<f64>]) -> Result<Vec<f64>> {
        check_width(x, self.features())?;
        Ok(x.iter().map(|r| self.decision_row(r)).collect())
    }

    /// The probabilities of the positive class, `1 / (1 + exp(−(w·x + b)))` (sklearn's
    /// `predict_proba(x)[:, 1]`).
    pub fn predict_proba(&self, x: &[Vec<f64>]) -> Result<Vec<f64>> {
        Ok(self
            .decision_function(x)?
            .into_iter()
            .map(sigmoid)
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standardizer_leaves_constant_features_at_zero() {
        let x = vec![vec![1.0, 5.0], vec![3.0, 5.0], vec![5.0, 5.0]];
        let s = Standardizer::fit(&x).unwrap();
        assert_eq!(s.mean, vec![3.0, 5.0]);
        assert!((s.scale[0] - (8.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.scale[1], 1.0);
        let t = s.transform(&x).unwrap();
        assert!(t.iter().all(|r| r[1] == 0.0));
    }

    #[test]
    fn gradient_vanishes_at_the_fit() {
        let x: Vec<Vec<f64>> = (0..40)
            .map(|i| vec![(i as f64 * 0.37).sin(), (i as f64 * 0.11).cos()])
            .collect();
        let y: Vec<bool> = (0..40).map(|i| (i * 7919) % 13 < 6).collect();
        let lr = LogisticRegression::default();
        let m = lr.fit(&x, &y).unwrap();
        assert!(m.converged);
        // ∂/∂w: C Σ (p − y) x + w = 0.
        for a in 0..2 {
            let g: f64 = x
                .iter()
                .zip(&y)
                .map(|(r, &yi)| (sigmoid(m.decision_row(r)) - if yi { 1.0 } else { 0.0 }) * r[a])
                .sum::<f64>()
                + m.coef[a];
            assert!(g.abs() < 1e-8, "{g}");
        }
    }

    #[test]
    fn separable_data_stays_finite() {
        let x = vec![vec![0.0], vec![1.0], vec![2.0], vec![3.0]];
        let y = [false, false, true, true];
        let m = LogisticRegression {
            c: 1e6,
            ..Default::default()
        }
        .fit(&x, &y)
        .unwrap();
        assert!(m.coef[0].is_finite() && m.coef[0] > 1.0);
        assert!(matches!(
            LogisticRegression {
                c: 0.0,
                ..Default::default()
            }
            .fit(&x, &y),
            Err(TwoSampleError::InvalidParameter { name: "c", .. })
        ));
    }
}
