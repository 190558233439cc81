//! Centre-bias check of CMA-ES and L-SHADE on F1–F8 (Kudela's protocol in
//! small): the geometric mean of the errors with the optimum shifted by up
//! to 10 % of the range must not exceed the centred one by more than 10×
//! (errors below 1e-8 count as 1e-8, i.e. solved is solved).
//!
//! The default test runs D = 10 with 20,000 evaluations and 3 runs per
//! case; `cargo test -p dgmn-optim --test peers_bias -- --ignored
//! --nocapture` runs the full-size preview (D = 30, 50,000 evaluations,
//! 5 runs) and prints the table quoted in the notes.

use dgmn_benchfns::{BenchFn, Benchmark};
use dgmn_optim::algorithms::cmaes::CmaEs;
use dgmn_optim::algorithms::lshade::LShade;
use dgmn_optim::{Budget, Optimizer};

const FLOOR: f64 = 1e-8;

fn geo_mean_error(
    algo: &dyn Optimizer,
    f: BenchFn,
    dim: usize,
    shifted: bool,
    evals: u64,
    runs: u64,
) -> f64 {
    let mut log_sum = 0.0;
    for r in 0..runs {
        let bench = if shifted {
            Benchmark::shifted(f, dim, 1000 + r).unwrap()
        } else {
            Benchmark::new(f, dim).unwrap()
        };
        let res = algo
            .run(
                &bench,
                &bench.bounds(),
                Budget::evaluations(evals),
                r,
                &mut dgmn_optim::NoObserver,
            )
            .unwrap();
        assert_eq!(res.evaluations, evals);
        let err = (res.best_f - bench.f_min()).max(FLOOR);
        log_sum += err.ln();
    }
    (log_sum / runs as f64).exp()
}

fn audit(dim: usize, evals: u64, runs: u64, print: bool) {
    let algos: Vec<Box<dyn Optimizer>> = vec![
        Box::new(CmaEs::with_population(0)),
        Box::new(LShade::with_population(0)),
    ];
    let mut failures = Vec::new();
    for algo in &algos {
        for f in BenchFn::ALL {
            let centred = geo_mean_error(algo.as_ref(), f, dim, false, evals, runs);
            let shifted = geo_mean_error(algo.as_ref(), f, dim, true, evals, runs);
            let ratio = shifted / centred;
            if print {
                println!(
                    "{:8} {f:?} D={dim}: centred {centred:.3e} shifted {shifted:.3e} ratio {ratio:.2}",
                    algo.name()
                );
            }
            if ratio > 10.0 {
                failures.push(format!(
                    "{} {f:?}: {centred:.3e} -> {shifted:.3e}",
                    algo.name()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "centre-biased: {failures:?}");
}

#[test]
fn peers_are_not_centre_biased_d10() {
    audit(10, 20_000, 3, false);
}

#[test]
#[ignore = "preview of the bias audit at full size (about a minute); run with --ignored"]
fn peers_are_not_centre_biased_d30_preview() {
    audit(30, 50_000, 5, true);
}
