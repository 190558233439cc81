//! Tests of the shift-invariant peers: CMA-ES and L-SHADE.
//!
//! Known optima, shift invariance (the point of issue 8), bounds, exact
//! evaluation counts, determinism across evaluation modes and rayon thread
//! counts, NaN handling, parameter validation, and a comparison with pycma's
//! median evaluations to 1e-8 (golden table made by
//! `tools/peers_pycma_reference.py`).

use dgmn_optim::algorithms::cmaes::CmaEs;
use dgmn_optim::algorithms::lshade::LShade;
use dgmn_optim::{
    Bounds, Budget, Control, EvalMode, IterationInfo, Objective, OptError, OptResult, Optimizer,
};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    x.iter()
        .enumerate()
        .map(|(i, v)| 10f64.powf(6.0 * i as f64 / (n - 1.0)) * v * v)
        .sum()
}

fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

fn rastrigin(x: &[f64]) -> f64 {
    x.iter()
        .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos() + 10.0)
        .sum()
}

/// Evaluations at the end of the first iteration whose best value is below
/// `target` (`None`: never).
fn evals_to(res: &OptResult, target: f64) -> Option<u64> {
    res.history
        .iter()
        .zip(&res.history_evals)
        .find(|(h, _)| **h < target)
        .map(|(_, e)| *e)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn check_result(res: &OptResult, bounds: &Bounds) {
    assert!(bounds.contains(&res.best_x), "best_x outside the box");
    assert_eq!(res.history.len(), res.iterations);
    assert_eq!(res.history_evals.len(), res.iterations);
    assert!(
        res.history.windows(2).all(|w| w[1] <= w[0]),
        "history got worse"
    );
    assert!(res.history_evals.windows(2).all(|w| w[1] >= w[0]));
    if let Some(last) = res.history.last() {
        assert_eq!(*last, res.best_f);
    }
}

#[test]
fn cmaes_sphere_d10_reaches_1e8_in_a_few_thousand_evaluations() {
    let b = Bounds::uniform(10, -5.0, 5.0).unwrap();
    for seed in 0..4 {
        let res = CmaEs::with_population(0)
            .minimize(&sphere, &b, Budget::evaluations(3_000), seed)
            .unwrap();
        check_result(&res, &b);
        assert!(res.best_f < 1e-8, "seed {seed}: {}", res.best_f);
        assert_eq!(res.evaluations, 3_000);
    }
}

#[test]
fn cmaes_rosenbrock_and_ellipsoid_d10() {
    let b = Bounds::uniform(10, -5.0, 5.0).unwrap();
    for seed in 0..4 {
        let res = CmaEs::with_population(0)
            .minimize(&rosenbrock, &b, Budget::evaluations(30_000), seed)
            .unwrap();
        check_result(&res, &b);
        assert!(res.best_f < 1e-6, "rosenbrock seed {seed}: {}", res.best_f);
        let res = CmaEs::with_population(0)
            .minimize(&ellipsoid, &b, Budget::evaluations(8_000), seed)
            .unwrap();
        assert!(res.best_f < 1e-8, "ellipsoid seed {seed}: {}", res.best_f);
    }
}

/// Over 20 seeds, pycma (same protocol) solved 11 runs by the end of its
/// λ = 64 restart (~15,000 evaluations) and ours 9; 50,000 leaves room.
#[test]
fn cmaes_ipop_restarts_grow_the_population_and_solve_rastrigin() {
    let d = 5;
    let b = Bounds::uniform(d, -5.12, 5.12).unwrap();
    let lambda0 = CmaEs::with_population(0).initial_lambda(d) as u64;
    let mut solved = 0;
    for seed in 0..4 {
        let res = CmaEs::with_population(0)
            .minimize(&rastrigin, &b, Budget::evaluations(50_000), seed)
            .unwrap();
        check_result(&res, &b);
        let per_gen: Vec<u64> = std::iter::once(res.history_evals[0])
            .chain(res.history_evals.windows(2).map(|w| w[1] - w[0]))
            .collect();
        assert_eq!(per_gen[0], lambda0);
        // Restarts double lambda: later generations are larger.
        assert!(
            per_gen.iter().any(|&n| n >= 4 * lambda0),
            "no restart seen for seed {seed}"
        );
        if res.best_f < 1e-8 {
            solved += 1;
        }
    }
    assert!(
        solved >= 3,
        "IPOP solved Rastrigin-5D in only {solved}/4 runs"
    );
}

#[test]
fn lshade_known_optima_d10() {
    let b = Bounds::uniform(10, -100.0, 100.0).unwrap();
    for seed in 0..3 {
        let res = LShade::with_population(0)
            .minimize(&sphere, &b, Budget::evaluations(20_000), seed)
            .unwrap();
        check_result(&res, &b);
        assert!(res.best_f < 1e-8, "sphere seed {seed}: {}", res.best_f);
        let rb = Bounds::uniform(10, -5.12, 5.12).unwrap();
        let res = LShade::with_population(0)
            .minimize(&rastrigin, &rb, Budget::evaluations(40_000), seed)
            .unwrap();
        check_result(&res, &rb);
        assert!(res.best_f < 1e-8, "rastrigin seed {seed}: {}", res.best_f);
        let res = LShade::with_population(0)
            .minimize(&rosenbrock, &b, Budget::evaluations(60_000), seed)
            .unwrap();
        assert!(res.best_f < 1e-6, "rosenbrock seed {seed}: {}", res.best_f);
    }
}

/// Median evaluations to reach `target` on `f` over seeds, with the
/// optimum at the origin or moved to `shift` in every coordinate.
fn median_evals_shifted<A: Optimizer>(
    algo: &A,
    bounds: &Bounds,
    shift: f64,
    budget: u64,
    target: f64,
    seeds: u64,
) -> f64 {
    let f = move |x: &[f64]| x.iter().map(|v| (v - shift) * (v - shift)).sum::<f64>();
    let evals: Vec<f64> = (0..seeds)
        .map(|s| {
            let res = algo
                .minimize(&f, bounds, Budget::evaluations(budget), 100 + s)
                .unwrap();
            evals_to(&res, target).unwrap_or(u64::MAX) as f64
        })
        .collect();
    median(evals)
}

#[test]
fn shifted_sphere_is_as_easy_as_centred() {
    // Box (-100, 100)^10; the shift moves the optimum by 30 % of the
    // half-range (and to a point of no symmetry of the box).
    let b = Bounds::uniform(10, -100.0, 100.0).unwrap();
    let c = CmaEs::with_population(0);
    let centred = median_evals_shifted(&c, &b, 0.0, 10_000, 1e-8, 7);
    let shifted = median_evals_shifted(&c, &b, 30.0, 10_000, 1e-8, 7);
    assert!(centred < 10_000.0 && shifted < 10_000.0);
    let ratio = shifted / centred;
    assert!(
        (0.8..1.25).contains(&ratio),
        "CMA-ES: {centred} vs {shifted}"
    );
    let l = LShade::with_population(0);
    let centred = median_evals_shifted(&l, &b, 0.0, 20_000, 1e-8, 5);
    let shifted = median_evals_shifted(&l, &b, 30.0, 20_000, 1e-8, 5);
    assert!(centred < 20_000.0 && shifted < 20_000.0);
    let ratio = shifted / centred;
    assert!(
        (0.8..1.25).contains(&ratio),
        "L-SHADE: {centred} vs {shifted}"
    );
}

/// An objective that flags any evaluation outside the box.
struct Guarded<'a> {
    bounds: &'a Bounds,
    outside: AtomicBool,
    count: AtomicU64,
}

