//! Statistics for comparing optimizers: descriptive summaries, the
//! Wilcoxon rank-sum (Mann–Whitney U) test, Friedman ranks and test, and
//! the regularised incomplete gamma function behind the chi-square tail.
//!
//! All functions are pure. They are checked against SciPy goldens
//! (`fixtures/stats/*.json`, produced by `tools/stats_goldens.py`).
//!
//! **Rank-sum variant.** [`rank_sum`] is
//! `scipy.stats.mannwhitneyu(x, y, alternative="two-sided",
//! method="asymptotic", use_continuity=True)`: normal approximation with
//! the tie-corrected variance and a continuity correction of 0.5.
//! (`scipy.stats.ranksums` has neither correction, so it is wrong for the
//! many exact ties of optimizer results, such as runs that all reach 0.)
//! Two samples in which every value is the same give p = 1.

use std::cmp::Ordering;

/// Mean, sample standard deviation (n − 1 denominator, computed without
/// underflow for tiny values), best (minimum) and worst (maximum) of a
/// sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation (denominator n − 1; 0 for n = 1).
    pub std: f64,
    /// Smallest value.
    pub best: f64,
    /// Largest value.
    pub worst: f64,
}

/// Summary of a non-empty sample (`None` when empty).
pub fn summary(values: &[f64]) -> Option<Summary> {
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    // Deviations are scaled by the largest one before squaring, so values
    // such as 1e-200 do not underflow to a zero spread (a naive sum of
    // squares gives std = 0 for them).
    let scale = values.iter().map(|v| (v - mean).abs()).fold(0.0, f64::max);
    let std = if n > 1 && scale > 0.0 && scale.is_finite() {
        let ss: f64 = values
            .iter()
            .map(|v| {
                let d = (v - mean) / scale;
                d * d
            })
            .sum();
        scale * (ss / (n - 1) as f64).sqrt()
    } else if scale.is_finite() {
        0.0
    } else {
        f64::NAN
    };
    let best = values.iter().copied().fold(f64::INFINITY, f64::min);
    let worst = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(Summary {
        n,
        mean,
        std,
        best,
        worst,
    })
}

/// Geometric mean of `max(v, floor)` over the values (`None` when empty).
/// The floor keeps exact zeros (solved runs) finite on the log scale.
pub fn geometric_mean_floored(values: &[f64], floor: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let s: f64 = values.iter().map(|&v| v.max(floor).ln()).sum();
    Some((s / values.len() as f64).exp())
}

/// Average ranks (1-based; tied values share the mean of their ranks), as
/// `scipy.stats.rankdata(method="average")`. NaN sorts last.
pub fn average_ranks(values: &[f64]) -> Vec<f64> {
    let n = values.len();
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&a, &b| cmp_f64(values[a], values[b]));
    let mut ranks = vec![0.0; n];
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && cmp_f64(values[idx[i]], values[idx[j]]) == Ordering::Equal {
            j += 1;
        }
        // positions i..j (0-based) share ranks i+1..=j.
        let r = (i + 1 + j) as f64 / 2.0;
        for &k in &idx[i..j] {
            ranks[k] = r;
        }
        i = j;
    }
    ranks
}

fn cmp_f64(a: f64, b: f64) -> Ordering {
    match (a.is_nan(), b.is_nan()) {
        (true, true) => Ordering::Equal,
        (true, false) => Ordering::Greater,
        (false, true) => Ordering::Less,
        _ => a.partial_cmp(&b).unwrap_or(Ordering::Equal),
    }
}

/// Sizes of the groups of tied values (only groups of 2 or more).
fn tie_groups(values: &[f64]) -> Vec<usize> {
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(|a, b| cmp_f64(*a, *b));
    let mut groups = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i + 1;
        while j < v.len() && cmp_f64(v[i], v[j]) == Ordering::Equal {
            j += 1;
        }
        if j - i > 1 {
            groups.push(j - i);
        }
        i = j;
    }
    groups
}

