//! F1–F8 values at their optima and at points computed by hand.

use approx::assert_relative_eq;
use dgmn_benchfns::{BenchError, BenchFn, Benchmark};
use dgmn_optim::Objective;
use proptest::prelude::*;
use std::f64::consts::{E, PI};

fn f(func: BenchFn, x: &[f64]) -> f64 {
    Benchmark::new(func, x.len()).unwrap().evaluate(x)
}

#[test]
fn minimum_at_optimum_every_dimension() {
    for func in BenchFn::ALL {
        for d in [1, 2, 7, 30, 100] {
            let b = Benchmark::new(func, d).unwrap();
            let v = b.evaluate(&b.optimum());
            assert!(v.abs() < 1e-14, "{func} d={d}: f(opt) = {v}");
            assert_eq!(b.f_min(), 0.0);
            assert!(b.bounds().contains(&b.optimum()));
        }
    }
}

#[test]
fn shifted_minimum_at_shifted_optimum() {
    for func in BenchFn::ALL {
        let b = Benchmark::shifted(func, 30, 42).unwrap();
        let opt = b.optimum();
        assert!(
            b.evaluate(&opt).abs() < 1e-12,
            "{func}: {}",
            b.evaluate(&opt)
        );
        assert!(b.bounds().contains(&opt));
        // The shift really moves the optimum: the centre is no longer optimal
        // (F4's max-norm needs only one coordinate to move).
        let centre = Benchmark::new(func, 30).unwrap().optimum();
        assert!(b.evaluate(&centre) > 1e-6, "{func}: centre still optimal");
        // Within ±10 % of the range width per coordinate.
        let (lo, hi) = func.range();
        for (s, c) in opt.iter().zip(&centre) {
            assert!((s - c).abs() <= 0.1 * (hi - lo) + 1e-12);
        }
        // Seeded: same seed, same shift; another seed, another shift.
        assert_eq!(Benchmark::shifted(func, 30, 42).unwrap(), b);
        assert_ne!(Benchmark::shifted(func, 30, 43).unwrap(), b);
    }
}

#[test]
fn hand_computed_values() {
    // F1: 1 + 4 + 9.
    assert_eq!(f(BenchFn::F1, &[1.0, -2.0, 3.0]), 14.0);
    // F2: (1 + 2 + 3) + 1·2·3.
    assert_eq!(f(BenchFn::F2, &[1.0, -2.0, 3.0]), 12.0);
    // F3: 1² + (1−2)² + (1−2+3)² = 1 + 1 + 4.
    assert_eq!(f(BenchFn::F3, &[1.0, -2.0, 3.0]), 6.0);
    // F4: max |x_i|.
    assert_eq!(f(BenchFn::F4, &[1.0, -5.0, 3.0]), 5.0);
    // F5 at integers: cos(2πk) = 1, so Σ x_i², exactly.
    assert_eq!(f(BenchFn::F5, &[1.0, -2.0]), 5.0);
    // F5 at x = 0.5: 0.25 + 10 + 10, exactly (cos_pi(1) = −1).
    assert_eq!(f(BenchFn::F5, &[0.5]), 20.25);
    // F6 at x = (1, 1): −20·exp(−0.2) − exp(1) + 20 + e = 20 − 20·exp(−0.2).
    assert_relative_eq!(
        f(BenchFn::F6, &[1.0, 1.0]),
        20.0 - 20.0 * (-0.2f64).exp(),
        epsilon = 1e-12
    );
    // F7 at (π, 0): π²/4000 − cos(π)·cos(0) + 1 = π²/4000 + 2.
    assert_relative_eq!(
        f(BenchFn::F7, &[PI, 0.0]),
        PI * PI / 4000.0 + 2.0,
        epsilon = 1e-12
    );
    // F8 at x = (1, 1): y = (1.5, 1.5), sin²(1.5π) = 1:
    // π/2·[10 + 0.25·(1 + 10) + 0.25] = π/2·13.
    assert_relative_eq!(
        f(BenchFn::F8, &[1.0, 1.0]),
        PI / 2.0 * 13.0,
        epsilon = 1e-12
    );
    // F8 penalty: x = 12 > a = 10 adds 100·2⁴ = 1600; y = 1 + 13/4 = 4.25,
    // sin²(4.25π) = 0.5: π·[5 + 3.25²] + 1600 (n = 1).
    assert_relative_eq!(
        f(BenchFn::F8, &[12.0]),
        PI * (5.0 + 3.25 * 3.25) + 1600.0,
        epsilon = 1e-9
    );
    // F6 far away approaches 20 + e − exp(mean cos) (> 19).
    assert!(f(BenchFn::F6, &[30.5, -30.5]) > 19.0);
    let _ = E;
}

