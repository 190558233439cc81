//! The shift-invariant peers at D = 30 on the sphere (algorithm overhead,
//! the objective is negligible): one CMA-ES generation (default
//! λ = 4 + ⌊3 ln 30⌋ = 14, eigendecomposition every generation at this
//! dimension) and one L-SHADE generation (NP = 50).
//!
//! A run of one generation also pays the set-up (and, for L-SHADE, the 50
//! initial evaluations), so each algorithm is timed for 1 and for 11
//! generations; the cost of one generation is the difference divided by 10.
//! The runs have a budget of 1000 generations and an observer stops them,
//! so L-SHADE's linear population reduction keeps NP at about 50.

use criterion::{Criterion, criterion_group, criterion_main};
use dgmn_optim::algorithms::cmaes::CmaEs;
use dgmn_optim::algorithms::lshade::LShade;
use dgmn_optim::{Bounds, Budget, Control, IterationInfo, OptResult, Optimizer};
use std::hint::black_box;

fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// `gens` generations of `algo` out of a budget of 1000.
fn run_gens(algo: &dyn Optimizer, bounds: &Bounds, gens: usize) -> OptResult {
    let mut stop = |info: &IterationInfo<'_>| {
        if info.iteration >= gens {
            Control::Stop
        } else {
            Control::Continue
        }
    };
    algo.run(&sphere, bounds, Budget::iterations(1000), 1, &mut stop)
        .unwrap()
}

fn bench_peers(c: &mut Criterion) {
    let bounds = Bounds::uniform(30, -100.0, 100.0).unwrap();
    let mut g = c.benchmark_group("peers_d30");
    g.sample_size(20);
    g.measurement_time(std::time::Duration::from_secs(2));
    let cma = CmaEs::with_population(0);
    let lshade = LShade::with_population(50);
    for gens in [1usize, 11] {
        g.bench_function(format!("cmaes_lambda14_{gens}gen"), |b| {
            b.iter(|| black_box(run_gens(&cma, &bounds, gens)))
        });
        g.bench_function(format!("lshade_np50_{gens}gen"), |b| {
            b.iter(|| black_box(run_gens(&lshade, &bounds, gens)))
        });
    }
    g.finish();
}

/// The fixed reference workload, measured in this binary before and after its
/// benches (`cargo xtask bench` reports every bench also as a ratio to it).
fn reference(c: &mut Criterion) {
    bench_suite::bench_reference(c, "peers");
}

fn reference_end(c: &mut Criterion) {
    bench_suite::bench_reference(c, "peers.end");
}

criterion_group!(benches, reference, bench_peers, reference_end);
criterion_main!(benches);
