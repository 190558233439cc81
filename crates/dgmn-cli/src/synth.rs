//! `dgmn synth`: generate a paired (sharp, degraded) dataset on disk.
//!
//! The sample content comes from `dgmn-synth` (no I/O there); this module
//! owns the directories, the atomic writes, resume, shards, the manifest
//! files, `--merge` and the progress bar.
//!
//! Layout of `DATASET/`:
//!
//! ```text
//! dataset.toml                 generator settings and version (checked on every rerun)
//! sharp/000123.png             the ideal image of sample 123
//! degraded/000123.png          its DGMN degradation
//! manifest.csv                 one row per sample (whole runs, or after --merge)
//! manifest.part-K-of-M.csv     the rows of shard K of M, after a `# dgmn-synth dataset ID` line
//! .lock, .lock-shard-K-of-M    one writer per dataset or shard (`lock`), no data
//! ```
//!
//! Writers: a whole run, `--index` and `--merge` hold `.lock` exclusively, a shard holds it
//! shared and its `.lock-shard-K-of-M` exclusively; a second writer is refused at once.
//! `dataset.toml`, `layout.toml` and the folders are created or checked under `.lock-setup`,
//! so shards may start together in any order. Before reporting success a run checks that the
//! files it reports exist. A manifest part carries the dataset's identity (a hash of
//! `dataset.toml` and `layout.toml`); `--merge` refuses a part of another dataset.
//!
//! Identity: a rerun checks `dataset.toml` against its settings and
//! refuses other settings; samples without a `dataset.toml` are refused
//! (`dgmn_synth::DatasetInfo::check_identity`).
//!
//! Resume rule: a sample is complete when both of its PNGs exist under their
//! final names and each passes `dgmn_synth::verify::check_sample_png`: every
//! byte is read and every chunk CRC checked, the header is the dataset's size
//! and bit depth. Files are written by `dgmn_io::write_atomic` (a hidden
//! `.<name>.<pid>-<n>.tmp` in the same directory, then a rename), so a killed
//! job leaves at most stray temporaries, which a rerun of the shard that owns
//! them removes (its locks keep every live writer of them away). `SIGINT`, `SIGTERM` and
//! `SIGHUP` stop the run after the samples being written (`crate::signals`). Manifest rows are rebuilt from the deterministic
//! plan, never accumulated, so a resumed run writes the same manifest as an
//! uninterrupted one.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use dgmn_io::{BitDepth, PngCompression};
use dgmn_synth::manifest::{self, MANIFEST_FILE};
use dgmn_synth::shard::Shard;
use dgmn_synth::{Centre, DatasetInfo, Generator, Identity, Planner, SynthConfig};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use ndarray::Array2;
use rayon::prelude::*;

use crate::exit::{Interrupted, usage};

mod lock;
mod scale;