#[test]
fn ranges_match_table_1() {
    assert_eq!(BenchFn::F1.range(), (-100.0, 100.0));
    assert_eq!(BenchFn::F2.range(), (-10.0, 10.0));
    assert_eq!(BenchFn::F5.range(), (-5.12, 5.12));
    assert_eq!(BenchFn::F6.range(), (-32.0, 32.0));
    assert_eq!(BenchFn::F7.range(), (-600.0, 600.0));
    assert_eq!(BenchFn::F8.range(), (-50.0, 50.0));
}

#[test]
fn names_and_errors() {
    for (k, func) in BenchFn::ALL.iter().enumerate() {
        assert_eq!(func.to_string(), format!("F{}", k + 1));
        assert_eq!(format!("f{}", k + 1).parse::<BenchFn>().unwrap(), *func);
    }
    assert!(matches!(
        "F9".parse::<BenchFn>(),
        Err(BenchError::UnknownFunction(_))
    ));
    assert!(matches!(
        "sphere".parse::<BenchFn>(),
        Err(BenchError::UnknownFunction(_))
    ));
    assert_eq!(
        Benchmark::new(BenchFn::F1, 0),
        Err(BenchError::ZeroDimension)
    );
    assert!(matches!(
        Benchmark::shifted_by(BenchFn::F1, 3, 0, 0.7),
        Err(BenchError::BadShiftFraction(_))
    ));
    assert_eq!(Benchmark::new(BenchFn::F3, 12).unwrap().dim(), Some(12));
    assert_eq!(
        Benchmark::shifted(BenchFn::F3, 2, 1).unwrap().name(),
        "F3-shifted"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every function is ≥ f_min everywhere in its box, shifted or not.
    #[test]
    fn never_below_minimum(k in 0usize..8, d in 1usize..12, seed in 0u64..1000, u in prop::collection::vec(0.0f64..1.0, 12)) {
        let func = BenchFn::ALL[k];
        let (lo, hi) = func.range();
        let x: Vec<f64> = u[..d].iter().map(|t| lo + t * (hi - lo)).collect();
        let c = Benchmark::new(func, d).unwrap();
        let s = Benchmark::shifted(func, d, seed).unwrap();
        prop_assert!(c.evaluate(&x) >= -1e-12);
        prop_assert!(s.evaluate(&x) >= -1e-12);
        prop_assert!(s.evaluate(&s.optimum()).abs() < 1e-12);
    }
}

proptest! {
    /// F7 with `dgmn_optim::trig::cos` is the textbook Griewank with the
    /// platform's `cos`, to rounding: in every dimension, through the
    /// vectorised terms (D ≤ 64) and the inline ones (D > 64).
    #[test]
    fn griewank_is_the_textbook_formula(
        x in prop::collection::vec(-600.0f64..600.0, 1..100),
    ) {
        let s: f64 = x.iter().map(|v| v * v).sum();
        let p: f64 = x
            .iter()
            .enumerate()
            .map(|(i, v)| (v / ((i + 1) as f64).sqrt()).cos())
            .product();
        let want = s / 4000.0 - p + 1.0;
        let got = f(BenchFn::F7, &x);
        prop_assert!((got - want).abs() <= 1e-13 * want.abs().max(1.0), "got {got}, want {want}");
    }
}