/// Result of the two-sided rank-sum test of `x` against `y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RankSum {
    /// Mann–Whitney U of `x` (`R_x − n_x(n_x+1)/2`), as SciPy reports it.
    pub u: f64,
    /// Standardised statistic (continuity-corrected, tie-corrected);
    /// 0 when every value is tied.
    pub z: f64,
    /// Two-sided p-value.
    pub p: f64,
}

/// Two-sided Wilcoxon rank-sum / Mann–Whitney U test with tie correction
/// and continuity correction (normal approximation). See the module docs.
/// Returns `None` when a sample is empty.
pub fn rank_sum(x: &[f64], y: &[f64]) -> Option<RankSum> {
    let (n1, n2) = (x.len(), y.len());
    if n1 == 0 || n2 == 0 {
        return None;
    }
    let all: Vec<f64> = x.iter().chain(y).copied().collect();
    let ranks = average_ranks(&all);
    let r1: f64 = ranks[..n1].iter().sum();
    let (n1f, n2f) = (n1 as f64, n2 as f64);
    let n = n1f + n2f;
    let u1 = r1 - n1f * (n1f + 1.0) / 2.0;
    let u2 = n1f * n2f - u1;
    let u = u1.max(u2);
    let mu = n1f * n2f / 2.0;
    let tie_term: f64 = tie_groups(&all)
        .iter()
        .map(|&t| {
            let t = t as f64;
            t * t * t - t
        })
        .sum();
    let var = n1f * n2f / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)));
    if var <= 0.0 || !var.is_finite() {
        return Some(RankSum {
            u: u1,
            z: 0.0,
            p: 1.0,
        });
    }
    let z = (u - mu - 0.5) / var.sqrt();
    let p = (2.0 * normal_sf(z)).clamp(0.0, 1.0);
    Some(RankSum { u: u1, z, p })
}

/// Result of the two-sided Wilcoxon signed-rank test of paired samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignedRank {
    /// `min(W+, W−)` over the non-zero differences, as SciPy reports it.
    pub statistic: f64,
    /// Pairs with a non-zero difference (zero differences are dropped).
    pub n: usize,
    /// Pairs where `x < y`.
    pub x_smaller: usize,
    /// Two-sided p-value (normal approximation).
    pub p: f64,
}

/// Two-sided Wilcoxon signed-rank test of the paired samples `x` and `y`
/// (`x[i]` and `y[i]` share a block, e.g. the same image and noise seed):
/// zero differences dropped (`zero_method="wilcox"`), ties among |d| given
/// average ranks with the tie-corrected variance, no continuity correction,
/// normal approximation — `scipy.stats.wilcoxon(x, y, method="approx")`.
/// Returns `None` for unequal lengths or no non-zero difference.
pub fn signed_rank(x: &[f64], y: &[f64]) -> Option<SignedRank> {
    if x.len() != y.len() {
        return None;
    }
    let d: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(a, b)| a - b)
        .filter(|d| *d != 0.0)
        .collect();
    let n = d.len();
    if n == 0 {
        return None;
    }
    let abs: Vec<f64> = d.iter().map(|v| v.abs()).collect();
    let ranks = average_ranks(&abs);
    let w_plus: f64 = d
        .iter()
        .zip(&ranks)
        .filter(|(v, _)| **v > 0.0)
        .map(|(_, r)| r)
        .sum();
    let nf = n as f64;
    let total = nf * (nf + 1.0) / 2.0;
    let w_minus = total - w_plus;
    let statistic = w_plus.min(w_minus);
    let mean = total / 2.0;
    let tie: f64 = tie_groups(&abs)
        .iter()
        .map(|&t| {
            let t = t as f64;
            t * t * t - t
        })
        .sum();
    let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - tie / 48.0;
    let p = if var > 0.0 {
        let z = (statistic - mean) / var.sqrt();
        (2.0 * normal_sf(z.abs())).clamp(0.0, 1.0)
    } else {
        1.0
    };
    Some(SignedRank {
        statistic,
        n,
        x_smaller: x.iter().zip(y).filter(|(a, b)| a < b).count(),
        p,
    })
}

/// Upper tail `P(Z > z)` of the standard normal distribution.
pub fn normal_sf(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// The outcome of comparing a reference algorithm (MISABO) with another.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Verdict {
    /// The reference is significantly better (smaller values).
    Better,
    /// No significant difference.
    Same,
    /// The reference is significantly worse.
    Worse,
}