impl Objective for Guarded<'_> {
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.count.fetch_add(1, Ordering::Relaxed);
        if !self.bounds.contains(x) {
            self.outside.store(true, Ordering::Relaxed);
        }
        // Optimum outside the box: the best feasible point is the upper corner.
        x.iter().map(|v| (v - 10.0) * (v - 10.0)).sum()
    }
}

#[test]
fn bounds_are_respected_and_the_corner_optimum_is_found() {
    let b = Bounds::new(
        vec![-1.0, -2.0, 0.0, -1.0, 3.0],
        vec![1.0, 2.0, 5.0, 9.0, 4.0],
    )
    .unwrap();
    let best = [1.0, 2.0, 5.0, 9.0, 4.0];
    let algos: Vec<Box<dyn Optimizer>> = vec![
        Box::new(CmaEs::with_population(0)),
        Box::new(LShade::with_population(0)),
    ];
    for algo in &algos {
        let g = Guarded {
            bounds: &b,
            outside: AtomicBool::new(false),
            count: AtomicU64::new(0),
        };
        let res = algo
            .run(
                &g,
                &b,
                Budget::evaluations(6_000),
                3,
                &mut dgmn_optim::NoObserver,
            )
            .unwrap();
        assert!(
            !g.outside.load(Ordering::Relaxed),
            "{} left the box",
            algo.name()
        );
        assert_eq!(g.count.load(Ordering::Relaxed), res.evaluations);
        check_result(&res, &b);
        for (x, e) in res.best_x.iter().zip(&best) {
            assert!((x - e).abs() < 1e-4, "{}: {:?}", algo.name(), res.best_x);
        }
    }
}

