//! `dgmn compare REAL SYNTH`: the realism report of any synthetic image against a photograph
//! (the same report `dgmn fit` writes): background noise σ and noise level functions, edge
//! width and profiles at the photograph's outline, low-pass structure error. Prints the report
//! as JSON; with `--out DIR` also writes `realism.json` and `realism.png` there.

use anyhow::{Context, Result};
use dgmn_droplet::SegmentOptions;
use dgmn_measure::{RealismOptions, compare_images};
use std::path::PathBuf;

/// Arguments of `dgmn compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The photograph (PNG/TIFF/.npy): its droplet's outline and background are where the
    /// statistics are measured.
    pub real: PathBuf,
    /// The synthetic image of the same size.
    pub synthetic: PathBuf,
    /// Write `realism.json` and `realism.png` into this directory (created).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// σ (px) of the smoothing before the low-pass structure error.
    #[arg(long, default_value_t = 2.0)]
    pub lowpass_sigma: f64,
}

/// Run `dgmn compare`.
pub fn run(args: Args) -> Result<()> {
    let real = dgmn_io::read_gray(&args.real)
        .with_context(|| format!("cannot read the photograph {}", args.real.display()))?;
    let synth = dgmn_io::read_gray(&args.synthetic).with_context(|| {
        format!(
            "cannot read the synthetic image {}",
            args.synthetic.display()
        )
    })?;
    if real.dim() != synth.dim() {
        anyhow::bail!(
            "the synthetic image {} is {}×{}, the photograph {} is {}×{}: compare images of one size",
            args.synthetic.display(),
            synth.nrows(),
            synth.ncols(),
            args.real.display(),
            real.nrows(),
            real.ncols()
        );
    }
    let opts = RealismOptions {
        lowpass_sigma: args.lowpass_sigma,
        ..RealismOptions::default()
    };
    let (report, _) = compare_images(&real, &synth, &SegmentOptions::default(), &opts)
        .with_context(|| {
            format!(
                "cannot measure {} against {}",
                args.synthetic.display(),
                args.real.display()
            )
        })?;
    let json = serde_json::to_string_pretty(&report)?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
        dgmn_io::write_atomic(dir.join("realism.json"), json.as_bytes())?;
        let title = format!(
            "{} against {}",
            args.synthetic.display(),
            args.real.display()
        );
        let rgb = dgmn_fit::report::realism_panel(&real, &synth, &report, &title)?;
        dgmn_io::write_rgb_png(dir.join("realism.png"), rgb.width, rgb.height, &rgb.data)?;
    }
    crate::outln!("{json}")?;
    Ok(())
}
