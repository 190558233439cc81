//! `dgmn compare REAL SYNTH`: the realism report of any synthetic image against a photograph
//! (the same report `dgmn fit` writes): background noise σ and noise level functions, edge
//! width and profiles at the photograph's outline, low-pass structure error. Prints the report
//! as JSON; with `--out DIR` also writes `realism.json` and `realism.png` there.
//!
//! `dgmn compare --dataset PHOTOS DATASET`: the dataset realism test
//! (`dgmn_measure::dataset`, see [`dataset`]): a folder of photographs (crops, or whole frames
//! cut into crops) against a folder of synthetic images.

mod dataset;

use anyhow::{Context, Result};
use dgmn_droplet::SegmentOptions;
use dgmn_measure::{RealismOptions, compare_images};
use std::path::PathBuf;

/// Arguments of `dgmn compare`.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "With --dataset: `dgmn compare --dataset PHOTOS DATASET [--out DIR] [--size S] \
                  [--crops-per-frame K] [--samples N] [--groups FILE] [--seed S]` compares a \
                  folder of photographs (crops of the samples' size, or whole frames cut into \
                  crops around their main drop) with a folder of synthetic images (a `dgmn \
                  synth` directory: its degraded/ images), by scene statistics and by \
                  classifiers with cross-validation grouped by source frame."
)]
pub struct Args {
    /// The photograph (PNG/TIFF/JPEG/.npy): its droplet's outline and background are where
    /// the statistics are measured. With --dataset: the folder of photographs (PHOTOS).
    #[arg(value_name = "REAL|PHOTOS")]
    pub real: PathBuf,
    /// The synthetic image of the same size. With --dataset: the folder of synthetic images, or
    /// a `dgmn synth` output directory (its degraded/ folder is used) (DATASET).
    #[arg(value_name = "SYNTH|DATASET")]
    pub synthetic: PathBuf,
    /// Compare a folder of photographs with a dataset (see below) instead of one pair.
    #[arg(long)]
    pub dataset: bool,
    /// Write `realism.json` and `realism.png` into this directory (created); with --dataset
    /// `dataset_realism.json`, `dataset_realism.md` and `montage.png`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// σ (px) of the smoothing before the low-pass structure error (pairs only).
    #[arg(
        allow_negative_numbers = true,
        long,
        default_value_t = 2.0,
        conflicts_with = "dataset"
    )]
    pub lowpass_sigma: f64,
    /// --dataset: the crop side S in px (default: the dataset's image size, which it must equal).
    #[arg(allow_negative_numbers = true, long, requires = "dataset", value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub size: Option<u32>,
    /// --dataset: crops cut from each whole frame around its main drop.
    #[arg(allow_negative_numbers = true, long, requires = "dataset", default_value_t = 6,
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub crops_per_frame: u32,
    /// --dataset: where a frame's crops are placed about its main drop: `centred` (the
    /// nozzle wherever it falls, as `dgmn synth --camera` places its drops) or
    /// `clear-of-nozzle` (moved off the frame's edge objects where they can be, as fits are:
    /// for samples that draw no nozzle).
    #[arg(long, requires = "dataset", default_value = "centred",
          value_parser = clap::builder::PossibleValuesParser::new(["centred", "clear-of-nozzle"]))]
    pub crop_placement: String,
    /// --dataset: samples taken from the dataset (default: as many as usable photo crops).
    #[arg(allow_negative_numbers = true, long, requires = "dataset", value_parser = clap::value_parser!(u32).range(1..))]
    pub samples: Option<u32>,
    /// --dataset: the images' groups (source frames), a TSV of `file<TAB>group` lines, or a
    /// file with a header naming the columns `file` and `group` (or `source_frame`, as the
    /// InkJetDroplet MANIFEST.tsv); groups match by their last path component, and a dataset
    /// image listed there shares its group with the photos of that frame. Default: a frame's
    /// crops share one group, every other image is its own.
    #[arg(long, requires = "dataset")]
    pub groups: Option<PathBuf>,
    /// --dataset: the seed of the crops, the choice of samples and the tests.
    #[arg(
        allow_negative_numbers = true,
        long,
        requires = "dataset",
        default_value_t = 0
    )]
    pub seed: u64,
    /// --dataset: group-label permutations of each test's p-value.
    #[arg(
        allow_negative_numbers = true,
        long,
        requires = "dataset",
        default_value_t = 100
    )]
    pub permutations: usize,
    /// --dataset: how each test's out-of-fold scores become its AUC: `within-fold` (pairs of a
    /// photo and a sample scored by the same model only) or `pooled` (every fold's scores
    /// together: below 0.5 with few frames even where nothing differs).
    #[arg(long, requires = "dataset", default_value = "within-fold",
          value_parser = clap::builder::PossibleValuesParser::new(["within-fold", "pooled"]))]
    pub auc_pooling: String,
}

/// Run `dgmn compare`.
pub fn run(args: Args) -> Result<()> {
    if args.dataset {
        return dataset::run(&args);
    }
    for p in [&args.real, &args.synthetic] {
        if let Ok(dims) = dgmn_io::image_size(p) {
            crate::limits::check_pixels(
                p,
                dims,
                crate::limits::FIT_BYTES_PER_PIXEL,
                "a realism report",
                "compare crops of the images",
            )?;
        }
    }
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
