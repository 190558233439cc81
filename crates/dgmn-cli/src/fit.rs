//! `dgmn fit`: find the degradation parameters whose synthetic image matches
//! a real droplet image, and show the result.
//!
//! Outputs in `--out DIR`: `params.toml` (physical units, loadable by
//! `dgmn degrade --params`), `synthetic.png`, `ideal.png`, `real.png` (the
//! image as read, 8-bit), `convergence.csv` (iteration, evaluations,
//! best_score), `convergence.svg`, `report.json` and `panel.png`
//! (ideal | synthetic | real with the score).
//!
//! Parallelism: with `--mode parallel` (the default) the algorithms evaluate
//! each generation's candidates with rayon (SABO family: every phase of a
//! generation from one snapshot; SCA, SFO, CMA-ES, L-SHADE: their
//! populations). `--mode faithful` is the published sequential behaviour
//! (SABO family: agents updated in place one after another). Results depend
//! only on the seeds, never on the number of threads.

use anyhow::{Context, Result, bail};
use dgmn_degrade::{Model, ParamRanges};
use dgmn_experiments::droplets::fitio::{self, FitRunConfig};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{Control, EvalMode, IterationInfo};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Arguments of `dgmn fit`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The real (measured) droplet image: PNG/TIFF (8/16-bit) or .npy.
    #[arg(long)]
    pub real: PathBuf,
    /// The sharp ideal image; derived from the real one by segmentation when absent.
    #[arg(long)]
    pub ideal: Option<PathBuf>,
    /// Degradation model: m1 (BDDF), m2 (+motion), m3 (+adaptive noise), dgmn (= m4).
    #[arg(long, default_value = "dgmn")]
    pub model: String,
    /// Optimizer: lshade (default, see the README), misabo (the paper's), sabo, sabo-v2,
    /// sabo-v3, sca, sfo, cmaes
    /// (default: from the fit config, see `configs/fit.toml`).
    #[arg(long)]
    pub algo: Option<String>,
    /// Population size (search agents).
    #[arg(long)]
    pub agents: Option<usize>,
    /// Iterations (generations).
    #[arg(long)]
    pub iters: Option<usize>,
    /// Image-quality metric: ms-ssim (default, chosen by the recovery study), sdists, ssim,
    /// dists (needs --dists-weights).
    #[arg(long)]
    pub metric: Option<String>,
    /// Weights of the DISTS network (safetensors), needed for `--metric dists`.
    #[arg(long)]
    pub dists_weights: Option<PathBuf>,
    /// Seed of the optimizer.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Seed of the synthetic noise, fixed during the fit (common random numbers).
    #[arg(long)]
    pub noise_seed: Option<u64>,
    /// Parameter ranges (TOML, Table 3 layout); default: the paper's Table 3.
    /// For the horizontal real photos use `configs/ranges_real_photos.toml`.
    #[arg(long)]
    pub ranges: Option<PathBuf>,
    /// Override one range, e.g. `--set-range theta=-10:10` (repeatable).
    /// Names: na, kd, ks, gk, gs, kv, theta.
    #[arg(long = "set-range", value_name = "NAME=LO:HI")]
    pub set_range: Vec<String>,
    /// Evaluation mode: parallel (generation-wise, rayon) or faithful (published, sequential).
    #[arg(long)]
    pub mode: Option<String>,
    /// Fit defaults (TOML); the command-line options override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output directory (created).
    #[arg(long)]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_mode(s: &str) -> Result<EvalMode> {
    match s.to_ascii_lowercase().as_str() {
        "parallel" => Ok(EvalMode::Parallel),
        "faithful" | "sequential" => Ok(EvalMode::Faithful),
        other => bail!("unknown --mode {other:?}: expected parallel or faithful"),
    }
}

/// Run `dgmn fit`.
pub fn run(args: Args) -> Result<()> {
    let mut cfg = match &args.config {
        Some(p) => FitRunConfig::load(p)?,
        None => FitRunConfig::default(),
    };
    if let Some(a) = &args.algo {
        cfg.algo = a.clone();
    }
    if let Some(v) = args.agents {
        cfg.agents = v;
    }
    if let Some(v) = args.iters {
        cfg.iters = v;
    }
    if let Some(v) = &args.metric {
        cfg.metric = v.clone();
    }
    if let Some(v) = args.seed {
        cfg.seed = v;
    }
    if let Some(v) = args.noise_seed {
        cfg.noise_seed = v;
    }
    if let Some(v) = &args.mode {
        cfg.mode = v.clone();
    }
    cfg.model = args.model.clone();
    let algo: AlgoSpec = cfg
        .algo
        .parse()
        .map_err(|e| anyhow::anyhow!("--algo: {e}"))?;
    let model: Model = cfg
        .model
        .parse()
        .map_err(|e| anyhow::anyhow!("--model: {e}"))?;
    let mode = parse_mode(&cfg.mode)?;
    let mut ranges = match &args.ranges {
        Some(p) => fitio::load_ranges(p)?,
        None => ParamRanges::default(),
    };
    for s in &args.set_range {
        fitio::apply_set_range(&mut ranges, s).with_context(|| format!("--set-range {s}"))?;
    }

    let inputs = fitio::load_inputs(&args.real, args.ideal.as_deref())?;
    let problem = fitio::prepare(
        &inputs,
        model,
        &ranges,
        &cfg.metric,
        args.dists_weights.as_deref(),
        cfg.noise_seed,
    )?;

    // Ctrl-C → stop after the current iteration, keep the best.
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(cfg.iters as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} it  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b.set_message(format!("{} on {}", algo.label(), cfg.metric));
        b
    };
    let mut observer = |info: &IterationInfo<'_>| {
        bar.set_position(info.iteration as u64);
        bar.set_message(format!(
            "best {} {:.5}  ({} evals)",
            cfg.metric, info.best_f, info.evaluations
        ));
        if stop.load(Ordering::SeqCst) {
            Control::Stop
        } else {
            Control::Continue
        }
    };
    let result = dgmn_fit::fit(
        &problem,
        algo,
        cfg.agents,
        cfg.iters,
        cfg.seed,
        mode,
        &mut observer,
    )?;
    bar.finish_and_clear();
    if stop.load(Ordering::SeqCst) {
        eprintln!(
            "interrupted after {} iterations: writing the best result found",
            result.iterations
        );
    }
    let written = fitio::write_fit_outputs(&args.out, &inputs, &problem, &cfg, algo, &result)?;
    println!(
        "{} {} = {:.5} after {} evaluations in {:.2} s (render {:.0}% / score {:.0}% of objective time)",
        algo.label(),
        cfg.metric,
        result.score,
        result.evaluations,
        result.wall_s,
        100.0 * result.time.render_share(),
        100.0 * (1.0 - result.time.render_share()),
    );
    println!("panel:      {}", written.panel.display());
    println!("parameters: {}", written.params.display());
    println!("all outputs in {}", args.out.display());
    Ok(())
}
