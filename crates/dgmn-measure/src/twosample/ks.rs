//! The two-sample Kolmogorov–Smirnov test, as `scipy.stats.ks_2samp(a, b)` computes it
//! (two-sided, `method='auto'`).
//!
//! * The statistic `D = max |F_a − F_b|` over the pooled values, with the ECDFs counted with
//!   `≤` (ties between and within samples allowed) and each ECDF value `count / n` rounded as a
//!   double, so `D` is SciPy's to the bit.
//! * `max(n_a, n_b) ≤ 10000` (SciPy's `MAX_AUTO_N`): the **exact** p-value. `D` is snapped to
//!   `h / lcm(n_a, n_b)` with `h = round(D · lcm)` (SciPy reports this snapped `D`), and
//!   `P(D ≥ h/lcm)` is computed as SciPy does: for `n_a = n_b` by the alternating reflection
//!   series of the paths outside the square's diagonals (Horner form), otherwise by Hodges'
//!   inside method in Viehmann's recursion for `1 − p` (one column of the lattice at a time, a
//!   sliding window). Where the result rounds outside `[0, 1]` (it happens for `n_a = n_b` and a
//!   small `h`, e.g. `1.0000000000000002`), SciPy falls back to the asymptotic p-value below
//!   at the snapped `D`, and so does this function ([`KsMethod::Asymptotic`]).
//! * `max(n_a, n_b) > 10000`: SciPy's **asymptotic** p-value, `kstwo.sf(D, round(n_a n_b /
//!   (n_a + n_b)))`, the one-sample Kolmogorov distribution at the effective size, evaluated
//!   with SciPy's branches (Simard & L'Ecuyer): Ruben–Gambino at the ends, the Durbin matrix
//!   (Marsaglia–Tsang–Wang) where SciPy uses it or Pomeranz's recursion (both exact, they
//!   differ by rounding only), twice the one-sided Smirnov tail (Birnbaum–Tingey sum, here in
//!   `f64` where SciPy uses double-double arithmetic) and the Pelz–Good approximation for large
//!   `n` and small `n·D²`.

use super::{Result, TwoSampleError};

/// SciPy's `MAX_AUTO_N`: the exact p-value up to this sample size.
const MAX_EXACT_N: usize = 10_000;

/// Which p-value [`ks_2samp`] computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KsMethod {
    /// The exact distribution of `D` (both samples at most 10000 values).
    Exact,
    /// The asymptotic one: the one-sample Kolmogorov distribution at `n_a n_b / (n_a + n_b)`
    /// (above 10000 values, or where the exact p-value rounds outside `[0, 1]`).
    Asymptotic,
}

/// The result of [`ks_2samp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KsResult {
    /// The statistic `D` (for the exact method snapped to a multiple of `1/lcm(n_a, n_b)`, as
    /// SciPy reports it).
    pub statistic: f64,
    /// The two-sided p-value `P(D ≥ statistic)` under the null of one continuous distribution.
    pub p_value: f64,
    /// How the p-value was computed.
    pub method: KsMethod,
}

/// The two-sided two-sample Kolmogorov–Smirnov test of `a` against `b`, matching
/// `scipy.stats.ks_2samp(a, b)` (module docs say how). Infinities are ordinary values; a NaN or
/// an empty sample is an error naming the sample (`"a"` or `"b"`).
pub fn ks_2samp(a: &[f64], b: &[f64]) -> Result<KsResult> {
    let a = sorted_sample(a, "a")?;
    let b = sorted_sample(b, "b")?;
    let (n1, n2) = (a.len(), b.len());
    let (lo, hi) = ecdf_extremes(&a, &b);
    // SciPy: minS = clip(-min diff, 0, 1); D is minS if it is larger, else maxS.
    let min_s = (-lo).clamp(0.0, 1.0);
    let d = if min_s > hi { min_s } else { hi };
    if n1.max(n2) <= MAX_EXACT_N {
        let g = gcd(n1, n2);
        let lcm = (n1 / g) * n2;
        let h = (d * lcm as f64).round_ties_even() as usize;
        let d = h as f64 / lcm as f64;
        if h == 0 {
            return Ok(exact(d, 1.0));
        }
        let p = if n1 == n2 {
            prob_outside_square(n1, h)
        } else {
            outer_prob_inside(n1, n2, g, h)
        };
        if (0.0..=1.0).contains(&p) {
            return Ok(exact(d, p));
        }
        // SciPy falls back to the asymptotic p-value (with the snapped D).
        return Ok(asymptotic(n1, n2, d));
    }
    Ok(asymptotic(n1, n2, d))
}

