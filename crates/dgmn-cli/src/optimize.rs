//! `dgmn optimize`: minimise one of the F1–F8 benchmark functions with one
//! of the optimizers and print one JSON object.

use anyhow::{Context, bail};
use dgmn_benchfns::{BenchFn, Benchmark, DEFAULT_SHIFT_FRACTION};
use dgmn_optim::algorithms::{AlgoSpec, SaboVariant};
use dgmn_optim::{Budget, EvalMode, NoObserver, Optimizer};
use serde::Serialize;

/// Arguments of `dgmn optimize`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Benchmark function of the paper's Table 1: F1..F8.
    #[arg(long = "fn", value_name = "F1..F8")]
    pub func: String,
    /// Move the optimum by a seeded shift vector (uniform within
    /// ±fraction of the range per coordinate; same f_min).
    #[arg(long)]
    pub shifted: bool,
    /// Seed of the shift vector (default: the run seed).
    #[arg(long, requires = "shifted")]
    pub shift_seed: Option<u64>,
    /// Shift fraction of the range width, in [0, 0.5).
    #[arg(long, default_value_t = DEFAULT_SHIFT_FRACTION, requires = "shifted")]
    pub shift_fraction: f64,
    /// Algorithm: misabo, sabo, sabo-v2, sabo-v3 (or v1..v4), sca, sfo, cmaes, lshade.
    #[arg(long, default_value = "misabo")]
    pub algo: String,
    /// MISABO/SABO family: switch Sobol initialisation off.
    #[arg(long)]
    pub no_sobol: bool,
    /// MISABO/SABO family: switch LensOBL off.
    #[arg(long)]
    pub no_lens: bool,
    /// MISABO/SABO family: switch DLH off.
    #[arg(long)]
    pub no_dlh: bool,
    /// SABO family: `released` (the authors' MATLAB code) or `paper` (the printed v-subtraction).
    #[arg(long, default_value = "released")]
    pub variant: String,
    /// Evaluation mode: `faithful` (the original's sequential updates) or `parallel`
    /// (generation-wise, rayon).
    #[arg(long, default_value = "faithful")]
    pub mode: String,
    /// Dimension D.
    #[arg(long, default_value_t = 30)]
    pub dim: usize,
    /// Population size N.
    #[arg(long, default_value_t = 50)]
    pub pop: usize,
    /// Iterations T.
    #[arg(long, default_value_t = 500)]
    pub iters: usize,
    /// Cap on objective evaluations (initialisation included).
    #[arg(long)]
    pub max_evals: Option<u64>,
    /// Run seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Debug, Serialize)]
struct Output {
    algo: String,
    #[serde(rename = "fn")]
    func: String,
    shifted: bool,
    dim: usize,
    pop: usize,
    iters: usize,
    mode: EvalMode,
    seed: u64,
    best_f: f64,
    f_min: f64,
    best_x: Vec<f64>,
    evaluations: u64,
    iterations: usize,
    stop_reason: dgmn_optim::StopReason,
    history: Vec<f64>,
}

fn parse_mode(s: &str) -> anyhow::Result<EvalMode> {
    match s.to_ascii_lowercase().as_str() {
        "faithful" | "sequential" => Ok(EvalMode::Faithful),
        "parallel" => Ok(EvalMode::Parallel),
        _ => bail!("unknown --mode `{s}`: expected `faithful` or `parallel`"),
    }
}

fn parse_variant(s: &str) -> anyhow::Result<SaboVariant> {
    match s.to_ascii_lowercase().as_str() {
        "released" => Ok(SaboVariant::Released),
        "paper" => Ok(SaboVariant::Paper),
        _ => bail!("unknown --variant `{s}`: expected `released` or `paper`"),
    }
}

/// Build the optimizer the arguments describe.
fn build(
    args: &Args,
    spec: AlgoSpec,
    mode: EvalMode,
) -> anyhow::Result<Box<dyn Optimizer + Send + Sync>> {
    let variant = parse_variant(&args.variant)?;
    let switches = args.no_sobol || args.no_lens || args.no_dlh;
    match spec.sabo_config(args.pop) {
        Some(mut sabo) => {
            sabo = sabo
                .mode(mode)
                .variant(variant)
                .with_sobol(sabo.sobol_init && !args.no_sobol)
                .with_lens(sabo.lens_obl && !args.no_lens)
                .with_dlh(sabo.dlh && !args.no_dlh);
            sabo.validate()?;
            Ok(Box::new(sabo))
        }
        None => {
            if switches {
                bail!(
                    "--no-sobol/--no-lens/--no-dlh switch MISABO's strategies; `{spec}` has none"
                );
            }
            if variant != SaboVariant::Released {
                bail!("--variant applies to the SABO family only, not to `{spec}`");
            }
            Ok(spec.build(args.pop, mode)?)
        }
    }
}

/// The largest `--dim`: far beyond the benchmark suites' 1000.
const MAX_DIM: usize = 100_000;
/// The largest `--iters` (the convergence history keeps one value per iteration).
const MAX_ITERS: usize = 100_000_000;
/// The most memory the populations, the history and (CMA-ES) the
/// covariance may need, estimated before anything is allocated.
const MAX_BYTES: u128 = 4 << 30;

