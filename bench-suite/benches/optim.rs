//! Optimizer iterations at the paper's size (N = 50, D = 30, F1).
//!
//! Each benchmark runs 10 iterations after the N initial evaluations, so
//! the reported time per element (throughput = 10) is the cost of one
//! iteration (the 50 initial sphere evaluations add about 1 µs).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dgmn_benchfns::{BenchFn, Benchmark};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{Budget, EvalMode, NoObserver};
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

/// The fixed reference workload, measured in this binary before and after its
/// benches (`cargo xtask bench` reports every bench also as a ratio to it).
fn reference(c: &mut Criterion) {
    bench_suite::bench_reference(c, "optim");
}

fn reference_end(c: &mut Criterion) {
    bench_suite::bench_reference(c, "optim.end");
}

criterion_group!(benches, reference, iterations, reference_end);
criterion_main!(benches);