use lock::{Role, WriterLock};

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
        return merge(dir);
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
    if scale::wanted(&args) {
        return scale::run(&args, &out, shard, png, &stop);
    }
    let config = build_config(&args)?;
    let planner = Planner::new(config)?;
    if let Some(i) = args.index
        && i >= planner.config().count
    {
        return Err(usage(format!(
            "--index {i} is outside the dataset (--count {} gives indices 0..{})",
            planner.config().count,
            planner.config().count
        )));
    }
    // Plan one renderer before touching the directory: kernels too large
    // for the image or for memory are refused here, not in the workers.
    Generator::new(&planner)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let info = DatasetInfo::new(planner.config().clone(), args.bit_depth);
    let layout = Layout {
        root: out.clone(),
        size: planner.config().size,
        bits: args.bit_depth,
    };
    let role = role_of(shard, args.index);
    let lock = WriterLock::acquire(&out, role)?;
    lock::setup(&out, role, || {
        remove_stray_shared(&out, &lock)?;
        scale::check_default_layout(&out)?;
        prepare_dataset(&layout, &info, true)
    })?;
    let identity = dataset_identity(&out)?;

    let count = planner.config().count;
    let single = args.index;
    layout.remove_stray_temporaries(role, &lock)?;
    let wanted = match single {
        Some(_) => 1,
        None => shard.len(count),
    };
    let todo: Vec<u64> = match single {
        Some(i) => vec![i],
        None => pool.install(|| {
            let owned: Vec<u64> = shard.indices(count).collect();
            owned
                .par_iter()
                .copied()
                .filter(|&i| !layout.is_complete(i))
                .collect()
        }),
    };
    let skipped = wanted - todo.len() as u64;

    let bar = progress_bar(todo.len() as u64, args.quiet || single.is_some());
    if skipped > 0 {
        crate::note!(
            "resuming: {skipped} of {wanted} samples already complete (every byte of their \
             files checked)"
        );
    }
    let t0 = Instant::now();
    let outcome = pool.install(|| {
        dgmn_synth::run_samples(
            &planner,
            &todo,
            &stop,
            Buffers::default,
            |buf, plan, sharp, degraded| -> Result<()> {
                buf.write(&layout, plan.index, sharp, degraded, png)?;
                bar.inc(1);
                Ok(())
            },
        )
    });
    bar.finish_and_clear();
    let elapsed = t0.elapsed().as_secs_f64();
    let report = match outcome {
        Ok(r) => r,
        Err(f) => {
            return Err(kept(
                f.error,
                format!(
                    "{} new samples were finished and are kept ({skipped} were already complete)",
                    f.written
                ),
            ));
        }
    };
    let done = report.written;
    if report.stopped {
        return Err(Interrupted::new(format!(
            "{done} new samples written in this run ({} of {wanted} complete, {} to go); rerun \
             the same command to resume (complete samples are kept)",
            skipped + done,
            wanted - skipped - done
        ))
        .into());
    }

    if let Some(i) = single {
        check_written(&out, [layout.sharp(i), layout.degraded(i)])?;
        let plan = planner.plan(i)?;
        crate::outln!("{}", planner.manifest_header())?;
        crate::outln!("{}", planner.manifest_row(&plan))?;
        crate::note!(
            "sample {i} written to {} and {}",
            layout.sharp(i).display(),
            layout.degraded(i).display()
        );
        return Ok(());
    }

    let manifest_path = if shard.is_whole() {
        out.join(MANIFEST_FILE)
    } else {
        out.join(manifest::part_file_name(shard))
    };
    // Streamed: a large dataset's manifest is not built in memory.
    let mut file = dgmn_io::AtomicFile::create(&manifest_path)?;
    let mut text = part_preamble(shard, &identity);
    text.push_str(&planner.manifest_header());
    text.push('\n');
    for i in shard.indices(count) {
        text.push_str(&planner.manifest_row(&planner.plan(i)?));
        text.push('\n');
        if text.len() > 1 << 20 {
            file.write_all(text.as_bytes())?;
            text.clear();
        }
    }
    file.write_all(text.as_bytes())?;
    file.commit()?;
    check_written(
        &out,
        [out.join("dataset.toml"), manifest_path.clone()]
            .into_iter()
            .chain(
                shard
                    .indices(count)
                    .flat_map(|i| [layout.sharp(i), layout.degraded(i)]),
            ),
    )?;
    let rate = if elapsed > 0.0 {
        done as f64 / elapsed
    } else {
        0.0
    };
    crate::note!(
        "{wanted} samples in {} ({done} new in {elapsed:.2} s, {rate:.0} pairs/s with {} threads, \
         {skipped} already complete); manifest: {}",
        out.display(),
        pool.current_num_threads(),
        manifest_path.display()
    );
    if !shard.is_whole() {
        crate::note!(
            "when all {} shards are done: dgmn synth --merge {}",
            shard.m(),
            out.display()
        );
    }
    Ok(())
}

/// How the images of a dataset are encoded.
#[derive(Debug, Clone, Copy)]
pub(super) struct Png {
    depth: BitDepth,
    compression: PngCompression,
}

impl Png {
    /// One image's PNG bytes.
    pub(super) fn encode(&self, img: &Array2<f32>) -> Result<Vec<u8>> {
        let (mut samples, mut out) = (Vec::new(), Vec::new());
        dgmn_io::encode_png_with(img, self.depth, self.compression, &mut samples, &mut out)?;
        Ok(out)
    }
}

/// `--png-compression`'s value.
fn parse_png_compression(s: &str) -> Result<PngCompression> {
    Ok(match s {
        "auto" => PngCompression::Auto,
        "fast" => PngCompression::Fast,
        "stored" => PngCompression::Stored,
        "best" => PngCompression::Best,
        other => {
            return Err(usage(format!(
                "--png-compression {other:?}: auto, fast, stored or best"
            )));
        }
    })
}