/// Refuse sizes that cannot run: the dimension and iteration limits, and a
/// memory estimate (8 copies of the population for the population methods'
/// archives and trial vectors, three `dim × dim` matrices for CMA-ES, one
/// `f64` per iteration of history).
fn check_size(args: &Args, spec: AlgoSpec) -> anyhow::Result<()> {
    if args.dim > MAX_DIM {
        bail!("--dim {} is above the limit of {MAX_DIM}", args.dim);
    }
    if args.iters > MAX_ITERS {
        bail!(
            "--iters {} is above the limit of {MAX_ITERS} (the history keeps one value per \
             iteration); use --max-evals for long runs",
            args.iters
        );
    }
    let (d, n) = (args.dim as u128, args.pop as u128);
    let mut bytes = 8 * 8 * n * d + 8 * args.iters as u128;
    if spec == AlgoSpec::CmaEs {
        bytes += 3 * 8 * d * d;
    }
    if bytes > MAX_BYTES {
        bail!(
            "--pop {} with --dim {} would need about {:.1} GiB of memory (limit 4 GiB, estimated \
             before allocating)",
            args.pop,
            args.dim,
            bytes as f64 / (1u64 << 30) as f64
        );
    }
    Ok(())
}

/// Run `dgmn optimize`.
pub fn run(args: Args) -> anyhow::Result<()> {
    use crate::exit::usage;
    let func: BenchFn = args.func.parse().map_err(|e| usage(format!("--fn: {e}")))?;
    let spec: AlgoSpec = args
        .algo
        .parse()
        .map_err(|e| usage(format!("--algo: {e}")))?;
    let mode = parse_mode(&args.mode).map_err(usage)?;
    if args.iters == 0 {
        return Err(usage("--iters must be at least 1"));
    }
    if args.max_evals == Some(0) {
        return Err(usage("--max-evals must be at least 1"));
    }
    check_size(&args, spec)?;
    let bench = if args.shifted {
        Benchmark::shifted_by(
            func,
            args.dim,
            args.shift_seed.unwrap_or(args.seed),
            args.shift_fraction,
        )?
    } else {
        Benchmark::new(func, args.dim)?
    };
    let opt = build(&args, spec, mode)?;
    let bounds = bench.bounds();
    let mut budget = Budget::iterations(args.iters);
    if let Some(e) = args.max_evals {
        budget = budget.with_max_evals(e);
    }
    let res = opt
        .run(&bench, &bounds, budget, args.seed, &mut NoObserver)
        .with_context(|| format!("running {} on {}", opt.name(), bench.name()))?;
    let out = Output {
        algo: opt.name(),
        func: func.to_string(),
        shifted: args.shifted,
        dim: args.dim,
        pop: args.pop,
        iters: args.iters,
        mode,
        seed: args.seed,
        best_f: res.best_f,
        f_min: bench.f_min(),
        best_x: res.best_x,
        evaluations: res.evaluations,
        iterations: res.iterations,
        stop_reason: res.stop_reason,
        history: res.history,
    };
    crate::outln!("{}", serde_json::to_string(&out)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn args(line: &str) -> Args {
        Cli::try_parse_from(std::iter::once("optimize").chain(line.split_whitespace()))
            .unwrap()
            .args
    }

    #[test]
    fn defaults_are_the_papers() {
        let a = args("--fn F1");
        assert_eq!((a.dim, a.pop, a.iters), (30, 50, 500));
        let opt = build(&a, a.algo.parse().unwrap(), EvalMode::Faithful).unwrap();
        assert_eq!(opt.name(), "MISABO");
    }

    #[test]
    fn strategy_switches_build_the_ablation_configurations() {
        let cases = [
            ("--no-dlh", "SABO+Sobol+LensOBL"),
            ("--no-dlh --no-lens", "SABO+Sobol"),
            ("--no-dlh --no-lens --no-sobol", "SABO"),
            ("--no-sobol", "SABO+LensOBL+DLH"),
            ("--variant paper", "MISABO(paper)"),
        ];
        for (flags, name) in cases {
            let a = args(&format!("--fn F2 --algo misabo {flags}"));
            let opt = build(&a, AlgoSpec::Misabo, EvalMode::Faithful).unwrap();
            assert_eq!(opt.name(), name, "{flags}");
        }
    }

    #[test]
    fn every_algo_name_is_accepted_and_bad_input_is_an_error() {
        for spec in AlgoSpec::ALL {
            let a = args(&format!("--fn F1 --algo {spec}"));
            assert_eq!(a.algo.parse::<AlgoSpec>().unwrap(), spec);
        }
        let a = args("--fn F1 --algo sca --no-lens");
        assert!(build(&a, AlgoSpec::Sca, EvalMode::Faithful).is_err());
        assert!(parse_mode("fast").is_err());
        assert!(parse_variant("v9").is_err());
        assert_eq!(parse_mode("Parallel").unwrap(), EvalMode::Parallel);
    }
}
