//! The library's contracts for every algorithm: bounds, monotone history,
//! exact evaluation counts, caps, determinism across thread counts, and
//! typed errors.

use dgmn_benchfns::{BenchFn, Benchmark};
use dgmn_optim::algorithms::{AlgoSpec, Sabo, SaboVariant, Sca, Sfo};
use dgmn_optim::{
    Bounds, Budget, Control, EvalMode, IterationInfo, NoObserver, Objective, OptError, OptResult,
    Optimizer, StopReason,
};
use proptest::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The algorithms this crate implements (the peers' CMA-ES / L-SHADE are
/// tested in their own files).
const OURS: [AlgoSpec; 6] = [
    AlgoSpec::Misabo,
    AlgoSpec::Sabo,
    AlgoSpec::SaboV2,
    AlgoSpec::SaboV3,
    AlgoSpec::Sca,
    AlgoSpec::Sfo,
];
const MODES: [EvalMode; 2] = [EvalMode::Faithful, EvalMode::Parallel];

/// An objective that counts its calls.
struct Counting<O> {
    inner: O,
    calls: AtomicU64,
}

impl<O: Objective> Objective for Counting<O> {
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.inner.evaluate(x)
    }
    fn dim(&self) -> Option<usize> {
        self.inner.dim()
    }
}

fn counting(func: BenchFn, d: usize) -> Counting<Benchmark> {
    Counting {
        inner: Benchmark::new(func, d).unwrap(),
        calls: AtomicU64::new(0),
    }
}

fn check_result(r: &OptResult, bounds: &Bounds) {
    assert!(bounds.contains(&r.best_x), "best_x outside the box");
    assert_eq!(r.history.len(), r.iterations);
    assert_eq!(r.history_evals.len(), r.iterations);
    for w in r.history.windows(2) {
        assert!(w[1] <= w[0], "history got worse: {} -> {}", w[0], w[1]);
    }
    for w in r.history_evals.windows(2) {
        assert!(w[1] >= w[0]);
    }
    if let Some(last) = r.history.last() {
        assert_eq!(*last, r.best_f);
    }
}

#[test]
fn evaluation_counts_are_exact() {
    let (n, t) = (12usize, 20usize);
    for mode in MODES {
        for (spec, expected) in [
            (AlgoSpec::Sabo, Some(n + n * t)),
            (AlgoSpec::SaboV2, Some(n + n * t)),
            (AlgoSpec::SaboV3, Some(n + 2 * n * t)),
            (AlgoSpec::Misabo, Some(n + 3 * n * t)),
            (AlgoSpec::Sca, Some(n + n * t)),
            (AlgoSpec::Sfo, None),
        ] {
            let obj = counting(BenchFn::F6, 8);
            let bounds = obj.inner.bounds();
            let opt = spec.build(n, mode).unwrap();
            let r = opt
                .run(&obj, &bounds, Budget::iterations(t), 1, &mut NoObserver)
                .unwrap();
            check_result(&r, &bounds);
            assert_eq!(r.evaluations, obj.calls.load(Ordering::Relaxed), "{spec}");
            assert_eq!(r.iterations, t);
            assert_eq!(r.stop_reason, StopReason::MaxIterations);
            if let Some(e) = expected {
                assert_eq!(r.evaluations, e as u64, "{spec} {mode:?}");
            } else {
                // SFO: N at init, then at least the N_SF sailfish per iteration.
                let (nsf, ns) = Sfo::new(n).split();
                assert!(r.evaluations >= (n + nsf * t) as u64);
                assert!(r.evaluations <= (n + (nsf + 2 * ns) * t) as u64);
            }
        }
    }
    assert_eq!(Sabo::misabo(50).evaluations_for(500), 75_050);
}

