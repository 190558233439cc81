//! `dgmn fit`: find the degradation parameters whose synthetic image matches a photograph of
//! the user's own camera, and say how well it matches.
//!
//! The work is done by `dgmn_fit::job` (measure the camera, derive the sharp scene, choose
//! ranges and noise, optimise) and `dgmn_fit::report` (every output in memory); this module
//! parses options, shows progress and writes the files. Outputs in `--out DIR`: see
//! `dgmn_fit::report` (`params.toml`, `fit.toml`, images, convergence, `panel.png`,
//! `report.json`, `realism.json`, `realism.png`).
//!
//! Parallelism: with `--mode parallel` (the default) the algorithms evaluate each generation's
//! candidates with rayon; `--mode faithful` is the published sequential behaviour. Results
//! depend only on the seeds, never on the number of threads.

use anyhow::{Context, Result, anyhow};
use dgmn_degrade::ParamRanges;
use dgmn_fit::{FitInput, FitSettings, NoiseSetting, RangesName, RangesSetting, score_label};
use dgmn_optim::{Control, IterationInfo};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

/// Arguments of `dgmn fit`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The photograph: PNG/TIFF (8/16-bit; colour converted to gray) or .npy.
    #[arg(long)]
    pub real: PathBuf,
    /// A sharp ideal image of the same size; derived from the photograph when absent.
    #[arg(long)]
    pub ideal: Option<PathBuf>,
    /// Degradation model: m1 (BDDF), m2 (+motion), m3 (+intensity-dependent noise), dgmn
    /// (= m4, default).
    #[arg(long)]
    pub model: Option<String>,
    /// Optimizer: lshade (default, see the README), misabo (the paper's), sabo, sabo-v2,
    /// sabo-v3, sca, sfo, cmaes.
    #[arg(long)]
    pub algo: Option<String>,
    /// Population size (search agents, default 15).
    #[arg(allow_negative_numbers = true, long)]
    pub agents: Option<usize>,
    /// Iterations (generations, default 50).
    #[arg(allow_negative_numbers = true, long)]
    pub iters: Option<usize>,
    /// Image-quality metric: ms-ssim (default; the fit minimises 1 − MS-SSIM), sdists,
    /// ssim, dists (needs --dists-weights).
    #[arg(long)]
    pub metric: Option<String>,
    /// Weights of the DISTS network (safetensors), needed for `--metric dists`.
    #[arg(long)]
    pub dists_weights: Option<PathBuf>,
    /// Seed of the optimizer (default 1).
    #[arg(allow_negative_numbers = true, long)]
    pub seed: Option<u64>,
    /// Seed of the synthetic noise, fixed during the fit (common random numbers; default 0).
    #[arg(allow_negative_numbers = true, long)]
    pub noise_seed: Option<u64>,
    /// Parameter ranges: `camera` (default: sized by the photograph's measured blur, θ over
    /// the half-circle), `paper` (Table 3), or a TOML file in Table 3's layout.
    #[arg(long)]
    pub ranges: Option<String>,
    /// Override one range after the ranges are chosen (camera ranges too), e.g.
    /// `--set-range kv=0:80` (repeatable, once per name). Names: na, kd, ks, gk, gs, kv,
    /// theta.
    #[arg(long = "set-range", value_name = "NAME=LO:HI")]
    pub set_range: Vec<String>,
    /// Noise: `measured` (default: the photograph's Poisson–Gaussian noise level function),
    /// `measured-eq1` (eq. 1 with measured σ_min/σ_max) or `paper` (σ 0.009–0.031).
    #[arg(long)]
    pub noise: Option<String>,
    /// Noise texture: `auto` (default: by the photograph's evidence — the camera's JPEG coding
    /// with the file's own table, a kernel made from the measured noise correlation, or white
    /// when the noise is not correlated), `white` (the paper's), `kernel`, `jpeg`.
    #[arg(long)]
    pub texture: Option<String>,
    /// Backlight of the derived ideal: poly2 (default), poly1–poly4, or flat (the paper's
    /// one level).
    #[arg(long)]
    pub backlight: Option<String>,
    /// The bright spot in the derived ideal: copy (default), level, or none (filled dark).
    #[arg(long)]
    pub spot: Option<String>,
    /// The bright rim ring in the derived ideal: auto (default) or none.
    #[arg(long)]
    pub rim: Option<String>,
    /// The paper's protocol: Table 3 ranges, the paper's noise, the paper's ideal (flat
    /// backlight, spot filled dark, no rim). Explicit options still override it.
    #[arg(long)]
    pub paper: bool,
    /// Evaluation mode: parallel (generation-wise, rayon; default) or faithful (published,
    /// sequential).
    #[arg(long)]
    pub mode: Option<String>,
    /// Fit settings (TOML: a `[fit]` table or top-level keys, as in `configs/fit.toml` or a
    /// fit's own `fit.toml`); the command-line options override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The window of the photograph to fit, `x,y,w,h` in its pixels (default: the whole
    /// photograph, or in a camera's whole frame a window around its main drop).
    #[arg(long, value_name = "X,Y,W,H")]
    pub roi: Option<String>,
    /// In a whole frame, fit the object numbered N in the summary's list instead of the main
    /// drop.
    #[arg(allow_negative_numbers = true, long, value_name = "N")]
    pub drop: Option<usize>,
    /// Output directory (created; files of an earlier fit there are replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The error of a fit stopped by Ctrl-C (after its best result was written): exit code 130.