#[test]
fn evaluation_counts_match_the_budget_exactly() {
    let b = Bounds::uniform(7, -3.0, 3.0).unwrap();
    for cap in [1u64, 5, 1_234, 5_001] {
        for algo in [
            Box::new(CmaEs::with_population(0)) as Box<dyn Optimizer>,
            Box::new(LShade::with_population(0)),
        ] {
            let count = AtomicU64::new(0);
            let f = |x: &[f64]| {
                count.fetch_add(1, Ordering::Relaxed);
                rastrigin(x)
            };
            let res = algo
                .run(
                    &f,
                    &b,
                    Budget::evaluations(cap),
                    9,
                    &mut dgmn_optim::NoObserver,
                )
                .unwrap();
            assert_eq!(res.evaluations, cap, "{}", algo.name());
            assert_eq!(count.load(Ordering::Relaxed), cap, "{}", algo.name());
            check_result(&res, &b);
        }
    }
}

#[test]
fn iteration_budgets_count_generations() {
    let d = 5;
    let b = Bounds::uniform(d, -3.0, 3.0).unwrap();
    // CMA-ES: T generations of lambda (no restart this early).
    let res = CmaEs::with_population(12)
        .minimize(&sphere, &b, Budget::iterations(9), 1)
        .unwrap();
    assert_eq!(res.iterations, 9);
    assert_eq!(res.evaluations, 9 * 12);
    // L-SHADE: initialisation, then shrinking generations reaching ~N_min.
    let t = 40;
    let res = LShade::with_population(0)
        .minimize(&rastrigin, &b, Budget::iterations(t), 1)
        .unwrap();
    assert_eq!(res.iterations, t);
    let n_init = 18 * d as u64;
    let per_gen: Vec<u64> = std::iter::once(res.history_evals[0] - n_init)
        .chain(res.history_evals.windows(2).map(|w| w[1] - w[0]))
        .collect();
    assert_eq!(per_gen[0], n_init);
    assert!(per_gen.windows(2).all(|w| w[1] <= w[0]), "{per_gen:?}");
    // Generation t runs with round(90 - 86 (t-1)/t) = 6 members.
    assert_eq!(*per_gen.last().unwrap(), 6, "{per_gen:?}");
    // Both limits: a small evaluation cap wins.
    let res = LShade::with_population(0)
        .minimize(
            &rastrigin,
            &b,
            Budget::iterations(1_000).with_max_evals(700),
            1,
        )
        .unwrap();
    assert_eq!(res.evaluations, 700);
    // A huge iteration count with a cap is planned in closed form.
    let huge = Budget::iterations(usize::MAX - 1).with_max_evals(900);
    let res = LShade::with_population(0)
        .minimize(&rastrigin, &b, huge, 1)
        .unwrap();
    assert_eq!(res.evaluations, 900);
}