impl Verdict {
    /// `+`, `=` or `-`.
    pub fn symbol(self) -> char {
        match self {
            Verdict::Better => '+',
            Verdict::Same => '=',
            Verdict::Worse => '-',
        }
    }
}

/// Compare `reference` with `other` (minimisation): [`Verdict::Better`]
/// when the two-sided rank-sum p-value is below `alpha` and the reference's
/// values are stochastically smaller (its U is below `n₁n₂/2`).
pub fn verdict(reference: &[f64], other: &[f64], alpha: f64) -> Option<(RankSum, Verdict)> {
    let r = rank_sum(reference, other)?;
    let mu = reference.len() as f64 * other.len() as f64 / 2.0;
    let v = if r.p >= alpha || r.u == mu {
        Verdict::Same
    } else if r.u < mu {
        Verdict::Better
    } else {
        Verdict::Worse
    };
    Some((r, v))
}

/// Friedman test over `blocks` (rows; e.g. benchmark functions) and
/// treatments (columns; e.g. algorithms).
#[derive(Debug, Clone, PartialEq)]
pub struct Friedman {
    /// Mean rank of each treatment (rank 1 = smallest value in a block).
    pub mean_ranks: Vec<f64>,
    /// Tie-corrected chi-square statistic (NaN when every block is fully
    /// tied, as SciPy).
    pub statistic: f64,
    /// Degrees of freedom `k − 1`.
    pub df: usize,
    /// Upper-tail chi-square p-value (NaN when the statistic is NaN).
    pub p: f64,
}

/// Friedman mean ranks and test, as `scipy.stats.friedmanchisquare` (with
/// its tie correction). `data[b][t]` is treatment `t` in block `b`; every
/// row needs the same length `k ≥ 2`. Returns `None` for fewer than one
/// block, fewer than two treatments, or ragged rows.
pub fn friedman(data: &[Vec<f64>]) -> Option<Friedman> {
    let n = data.len();
    let k = data.first()?.len();
    if k < 2 || data.iter().any(|r| r.len() != k) {
        return None;
    }
    let mut sums = vec![0.0; k];
    let mut ties = 0.0;
    for row in data {
        for (s, r) in sums.iter_mut().zip(average_ranks(row)) {
            *s += r;
        }
        for t in tie_groups(row) {
            let t = t as f64;
            ties += t * (t * t - 1.0);
        }
    }
    let (nf, kf) = (n as f64, k as f64);
    let c = 1.0 - ties / (kf * (kf * kf - 1.0) * nf);
    let ssbn: f64 = sums.iter().map(|s| s * s).sum();
    let statistic = if c > 0.0 {
        (12.0 / (kf * nf * (kf + 1.0)) * ssbn - 3.0 * nf * (kf + 1.0)) / c
    } else {
        f64::NAN
    };
    let df = k - 1;
    let p = if statistic.is_nan() {
        f64::NAN
    } else {
        chi2_sf(statistic.max(0.0), df as f64)
    };
    Some(Friedman {
        mean_ranks: sums.iter().map(|s| s / nf).collect(),
        statistic,
        df,
        p,
    })
}

/// Upper tail of the chi-square distribution with `df` degrees of freedom.
pub fn chi2_sf(x: f64, df: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    gamma_q(df / 2.0, x / 2.0)
}

/// Regularised upper incomplete gamma function `Q(a, x) = Γ(a, x) / Γ(a)`
/// for `a > 0`, `x ≥ 0` (series for `x < a + 1`, Lentz continued fraction
/// otherwise; relative accuracy about 1e-14). NaN outside the domain.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if a.is_nan() || x.is_nan() || a <= 0.0 || x < 0.0 {
        return f64::NAN;
    }
    if x == 0.0 {
        return 1.0;
    }
    if x < a + 1.0 {
        1.0 - gamma_p_series(a, x)
    } else {
        gamma_q_cf(a, x)
    }
}

