//! Time the paper's Table-2 protocol (or a part of it) and print the
//! statistics: `cargo run --release -p dgmn-optim --example table2_cell --
//! [F1,F2,..] [misabo,sabo,..] [runs]`. Runs of a cell are spread over the
//! rayon pool (seeds 0..runs, results in seed order). Environment:
//! `DGMN_MODE=parallel` (generation-wise SABO family), `DGMN_VARIANT=paper`,
//! `DGMN_SHIFT_SEED=s` (the shifted functions, ±10 % of the range).

use dgmn_benchfns::{BenchFn, Benchmark};
use dgmn_optim::algorithms::{AlgoSpec, SaboVariant};
use dgmn_optim::{Budget, EvalMode, NoObserver, Optimizer};
use rayon::prelude::*;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let fns: Vec<BenchFn> = args
        .get(1)
        .map(|s| s.split(',').map(|x| x.parse().expect("F1..F8")).collect())
        .unwrap_or_else(|| BenchFn::ALL.to_vec());
    let algos: Vec<AlgoSpec> = args
        .get(2)
        .map(|s| {
            s.split(',')
                .map(|x| x.parse().expect("algorithm"))
                .collect()
        })
        .unwrap_or_else(|| AlgoSpec::ALL_PAPER.to_vec());
    let runs: u64 = args.get(3).map(|s| s.parse().expect("runs")).unwrap_or(50);
    // Environment switches: DGMN_MODE=parallel, DGMN_VARIANT=paper.
    let mode = match std::env::var("DGMN_MODE").as_deref() {
        Ok("parallel") => EvalMode::Parallel,
        _ => EvalMode::Faithful,
    };
    let variant = match std::env::var("DGMN_VARIANT").as_deref() {
        Ok("paper") => SaboVariant::Paper,
        _ => SaboVariant::Released,
    };
    let total = Instant::now();
    println!("fn  algo      mean       std        best       worst      evals   seconds");
    for &f in &fns {
        let b = match std::env::var("DGMN_SHIFT_SEED") {
            Ok(seed) => Benchmark::shifted(f, 30, seed.parse().expect("shift seed")).unwrap(),
            Err(_) => Benchmark::new(f, 30).unwrap(),
        };
        let bounds = b.bounds();
        for &a in &algos {
            let opt: Box<dyn Optimizer + Send + Sync> = match a.sabo_config(50) {
                Some(sabo) => Box::new(sabo.mode(mode).variant(variant)),
                None => a.build(50, mode).unwrap(),
            };
            let t0 = Instant::now();
            let res: Vec<(f64, u64)> = (0..runs)
                .into_par_iter()
                .map(|s| {
                    let r = opt
                        .run(&b, &bounds, Budget::iterations(500), s, &mut NoObserver)
                        .unwrap();
                    (r.best_f, r.evaluations)
                })
                .collect();
            let secs = t0.elapsed().as_secs_f64();
            let v: Vec<f64> = res.iter().map(|r| r.0).collect();
            let n = v.len() as f64;
            let mean = v.iter().sum::<f64>() / n;
            let std = (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0).max(1.0))
                .sqrt();
            let best = v.iter().cloned().fold(f64::INFINITY, f64::min);
            let worst = v.iter().cloned().fold(0.0, f64::max);
            let evals = res.iter().map(|r| r.1).sum::<u64>() as f64 / n;
            println!(
                "{f:3} {:9} {mean:.3e}  {std:.3e}  {best:.3e}  {worst:.3e}  {evals:7.0} {secs:6.2}",
                opt.name()
            );
        }
    }
    println!(
        "total {:.2} s on {} rayon threads",
        total.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
}
