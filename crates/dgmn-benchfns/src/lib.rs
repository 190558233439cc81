//! # dgmn-benchfns
//!
//! The eight benchmark functions of Table 1 of the DGMN-MISABO paper, in
//! any dimension `n ≥ 1`, each with its search range and minimum, and a
//! shifted variant of each (optimum moved by a seeded vector) for the
//! centre-bias audit.
//!
//! | fn | name | range | f_min | optimum |
//! |----|------|-------|-------|---------|
//! | F1 | sphere `Σ x_i²` | [−100, 100] | 0 | 0 |
//! | F2 | Schwefel 2.22 `Σ|x_i| + Π|x_i|` | [−10, 10] | 0 | 0 |
//! | F3 | Schwefel 1.2 `Σ_i (Σ_{j≤i} x_j)²` | [−100, 100] | 0 | 0 |
//! | F4 | Schwefel 2.21 `max_i |x_i|` | [−100, 100] | 0 | 0 |
//! | F5 | Rastrigin `Σ [x_i² − 10 cos(2π x_i) + 10]` | [−5.12, 5.12] | 0 | 0 |
//! | F6 | Ackley | [−32, 32] | 0 | 0 |
//! | F7 | Griewank | [−600, 600] | 0 | 0 |
//! | F8 | generalized penalized 1, `u(x, 10, 100, 4)` | [−50, 50] | 0 | −1 |
//!
//! F8: Table 1 of the paper prints the first term as `10 sin(π y_1)`; the
//! standard function (Yao, Liu & Lin 1999, whose minimum 0 at `x = −1` the
//! table quotes) has `10 sin²(π y_1)`, which is what we implement (with the
//! printed form the minimum would be negative, not 0).
//!
//! ```
//! use dgmn_benchfns::{BenchFn, Benchmark};
//! use dgmn_optim::Objective;
//! let f = Benchmark::new(BenchFn::F5, 30).unwrap();
//! assert_eq!(f.evaluate(&vec![0.0; 30]), 0.0);
//! ```
//!
//! `cos(2πx)` (F5, F6) and `sin(πy)` (F8) are [`dgmn_optim::trig`]'s
//! `cos_pi(2x)` and `sin_pi(y)`: exact argument reduction, the same bits on
//! every platform, and computed for all coordinates by one vectorised loop
//! (up to 64 dimensions; one at a time beyond, with the same results).
//! Before record version 2 of `dgmn-experiments` they were libm's `cos`/`sin`
//! of the rounded `2πx` and `πy`, which differ from these in the last bit now
//! and then. F7's `cos(x_i/√i)` is [`dgmn_optim::trig::cos`] (fdlibm's
//! reduction and kernels in plain arithmetic, within 1 ulp, vectorised
//! likewise; libm's before record version 3). F6's `exp` is libm's.
//!
//! Evaluation allocates nothing.

use dgmn_optim::trig::{COS_MEDIUM_MAX, cos, cos_medium, cos_pi, sin_pi};
use dgmn_optim::{Bounds, Objective};
use rand::{Rng as _, SeedableRng};
use std::fmt;
use std::str::FromStr;

/// One of the eight functions of Table 1.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum BenchFn {
    /// Sphere.
    F1,
    /// Schwefel 2.22.
    F2,
    /// Schwefel 1.2.
    F3,
    /// Schwefel 2.21.
    F4,
    /// Rastrigin.
    F5,
    /// Ackley.
    F6,
    /// Griewank.
    F7,
    /// Generalized penalized function 1.
    F8,
}

/// Errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BenchError {
    /// An unknown function name.
    #[error("unknown benchmark function `{0}`: expected F1..F8")]
    UnknownFunction(String),
    /// Dimension zero.
    #[error("benchmark dimension must be at least 1")]
    ZeroDimension,
    /// A shift fraction outside [0, 0.5).
    #[error("shift fraction must be in [0, 0.5), got {0}")]
    BadShiftFraction(f64),
}

impl BenchFn {
    /// All eight, in order.
    pub const ALL: [BenchFn; 8] = [
        BenchFn::F1,
        BenchFn::F2,
        BenchFn::F3,
        BenchFn::F4,
        BenchFn::F5,
        BenchFn::F6,
        BenchFn::F7,
        BenchFn::F8,
    ];