/// One worker's PNG buffers.
#[derive(Default)]
struct Buffers {
    samples: Vec<u8>,
    sharp_png: Vec<u8>,
    degraded_png: Vec<u8>,
}

impl Buffers {
    /// Encode and write sample `i` (degraded first, sharp last).
    fn write(
        &mut self,
        layout: &Layout,
        i: u64,
        sharp: &Array2<f32>,
        degraded: &Array2<f32>,
        png: Png,
    ) -> Result<()> {
        let Png { depth, compression } = png;
        let samples = &mut self.samples;
        dgmn_io::encode_png_with(sharp, depth, compression, samples, &mut self.sharp_png)?;
        dgmn_io::encode_png_with(
            degraded,
            depth,
            compression,
            samples,
            &mut self.degraded_png,
        )?;
        dgmn_io::write_atomic(layout.degraded(i), &self.degraded_png)?;
        dgmn_io::write_atomic(layout.sharp(i), &self.sharp_png)?;
        Ok(())
    }
}

fn progress_bar(len: u64, hidden: bool) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(
        Some(len),
        if hidden {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} pairs  {per_sec}  elapsed {elapsed}  left {eta}",
        )
        .expect("valid template"),
    );
    bar
}

/// Load the fits (or the single parameter file, or the camera) and the ranges into a config.
fn build_config(args: &Args) -> Result<SynthConfig> {
    let scene = match args.scene.as_deref().map(str::trim) {
        None => {
            if args.params.is_some() {
                "procedural"
            } else {
                "camera"
            }
        }
        Some(s @ ("camera" | "procedural")) => s,
        Some(other) => {
            return Err(usage(format!("--scene {other:?}: camera or procedural")));
        }
    };
    if scene == "camera" && args.params.is_some() {
        return Err(usage(
            "--scene camera needs --camera DIR or --fits DIR...: a parameter file has no scene"
                .to_string(),
        ));
    }
    if scene == "procedural" && args.camera.is_some() {
        return Err(usage(
            "--scene procedural cannot be used with --camera (give the fits with --fits)"
                .to_string(),
        ));
    }
    if scene == "camera" && args.shapes.is_some() {
        return Err(usage(
            "--shapes chooses procedural droplets: camera scenes draw the camera's own drop \
             shapes (add --scene procedural to use --shapes with --fits)"
                .to_string(),
        ));
    }
    if scene == "camera" {
        let camera = match &args.camera {
            Some(dir) => dgmn_synth::load_camera(dir)?,
            None => dgmn_synth::camera_of_fits(&args.fits)?,
        };
        let mut config = SynthConfig::for_camera(camera);
        if let Some(p) = &args.ranges {
            let text = fs::read_to_string(p)
                .with_context(|| format!("cannot read the ranges file {}", p.display()))?;
            config.ranges = dgmn_synth::parse_ranges(&text)
                .with_context(|| format!("ranges file {} is malformed", p.display()))?;
        }
        config.seed = args.seed;
        config.count = args.count;
        config.size = args.size;
        let model: dgmn_degrade::Model = args
            .model
            .parse()
            .map_err(|e| usage(format!("--model: {e}")))?;
        if model != config.model {
            return Err(usage(format!(
                "--model {model}: the camera's photographs were fitted with {}",
                config.model
            )));
        }
        if let Some(j) = args.jitter {
            config.jitter = j;
        }
        return Ok(config);
    }
    let mut centres = Vec::new();
    let mut recorded: Vec<Option<dgmn_degrade::ParamRanges>> = Vec::new();
    if let Some(p) = &args.params {
        let text = fs::read_to_string(p)
            .with_context(|| format!("cannot read the parameter file {}", p.display()))?;
        let file = dgmn_synth::parse_params(&text)
            .with_context(|| format!("parameter file {} is malformed", p.display()))?;
        recorded.push(file.ranges);
        centres.push(Centre {
            name: p.display().to_string(),
            params: file.params,
            noise: file.noise,
        });
    }
    for dir in &args.fits {
        if !dir.is_dir() {
            bail!(
                "fit directory {} does not exist or is not a directory",
                dir.display()
            );
        }
        let p = dir.join("params.toml");
        let text = fs::read_to_string(&p).with_context(|| {
            format!(
                "unreadable fit directory {}: cannot read {} (is it the --out of `dgmn fit`?)",
                dir.display(),
                p.display()
            )
        })?;
        let file = dgmn_synth::parse_params(&text)
            .with_context(|| format!("fit {}: params.toml is malformed", dir.display()))?;
        // A fit's params.toml must be the one its set lists (not left by another fit).
        dgmn_io::check_fit_set(dir, &["params.toml"])?;
        recorded.push(file.ranges);
        centres.push(Centre {
            name: dir.display().to_string(),
            params: file.params,
            noise: file.noise,
        });
    }
    let ranges = match &args.ranges {
        Some(p) => {
            let text = fs::read_to_string(p)
                .with_context(|| format!("cannot read the ranges file {}", p.display()))?;
            dgmn_synth::parse_ranges(&text)
                .with_context(|| format!("ranges file {} is malformed", p.display()))?
        }
        // The fits' own ranges (a camera fit records them), joined; Table 3 for files that
        // record none.
        None if recorded.iter().any(Option::is_some) => recorded
            .iter()
            .map(|r| r.unwrap_or_else(dgmn_degrade::ParamRanges::table3))
            .reduce(|a, b| a.hull(&b))
            .unwrap_or_else(dgmn_degrade::ParamRanges::table3),
        None => dgmn_degrade::ParamRanges::table3(),
    };
    let mut config = SynthConfig::new(centres);
    config.seed = args.seed;
    config.count = args.count;
    config.size = args.size;
    config.model = args
        .model
        .parse()
        .map_err(|e| usage(format!("--model: {e}")))?;
    config.jitter = args.jitter.unwrap_or(0.1);
    if let Some(shapes) = &args.shapes {
        config.shapes = dgmn_synth::parse_shapes(shapes).map_err(usage)?;
    }
    config.ranges = ranges;
    if let Some(px) = args.px_per_um {
        config.droplet.px_per_um = px;
    }
    Ok(config)
}