#[derive(Debug)]
pub struct Interrupted(pub String);

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Interrupted {}

/// The settings from `--config` and the options.
///
/// # Errors
/// An unreadable or malformed config, a malformed option.
pub fn settings(args: &Args) -> Result<FitSettings> {
    let mut s = match &args.config {
        Some(p) => {
            let text = dgmn_io::read_text(p)
                .with_context(|| format!("cannot read the fit settings {}", p.display()))?;
            FitSettings::from_toml_str(&text)
                .with_context(|| format!("fit settings {}", p.display()))?
        }
        None if args.paper => FitSettings::paper(),
        None => FitSettings::default(),
    };
    if args.paper && args.config.is_some() {
        let p = FitSettings::paper();
        s.ranges = p.ranges;
        s.noise = p.noise;
        s.ideal = p.ideal;
    }
    macro_rules! set {
        ($field:ident) => {
            if let Some(v) = &args.$field {
                s.$field = v.clone();
            }
        };
    }
    set!(algo);
    set!(agents);
    set!(iters);
    set!(metric);
    set!(seed);
    set!(noise_seed);
    set!(mode);
    set!(model);
    // A name on the command line that is not one of the choices is a usage error (exit 2);
    // the same name in a config file is bad input (1), reported by `validate`/`prepare`.
    let usage = crate::exit::usage;
    if let Some(a) = &args.algo {
        a.parse::<dgmn_optim::algorithms::AlgoSpec>()
            .map_err(|e| usage(format!("--algo: {e}")))?;
    }
    if let Some(m) = &args.model {
        m.parse::<dgmn_degrade::Model>()
            .map_err(|e| usage(format!("--model: {e}")))?;
    }
    if let Some(m) = &args.metric {
        if let Err(e @ dgmn_iqa::IqaError::UnknownMetric(_)) = dgmn_iqa::metric_by_name(m, None) {
            return Err(usage(format!("--metric: {e}")));
        }
    }
    if let Some(r) = &args.ranges {
        s.ranges = match r.trim().to_ascii_lowercase().as_str() {
            "camera" => RangesSetting::Named(RangesName::Camera),
            "paper" | "table3" => RangesSetting::Named(RangesName::Paper),
            _ => {
                let p = Path::new(r);
                let text = dgmn_io::read_text(p).with_context(|| {
                    format!("--ranges {r}: not `camera` or `paper`, and not a readable file")
                })?;
                RangesSetting::Explicit(
                    ParamRanges::from_toml_str(&text)
                        .with_context(|| format!("--ranges {}", p.display()))?,
                )
            }
        };
    }
    s.set_range.extend(args.set_range.iter().cloned());
    if let Some(n) = &args.noise {
        s.noise = NoiseSetting::Named(n.parse().map_err(|e: String| anyhow!("--noise: {e}"))?);
    }
    if let Some(r) = &args.roi {
        let v: Vec<usize> = r
            .split(',')
            .map(|p| p.trim().parse::<usize>())
            .collect::<Result<_, _>>()
            .map_err(|_| usage(format!("--roi {r}: expected four whole numbers x,y,w,h")))?;
        let [x, y, w, h] = v[..] else {
            return Err(usage(format!("--roi {r}: expected four numbers x,y,w,h")));
        };
        s.roi = Some([x, y, w, h]);
        s.drop = None;
    }
    if let Some(n) = args.drop {
        s.drop = Some(n);
        s.roi = None;
    }
    if let Some(t) = &args.texture {
        s.texture = dgmn_fit::TextureSetting::Named(
            t.parse()
                .map_err(|e: String| usage(format!("--texture: {e}")))?,
        );
    }
    if let Some(b) = &args.backlight {
        s.ideal.backlight = b.parse().context("--backlight")?;
    }
    if let Some(v) = &args.spot {
        s.ideal.spot = v.parse().context("--spot")?;
    }
    if let Some(v) = &args.rim {
        s.ideal.rim = v.parse().context("--rim")?;
    }
    s.validate()?;
    Ok(s)
}