fn exact(statistic: f64, p: f64) -> KsResult {
    KsResult {
        statistic,
        p_value: p.clamp(0.0, 1.0),
        method: KsMethod::Exact,
    }
}

fn asymptotic(n1: usize, n2: usize, d: f64) -> KsResult {
    let (m, n) = (n1.max(n2) as f64, n1.min(n2) as f64);
    let en = m * n / (m + n);
    let p = kolmogorov_sf(en.round_ties_even() as u64, d);
    KsResult {
        statistic: d,
        p_value: p.clamp(0.0, 1.0),
        method: KsMethod::Asymptotic,
    }
}

fn sorted_sample(v: &[f64], what: &'static str) -> Result<Vec<f64>> {
    if v.is_empty() {
        return Err(TwoSampleError::Empty { what });
    }
    if let Some((index, &value)) = v.iter().enumerate().find(|(_, x)| x.is_nan()) {
        return Err(TwoSampleError::NonFinite { what, index, value });
    }
    let mut s = v.to_vec();
    // No NaN: partial_cmp is total here, and −0 == +0 as in numpy's searchsorted.
    s.sort_by(|x, y| x.partial_cmp(y).expect("no NaN"));
    Ok(s)
}

/// The minimum and maximum of `F_a(v) − F_b(v)` over the pooled values `v` (`F` counted with
/// `≤`, each `count / n` rounded to a double as numpy does).
fn ecdf_extremes(a: &[f64], b: &[f64]) -> (f64, f64) {
    let (n1, n2) = (a.len() as f64, b.len() as f64);
    let (mut i, mut j) = (0usize, 0usize);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    while i < a.len() || j < b.len() {
        let v = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) => x.min(y),
            (Some(&x), None) => x,
            (None, Some(&y)) => y,
            (None, None) => unreachable!(),
        };
        while i < a.len() && a[i] <= v {
            i += 1;
        }
        while j < b.len() && b[j] <= v {
            j += 1;
        }
        let diff = i as f64 / n1 - j as f64 / n2;
        lo = lo.min(diff);
        hi = hi.max(diff);
    }
    (lo, hi)
}