fn run_both_modes(algo_faithful: &dyn Optimizer, algo_parallel: &(dyn Optimizer + Sync)) {
    let b = Bounds::uniform(8, -5.0, 5.0).unwrap();
    let budget = Budget::evaluations(4_000);
    let a = algo_faithful
        .run(&rosenbrock, &b, budget, 42, &mut dgmn_optim::NoObserver)
        .unwrap();
    let again = algo_faithful
        .run(&rosenbrock, &b, budget, 42, &mut dgmn_optim::NoObserver)
        .unwrap();
    assert_eq!(a, again, "same seed must give the same result");
    let other = algo_faithful
        .run(&rosenbrock, &b, budget, 43, &mut dgmn_optim::NoObserver)
        .unwrap();
    assert_ne!(a.best_x, other.best_x, "another seed should differ");
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let p = pool.install(|| {
            algo_parallel
                .run(&rosenbrock, &b, budget, 42, &mut dgmn_optim::NoObserver)
                .unwrap()
        });
        assert_eq!(
            a,
            p,
            "{} differs in parallel with {threads} threads",
            algo_parallel.name()
        );
    }
}

#[test]
fn deterministic_across_modes_and_thread_counts() {
    run_both_modes(
        &CmaEs::with_population(0),
        &CmaEs::with_population(0).mode(EvalMode::Parallel),
    );
    run_both_modes(
        &LShade::with_population(0),
        &LShade::with_population(0).mode(EvalMode::Parallel),
    );
}

#[test]
fn nan_is_worst_and_counted() {
    let b = Bounds::uniform(4, -2.0, 2.0).unwrap();
    // NaN on half the box; the optimum (0.5, 0.5, ...) lies in the other half.
    let f = |x: &[f64]| {
        if x[0] < 0.0 {
            f64::NAN
        } else {
            x.iter().map(|v| (v - 0.5).powi(2)).sum()
        }
    };
    for algo in [
        Box::new(CmaEs::with_population(0)) as Box<dyn Optimizer>,
        Box::new(LShade::with_population(0)),
    ] {
        let res = algo
            .run(
                &f,
                &b,
                Budget::evaluations(3_000),
                5,
                &mut dgmn_optim::NoObserver,
            )
            .unwrap();
        assert!(res.nan_evaluations > 0, "{}", algo.name());
        assert!(
            res.best_f.is_finite() && res.best_f < 1e-6,
            "{}: {}",
            algo.name(),
            res.best_f
        );
        assert!(res.best_x[0] >= 0.0);
        check_result(&res, &b);
        // Always NaN: no panic, +inf best, every evaluation counted.
        let res = algo
            .run(
                &|_: &[f64]| f64::NAN,
                &b,
                Budget::evaluations(500),
                5,
                &mut dgmn_optim::NoObserver,
            )
            .unwrap();
        assert_eq!(res.evaluations, 500);
        assert_eq!(res.nan_evaluations, 500);
        assert_eq!(res.best_f, f64::INFINITY);
        assert!(b.contains(&res.best_x));
    }
}

struct Fixed(usize);

impl Objective for Fixed {
    fn evaluate(&self, x: &[f64]) -> f64 {
        sphere(x)
    }
    fn dim(&self) -> Option<usize> {
        Some(self.0)
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let b = Bounds::uniform(3, -1.0, 1.0).unwrap();
    let budget = Budget::evaluations(100);
    let e = CmaEs::with_population(3).minimize(&sphere, &b, budget, 0);
    assert!(matches!(
        e,
        Err(OptError::PopulationTooSmall { min: 4, .. })
    ));
    let e = LShade::with_population(3).minimize(&sphere, &b, budget, 0);
    assert!(matches!(
        e,
        Err(OptError::PopulationTooSmall { min: 4, .. })
    ));
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = CmaEs::with_population(0)
            .sigma0(bad)
            .minimize(&sphere, &b, budget, 0);
        assert!(matches!(
            e,
            Err(OptError::InvalidParameter { name: "sigma0", .. })
        ));
    }
    let e = CmaEs::with_population(0).tol_fun(-1.0).validate();
    assert!(matches!(e, Err(OptError::InvalidParameter { .. })));
    let e = LShade::with_population(0).p_best(0.0).validate();
    assert!(matches!(
        e,
        Err(OptError::InvalidParameter { name: "p_best", .. })
    ));
    let e = LShade::with_population(0).memory_size(0).validate();
    assert!(matches!(e, Err(OptError::InvalidParameter { .. })));
    let e = LShade::with_population(0).archive_rate(f64::NAN).validate();
    assert!(matches!(e, Err(OptError::InvalidParameter { .. })));
    let e = LShade::with_population(0).min_population(2).validate();
    assert!(matches!(e, Err(OptError::InvalidParameter { .. })));
    for algo in [
        Box::new(CmaEs::with_population(0)) as Box<dyn Optimizer>,
        Box::new(LShade::with_population(0)),
    ] {
        let e = algo.run(&Fixed(4), &b, budget, 0, &mut dgmn_optim::NoObserver);
        assert!(matches!(
            e,
            Err(OptError::DimensionMismatch {
                expected: 4,
                got: 3
            })
        ));
        let e = algo.run(
            &sphere,
            &b,
            Budget::evaluations(0),
            0,
            &mut dgmn_optim::NoObserver,
        );
        assert!(matches!(e, Err(OptError::EmptyBudget)));
        assert!(algo.validate().is_ok());
    }
    assert_eq!(CmaEs::with_population(0).name(), "CMA-ES");
    assert_eq!(LShade::with_population(0).name(), "L-SHADE");
}

