//! Table 2 orders of magnitude on F1 (D = 30, N = 50, T = 500), and SABO /
//! MISABO reaching the optimum of F5 and F7.

use dgmn_benchfns::{BenchFn, Benchmark};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{Budget, EvalMode, NoObserver};

fn finals(spec: AlgoSpec, func: BenchFn, seeds: std::ops::Range<u64>) -> Vec<f64> {
    let b = Benchmark::new(func, 30).unwrap();
    let bounds = b.bounds();
    let opt = spec.build(50, EvalMode::Faithful).unwrap();
    seeds
        .map(|s| {
            let r = opt
                .run(&b, &bounds, Budget::iterations(500), s, &mut NoObserver)
                .unwrap();
            assert!(bounds.contains(&r.best_x));
            r.best_f
        })
        .collect()
}

#[test]
fn f1_orders_of_magnitude_as_table_2() {
    let misabo = finals(AlgoSpec::Misabo, BenchFn::F1, 0..3);
    let sabo = finals(AlgoSpec::Sabo, BenchFn::F1, 0..3);
    let sfo = finals(AlgoSpec::Sfo, BenchFn::F1, 0..3);
    let sca = finals(AlgoSpec::Sca, BenchFn::F1, 0..3);
    for v in &misabo {
        assert!(*v < 1e-100, "MISABO F1 {v:e}");
    }
    for v in &sabo {
        assert!(*v < 1e-100, "SABO F1 {v:e}");
    }
    for v in &sfo {
        assert!(*v < 1e-10, "SFO F1 {v:e}");
    }
    let best_other = sfo.iter().chain(&sabo).cloned().fold(0.0, f64::max);
    for v in &sca {
        // Table 2: SCA mean 4.36, best 4.2e-2 — far above the others.
        assert!(*v > 1e-6 && *v > 1e4 * best_other, "SCA F1 {v:e}");
    }
}

#[test]
fn sabo_and_misabo_solve_rastrigin_and_griewank() {
    for func in [BenchFn::F5, BenchFn::F7] {
        for spec in [AlgoSpec::Sabo, AlgoSpec::Misabo] {
            for v in finals(spec, func, 0..2) {
                assert!(v < 1e-12, "{spec} {func}: {v:e}");
            }
        }
    }
}

#[test]
fn misabo_improves_on_sabo_on_f8() {
    // Table 2: F8 mean 7.1e-4 (MISABO) against 1.7e-1 (SABO).
    let m = finals(AlgoSpec::Misabo, BenchFn::F8, 0..3);
    let s = finals(AlgoSpec::Sabo, BenchFn::F8, 0..3);
    let gm = |v: &[f64]| (v.iter().map(|x| x.ln()).sum::<f64>() / v.len() as f64).exp();
    assert!(gm(&m) * 10.0 < gm(&s), "MISABO {m:?} vs SABO {s:?}");
}
