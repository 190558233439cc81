//! `dgmn synth`: generate a paired (sharp, degraded) dataset on disk.
//!
//! The dataset writer is `dgmn_synth::writer` (the layout, `dataset.toml` and `layout.toml`,
//! locks, resume, WebDataset tar shards, manifests and `--merge`); this module parses the
//! arguments into its `WriteOptions` (`config.rs`), shows its progress as a bar, prints its
//! summary and maps its errors to the exit codes: a stop (`SIGINT`, `SIGTERM`, `SIGHUP`,
//! `crate::signals`) is `exit::Interrupted`, an `--index` outside the dataset of the droplet
//! PNG path is a usage error, and "rerun the same command to go on" is added to what a failed
//! run kept only when a rerun can get past the error (`exit::is_resumable`).

use std::path::PathBuf;

use anyhow::{Result, bail};
use dgmn_io::BitDepth;
use dgmn_synth::CropMode;
use dgmn_synth::shard::Shard;
use dgmn_synth::writer::{
    self, Format, Note, Observer, Png, SampleSource, Unit, WriteError, WriteOptions,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::exit::{Interrupted, usage};

mod config;

use config::{build_config, parse_png_compression};

/// Arguments of `dgmn synth`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").args(["fits", "params", "camera", "merge"]).required(true)))]
pub struct Args {
    /// Fit output directories (each holding the `params.toml` written by
    /// `dgmn fit`); samples are drawn around one of them, chosen per sample.
    #[arg(long, num_args = 1.., value_name = "DIR")]
    fits: Vec<PathBuf>,
    /// A single parameter file (physical units, as `dgmn degrade --params`).
    #[arg(long, value_name = "FILE", conflicts_with = "fits")]
    params: Option<PathBuf>,
    /// A camera model made by `dgmn camera` (its directory, holding `camera.toml`): the
    /// samples show the camera's scenes (its backlight, drop levels, bright spot, rim, drop
    /// shapes, satellites and ligaments) degraded by its photographs' blur, noise and texture.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["fits", "params"])]
    camera: Option<PathBuf>,
    /// The sharp scenes: `camera` (default with --camera and --fits: drawn from the camera
    /// model of the photographs) or `procedural` (the paper's droplets of --shapes; the default
    /// with --params).
    #[arg(long, value_name = "camera|procedural")]
    scene: Option<String>,
    /// Number of samples in the dataset (indices 0..N).
    #[arg(long, default_value_t = 1000)]
    count: u64,
    /// Image size in pixels (square).
    #[arg(long, default_value_t = 230)]
    size: usize,
    /// Degradation model: m1, m2, m3 or dgmn.
    #[arg(long, default_value = "dgmn")]
    model: String,
    /// Jitter of every parameter around the fit, as a fraction of its range
    /// in the normalised box (uniform in ±jitter·range, clamped to the box); default 0.1, and
    /// 0.05 with camera scenes (the photographs already spread the blur).
    #[arg(long, allow_negative_numbers = true)]
    jitter: Option<f64>,
    /// Droplet shapes of procedural scenes to draw from (uniformly), comma separated; default
    /// `round,tail,satellites`. Camera scenes draw the camera's own shapes and refuse it.
    #[arg(long, value_delimiter = ',', value_name = "round,tail,satellites")]
    shapes: Option<Vec<String>>,
    /// Parameter ranges (TOML, the `ParamRanges` of dgmn-degrade) defining the
    /// normalised box the jitter acts in; default: the paper's Table 3.
    #[arg(long, value_name = "FILE")]
    ranges: Option<PathBuf>,
    /// Dataset seed: sample i follows from (seed, i) alone.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Generate only shard K of M (indices i with i mod M = K-1; with
    /// `--format webdataset`, the tar shards t with t mod M = K-1) and write
    /// its manifest part; join the parts with `--merge`. `auto` takes K/M
    /// from a Slurm job array or a Kubernetes Indexed Job (docs/cluster.md).
    #[arg(long, value_name = "K/M|auto")]
    shard: Option<String>,
    /// The number of shards M for `--shard auto` in a Kubernetes Indexed Job
    /// (its `completions`); optional with Slurm, where it must agree.
    #[arg(long, value_name = "M")]
    shards: Option<u32>,
    /// Degrade crops of the sharp images (PNG, JPEG, TIFF; sub-folders
    /// included, colour converted to gray) in DIR instead of generated
    /// droplets: sample i crops image i mod n (n images, sorted by path).
    #[arg(long, value_name = "DIR")]
    sharp_dir: Option<PathBuf>,
    /// Crop window with --sharp-dir: random (seeded per sample) or center.
    #[arg(long, default_value = "random")]
    crop: String,
    /// Output format: png (sharp/ and degraded/ folders) or webdataset (tar
    /// shards of --shard-size samples each).
    #[arg(long, default_value = "png")]
    format: String,
    /// Samples per tar shard with --format webdataset.
    #[arg(long, default_value_t = 1000)]
    shard_size: u64,
    /// Regenerate one sample (overwriting its files) and print its manifest row.
    #[arg(long, value_name = "I", conflicts_with = "shard")]
    index: Option<u64>,
    /// PNG bit depth of both images: 8 or 16.
    #[arg(long, default_value_t = 16)]
    bit_depth: u8,
    /// PNG deflate: auto (noisy 16-bit images stored, the rest fast-deflated), fast, stored (no
    /// compression: the fastest to write and to read, the largest files) or best (smallest,
    /// slowest). The pixels are the same whichever is chosen, so it is not part of the dataset's
    /// identity.
    #[arg(long, default_value = "auto", value_name = "auto|fast|stored|best")]
    png_compression: String,
    /// Image scale of the droplet generator in pixels per micrometre (the
    /// paper's 12–26 µm droplets; default 4 px/µm, 48–104 px at 230×230).
    #[arg(long, value_name = "PX")]
    px_per_um: Option<f64>,
    /// Worker threads (default: all cores; at most 64 per core). Samples do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Join the manifest parts of DATASET into DATASET/manifest.csv.
    #[arg(long, value_name = "DATASET", conflicts_with_all = ["out", "shard", "index"])]
    merge: Option<PathBuf>,
    /// The dataset directory.
    #[arg(long, value_name = "DATASET", required_unless_present = "merge")]
    out: Option<PathBuf>,
}

/// Run `dgmn synth`.
pub fn run(args: Args) -> Result<()> {
    if let Some(dir) = &args.merge {
        let summary = writer::merge(dir, &Cli::new(true)).map_err(cli_error)?;
        crate::note!(
            "merged {} parts into {} ({} samples)",
            summary.parts,
            summary.manifest.display(),
            summary.count
        );
        return Ok(());
    }
    // Before any thread is started (100000 threads took minutes, then overflowed a stack).
    crate::limits::check_threads("--threads", args.threads)?;
    let out = args
        .out
        .clone()
        .expect("clap requires --out without --merge");
    // Handlers first: a signal from here on stops the run with its count, never kills it.
    let stop = crate::signals::stop_flag();
    let shard = match &args.shard {
        Some(s) if s.trim() == "auto" => {
            let (shard, engine) =
                dgmn_synth::cluster::shard_from_env(&|k| std::env::var(k).ok(), args.shards)?;
            crate::note!("--shard auto: shard {shard} from the {engine}");
            shard
        }
        Some(s) => s
            .parse::<Shard>()
            .map_err(|e| usage(format!("--shard: {e}")))?,
        None => Shard::WHOLE,
    };
    let bit_depth = match args.bit_depth {
        8 => BitDepth::Eight,
        16 => BitDepth::Sixteen,
        b => {
            return Err(usage(format!(
                "--bit-depth {b}: only 8 and 16 are supported"
            )));
        }
    };
    let png = Png {
        depth: bit_depth,
        compression: parse_png_compression(&args.png_compression)?,
    };
    // A folder source or tar shards (a `layout.toml`); any --format but png goes this way.
    let scaled = args.sharp_dir.is_some() || args.format != "png";
    let format = match args.format.as_str() {
        "png" => Format::Png,
        "webdataset" | "wds" => Format::WebDataset {
            shard_size: args.shard_size,
        },
        other => bail!("--format must be png or webdataset, got {other:?}"),
    };
    if format != Format::Png && args.shard_size == 0 {
        bail!("--shard-size must be at least 1 sample per tar shard");
    }
    let config = build_config(&args)?;
    let source = match &args.sharp_dir {
        None => SampleSource::Droplets,
        Some(dir) => {
            let crop: CropMode = args.crop.parse()?;
            SampleSource::Folder {
                dir: dir.clone(),
                crop,
            }
        }
    };
    let options = WriteOptions {
        out: out.clone(),
        config,
        source,
        format,
        shard,
        index: args.index,
        png,
        threads: args.threads,
    };
    let observer = Cli::new(args.quiet || args.index.is_some());
    let summary = match writer::write(&options, &stop, &observer) {
        Ok(s) => s,
        Err(WriteError::IndexOutside { index, count }) if !scaled => {
            return Err(usage(WriteError::IndexOutside { index, count }));
        }
        Err(e) => return Err(cli_error(e)),
    };
    if let Some(i) = args.index {
        let (header, row) = summary.row.as_ref().expect("--index returns its row");
        crate::outln!("{header}")?;
        crate::outln!("{row}")?;
        if !scaled {
            crate::note!(
                "sample {i} written to {} and {}",
                summary.files[0].display(),
                summary.files[1].display()
            );
        }
        return Ok(());
    }
    let manifest_path = summary
        .manifest
        .as_ref()
        .expect("a run without --index writes a manifest");
    let (done, skipped, elapsed) = (summary.written, summary.skipped, summary.elapsed);
    if scaled {
        crate::note!(
            "{} samples in {} ({done} {} written in {elapsed:.2} s, {skipped} already complete); \
             manifest: {}",
            summary.samples,
            out.display(),
            summary.unit,
            manifest_path.display()
        );
    } else {
        let rate = if elapsed > 0.0 {
            done as f64 / elapsed
        } else {
            0.0
        };
        crate::note!(
            "{} samples in {} ({done} new in {elapsed:.2} s, {rate:.0} pairs/s with {} threads, \
             {skipped} already complete); manifest: {}",
            summary.samples,
            out.display(),
            summary.threads,
            manifest_path.display()
        );
    }
    if !shard.is_whole() {
        crate::note!(
            "when all {} shards are done: dgmn synth --merge {}",
            shard.m(),
            out.display()
        );
    }
    Ok(())
}

/// The writer's error for `main`: a stop is [`Interrupted`] (exit 128 + the signal); what a
/// failed run kept is said, with "rerun the same command to go on" only when a rerun can get
/// past the error (`exit::is_resumable`): bad input fails on every rerun.
fn cli_error(e: WriteError) -> anyhow::Error {
    match e {
        WriteError::Stopped(s) => Interrupted::new(s.to_string()).into(),
        WriteError::Partial { kept, source } => {
            let e = anyhow::Error::from(*source);
            if crate::exit::is_resumable(&e) {
                e.context(format!("{kept}; rerun the same command to go on"))
            } else {
                e.context(kept)
            }
        }
        e => e.into(),
    }
}

/// The progress bar and the notes of a run.
struct Cli {
    bar: ProgressBar,
    hidden: bool,
}

impl Cli {
    fn new(hidden: bool) -> Self {
        Cli {
            bar: ProgressBar::hidden(),
            hidden,
        }
    }
}

impl Observer for Cli {
    fn start(&self, total: u64, _unit: Unit) {
        self.bar.reset();
        self.bar.set_length(total);
        self.bar.set_draw_target(if self.hidden {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        });
        self.bar.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} pairs  {per_sec}  elapsed {elapsed}  left {eta}",
            )
            .expect("valid template"),
        );
    }

    fn advance(&self) {
        self.bar.inc(1);
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }

    fn note(&self, note: &Note) {
        crate::note!("{note}");
    }
}