/// The locks a run of `shard` (or of sample `index`) takes.
fn role_of(shard: Shard, index: Option<u64>) -> Role {
    if index.is_some() || shard.is_whole() {
        Role::Whole
    } else {
        Role::Shard(shard)
    }
}

/// Remove stray temporaries of the shared files (`dataset.toml`, `layout.toml`); called with
/// the setup lock held, which every writer of them holds.
fn remove_stray_shared(out: &Path, lock: &WriterLock) -> Result<()> {
    lock::remove_stray(out, lock.held(), |t| {
        t == "dataset.toml" || t == scale::LAYOUT_FILE
    })?;
    Ok(())
}

/// The first line of a manifest part: the identity of its dataset ([`dataset_identity`]),
/// checked by `--merge`. Whole manifests have none.
const IDENTITY_PREFIX: &str = "# dgmn-synth dataset ";

/// The preamble of the manifest of `shard`: the identity line for a part, nothing for a
/// whole manifest.
fn part_preamble(shard: Shard, identity: &str) -> String {
    if shard.is_whole() {
        String::new()
    } else {
        format!("{IDENTITY_PREFIX}{identity}\n")
    }
}

/// The identity of the dataset in `dir`: a 64-bit FNV-1a hash of its `dataset.toml` and
/// `layout.toml` bytes (16 hex digits). Every shard of one dataset reads the same files, so
/// their parts carry the same identity; a part of another seed or other settings does not.
fn dataset_identity(dir: &Path) -> Result<String> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for name in ["dataset.toml", scale::LAYOUT_FILE] {
        let path = dir.join(name);
        let bytes = match fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && name != "dataset.toml" => {
                Vec::new()
            }
            Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
        };
        for b in bytes.iter().chain(b"\0") {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    Ok(format!("{h:016x}"))
}

/// Refuse to report success when a file this run reports is not there (the directory was
/// removed or moved while the run wrote it).
/// `e` with what the run kept; "rerun the same command to go on" only when a rerun can get
/// past `e` (`exit::is_resumable`): bad input fails on every rerun.
pub(crate) fn kept(e: anyhow::Error, what: String) -> anyhow::Error {
    if crate::exit::is_resumable(&e) {
        e.context(format!("{what}; rerun the same command to go on"))
    } else {
        e.context(what)
    }
}

fn check_written(out: &Path, files: impl IntoIterator<Item = PathBuf>) -> Result<()> {
    let mut missing = files.into_iter().filter(|p| !p.is_file());
    if let Some(first) = missing.next() {
        let more = missing.count();
        bail!(
            "{} lost files while this run wrote it: {} {}is missing (was the directory removed \
             or moved?); rerun the same command to write them again",
            out.display(),
            first.display(),
            if more > 0 {
                format!("and {more} more ")
            } else {
                String::new()
            }
        );
    }
    Ok(())
}