#[test]
fn observer_sees_every_iteration_and_can_stop() {
    let b = Bounds::uniform(6, -1.0, 1.0).unwrap();
    for algo in [
        Box::new(CmaEs::with_population(0)) as Box<dyn Optimizer>,
        Box::new(LShade::with_population(0)),
    ] {
        let mut seen = Vec::new();
        let mut obs = |info: &IterationInfo<'_>| {
            seen.push((info.iteration, info.evaluations, info.best_f));
            if info.iteration == 5 {
                Control::Stop
            } else {
                Control::Continue
            }
        };
        let res = algo
            .run(&sphere, &b, Budget::evaluations(100_000), 1, &mut obs)
            .unwrap();
        assert_eq!(res.iterations, 5);
        assert_eq!(res.stop_reason, dgmn_optim::StopReason::Observer);
        assert_eq!(seen.len(), 5);
        assert_eq!(seen.last().unwrap().1, res.evaluations);
        assert_eq!(seen.last().unwrap().2, res.best_f);
    }
}

/// The `"median"` recorded for `function` in the pycma golden table.
fn pycma_median(table: &str, function: &str) -> f64 {
    let start = table
        .find(&format!("\"{function}\""))
        .unwrap_or_else(|| panic!("{function} missing from the pycma table"));
    let rest = &table[start..];
    let m = rest.find("\"median\":").expect("median field") + "\"median\":".len();
    let num: String = rest[m..]
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == 'e' || *c == '-' || *c == '+')
        .collect();
    num.parse().expect("median is a number")
}

type TestFn = fn(&[f64]) -> f64;

#[test]
fn cmaes_matches_pycma_medians_within_1_5x() {
    let table = include_str!("../../../fixtures/peers/pycma_reference.json");
    let b = Bounds::uniform(10, -5.0, 5.0).unwrap();
    let fns: [(&str, TestFn); 3] = [
        ("sphere", sphere),
        ("ellipsoid", ellipsoid),
        ("rosenbrock", rosenbrock),
    ];
    for (name, f) in fns {
        let reference = pycma_median(table, name);
        let evals: Vec<f64> = (0..21)
            .map(|s| {
                let res = CmaEs::with_population(0)
                    .minimize(&f, &b, Budget::evaluations(100_000), s)
                    .unwrap();
                evals_to(&res, 1e-8).unwrap_or(100_000) as f64
            })
            .collect();
        let ours = median(evals);
        let ratio = ours / reference;
        assert!(
            (1.0 / 1.5..=1.5).contains(&ratio),
            "{name}: ours {ours} vs pycma {reference} (ratio {ratio:.2})"
        );
    }
}

#[test]
fn one_dimension_and_tiny_boxes_work() {
    let b = Bounds::uniform(1, 2.0, 2.000001).unwrap();
    let f = |x: &[f64]| (x[0] - 2.0000007).powi(2);
    for algo in [
        Box::new(CmaEs::with_population(0)) as Box<dyn Optimizer>,
        Box::new(LShade::with_population(0)),
    ] {
        let res = algo
            .run(
                &f,
                &b,
                Budget::evaluations(2_000),
                3,
                &mut dgmn_optim::NoObserver,
            )
            .unwrap();
        check_result(&res, &b);
        assert!(res.best_f < 1e-20, "{}: {}", algo.name(), res.best_f);
        assert_eq!(res.evaluations, 2_000);
    }
}