#[test]
fn evaluation_cap_is_respected_exactly() {
    for mode in MODES {
        for spec in OURS {
            for cap in [5u64, 37, 1001] {
                let obj = counting(BenchFn::F2, 6);
                let bounds = obj.inner.bounds();
                let opt = spec.build(10, mode).unwrap();
                let budget = Budget::iterations(10_000).with_max_evals(cap);
                let r = opt.run(&obj, &bounds, budget, 3, &mut NoObserver).unwrap();
                assert_eq!(r.evaluations, cap, "{spec} {mode:?} cap {cap}");
                assert_eq!(obj.calls.load(Ordering::Relaxed), cap);
                assert_eq!(r.stop_reason, StopReason::MaxEvaluations);
                check_result(&r, &bounds);
                // Evaluation budget alone.
                let r2 = opt
                    .run(
                        &obj.inner,
                        &bounds,
                        Budget::evaluations(cap),
                        3,
                        &mut NoObserver,
                    )
                    .unwrap();
                assert_eq!(r2.evaluations, cap);
            }
        }
    }
}

fn run_in_pool(threads: usize, spec: AlgoSpec, mode: EvalMode) -> OptResult {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let b = Benchmark::new(BenchFn::F8, 10).unwrap();
        let opt = spec.build(16, mode).unwrap();
        opt.run(&b, &b.bounds(), Budget::iterations(30), 99, &mut NoObserver)
            .unwrap()
    })
}

#[test]
fn deterministic_across_thread_counts_and_runs() {
    for spec in OURS {
        for mode in MODES {
            let a = run_in_pool(1, spec, mode);
            let b = run_in_pool(2, spec, mode);
            let c = run_in_pool(2, spec, mode);
            assert_eq!(a, b, "{spec} {mode:?}: 1 vs 2 threads");
            assert_eq!(b, c, "{spec} {mode:?}: repeated run");
        }
    }
    // A different seed gives a different run.
    let b = Benchmark::new(BenchFn::F1, 5).unwrap();
    let opt = Sabo::sabo(10);
    let r1 = opt
        .minimize(&b, &b.bounds(), Budget::iterations(5), 1)
        .unwrap();
    let r2 = opt
        .minimize(&b, &b.bounds(), Budget::iterations(5), 2)
        .unwrap();
    assert_ne!(r1.best_x, r2.best_x);
}

#[test]
fn sca_and_sfo_are_mode_independent() {
    // Both are generation-wise: the modes differ only in who evaluates.
    for spec in [AlgoSpec::Sca, AlgoSpec::Sfo] {
        assert_eq!(
            run_in_pool(2, spec, EvalMode::Faithful),
            run_in_pool(2, spec, EvalMode::Parallel),
            "{spec}"
        );
    }
}

#[test]
fn sabo_modes_differ_but_both_converge() {
    let b = Benchmark::new(BenchFn::F1, 10).unwrap();
    let f = Sabo::misabo(20)
        .minimize(&b, &b.bounds(), Budget::iterations(100), 5)
        .unwrap();
    let p = Sabo::misabo(20)
        .mode(EvalMode::Parallel)
        .minimize(&b, &b.bounds(), Budget::iterations(100), 5)
        .unwrap();
    assert_ne!(f.history, p.history);
    assert!(
        f.best_f < 1e-20 && p.best_f < 1e-20,
        "{} {}",
        f.best_f,
        p.best_f
    );
}

#[test]
fn paper_variant_runs_and_improves() {
    let b = Benchmark::new(BenchFn::F1, 10).unwrap();
    let bounds = b.bounds();
    for mode in MODES {
        let opt = Sabo::sabo(20).variant(SaboVariant::Paper).mode(mode);
        assert_eq!(opt.name(), "SABO(paper)");
        let r = opt
            .minimize(&b, &bounds, Budget::iterations(200), 4)
            .unwrap();
        check_result(&r, &bounds);
        assert!(
            r.best_f < r.history[0],
            "no progress: {:?}",
            &r.history[..3]
        );
    }
    assert_eq!(
        Sabo::misabo(5).variant(SaboVariant::Paper).name(),
        "MISABO(paper)"
    );
}

#[test]
fn names() {
    assert_eq!(Sabo::v1(5).name(), "SABO");
    assert_eq!(Sabo::v2(5).name(), "SABO+Sobol");
    assert_eq!(Sabo::v3(5).name(), "SABO+Sobol+LensOBL");
    assert_eq!(Sabo::v4(5).name(), "MISABO");
    assert_eq!(Sabo::sabo(5).with_dlh(true).name(), "SABO+DLH");
    assert_eq!(Sca::new(5).name(), "SCA");
    assert_eq!(Sfo::new(5).name(), "SFO");
}