/// Create the directories (the PNG folders when `png_dirs`) and write or check
/// `dataset.toml`. Called with the setup lock held ([`lock::setup`]).
fn prepare_dataset(layout: &Layout, info: &DatasetInfo, png_dirs: bool) -> Result<Identity> {
    let out = &layout.root;
    let path = out.join("dataset.toml");
    let existing = match fs::read_to_string(&path) {
        Ok(t) => Some(t),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", path.display())),
    };
    let files = if existing.is_none() {
        layout.count_dataset_files()?
    } else {
        0
    };
    let identity = info.check_identity(&out.display().to_string(), existing.as_deref(), files)?;
    let mut dirs = vec![out.to_path_buf()];
    if png_dirs {
        dirs.extend([out.join("sharp"), out.join("degraded")]);
    }
    for d in dirs {
        fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    if identity == Identity::New {
        dgmn_io::write_atomic(&path, info.to_toml()?.as_bytes())?;
    }
    Ok(identity)
}

/// Where the files of a dataset live, and how complete ones are recognised.
struct Layout {
    root: PathBuf,
    size: usize,
    bits: u8,
}

impl Layout {
    fn sharp(&self, i: u64) -> PathBuf {
        self.root.join("sharp").join(dgmn_synth::file_name(i))
    }

    fn degraded(&self, i: u64) -> PathBuf {
        self.root.join("degraded").join(dgmn_synth::file_name(i))
    }

    /// Sample images and manifests already in the directory (for the
    /// identity check when `dataset.toml` is missing).
    fn count_dataset_files(&self) -> Result<u64> {
        let mut n = 0u64;
        for (dir, ext) in [
            (self.root.clone(), ".csv"),
            (self.root.join("sharp"), ".png"),
            (self.root.join("degraded"), ".png"),
        ] {
            let entries = match fs::read_dir(&dir) {
                Ok(e) => e,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(e).with_context(|| format!("listing {}", dir.display())),
            };
            for entry in entries {
                let entry = entry.with_context(|| format!("listing {}", dir.display()))?;
                if let Some(name) = entry.file_name().to_str()
                    && !dgmn_io::is_temporary_name(name)
                    && ((ext == ".png" && name.ends_with(".png"))
                        || (ext == ".csv"
                            && name.starts_with("manifest")
                            && name.ends_with(".csv"))
                        || (ext == ".csv" && name.starts_with("shard-") && name.ends_with(".tar")))
                {
                    n += 1;
                }
            }
        }
        Ok(n)
    }

    /// Remove the temporaries left by a killed or stopped writer of what `role` owns: a whole
    /// run (or `--index`) owns every file, shard `K/M` its samples and its manifest part.
    /// Only files under the locks this run holds are owned, so no live writer's temporary is
    /// touched ([`lock::remove_stray`]).
    fn remove_stray_temporaries(&self, role: Role, lock: &WriterLock) -> Result<()> {
        let owns_sample = |target: &str| match role {
            Role::Shard(s) => target
                .strip_suffix(".png")
                .and_then(|stem| stem.parse::<u64>().ok())
                .is_some_and(|i| s.contains(i)),
            Role::Whole | Role::Merge => true,
        };
        for sub in ["sharp", "degraded"] {
            lock::remove_stray(&self.root.join(sub), lock.held(), owns_sample)?;
        }
        let part = match role {
            Role::Shard(s) => Some(manifest::part_file_name(s)),
            Role::Whole | Role::Merge => None,
        };
        lock::remove_stray(&self.root, lock.held(), |target| match &part {
            Some(p) => target == p,
            None => target != "dataset.toml" && target != scale::LAYOUT_FILE,
        })?;
        Ok(())
    }

    /// Whether sample `i` may be kept: both files pass
    /// [`dgmn_synth::verify::check_sample_png`] (every byte read, every chunk
    /// CRC checked).
    fn is_complete(&self, i: u64) -> bool {
        self.file_ok(&self.degraded(i)) && self.file_ok(&self.sharp(i))
    }

    fn file_ok(&self, path: &Path) -> bool {
        match fs::read(path) {
            Ok(bytes) => dgmn_synth::verify::check_sample_png(
                &path.display().to_string(),
                &bytes,
                self.size,
                self.bits,
            )
            .is_ok(),
            Err(_) => false,
        }
    }
}

/// `dgmn synth --merge DATASET`.
fn merge(dir: &Path) -> Result<()> {
    let info_path = dir.join("dataset.toml");
    let text = fs::read_to_string(&info_path).with_context(|| {
        format!(
            "cannot read {} (is {} a dataset made by `dgmn synth`?)",
            info_path.display(),
            dir.display()
        )
    })?;
    let info = DatasetInfo::from_toml(&text)
        .with_context(|| format!("{} is malformed", info_path.display()))?;
    let lock = WriterLock::acquire(dir, Role::Merge)?;
    lock::remove_stray(dir, lock.held(), |t| t == MANIFEST_FILE)?;
    let identity = dataset_identity(dir)?;
    let texts = read_parts(dir, &identity)?;
    let count = info.config.count;
    let merged = manifest::merge_parts(&texts, count)?;
    let incomplete = match scale::merge_incomplete(dir, &info, &merged)? {
        Some(v) => v,
        None => {
            let layout = Layout {
                root: dir.to_path_buf(),
                size: info.config.size,
                bits: info.bit_depth,
            };
            (0..count)
                .into_par_iter()
                .filter(|&i| !layout.is_complete(i))
                .map(|i| format!("sample {i}"))
                .collect()
        }
    };
    if !incomplete.is_empty() {
        bail!(
            "{} listed in the manifests {} missing or incomplete (first: {}); rerun their shards",
            if incomplete.len() == 1 {
                "1 item".to_string()
            } else {
                format!("{} items", incomplete.len())
            },
            if incomplete.len() == 1 { "is" } else { "are" },
            incomplete[0]
        );
    }
    let out = dir.join(MANIFEST_FILE);
    dgmn_io::write_atomic(&out, merged.as_bytes())?;
    check_written(dir, [out.clone()])?;
    crate::note!(
        "merged {} parts into {} ({count} samples)",
        texts.len(),
        out.display()
    );
    Ok(())
}

/// The manifest parts of `dir` (`(path, CSV text)`, their identity lines removed), every shard
/// of one count present, each of the dataset `identity`; a part of another dataset is
/// refused by name.
fn read_parts(dir: &Path, identity: &str) -> Result<Vec<(String, String)>> {
    let mut parts: Vec<(Shard, PathBuf)> = Vec::new();
    for entry in fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
        let entry = entry.with_context(|| format!("listing {}", dir.display()))?;
        if let Some(s) = entry
            .file_name()
            .to_str()
            .and_then(manifest::parse_part_file_name)
        {
            parts.push((s, entry.path()));
        }
    }
    if parts.is_empty() {
        bail!(
            "no manifest parts (manifest.part-K-of-M.csv) in {}",
            dir.display()
        );
    }
    parts.sort_by_key(|(s, _)| (s.m(), s.k()));
    let m = parts[0].0.m();
    if let Some((s, _)) = parts.iter().find(|(s, _)| s.m() != m) {
        bail!(
            "manifest parts of different shard counts in {} ({}/{m} and {s}); \
             remove the stale ones",
            dir.display(),
            parts[0].0.k()
        );
    }
    let missing: Vec<String> = (1..=m)
        .filter(|k| !parts.iter().any(|(s, _)| s.k() == *k))
        .map(|k| format!("{k}/{m}"))
        .collect();
    if !missing.is_empty() {
        bail!(
            "shards {} have not written their manifest parts yet",
            missing.join(", ")
        );
    }
    let mut texts = Vec::new();
    for (_, p) in &parts {
        let t = fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        let (first, rest) = t.split_once('\n').unwrap_or((t.as_str(), ""));
        match first.strip_prefix(IDENTITY_PREFIX) {
            Some(id) if id.trim() == identity => {}
            Some(id) => bail!(
                "{} belongs to another dataset (identity {}, while {}'s dataset.toml and \
                 layout.toml give {identity}: another seed or other settings); it is not merged. \
                 Remove it and rerun its shard with this dataset's settings",
                p.display(),
                id.trim(),
                dir.display()
            ),
            None => bail!(
                "{} records no dataset identity (a part of another dataset, or written by an \
                 older dgmn); rerun its shard to write it again, then merge",
                p.display()
            ),
        }
        texts.push((p.display().to_string(), rest.to_string()));
    }
    Ok(texts)
}