    /// The search range `[lo, hi]` of every coordinate (Table 1).
    pub fn range(&self) -> (f64, f64) {
        match self {
            BenchFn::F1 | BenchFn::F3 | BenchFn::F4 => (-100.0, 100.0),
            BenchFn::F2 => (-10.0, 10.0),
            BenchFn::F5 => (-5.12, 5.12),
            BenchFn::F6 => (-32.0, 32.0),
            BenchFn::F7 => (-600.0, 600.0),
            BenchFn::F8 => (-50.0, 50.0),
        }
    }

    /// The minimum value (0 for all eight).
    pub fn f_min(&self) -> f64 {
        0.0
    }

    /// The value of every coordinate of the (centred) minimiser: 0, except
    /// −1 for F8.
    pub fn optimum_coord(&self) -> f64 {
        match self {
            BenchFn::F8 => -1.0,
            _ => 0.0,
        }
    }

    /// Descriptive name.
    pub fn long_name(&self) -> &'static str {
        match self {
            BenchFn::F1 => "sphere",
            BenchFn::F2 => "Schwefel 2.22",
            BenchFn::F3 => "Schwefel 1.2",
            BenchFn::F4 => "Schwefel 2.21",
            BenchFn::F5 => "Rastrigin",
            BenchFn::F6 => "Ackley",
            BenchFn::F7 => "Griewank",
            BenchFn::F8 => "generalized penalized 1",
        }
    }

    /// Whether the function is unimodal (F1–F4) rather than multimodal.
    pub fn is_unimodal(&self) -> bool {
        matches!(self, BenchFn::F1 | BenchFn::F2 | BenchFn::F3 | BenchFn::F4)
    }

    /// Evaluate the centred function at `x` (any length ≥ 1).
    pub fn eval(&self, x: &[f64]) -> f64 {
        eval_with(*self, x, None)
    }
}

/// `u(x, a, k, m)` of F8.
#[inline]
fn penalty(x: f64, a: f64, k: f64, m: i32) -> f64 {
    if x > a {
        k * (x - a).powi(m)
    } else if x < -a {
        k * (-x - a).powi(m)
    } else {
        0.0
    }
}

/// Dimensions up to which the `sin`/`cos` terms of F5, F6 and F8 are
/// computed first into a stack buffer by a vectorised loop (beyond, one at a
/// time inside the sum: the same numbers either way).
const TRIG_BUF: usize = 64;

/// F8's `y = 1 + (z + 1)/4`.
#[inline(always)]
fn f8_y(z: f64) -> f64 {
    1.0 + (z + 1.0) / 4.0
}

/// The `sin`/`cos` term of F5/F6 (`cos(2π z_i)`), F7 (`cos(z_i/√i)`,
/// `i` 1-based) or F8 (`sin(π y_i)`).
#[derive(Clone, Copy)]
enum Trig {
    Cos2Pi,
    Griewank,
    SinPiY,
}

impl Trig {
    /// The term of coordinate `i` (0-based) at `z`.
    #[inline(always)]
    fn term(self, i: usize, z: f64) -> f64 {
        match self {
            Trig::Cos2Pi => cos_pi(2.0 * z),
            Trig::Griewank => cos(griewank_arg(i, z)),
            Trig::SinPiY => sin_pi(f8_y(z)),
        }
    }
}

/// F7's `z_i / √i` for the 0-based coordinate `i`.
#[inline(always)]
fn griewank_arg(i: usize, z: f64) -> f64 {
    // Exact for any dimension below 2⁵³.
    let k = (i + 1) as f64;
    z / k.sqrt()
}

/// `out[i] = trig.term(z_i)` for every `i`, under `pulp`'s dispatch (the
/// terms are branch-free, so the loop vectorises; same bits as one at a time).
struct TrigTerms<'a> {
    x: &'a [f64],
    shift: Option<&'a [f64]>,
    trig: Trig,
    out: &'a mut [f64],
}