#[test]
fn lens_factor_schedule() {
    assert_eq!(Sabo::lens_factor(0, 500), 1.0);
    assert!((Sabo::lens_factor(500, 500) - 1024.0).abs() < 1e-9);
    let k125 = Sabo::lens_factor(125, 500);
    assert!((k125 - 1.5f64.powi(10)).abs() < 1e-9);
}

#[test]
fn sobol_initialisation_is_spread_and_seeded() {
    // With T = 1 iteration of V2 and a constant objective nothing moves...
    // so instead check the first evaluations through an observer-free
    // recording objective.
    use std::sync::Mutex;
    struct Record(Mutex<Vec<Vec<f64>>>);
    impl Objective for Record {
        fn evaluate(&self, x: &[f64]) -> f64 {
            self.0.lock().unwrap().push(x.to_vec());
            0.0
        }
    }
    let bounds = Bounds::uniform(2, 0.0, 1.0).unwrap();
    let rec = Record(Mutex::new(Vec::new()));
    Sabo::v2(16)
        .minimize(&rec, &bounds, Budget::evaluations(16), 7)
        .unwrap();
    let pts = rec.0.into_inner().unwrap();
    assert_eq!(pts.len(), 16);
    // A (0,2)-net in base 2: each of the 4×4 cells holds exactly one point.
    let mut cells = [0u8; 16];
    for p in &pts {
        let c = (p[0] * 4.0) as usize + 4 * (p[1] * 4.0) as usize;
        cells[c] += 1;
    }
    assert!(cells.iter().all(|&c| c == 1), "{cells:?}");
    // Another seed scrambles differently.
    let rec2 = Record(Mutex::new(Vec::new()));
    Sabo::v2(16)
        .minimize(&rec2, &bounds, Budget::evaluations(16), 8)
        .unwrap();
    assert_ne!(rec2.0.into_inner().unwrap(), pts);
}

#[test]
fn nan_is_worst_and_counted() {
    // NaN on half of the box: never chosen as best, always counted.
    let half_nan = |x: &[f64]| {
        if x[0] > 0.0 {
            f64::NAN
        } else {
            x.iter().map(|v| v * v).sum()
        }
    };
    let bounds = Bounds::uniform(4, -5.0, 5.0).unwrap();
    for mode in MODES {
        for spec in OURS {
            let opt = spec.build(10, mode).unwrap();
            let r = opt
                .run(
                    &half_nan,
                    &bounds,
                    Budget::iterations(20),
                    2,
                    &mut NoObserver,
                )
                .unwrap();
            assert!(r.best_f.is_finite(), "{spec}");
            assert!(r.best_x[0] <= 0.0, "{spec}: best in the NaN half");
            assert!(r.nan_evaluations > 0, "{spec}");
            check_result(&r, &bounds);
        }
    }
    let all_nan = |_: &[f64]| f64::NAN;
    let r = Sabo::misabo(6)
        .minimize(&all_nan, &bounds, Budget::iterations(3), 0)
        .unwrap();
    assert_eq!(r.best_f, f64::INFINITY);
    assert_eq!(r.nan_evaluations, r.evaluations);
    assert!(bounds.contains(&r.best_x));
}