/// Regularised lower incomplete gamma function `P(a, x) = 1 − Q(a, x)`.
pub fn gamma_p(a: f64, x: f64) -> f64 {
    if a.is_nan() || x.is_nan() || a <= 0.0 || x < 0.0 {
        return f64::NAN;
    }
    if x == 0.0 {
        return 0.0;
    }
    if x < a + 1.0 {
        gamma_p_series(a, x)
    } else {
        1.0 - gamma_q_cf(a, x)
    }
}

fn gamma_p_series(a: f64, x: f64) -> f64 {
    let mut ap = a;
    let mut sum = 1.0 / a;
    let mut del = sum;
    for _ in 0..10_000 {
        ap += 1.0;
        del *= x / ap;
        sum += del;
        if del.abs() < sum.abs() * 1e-16 {
            break;
        }
    }
    sum * (-x + a * x.ln() - libm::lgamma(a)).exp()
}

fn gamma_q_cf(a: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut b = x + 1.0 - a;
    let mut c = 1.0 / TINY;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..10_000 {
        let an = -(i as f64) * (i as f64 - a);
        b += 2.0;
        d = an * d + b;
        if d.abs() < TINY {
            d = TINY;
        }
        c = b + an / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (-x + a * x.ln() - libm::lgamma(a)).exp() * h
}

/// Counts of `+`, `=`, `-` verdicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct VerdictCounts {
    /// Reference significantly better.
    pub better: usize,
    /// No significant difference.
    pub same: usize,
    /// Reference significantly worse.
    pub worse: usize,
}

impl VerdictCounts {
    /// Count one verdict.
    pub fn add(&mut self, v: Verdict) {
        match v {
            Verdict::Better => self.better += 1,
            Verdict::Same => self.same += 1,
            Verdict::Worse => self.worse += 1,
        }
    }
}

impl std::fmt::Display for VerdictCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}/{}", self.better, self.same, self.worse)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_with_ties() {
        assert_eq!(
            average_ranks(&[3.0, 1.0, 3.0, 2.0, 3.0]),
            vec![4.0, 1.0, 4.0, 2.0, 4.0]
        );
        assert_eq!(average_ranks(&[0.0, 0.0]), vec![1.5, 1.5]);
        assert!(average_ranks(&[]).is_empty());
    }

    #[test]
    fn all_equal_samples_give_p_one() {
        let z = [0.0; 10];
        let (r, v) = verdict(&z, &z, 0.05).unwrap();
        assert_eq!(r.p, 1.0);
        assert_eq!(v, Verdict::Same);
    }

    #[test]
    fn clearly_separated_samples_are_significant_in_the_right_direction() {
        let a: Vec<f64> = (0..20).map(|i| i as f64).collect();
        let b: Vec<f64> = (0..20).map(|i| 100.0 + i as f64).collect();
        assert_eq!(verdict(&a, &b, 0.05).unwrap().1, Verdict::Better);
        assert_eq!(verdict(&b, &a, 0.05).unwrap().1, Verdict::Worse);
    }

    #[test]
    fn summary_values() {
        let s = summary(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(s.mean, 2.5);
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!((s.best, s.worst), (1.0, 4.0));
        assert!(summary(&[]).is_none());
        // Tiny values keep their spread (a naive sum of squares underflows).
        let t = summary(&[1e-200, 3e-200]).unwrap();
        assert!((t.std / (2f64.sqrt() * 1e-200) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn gamma_identities() {
        // Q(1, x) = exp(-x); chi2 with 2 df: sf(x) = exp(-x/2).
        for &x in &[0.1, 1.0, 5.0, 30.0] {
            assert!((gamma_q(1.0, x) - (-x).exp()).abs() < 1e-14);
            assert!((chi2_sf(x, 2.0) - (-x / 2.0f64).exp()).abs() < 1e-14);
            assert!((gamma_p(2.5, x) + gamma_q(2.5, x) - 1.0).abs() < 1e-14);
        }
        assert!(gamma_q(-1.0, 1.0).is_nan());
    }

    #[test]
    fn geometric_mean_floor() {
        let g = geometric_mean_floored(&[0.0, 1e-100], 1e-300).unwrap();
        assert!((g.log10() + 200.0).abs() < 1e-9);
    }
}