impl pulp::WithSimd for TrigTerms<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let Self {
            x,
            shift,
            trig,
            out,
        } = self;
        // One loop per shift case; `trig` is loop-invariant (hoisted).
        // F7's cosine takes the branch-free `cos_medium` here; a coordinate
        // past its range (never within F7's box) is redone below.
        let term = |i: usize, z: f64| match trig {
            Trig::Griewank => cos_medium(griewank_arg(i, z)),
            t => t.term(i, z),
        };
        match shift {
            None => {
                for (i, (o, &v)) in out.iter_mut().zip(x).enumerate() {
                    *o = term(i, v);
                }
            }
            Some(s) => {
                for (i, ((o, &v), &sv)) in out.iter_mut().zip(x).zip(s).enumerate() {
                    *o = term(i, v - sv);
                }
            }
        }
        if let Trig::Griewank = trig {
            for (i, o) in out.iter_mut().enumerate() {
                let z = shift.map_or(x[i], |s| x[i] - s[i]);
                // |z/√i| ≤ |z|: only such a coordinate can be past the range.
                if z.abs() > COS_MEDIUM_MAX {
                    *o = trig.term(i, z);
                }
            }
        }
    }
}

/// Evaluate `f` at `z_i = x_i − shift_i` (or `x_i`) without allocating.
#[inline]
fn eval_with(f: BenchFn, x: &[f64], shift: Option<&[f64]>) -> f64 {
    let n = x.len();
    let trig = match f {
        BenchFn::F5 | BenchFn::F6 => Some(Trig::Cos2Pi),
        BenchFn::F7 => Some(Trig::Griewank),
        BenchFn::F8 => Some(Trig::SinPiY),
        _ => None,
    };
    // One copy of the sums per shift case and per source of the trig terms
    // (precomputed by one vectorised loop, or computed in the sum), so that
    // every coordinate access and term inlines into a plain loop.
    match (trig, shift) {
        (Some(t), _) if n <= TRIG_BUF => {
            let mut buf = [0.0; TRIG_BUF];
            pulp::Arch::new().dispatch(TrigTerms {
                x,
                shift,
                trig: t,
                out: &mut buf[..n],
            });
            let terms = &buf[..n];
            match shift {
                None => sums(f, n, |i| x[i], |i| terms[i]),
                Some(s) => sums(f, n, |i| x[i] - s[i], |i| terms[i]),
            }
        }
        (Some(t), None) => sums(f, n, |i| x[i], |i| t.term(i, x[i])),
        (Some(t), Some(s)) => sums(f, n, |i| x[i] - s[i], |i| t.term(i, x[i] - s[i])),
        (None, None) => sums(f, n, |i| x[i], |_| f64::NAN),
        (None, Some(s)) => sums(f, n, |i| x[i] - s[i], |_| f64::NAN),
    }
}

/// The sums of `f` over `n` coordinates `z(i)`, with `term(i)` the trig
/// term of coordinate `i` (F5–F8; not called for F1–F4).
#[inline(always)]
fn sums(f: BenchFn, n: usize, z: impl Fn(usize) -> f64, term: impl Fn(usize) -> f64) -> f64 {
    use std::f64::consts::{E, PI};
    match f {
        BenchFn::F1 => (0..n).map(|i| z(i) * z(i)).sum(),
        BenchFn::F2 => {
            let mut s = 0.0;
            let mut p = 1.0;
            for i in 0..n {
                let a = z(i).abs();
                s += a;
                p *= a;
            }
            s + p
        }
        BenchFn::F3 => {
            let mut run = 0.0;
            let mut s = 0.0;
            for i in 0..n {
                run += z(i);
                s += run * run;
            }
            s
        }
        BenchFn::F4 => (0..n).map(|i| z(i).abs()).fold(0.0, f64::max),
        BenchFn::F5 => (0..n)
            .map(|i| {
                let v = z(i);
                v * v - 10.0 * term(i) + 10.0
            })
            .sum(),
        BenchFn::F6 => {
            let mut sq = 0.0;
            let mut cs = 0.0;
            for i in 0..n {
                let v = z(i);
                sq += v * v;
                cs += term(i);
            }
            let nf = n as f64;
            -20.0 * (-0.2 * (sq / nf).sqrt()).exp() - (cs / nf).exp() + 20.0 + E
        }
        BenchFn::F7 => {
            let mut s = 0.0;
            let mut p = 1.0;
            for i in 0..n {
                let v = z(i);
                s += v * v;
                p *= term(i);
            }
            s / 4000.0 - p + 1.0
        }
        BenchFn::F8 => {
            let y = |i: usize| f8_y(z(i));
            let s1 = term(0);
            let mut s = 10.0 * s1 * s1;
            for i in 0..n - 1 {
                let yi = y(i);
                let s2 = term(i + 1);
                s += (yi - 1.0) * (yi - 1.0) * (1.0 + 10.0 * s2 * s2);
            }
            let yn = y(n - 1);
            s += (yn - 1.0) * (yn - 1.0);
            let mut pen = 0.0;
            for i in 0..n {
                pen += penalty(z(i), 10.0, 100.0, 4);
            }
            PI / n as f64 * s + pen
        }
    }
}