/// Write a fit's files into `dir` (each atomically), removing the files of an earlier fit there
/// that this one does not write.
pub(crate) fn write_outputs(dir: &Path, outputs: &dgmn_fit::FitOutputs) -> Result<()> {
    Ok(outputs.write_to(dir)?)
}

/// Create `dir` and check that a file can be written there, before any work.
pub(crate) fn check_out_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
    let probe = dir.join(".dgmn-write-test");
    std::fs::write(&probe, b"ok")
        .with_context(|| format!("cannot write into the output directory {}", dir.display()))?;
    let _ = std::fs::remove_file(probe);
    Ok(())
}

/// The pixel budget of a fit (README, "Exit codes, bad input and limits"): the photograph,
/// or with `--roi` its window, at most [`crate::limits::MAX_WORKING_BYTES`] at
/// [`crate::limits::FIT_BYTES_PER_PIXEL`] (16.7 Mpx, 4096×4096), checked from the header
/// before the photograph is decoded. A window is cut right after reading, so a larger
/// photograph passes with `--roi` (up to the decoding limit of `dgmn_io`).
fn check_photo_size(real: &Path, roi: Option<[usize; 4]>) -> Result<()> {
    use crate::limits::{FIT_BYTES_PER_PIXEL, check_pixels};
    let hint = "crop the photograph, or fit a window of it with --roi X,Y,W,H";
    match roi {
        Some([_, _, w, h]) => {
            check_pixels(real, (h, w), FIT_BYTES_PER_PIXEL, "a fit's --roi", hint)
        }
        None => match dgmn_io::image_size(real) {
            Ok(dims) => check_pixels(real, dims, FIT_BYTES_PER_PIXEL, "a fit", hint),
            Err(_) => Ok(()), // the read reports the file
        },
    }
}

/// Run `dgmn fit`.
pub fn run(args: Args) -> Result<()> {
    // Ctrl-C, SIGTERM, SIGHUP → stop after the current iteration, keep the best. Installed
    // first, so a signal during the preparation stops the fit at its first iteration.
    let stop = crate::signals::stop_flag();
    let settings = settings(&args)?;
    check_photo_size(&args.real, settings.roi)?;
    let photo = dgmn_io::read_photo(&args.real)
        .with_context(|| format!("cannot read the photograph {}", args.real.display()))?;
    let real = photo.image;
    let ideal = match &args.ideal {
        Some(p) => Some(
            dgmn_io::read_gray(p)
                .with_context(|| format!("cannot read the ideal image {}", p.display()))?,
        ),
        None => None,
    };
    check_out_dir(&args.out)?;
    let input = FitInput {
        real,
        ideal,
        real_name: args.real.display().to_string(),
        ideal_name: args.ideal.as_ref().map(|p| p.display().to_string()),
        jpeg: photo.jpeg_table.map(|table| dgmn_fit::JpegOrigin {
            table,
            grid_offset: [0, 0],
        }),
    };
    let mut prep = dgmn_fit::prepare(&input, &settings, args.dists_weights.as_deref())?;
    let passes = dgmn_fit::job::passes(&prep);
    let label = score_label(&settings.metric);

    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new((settings.iters * passes) as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} it  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b.set_message(format!("{} on {label}", prep.algo.label()));
        b
    };
    let mut done = 0u64;
    let mut last = 0u64;
    let mut observer = |info: &IterationInfo<'_>| {
        if (info.iteration as u64) < last {
            done += last;
        }
        last = info.iteration as u64;
        bar.set_position(done + last);
        bar.set_message(format!(
            "best {label} {:.5}  ({} evals)",
            info.best_f, info.evaluations
        ));
        if stop.load(Ordering::SeqCst) {
            Control::Stop
        } else {
            Control::Continue
        }
    };
    let result = dgmn_fit::run(&mut prep, &mut observer)?;
    bar.finish_and_clear();
    let interrupted = stop.load(Ordering::SeqCst);
    let outputs = dgmn_fit::build_outputs(&prep, &result)?;
    let lines = dgmn_fit::summary_lines(&prep, &outputs);
    write_outputs(&args.out, &outputs)?;
    let mut out = std::io::stdout().lock();
    use std::io::Write;
    for l in &lines {
        writeln!(out, "{l}")?;
    }
    writeln!(out, "panel:      {}", args.out.join("panel.png").display())?;
    writeln!(
        out,
        "realism:    {}",
        args.out.join("realism.png").display()
    )?;
    writeln!(
        out,
        "parameters: {}",
        args.out.join("params.toml").display()
    )?;
    writeln!(out, "all outputs in {}", args.out.display())?;
    out.flush()?;
    if interrupted {
        return Err(Interrupted(format!(
            "interrupted after {} of {} iterations: the best result so far is written to {}",
            result.iterations,
            settings.iters,
            args.out.display()
        ))
        .into());
    }
    Ok(())
}