fn gcd(mut a: usize, mut b: usize) -> usize {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// `P(D_{n,n} ≥ h/n)`: `2 Σ_k (−1)^{k+1} C(2n, n − kh) / C(2n, n)`, each ratio a product of `h`
/// factors, nested Horner-like to avoid cancellation (SciPy's `_compute_prob_outside_square`).
fn prob_outside_square(n: usize, h: usize) -> f64 {
    let (n, h) = (n as i64, h as i64);
    let mut p = 0.0;
    let mut k = n / h;
    while k >= 0 {
        let mut p1 = 1.0;
        for j in 0..h {
            p1 = (n - k * h - j) as f64 * p1 / (n + k * h + j + 1) as f64;
        }
        p = p1 * (1.0 - p);
        k -= 1;
    }
    2.0 * p
}

/// `P(D_{m,n} ≥ h/lcm)` for `m ≠ n`: one minus the proportion of lattice paths from (0, 0) to
/// (m, n) with `|x/m − y/n| < h/lcm` throughout, each column of the lattice a weighted average
/// of the previous one so that the recursion carries probabilities, not counts (Hodges' inside
/// method in Viehmann's form; SciPy's `_compute_outer_prob_inside_method`).
fn outer_prob_inside(m: usize, n: usize, g: usize, h: usize) -> f64 {
    let (m, n) = if m < n { (n, m) } else { (m, n) };
    let (m, n, g, h) = (m as i64, n as i64, g as i64, h as i64);
    let (mg, ng) = (m / g, n / g);
    let ceil_div = |a: i64, b: i64| -> i64 { -(-a).div_euclid(b) };
    let mut minj: i64 = 0;
    let mut maxj: i64 = ceil_div(h, mg).min(n + 1);
    let mut curlen = maxj - minj;
    let len_a = (2 * maxj + 2).min(n + 1) as usize;
    let mut a = vec![1.0f64; len_a];
    a[minj as usize..maxj as usize].fill(0.0);
    for i in 1..=m {
        let (lastminj, lastlen) = (minj, curlen);
        minj = ((ng * i - h).div_euclid(mg) + 1).max(0).min(n);
        maxj = ceil_div(ng * i + h, mg).min(n + 1);
        if maxj <= minj {
            return 1.0;
        }
        let mut val = if minj == 0 { 0.0 } else { 1.0 };
        let shift = (minj - lastminj) as usize;
        let fi = i as f64;
        for jj in 0..(maxj - minj) as usize {
            let j = jj as i64 + minj;
            val = (a[jj + shift] * fi + val * j as f64) / (i + j) as f64;
            a[jj] = val;
        }
        curlen = maxj - minj;
        if lastlen > curlen {
            let start = curlen as usize;
            let end = (start + (lastlen - curlen) as usize).min(len_a);
            a[start..end].fill(1.0);
        }
    }
    a[(maxj - minj - 1) as usize]
}

// ---------------------------------------------------------------------------------------------
// The one-sample Kolmogorov distribution (SciPy's `kstwo`), for the asymptotic p-value.

/// `log(2^-1022)`, cephes' `MINLOG`.
const MINLOG: f64 = -708.396_418_532_264_1;

/// `P(D_n ≥ x)` of the two-sided one-sample Kolmogorov statistic, following SciPy's
/// `_kolmogn(n, x, cdf=False)` branch for branch.
fn kolmogorov_sf(n: u64, x: f64) -> f64 {
    if n == 0 {
        return f64::NAN;
    }
    if x >= 1.0 {
        return 0.0;
    }
    if x <= 0.0 {
        return 1.0;
    }
    let nf = n as f64;
    let t = nf * x;
    if t <= 1.0 {
        // Ruben–Gambino: 1/(2n) < x ≤ 1/n.
        if t <= 0.5 {
            return 1.0;
        }
        let prob = if n <= 140 {
            (1..=n).fold(1.0, |p, i| p * (i as f64 * (1.0 / nf) * (2.0 * t - 1.0)))
        } else {
            (log_nfactorial_div_n_pow_n(nf) + nf * (2.0 * t - 1.0).ln()).exp()
        };
        return (1.0 - prob).clamp(0.0, 1.0);
    }
    if t >= nf - 1.0 {
        return (2.0 * (1.0 - x).powf(nf)).clamp(0.0, 1.0);
    }
    if x >= 0.5 {
        return (2.0 * smirnov_sf(n, x)).clamp(0.0, 1.0);
    }
    let nxsq = t * x;
    if n <= 140 {
        if nxsq <= 4.0 {
            // SciPy: Durbin matrix up to n x² = 0.754693, Pomeranz up to 4; both exact.
            return (1.0 - durbin_cdf(n, x)).clamp(0.0, 1.0);
        }
        return (2.0 * smirnov_sf(n, x)).clamp(0.0, 1.0);
    }
    if nxsq >= 370.0 {
        return 0.0;
    }
    if nxsq >= 2.2 {
        return (2.0 * smirnov_sf(n, x)).clamp(0.0, 1.0);
    }
    let cdf = if n <= 100_000 && nf * x.powf(1.5) <= 1.4 {
        durbin_cdf(n, x)
    } else {
        pelz_good_cdf(nf, x)
    };
    (1.0 - cdf).clamp(0.0, 1.0)
}

/// `log(n! / n^n)` by Stirling's series with `n log n` removed up front.
fn log_nfactorial_div_n_pow_n(n: f64) -> f64 {
    const C: [f64; 8] = [
        -2.955_065_359_477_124e-2,
        6.410_256_410_256_41e-3,
        -1.917_526_917_526_917_5e-3,
        8.417_508_417_508_418e-4,
        -5.952_380_952_380_952e-4,
        7.936_507_936_507_937e-4,
        -2.777_777_777_777_778e-3,
        8.333_333_333_333_333e-2,
    ];
    let rn = 1.0 / n;
    let poly = C.iter().fold(0.0, |acc, &c| acc * (rn / n) + c);
    n.ln() / 2.0 - n + (2.0 * std::f64::consts::PI).ln() / 2.0 + rn * poly
}

/// `P(D_n ≤ d)` by the Durbin matrix (Marsaglia, Tsang & Wang 2003): the central element of
/// `(n!/n^n) H^n`, with `H` of side `2k − 1`, `k = ⌈n d⌉`; powers rescaled by `2^±128`.
fn durbin_cdf(n: u64, d: f64) -> f64 {
    let nd = n as f64 * d;
    if d >= 1.0 {
        return 1.0;
    }
    if nd <= 0.5 {
        return 0.0;
    }
    let k = nd.ceil() as usize;
    let h = k as f64 - nd;
    let m = 2 * k - 1;
    let mut v: Vec<f64> = (1..=m).map(|j| 1.0 - h.powi(j as i32)).collect();
    let mut w = vec![0.0; m];
    let mut fac = 1.0;
    for j in 1..=m {
        w[j - 1] = fac;
        fac /= j as f64;
        v[j - 1] *= fac;
    }
    let tt = (2.0 * h - 1.0).max(0.0).powi(m as i32) - 2.0 * h.powi(m as i32);
    v[m - 1] = (1.0 + tt) * fac;
    let mut hm = vec![0.0; m * m];
    for i in 1..m {
        for r in (i - 1)..m {
            hm[r * m + i] = w[r - (i - 1)];
        }
    }
    for r in 0..m {
        hm[r * m] = v[r];
    }
    for c in 0..m {
        hm[(m - 1) * m + c] = v[m - 1 - c];
    }
    let matmul = |a: &[f64], b: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; m * m];
        for i in 0..m {
            for l in 0..m {
                let ail = a[i * m + l];
                if ail != 0.0 {
                    for j in 0..m {
                        out[i * m + j] += ail * b[l * m + j];
                    }
                }
            }
        }
        out
    };
    let scale = 2f64.powi(128);
    let mut pw: Vec<f64> = (0..m * m)
        .map(|i| if i / m == i % m { 1.0 } else { 0.0 })
        .collect();
    let (mut expnt, mut h_expnt) = (0i64, 0i64);
    let mut nn = n;
    while nn > 0 {
        if nn % 2 == 1 {
            pw = matmul(&pw, &hm);
            expnt += h_expnt;
        }
        hm = matmul(&hm, &hm);
        h_expnt *= 2;
        if hm[(k - 1) * m + (k - 1)].abs() > scale {
            hm.iter_mut().for_each(|x| *x /= scale);
            h_expnt += 128;
        }
        nn /= 2;
    }
    let mut p = pw[(k - 1) * m + (k - 1)];
    let nf = n as f64;
    for i in 1..=n {
        p = i as f64 * p / nf;
        if p.abs() < 1.0 / scale {
            p *= scale;
            expnt -= 128;
        }
    }
    if expnt != 0 {
        p = ldexp(p, expnt);
    }
    p.clamp(0.0, 1.0)
}