impl fmt::Display for BenchFn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "F{}", *self as usize + 1)
    }
}

impl FromStr for BenchFn {
    type Err = BenchError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        let num = t
            .strip_prefix('F')
            .or_else(|| t.strip_prefix('f'))
            .and_then(|r| r.parse::<usize>().ok());
        match num {
            Some(k @ 1..=8) => Ok(BenchFn::ALL[k - 1]),
            _ => Err(BenchError::UnknownFunction(s.to_string())),
        }
    }
}

/// Default shift fraction of [`Benchmark::shifted`]: each optimum
/// coordinate moves uniformly within ±10 % of the range width.
pub const DEFAULT_SHIFT_FRACTION: f64 = 0.1;

/// A benchmark problem: a function, a dimension, and an optional shift.
///
/// With a shift vector `s`, the shifted function is `f(x − s)`: its
/// minimiser is `x* + s` (with `x*` the centred minimiser) and its minimum
/// is the same `f_min`. The search box stays the function's range.
#[derive(Debug, Clone, PartialEq)]
pub struct Benchmark {
    func: BenchFn,
    dim: usize,
    shift: Option<Vec<f64>>,
}

impl Benchmark {
    /// The centred function `f` in dimension `dim`.
    ///
    /// # Errors
    /// [`BenchError::ZeroDimension`].
    pub fn new(func: BenchFn, dim: usize) -> Result<Self, BenchError> {
        if dim == 0 {
            return Err(BenchError::ZeroDimension);
        }
        Ok(Self {
            func,
            dim,
            shift: None,
        })
    }

    /// The shifted function with the default fraction
    /// ([`DEFAULT_SHIFT_FRACTION`] = 10 % of the range).
    ///
    /// # Errors
    /// As [`Benchmark::shifted_by`].
    pub fn shifted(func: BenchFn, dim: usize, seed: u64) -> Result<Self, BenchError> {
        Self::shifted_by(func, dim, seed, DEFAULT_SHIFT_FRACTION)
    }

    /// The shifted function: every shift coordinate is drawn uniformly in
    /// `[−fraction·(hi − lo), +fraction·(hi − lo)]` from
    /// `Pcg64Mcg::seed_from_u64(seed)`, then limited so that the shifted
    /// optimum stays inside the range (only matters for F8, whose optimum
    /// −1 is not at the centre, or for large fractions).
    ///
    /// # Errors
    /// [`BenchError::ZeroDimension`], [`BenchError::BadShiftFraction`]
    /// (fraction outside `[0, 0.5)`).
    pub fn shifted_by(
        func: BenchFn,
        dim: usize,
        seed: u64,
        fraction: f64,
    ) -> Result<Self, BenchError> {
        if !(0.0..0.5).contains(&fraction) {
            return Err(BenchError::BadShiftFraction(fraction));
        }
        let mut b = Self::new(func, dim)?;
        let (lo, hi) = func.range();
        let w = hi - lo;
        let o = func.optimum_coord();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
        let shift = (0..dim)
            .map(|_| {
                let u: f64 = rng.random();
                let s = (2.0 * u - 1.0) * fraction * w;
                (o + s).clamp(lo, hi) - o
            })
            .collect();
        b.shift = Some(shift);
        Ok(b)
    }

    /// The function.
    pub fn func(&self) -> BenchFn {
        self.func
    }

    /// The dimension.
    pub fn dimension(&self) -> usize {
        self.dim
    }

