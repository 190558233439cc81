//! Optimizer iterations at the paper's size (N = 50, D = 30, F1), and one
//! evaluation of each benchmark function at D = 30.
//!
//! Each optimizer benchmark runs 10 iterations after the N initial
//! evaluations, so the reported time per element (throughput = 10) is the
//! cost of one iteration (the 50 initial sphere evaluations add about 1 µs).
//!
//! The functions are timed at 64 points spread over their box and at 64
//! points of a population converged onto the optimum (coordinates about
//! 1e-160, where squares are subnormal or underflow and where Table 2's
//! MISABO and SABO spend most of their runs). Subnormal arithmetic costs a
//! microcode assist per operation on x86: the squares in the sums are
//! subnormal there by definition (and must stay so, bit for bit), the trig
//! kernels skip their polynomials; the second set tracks what that regime
//! costs (on 2026-12-18's VM, ns per evaluation, spread / converged: F1
//! 17 / 44, F5 148 / 202, F7 326 / 358).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dgmn_benchfns::{BenchFn, Benchmark};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{Budget, EvalMode, NoObserver, Objective};
use std::hint::black_box;
use std::time::Duration;

const ITERS: usize = 10;

fn iterations(c: &mut Criterion) {
    let b = Benchmark::new(BenchFn::F1, 30).unwrap();
    let bounds = b.bounds();
    let mut g = c.benchmark_group("optim_f1_n50_d30_per_iteration");
    g.sample_size(20)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500))
        .throughput(Throughput::Elements(ITERS as u64));
    for spec in [
        AlgoSpec::Sabo,
        AlgoSpec::SaboV2,
        AlgoSpec::SaboV3,
        AlgoSpec::Misabo,
        AlgoSpec::Sca,
        AlgoSpec::Sfo,
    ] {
        for mode in [EvalMode::Faithful, EvalMode::Parallel] {
            let opt = spec.build(50, mode).unwrap();
            let id = format!("{}/{mode:?}", opt.name());
            let mut seed = 0u64;
            g.bench_function(id, |bench| {
                bench.iter(|| {
                    seed += 1;
                    black_box(
                        opt.run(
                            &b,
                            &bounds,
                            Budget::iterations(ITERS),
                            seed,
                            &mut NoObserver,
                        )
                        .unwrap()
                        .best_f,
                    )
                })
            });
        }
    }
    g.finish();
}

fn functions(c: &mut Criterion) {
    let mut g = c.benchmark_group("benchfns_d30_per_eval");
    g.sample_size(20)
        .measurement_time(Duration::from_secs(1))
        .warm_up_time(Duration::from_millis(300))
        .throughput(Throughput::Elements(64));
    for f in BenchFn::ALL {
        let b = Benchmark::new(f, 30).unwrap();
        let (lo, hi) = f.range();
        let opt = f.optimum_coord();
        // A fixed, seedless spread: phases (31p + 17k) mod 97 over [0, 1].
        let phase = |p: usize, k: usize| ((p * 31 + k * 17) % 97) as f64 / 96.0;
        let spread: Vec<Vec<f64>> = (0..64)
            .map(|p| (0..30).map(|k| lo + (hi - lo) * phase(p, k)).collect())
            .collect();
        let converged: Vec<Vec<f64>> = (0..64)
            .map(|p| {
                (0..30)
                    .map(|k| opt + (phase(p, k) - 0.5) * 3e-160)
                    .collect()
            })
            .collect();
        for (set, points) in [("spread", &spread), ("converged", &converged)] {
            g.bench_function(format!("{f}/{set}"), |bench| {
                bench.iter(|| {
                    let mut acc = 0.0;
                    for x in points {
                        acc += b.evaluate(black_box(x));
                    }
                    black_box(acc)
                })
            });
        }
    }
    g.finish();
}

/// The fixed reference workload, measured in this binary before and after its
/// benches (`cargo xtask bench` reports every bench also as a ratio to it).
fn reference(c: &mut Criterion) {
    bench_suite::bench_reference(c, "optim");
}

fn reference_end(c: &mut Criterion) {
    bench_suite::bench_reference(c, "optim.end");
}

criterion_group!(benches, reference, iterations, functions, reference_end);
criterion_main!(benches);