#[test]
fn typed_errors_before_any_evaluation() {
    assert_eq!(Bounds::new(vec![], vec![]), Err(OptError::EmptyBounds));
    assert!(matches!(
        Bounds::new(vec![0.0, 1.0], vec![1.0, 0.5]),
        Err(OptError::InvertedBound { index: 1, .. })
    ));
    assert!(matches!(
        Bounds::uniform(3, 1.0, 1.0),
        Err(OptError::InvertedBound { index: 0, .. })
    ));
    assert!(matches!(
        Bounds::new(vec![0.0], vec![f64::NAN]),
        Err(OptError::NonFiniteBound { .. })
    ));
    assert!(matches!(
        Bounds::new(vec![0.0], vec![1.0, 2.0]),
        Err(OptError::BoundsLengthMismatch { .. })
    ));
    for spec in OURS {
        assert!(
            matches!(
                spec.build(0, EvalMode::Faithful),
                Err(OptError::PopulationTooSmall { got: 0, .. })
            ),
            "{spec}"
        );
    }
    assert!(matches!(
        Sfo::new(20).sailfish_fraction(1.5).validate(),
        Err(OptError::InvalidParameter {
            name: "sailfish_fraction",
            ..
        })
    ));
    assert!(matches!(
        Sca::new(20).amplitude(f64::NAN).validate(),
        Err(OptError::InvalidParameter { name: "a", .. })
    ));
    let obj = counting(BenchFn::F1, 10);
    let wrong = Bounds::uniform(5, -1.0, 1.0).unwrap();
    for spec in OURS {
        let opt = spec.build(10, EvalMode::Faithful).unwrap();
        let e = opt.run(&obj, &wrong, Budget::iterations(5), 0, &mut NoObserver);
        assert_eq!(
            e,
            Err(OptError::DimensionMismatch {
                expected: 10,
                got: 5
            })
        );
        let e = opt.run(
            &obj,
            &obj.inner.bounds(),
            Budget::iterations(0),
            0,
            &mut NoObserver,
        );
        assert_eq!(e, Err(OptError::EmptyBudget));
    }
    assert_eq!(obj.calls.load(Ordering::Relaxed), 0);
}

#[test]
fn observer_sees_every_iteration_and_can_stop() {
    let b = Benchmark::new(BenchFn::F3, 5).unwrap();
    for spec in OURS {
        let mut seen = Vec::new();
        let mut obs = |info: &IterationInfo<'_>| {
            seen.push((info.iteration, info.evaluations, info.best_f));
            if info.iteration == 4 {
                Control::Stop
            } else {
                Control::Continue
            }
        };
        let opt = spec.build(8, EvalMode::Faithful).unwrap();
        let r = opt
            .run(&b, &b.bounds(), Budget::iterations(50), 0, &mut obs)
            .unwrap();
        assert_eq!(r.iterations, 4);
        assert_eq!(r.stop_reason, StopReason::Observer);
        assert_eq!(seen.len(), 4);
        assert_eq!(
            seen.iter().map(|s| s.0).collect::<Vec<_>>(),
            vec![1, 2, 3, 4]
        );
        assert_eq!(seen[3].1, r.evaluations);
        assert_eq!(seen[3].2, r.best_f);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random boxes: every algorithm returns a point inside, and its whole
    /// search stays inside (checked by the objective).
    #[test]
    fn points_stay_in_random_boxes(
        d in 1usize..6,
        lows in prop::collection::vec(-1e3f64..1e3, 6),
        widths in prop::collection::vec(1e-3f64..1e3, 6),
        k in 0usize..6,
        parallel in any::<bool>(),
        seed in any::<u64>(),
    ) {
        let lower: Vec<f64> = lows[..d].to_vec();
        let upper: Vec<f64> = lower.iter().zip(&widths).map(|(l, w)| l + w).collect();
        let bounds = Bounds::new(lower, upper).unwrap();
        let b2 = bounds.clone();
        let outside = AtomicU64::new(0);
        let obj = |x: &[f64]| {
            if !b2.contains(x) {
                outside.fetch_add(1, Ordering::Relaxed);
            }
            // Optimum at the origin, possibly outside the box.
            x.iter().map(|v| v * v).sum::<f64>()
        };
        let mode = if parallel { EvalMode::Parallel } else { EvalMode::Faithful };
        let opt = OURS[k].build(6, mode).unwrap();
        let r = opt.run(&obj, &bounds, Budget::iterations(15), seed, &mut NoObserver).unwrap();
        prop_assert!(bounds.contains(&r.best_x));
        prop_assert_eq!(outside.load(Ordering::Relaxed), 0);
        for w in r.history.windows(2) {
            prop_assert!(w[1] <= w[0]);
        }
    }
}
