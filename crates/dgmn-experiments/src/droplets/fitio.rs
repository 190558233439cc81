//! The I/O of one fit (`dgmn fit` and the experiments): the run settings,
//! reading the real and ideal images, preparing the problem, writing every
//! output file.

use crate::droplets::plot::{self, ConvergencePanel, Curve, Tile};
use crate::{ExpError, Result};
use dgmn_degrade::{Model, ParamRanges};
use dgmn_fit::{FitProblem, FitResult};
use dgmn_optim::algorithms::AlgoSpec;
use ndarray::Array2;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Settings of one fit (the `[fit]` defaults of `configs/fit.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitRunConfig {
    /// Optimizer name (see [`AlgoSpec`]).
    pub algo: String,
    /// Population size.
    pub agents: usize,
    /// Iterations.
    pub iters: usize,
    /// Metric name (see `dgmn_iqa::metric_by_name`).
    pub metric: String,
    /// Degradation model name.
    pub model: String,
    /// Optimizer seed.
    pub seed: u64,
    /// Noise seed, fixed during the fit (common random numbers).
    pub noise_seed: u64,
    /// `parallel` or `faithful`.
    pub mode: String,
}

/// The default optimizer of `dgmn fit`: L-SHADE, chosen on the evidence of
/// the droplet studies (`cargo xtask table4`, `cargo xtask recovery`; see
/// the README, "Which metric, which algorithm"). At the paper's 15 agents ×
/// 50 iterations it spends about 500 evaluations, against MISABO's 2,265,
/// and reaches scores at least as good (paired by noise seed, better on the
/// fixtures, no different on the photographs); at equal evaluations it
/// beats MISABO's best-so-far on both image sets; its recovery of hidden
/// parameters does not differ significantly; and it shows no centre bias on
/// the shifted benchmark functions, where MISABO does. MISABO stays
/// available as `--algo misabo`.
pub const DEFAULT_ALGO: &str = "lshade";

/// The default metric of `dgmn fit`: MS-SSIM (as the distance 1 − MS-SSIM),
/// chosen by the recovery study (`cargo xtask recovery`): on the fixtures
/// with hidden parameters it gave the lowest noise-free render error of the
/// fitted parameters (median RMSE 0.56 gray levels of 255, against 1.09 for
/// SSIM and 1.31 for the weight-free `sdists`), with every algorithm. Like
/// `sdists` it needs no download. The droplet tables (Tables 4–6) keep
/// `sdists`, the weight-free stand-in for the paper's DISTS.
pub const DEFAULT_FIT_METRIC: &str = "ms-ssim";

impl Default for FitRunConfig {
    fn default() -> Self {
        Self {
            algo: DEFAULT_ALGO.into(),
            agents: 15,
            iters: 50,
            metric: DEFAULT_FIT_METRIC.into(),
            model: "dgmn".into(),
            seed: 1,
            noise_seed: 0,
            mode: "parallel".into(),
        }
    }
}

#[derive(Deserialize)]
struct FitFile {
    fit: FitRunConfig,
}

impl FitRunConfig {
    /// Load the `[fit]` table of a TOML file.
    ///
    /// # Errors
    /// I/O or parse errors naming the file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
        toml::from_str::<FitFile>(&text)
            .map(|f| f.fit)
            .map_err(|e| ExpError::Config {
                path: path.to_path_buf(),
                message: e.to_string(),
            })
    }
}

/// Load parameter ranges (the Table 3 layout of `dgmn_degrade::ParamRanges`)
/// from a TOML file; keys left out keep Table 3's values.
///
/// # Errors
/// I/O or parse errors naming the file, or invalid ranges.
pub fn load_ranges(path: &Path) -> Result<ParamRanges> {
    let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
    ParamRanges::from_toml_str(&text).map_err(|e| ExpError::Config {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Apply one `NAME=LO:HI` override (e.g. `theta=-10:10`) to `ranges`.
///
/// # Errors
/// A malformed override, an unknown name or an invalid range.
pub fn apply_set_range(ranges: &mut ParamRanges, spec: &str) -> Result<()> {
    let bad = |reason: String| ExpError::Invalid {
        name: "range override",
        reason,
    };
    let (name, rest) = spec
        .split_once('=')
        .ok_or_else(|| bad(format!("`{spec}`: expected NAME=LO:HI, e.g. theta=-10:10")))?;
    let (lo, hi) = rest
        .split_once(':')
        .ok_or_else(|| bad(format!("`{spec}`: expected NAME=LO:HI, e.g. theta=-10:10")))?;
    let lo: f64 = lo
        .trim()
        .parse()
        .map_err(|_| bad(format!("`{spec}`: lower bound `{lo}` is not a number")))?;
    let hi: f64 = hi
        .trim()
        .parse()
        .map_err(|_| bad(format!("`{spec}`: upper bound `{hi}` is not a number")))?;
    let odd = |v: f64, which: &str| -> Result<usize> {
        let r = v.round();
        if (r - v).abs() > 1e-9 || r < 1.0 || (r as usize) % 2 == 0 {
            return Err(bad(format!(
                "`{spec}`: the {which} end of a kernel size must be an odd integer >= 1"
            )));
        }
        Ok(r as usize)
    };
    match name.trim().to_ascii_lowercase().as_str() {
        "na" => ranges.na = [lo, hi],
        "kd" => ranges.kd = [odd(lo, "lower")?, odd(hi, "upper")?],
        "ks" => ranges.ks = [lo, hi],
        "gk" => ranges.gk = [odd(lo, "lower")?, odd(hi, "upper")?],
        "gs" => ranges.gs = [lo, hi],
        "kv" => ranges.kv = [lo, hi],
        "theta" => ranges.theta = [lo, hi],
        other => {
            return Err(bad(format!(
                "`{spec}`: unknown parameter `{other}` (na, kd, ks, gk, gs, kv, theta)"
            )));
        }
    }
    ranges
        .validate()
        .map_err(|e| bad(format!("`{spec}`: {e}")))?;
    Ok(())
}

/// The images of a fit.
#[derive(Debug, Clone)]
pub struct FitInputs {
    /// The real image as read.
    pub real: Array2<f32>,
    /// The ideal image (given, or derived from the real one).
    pub ideal: Array2<f32>,
    /// Whether the ideal was derived by segmentation.
    pub ideal_derived: bool,
    /// Path of the real image.
    pub real_path: PathBuf,
    /// Path of the ideal image, if given.
    pub ideal_path: Option<PathBuf>,
}

/// Read the real image and the ideal (or derive it with
/// `dgmn_droplet::ideal_from_real`).
///
/// # Errors
/// Unreadable files, different sizes, or a failed segmentation.
pub fn load_inputs(real: &Path, ideal: Option<&Path>) -> Result<FitInputs> {
    let real_img = dgmn_io::read_gray(real).map_err(|e| ExpError::Invalid {
        name: "real image",
        reason: e.to_string(),
    })?;
    let (ideal_img, derived) = match ideal {
        Some(p) => (
            dgmn_io::read_gray(p).map_err(|e| ExpError::Invalid {
                name: "ideal image",
                reason: e.to_string(),
            })?,
            false,
        ),
        None => (derive_ideal(&real_img, real)?, true),
    };
    if ideal_img.dim() != real_img.dim() {
        return Err(ExpError::Invalid {
            name: "ideal image",
            reason: format!(
                "its size {:?} differs from the real image's {:?}",
                ideal_img.dim(),
                real_img.dim()
            ),
        });
    }
    Ok(FitInputs {
        real: real_img,
        ideal: ideal_img,
        ideal_derived: derived,
        real_path: real.to_path_buf(),
        ideal_path: ideal.map(Path::to_path_buf),
    })
}

/// The ideal image of a real photograph by segmentation (default options).
///
/// # Errors
/// A failed segmentation, naming the file.
pub fn derive_ideal(real: &Array2<f32>, path: &Path) -> Result<Array2<f32>> {
    dgmn_droplet::ideal_from_real(real, &dgmn_droplet::SegmentOptions::default())
        .map(|r| r.ideal)
        .map_err(|e| ExpError::Invalid {
            name: "ideal from real",
            reason: format!("{}: {e}", path.display()),
        })
}

/// Prepare the fitting problem of `inputs`.
///
/// # Errors
/// Unknown metric, missing DISTS weights, renderer or metric failures.
pub fn prepare(
    inputs: &FitInputs,
    model: Model,
    ranges: &ParamRanges,
    metric: &str,
    dists_weights: Option<&Path>,
    noise_seed: u64,
) -> Result<FitProblem> {
    let m = dgmn_iqa::metric_by_name(metric, dists_weights).map_err(|e| ExpError::Invalid {
        name: "metric",
        reason: e.to_string(),
    })?;
    FitProblem::new(
        &inputs.ideal,
        &inputs.real,
        model,
        ranges,
        m.as_ref(),
        noise_seed,
    )
    .map_err(fit_err)
}

/// A fit error as an experiment error.
pub fn fit_err(e: dgmn_fit::FitError) -> ExpError {
    ExpError::Invalid {
        name: "fit",
        reason: e.to_string(),
    }
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> ExpError {
    ExpError::Invalid {
        name: "output",
        reason: format!("{}: {e}", path.display()),
    }
}

/// Paths written by [`write_fit_outputs`].
#[derive(Debug, Clone)]
pub struct FitOutputs {
    /// `params.toml`.
    pub params: PathBuf,
    /// `panel.png`.
    pub panel: PathBuf,
    /// `report.json`.
    pub report: PathBuf,
}

/// `report.json` of a fit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitReport {
    /// Toolkit version.
    pub version: String,
    /// The real image.
    pub real: String,
    /// The ideal image, or `"derived from the real image"`.
    pub ideal: String,
    /// Model name.
    pub model: String,
    /// Optimizer label.
    pub algorithm: String,
    /// Metric name.
    pub metric: String,
    /// Best score (distance, lower is better).
    pub score: f64,
    /// Evaluations spent.
    pub evaluations: u64,
    /// Iterations completed.
    pub iterations: usize,
    /// Agents.
    pub agents: usize,
    /// Optimizer seed.
    pub seed: u64,
    /// Noise seed (common random numbers).
    pub noise_seed: u64,
    /// Evaluation mode.
    pub mode: String,
    /// Why the run stopped.
    pub stop_reason: String,
    /// Wall time of the optimisation, seconds.
    pub wall_s: f64,
    /// Seconds inside rendering (summed over threads).
    pub render_s: f64,
    /// Seconds inside scoring (summed over threads).
    pub score_s: f64,
    /// Rayon threads.
    pub threads: usize,
    /// Fitted point in the normalised box (0, 100)^d.
    pub x_normalised: Vec<f64>,
    /// Names of the normalised coordinates.
    pub names: Vec<String>,
}

/// Write every output of a fit into `dir` (created).
///
/// # Errors
/// I/O or drawing failures naming the file.
pub fn write_fit_outputs(
    dir: &Path,
    inputs: &FitInputs,
    problem: &FitProblem,
    cfg: &FitRunConfig,
    algo: AlgoSpec,
    result: &FitResult,
) -> Result<FitOutputs> {
    std::fs::create_dir_all(dir).map_err(|e| ExpError::io(dir, e))?;
    // params.toml
    let params_path = dir.join("params.toml");
    let mut text = format!(
        "# DGMN parameters fitted by `dgmn fit` ({} on {}, {} = {:.6}).\n# Load with `dgmn degrade --params {}`.\n",
        algo.label(),
        inputs.real_path.display(),
        cfg.metric,
        result.score,
        params_path.display()
    );
    text.push_str(&toml::to_string(&result.params).map_err(|e| io_err(&params_path, e))?);
    dgmn_io::write_atomic(&params_path, text.as_bytes()).map_err(|e| io_err(&params_path, e))?;
    // images
    let synthetic = problem.render(&result.params).map_err(fit_err)?;
    let bd = dgmn_io::BitDepth::Eight;
    for (name, img) in [
        ("synthetic.png", &synthetic),
        ("ideal.png", &inputs.ideal),
        ("real.png", &inputs.real),
    ] {
        let p = dir.join(name);
        dgmn_io::write_gray(&p, img, bd).map_err(|e| io_err(&p, e))?;
    }
    // convergence.csv
    let csv_path = dir.join("convergence.csv");
    let mut csv = String::from("iteration,evaluations,best_score\n");
    for (i, (f, e)) in result.history.iter().zip(&result.history_evals).enumerate() {
        csv.push_str(&format!("{},{},{:.8}\n", i + 1, e, f));
    }
    dgmn_io::write_atomic(&csv_path, csv.as_bytes()).map_err(|e| io_err(&csv_path, e))?;
    // convergence.svg
    let panel = ConvergencePanel {
        title: format!(
            "{} on {}: best {} so far",
            algo.label(),
            file_name(&inputs.real_path),
            cfg.metric
        ),
        curves: vec![Curve {
            label: String::new(),
            points: result
                .history
                .iter()
                .enumerate()
                .map(|(i, &f)| ((i + 1) as f64, f))
                .collect(),
        }],
    };
    for name in ["convergence.svg", "convergence.png"] {
        plot::convergence_figure(
            &dir.join(name),
            std::slice::from_ref(&panel),
            1,
            (720, 440),
            "iteration",
            &format!("best {} (lower is better)", cfg.metric),
        )?;
    }
    // panel.png
    let panel_path = dir.join("panel.png");
    let tiles = vec![vec![
        Tile {
            image: &inputs.ideal,
            title: if inputs.ideal_derived {
                "ideal (from real)".into()
            } else {
                "ideal".into()
            },
            badge: None,
        },
        Tile {
            image: &synthetic,
            title: format!("synthetic ({}-{})", cfg.model.to_uppercase(), algo.label()),
            badge: Some(format!("{} {:.4}", cfg.metric, result.score)),
        },
        Tile {
            image: &inputs.real,
            title: format!("real: {}", file_name(&inputs.real_path)),
            badge: None,
        },
    ]];
    let caption = format!(
        "{} evaluations, {:.1} s; score = {} distance of synthetic to real (0 = identical)",
        result.evaluations, result.wall_s, cfg.metric
    );
    let rgb = plot::tile_grid(&tiles, &[], Some(&caption), 2)?;
    dgmn_io::write_rgb_png(&panel_path, rgb.width, rgb.height, &rgb.data)
        .map_err(|e| io_err(&panel_path, e))?;
    // report.json
    let report_path = dir.join("report.json");
    let report = FitReport {
        version: env!("CARGO_PKG_VERSION").into(),
        real: inputs.real_path.display().to_string(),
        ideal: match &inputs.ideal_path {
            Some(p) => p.display().to_string(),
            None => "derived from the real image".into(),
        },
        model: cfg.model.clone(),
        algorithm: algo.label().into(),
        metric: cfg.metric.clone(),
        score: result.score,
        evaluations: result.evaluations,
        iterations: result.iterations,
        agents: cfg.agents,
        seed: cfg.seed,
        noise_seed: cfg.noise_seed,
        mode: cfg.mode.clone(),
        stop_reason: format!("{:?}", result.stop_reason),
        wall_s: result.wall_s,
        render_s: result.time.render_s,
        score_s: result.time.score_s,
        threads: rayon::current_num_threads(),
        x_normalised: result.x.clone(),
        names: problem.names(),
    };
    let json = serde_json::to_string_pretty(&report)?;
    dgmn_io::write_atomic(&report_path, json.as_bytes()).map_err(|e| io_err(&report_path, e))?;
    Ok(FitOutputs {
        params: params_path,
        panel: panel_path,
        report: report_path,
    })
}

/// The file name of a path, for titles.
pub fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}