/// `x · 2^e` for any `e` (in steps that neither overflow nor underflow early).
fn ldexp(mut x: f64, mut e: i64) -> f64 {
    while e > 1000 {
        x *= 2f64.powi(1000);
        e -= 1000;
    }
    while e < -1000 {
        x *= 2f64.powi(-1000);
        e += 1000;
    }
    x * 2f64.powi(e as i32)
}

/// The Pelz–Good approximation of `P(D_n ≤ x)` (four terms of the Li-Chien/Korolyuk expansion
/// in the theta-function form for small `√n x`).
fn pelz_good_cdf(n: f64, x: f64) -> f64 {
    use std::f64::consts::PI;
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let z = n.sqrt() * x;
    let (z2, z3, z4, z6) = (z * z, z.powi(3), z.powi(4), z.powi(6));
    let qlog = -PI * PI / 8.0 / z2;
    if qlog < -708.0 {
        return 0.0;
    }
    let q = qlog.exp();
    let (pi2, pi4, pi6) = (PI * PI, PI.powi(4), PI.powi(6));
    let k1a = -z2;
    let k1b = pi2 / 4.0;
    let k2a = 6.0 * z6 + 2.0 * z4;
    let k2b = (2.0 * z4 - 5.0 * z2) * pi2 / 4.0;
    let k2c = pi4 * (1.0 - 2.0 * z2) / 16.0;
    let k3d = pi6 * (5.0 - 30.0 * z2) / 64.0;
    let k3c = pi4 * (-60.0 * z2 + 212.0 * z4) / 16.0;
    let k3b = pi2 * (135.0 * z4 - 96.0 * z6) / 4.0;
    let k3a = -30.0 * z6 - 90.0 * z.powi(8);
    let mut kk = [0.0f64; 4];
    let maxk = (16.0 * z / PI).ceil() as i64;
    for k in (1..=maxk).rev() {
        let mm = (2 * k - 1) as f64;
        let (m2, m4, m6) = (mm * mm, mm.powi(4), mm.powi(6));
        let qp = q.powf(8.0 * k as f64);
        let c = [
            1.0,
            k1a + k1b * m2,
            k2a + k2b * m2 + k2c * m4,
            k3a + k3b * m2 + k3c * m4 + k3d * m6,
        ];
        for i in 0..4 {
            kk[i] = kk[i] * qp + c[i];
        }
    }
    let sqrt2pi = (2.0 * PI).sqrt();
    let den = [z, 6.0 * z4, 72.0 * z.powi(7), 6480.0 * z.powi(10)];
    for i in 0..4 {
        kk[i] = kk[i] * q * sqrt2pi / den[i];
    }
    let q2 = (-pi2 / 2.0 / z2).exp();
    let sqrt3z = 3f64.sqrt() * z;
    let (mut k2extra, mut k3extra) = (0.0, 0.0);
    for k in (1..=maxk).rev() {
        let kf = k as f64;
        let qk = q2.powf(kf * kf);
        k2extra += kf * kf * qk;
        let kspi = PI * kf;
        k3extra += (sqrt3z + kspi) * (sqrt3z - kspi) * kf * kf * qk;
    }
    kk[2] += k2extra * pi2 * sqrt2pi / (-36.0 * z3);
    kk[3] += k3extra * pi2 * sqrt2pi / (216.0 * z6);
    for (i, v) in kk.iter_mut().enumerate() {
        *v /= n.powf(i as f64 / 2.0);
    }
    kk.iter().sum()
}