    /// The shift vector, if any.
    pub fn shift(&self) -> Option<&[f64]> {
        self.shift.as_deref()
    }

    /// The search box (the function's range in every dimension).
    pub fn bounds(&self) -> Bounds {
        let (lo, hi) = self.func.range();
        Bounds::uniform(self.dim, lo, hi).expect("benchmark ranges are valid")
    }

    /// The minimum value.
    pub fn f_min(&self) -> f64 {
        self.func.f_min()
    }

    /// The minimiser (shift included).
    pub fn optimum(&self) -> Vec<f64> {
        let o = self.func.optimum_coord();
        match &self.shift {
            Some(s) => s.iter().map(|v| o + v).collect(),
            None => vec![o; self.dim],
        }
    }

    /// Display name, e.g. `F1` or `F1-shifted`.
    pub fn name(&self) -> String {
        if self.shift.is_some() {
            format!("{}-shifted", self.func)
        } else {
            self.func.to_string()
        }
    }
}

impl Objective for Benchmark {
    fn evaluate(&self, x: &[f64]) -> f64 {
        match &self.shift {
            None => self.func.eval(x),
            Some(s) => eval_with(self.func, x, Some(s)),
        }
    }

    fn dim(&self) -> Option<usize> {
        Some(self.dim)
    }
}

#[cfg(test)]
mod trig_tests {
    use super::*;

    /// The vectorised `sin`/`cos` terms are those computed one at a time,
    /// on the dispatched and the scalar path, shifted or not; so evaluating
    /// at D ≤ 64 (precomputed) and D > 64 (inline) are the same function.
    #[test]
    fn precomputed_terms_are_the_inline_ones() {
        let mut g = rand_pcg::Pcg64Mcg::seed_from_u64(5);
        for (n, wide) in [1usize, 2, 3, 5, 8, 30, 63, 64, 1, 30, 64]
            .into_iter()
            .enumerate()
            .map(|(k, n)| (n, k >= 8))
        {
            let mut x: Vec<f64> = (0..n).map(|_| g.random_range(-60.0..60.0)).collect();
            if wide {
                // Past F7's vectorised cosine (redone with libm there), and
                // within it.
                x[0] = 2.5e6;
                x[n - 1] = -1.0e7 - x[n - 1];
                x[n / 2] = 8.0e5;
            }
            let s: Vec<f64> = (0..n).map(|_| g.random_range(-5.0..5.0)).collect();
            for trig in [Trig::Cos2Pi, Trig::Griewank, Trig::SinPiY] {
                for shift in [None, Some(&s[..])] {
                    let z = |i: usize| shift.map_or(x[i], |s| x[i] - s[i]);
                    let inline: Vec<u64> = (0..n).map(|i| trig.term(i, z(i)).to_bits()).collect();
                    let mut a = vec![0.0; n];
                    pulp::Arch::new().dispatch(TrigTerms {
                        x: &x,
                        shift,
                        trig,
                        out: &mut a,
                    });
                    let mut b = vec![0.0; n];
                    pulp::WithSimd::with_simd(
                        TrigTerms {
                            x: &x,
                            shift,
                            trig,
                            out: &mut b,
                        },
                        pulp::Scalar::new(),
                    );
                    let bits = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&a), inline, "dispatched, n = {n}");
                    assert_eq!(bits(&b), inline, "scalar, n = {n}");
                }
            }
        }
    }

    /// Past the buffer the terms are computed inline: F5 of a vector that
    /// repeats a 64-vector equals a sum of copies of its terms.
    #[test]
    fn large_dimensions_use_the_same_terms() {
        let x: Vec<f64> = (0..64).map(|i| -5.0 + 0.156_25 * f64::from(i)).collect();
        let long: Vec<f64> = x.iter().chain(&x).copied().collect();
        let per = |v: f64| v * v - 10.0 * cos_pi(2.0 * v) + 10.0;
        let want: f64 = long.iter().map(|&v| per(v)).sum();
        assert_eq!(BenchFn::F5.eval(&long).to_bits(), want.to_bits());
        let want64: f64 = x.iter().map(|&v| per(v)).sum();
        assert_eq!(BenchFn::F5.eval(&x).to_bits(), want64.to_bits());
    }
}