/// The one-sided Smirnov tail `P(D_n^+ ≥ x)` (cephes' `smirnov`): exact special cases at the
/// ends, else the Birnbaum–Tingey sum `x Σ_{v ≤ n(1−x)} C(n,v) (1−x−v/n)^{n−v} (x+v/n)^{v−1}`
/// with each term in logarithms (all terms positive: no cancellation).
fn smirnov_sf(n: u64, x: f64) -> f64 {
    if !(0.0..=1.0).contains(&x) || n == 0 {
        return f64::NAN;
    }
    if n == 1 {
        return 1.0 - x;
    }
    if x == 0.0 {
        return 1.0;
    }
    if x == 1.0 {
        return 0.0;
    }
    let nf = n as f64;
    // floor(n x) and the remainder, from the exact product n·x = hi + lo.
    let hi = nf * x;
    let lo = nf.mul_add(x, -hi);
    let mut nxfl = hi.floor();
    if nxfl == hi && lo < 0.0 {
        nxfl -= 1.0;
    }
    let mut alpha = (hi - nxfl) + lo;
    if alpha >= 1.0 {
        nxfl += 1.0;
        alpha = 0.0;
    }
    let nxfl = nxfl as i64;
    let n_i = n as i64;
    if nxfl == 0 || (nxfl == 1 && alpha == 0.0) {
        return 1.0 - x * (1.0 + x).powf(nf - 1.0);
    }
    if -2.0 * nf * x * x < MINLOG {
        return 0.0;
    }
    if nxfl >= n_i - 1 {
        return (1.0 - x).powf(nf);
    }
    if n > 1_000_000 {
        let logp = -(6.0 * nf * x + 1.0).powi(2) / 18.0 / nf;
        return if logp < -std::f64::consts::LN_2 {
            logp.exp()
        } else {
            1.0 + logp.exp_m1()
        };
    }
    // The last term has 1 − x − v/n > 0 (with alpha = 0 the term at n(1 − x) is zero).
    let last = n_i - nxfl - 1;
    let mut sum = (1.0 - x).powf(nf) / x;
    let mut ln_binom = 0.0;
    let eps = f64::EPSILON;
    for v in 1..=last {
        ln_binom += ((n_i - v + 1) as f64 / v as f64).ln();
        let base2 = (n_i - v) as f64 / nf - x;
        let base1 = v as f64 / nf + x;
        let term = (ln_binom + (n_i - v) as f64 * base2.ln() + (v - 1) as f64 * base1.ln()).exp();
        sum += term;
        if term != 0.0 {
            if 4.0 * (last + 1 - v) as f64 * term < eps * sum && v != last {
                break;
            }
        } else if v > n_i / 2 {
            break;
        }
    }
    (x * sum).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_sample() {
        assert_eq!(
            ks_2samp(&[], &[1.0]),
            Err(TwoSampleError::Empty { what: "a" })
        );
        assert_eq!(
            ks_2samp(&[1.0], &[]),
            Err(TwoSampleError::Empty { what: "b" })
        );
        let e = ks_2samp(&[1.0], &[0.0, f64::NAN]).unwrap_err();
        assert!(matches!(
            e,
            TwoSampleError::NonFinite {
                what: "b",
                index: 1,
                ..
            }
        ));
    }

    #[test]
    fn identical_samples_have_d_zero_and_p_one() {
        let r = ks_2samp(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]).unwrap();
        assert_eq!((r.statistic, r.p_value), (0.0, 1.0));
        // −0 and +0 are one value.
        let r = ks_2samp(&[-0.0, 1.0], &[0.0, 1.0]).unwrap();
        assert_eq!(r.statistic, 0.0);
    }

    #[test]
    fn exact_small_cases_by_enumeration() {
        // n = m = 2, disjoint samples: D = 1, P(D ≥ 1) = 2 / C(4, 2) = 1/3.
        let r = ks_2samp(&[0.0, 1.0], &[2.0, 3.0]).unwrap();
        assert_eq!(r.statistic, 1.0);
        assert!((r.p_value - 1.0 / 3.0).abs() < 1e-15);
        // m = 3, n = 1: D = 1 when b lies outside a: 2 of the 4 orderings.
        let r = ks_2samp(&[0.0, 1.0, 2.0], &[5.0]).unwrap();
        assert_eq!(r.statistic, 1.0);
        assert!((r.p_value - 0.5).abs() < 1e-15, "{}", r.p_value);
    }

    #[test]
    fn durbin_and_pelz_good_agree_where_both_apply() {
        // At n = 1000, x = 0.03 (n x² = 0.9) both are accurate to ~1e-6.
        let (a, b) = (durbin_cdf(1000, 0.03), pelz_good_cdf(1000.0, 0.03));
        assert!((a - b).abs() < 1e-5, "{a} {b}");
    }
}
