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
//! manifest.part-K-of-M.csv     the rows of shard K of M
//! ```
//!
//! Resume rule: a sample is complete when both of its PNGs exist under their
//! final names and each is a whole PNG of the dataset's size and bit depth
//! (signature, `IHDR` and the final `IEND` chunk are checked, which catches
//! truncated files). Files are written by `dgmn_io::write_atomic` (a hidden
//! `.<name>.<pid>-<n>.tmp` in the same directory, then a rename), so a killed
//! job leaves at most stray temporaries, which a rerun of the shard that owns
//! them removes. Manifest rows are rebuilt from the deterministic
//! plan, never accumulated, so a resumed run writes the same manifest as an
//! uninterrupted one.

use std::fs;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use dgmn_io::BitDepth;
use dgmn_synth::manifest::{self, MANIFEST_FILE};
use dgmn_synth::shard::Shard;
use dgmn_synth::{Centre, DatasetInfo, Generator, Planner, SynthConfig};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use ndarray::Array2;
use rayon::prelude::*;

mod scale;

/// Arguments of `dgmn synth`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").args(["fits", "params", "merge"]).required(true)))]
pub struct Args {
    /// Fit output directories (each holding the `params.toml` written by
    /// `dgmn fit`); samples are drawn around one of them, chosen per sample.
    #[arg(long, num_args = 1.., value_name = "DIR")]
    fits: Vec<PathBuf>,
    /// A single parameter file (physical units, as `dgmn degrade --params`).
    #[arg(long, value_name = "FILE", conflicts_with = "fits")]
    params: Option<PathBuf>,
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
    /// in the normalised box (uniform in ±jitter·range, clamped to the box).
    #[arg(long, default_value_t = 0.1)]
    jitter: f64,
    /// Droplet shapes to draw from (uniformly), comma separated.
    #[arg(long, value_delimiter = ',', default_value = "round,tail,satellites")]
    shapes: Vec<String>,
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
    /// Image scale of the droplet generator in pixels per micrometre (the
    /// paper's 12–26 µm droplets; default 4 px/µm, 48–104 px at 230×230).
    #[arg(long, value_name = "PX")]
    px_per_um: Option<f64>,
    /// Worker threads (default: all cores). Samples do not depend on it.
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
    let out = args
        .out
        .clone()
        .expect("clap requires --out without --merge");
    let shard = match &args.shard {
        Some(s) if s.trim() == "auto" => {
            let (shard, engine) =
                dgmn_synth::cluster::shard_from_env(&|k| std::env::var(k).ok(), args.shards)?;
            eprintln!("--shard auto: shard {shard} from the {engine}");
            shard
        }
        Some(s) => s.parse::<Shard>()?,
        None => Shard::WHOLE,
    };
    let bit_depth = match args.bit_depth {
        8 => BitDepth::Eight,
        16 => BitDepth::Sixteen,
        b => bail!("--bit-depth {b}: only 8 and 16 are supported"),
    };
    if scale::wanted(&args) {
        return scale::run(&args, &out, shard, bit_depth);
    }
    scale::check_default_layout(&out)?;
    let config = build_config(&args)?;
    let planner = Planner::new(config)?;
    if let Some(i) = args.index
        && i >= planner.config().count
    {
        bail!(
            "--index {i} is outside the dataset (--count {} gives indices 0..{})",
            planner.config().count,
            planner.config().count
        );
    }
    let info = DatasetInfo::new(planner.config().clone(), args.bit_depth);
    prepare_dataset(&out, &info)?;

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let layout = Layout {
        root: out.clone(),
        size: planner.config().size,
        bits: args.bit_depth,
    };

    let count = planner.config().count;
    let wanted: Vec<u64> = match args.index {
        Some(i) => vec![i],
        None => shard.indices(count).collect(),
    };
    pool.install(|| layout.remove_stray_temporaries(&wanted, shard, args.index.is_some()))?;
    let todo: Vec<u64> = if args.index.is_some() {
        wanted.clone()
    } else {
        pool.install(|| {
            wanted
                .par_iter()
                .copied()
                .filter(|&i| !layout.is_complete(i))
                .collect()
        })
    };
    let skipped = wanted.len() - todo.len();

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second handler cannot be installed in one process; ignore that case.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let bar = progress_bar(todo.len() as u64, args.quiet || args.index.is_some());
    if skipped > 0 {
        eprintln!(
            "resuming: {skipped} of {} samples already complete",
            wanted.len()
        );
    }
    let t0 = Instant::now();
    let result: Result<()> = pool.install(|| {
        todo.par_iter().try_for_each_init(
            || Worker::new(&planner),
            |worker, &i| -> Result<()> {
                if stop.load(Ordering::Relaxed) {
                    bail!(Interrupted);
                }
                let worker = worker.as_mut().map_err(|e| anyhow!("{e}"))?;
                worker.sample(&planner, &layout, i, bit_depth)?;
                bar.inc(1);
                Ok(())
            },
        )
    });
    bar.finish_and_clear();
    let elapsed = t0.elapsed().as_secs_f64();
    let done = bar.position();
    if let Err(e) = result {
        if e.is::<Interrupted>() {
            eprintln!(
                "interrupted after {done} new samples; rerun the same command to resume \
                 (complete samples are kept)"
            );
            std::process::exit(130);
        }
        return Err(e);
    }

    if let Some(i) = args.index {
        let plan = planner.plan(i)?;
        println!("{}", planner.manifest_header());
        println!("{}", planner.manifest_row(&plan));
        eprintln!(
            "sample {i} written to {} and {}",
            layout.sharp(i).display(),
            layout.degraded(i).display()
        );
        return Ok(());
    }

    let mut text = planner.manifest_header();
    text.push('\n');
    for i in shard.indices(count) {
        text.push_str(&planner.manifest_row(&planner.plan(i)?));
        text.push('\n');
    }
    let manifest_path = if shard.is_whole() {
        out.join(MANIFEST_FILE)
    } else {
        out.join(manifest::part_file_name(shard))
    };
    dgmn_io::write_atomic(&manifest_path, text.as_bytes())?;
    let rate = if elapsed > 0.0 {
        done as f64 / elapsed
    } else {
        0.0
    };
    eprintln!(
        "{} samples in {} ({} new in {elapsed:.2} s, {rate:.0} pairs/s with {} threads, \
         {skipped} already complete); manifest: {}",
        wanted.len(),
        out.display(),
        done,
        pool.current_num_threads(),
        manifest_path.display()
    );
    if !shard.is_whole() {
        eprintln!(
            "when all {} shards are done: dgmn synth --merge {}",
            shard.m(),
            out.display()
        );
    }
    Ok(())
}

/// One thread's generator and PNG buffers, made once per rayon worker.
struct Worker {
    generator: Generator,
    samples: Vec<u8>,
    sharp_png: Vec<u8>,
    degraded_png: Vec<u8>,
}

impl Worker {
    fn new(planner: &Planner) -> Result<Self> {
        Ok(Worker {
            generator: Generator::new(planner)?,
            samples: Vec::new(),
            sharp_png: Vec::new(),
            degraded_png: Vec::new(),
        })
    }

    /// Generate, encode and write sample `i` (degraded first, sharp last).
    fn sample(
        &mut self,
        planner: &Planner,
        layout: &Layout,
        i: u64,
        depth: BitDepth,
    ) -> Result<()> {
        let plan = planner.plan(i)?;
        let (sharp, degraded): (&Array2<f32>, &Array2<f32>) = self.generator.generate(&plan)?;
        dgmn_io::encode_png_into(sharp, depth, &mut self.samples, &mut self.sharp_png)?;
        dgmn_io::encode_png_into(degraded, depth, &mut self.samples, &mut self.degraded_png)?;
        dgmn_io::write_atomic(layout.degraded(i), &self.degraded_png)?;
        dgmn_io::write_atomic(layout.sharp(i), &self.sharp_png)?;
        Ok(())
    }
}

/// Ctrl-C was pressed: stop taking new samples.
#[derive(Debug)]
struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted")
    }
}

impl std::error::Error for Interrupted {}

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

/// Load the fits (or the single parameter file) and the ranges into a config.
fn build_config(args: &Args) -> Result<SynthConfig> {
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
    config.model = args.model.parse()?;
    config.jitter = args.jitter;
    config.shapes = dgmn_synth::parse_shapes(&args.shapes)?;
    config.ranges = ranges;
    if let Some(px) = args.px_per_um {
        config.droplet.px_per_um = px;
    }
    Ok(config)
}

/// Create the directories and write or check `dataset.toml`.
fn prepare_dataset(out: &Path, info: &DatasetInfo) -> Result<()> {
    for d in [out.to_path_buf(), out.join("sharp"), out.join("degraded")] {
        fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let path = out.join("dataset.toml");
    let ours = info.to_toml()?;
    match fs::read_to_string(&path) {
        Ok(existing) => {
            let theirs = DatasetInfo::from_toml(&existing)
                .with_context(|| format!("{} is malformed", path.display()))?;
            if let Some(diff) = info.differences(&theirs) {
                bail!(
                    "{} was generated with other settings ({diff}); use a new --out directory \
                     or the same settings",
                    out.display()
                );
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            dgmn_io::write_atomic(&path, ours.as_bytes())?;
            Ok(())
        }
        Err(e) => Err(e).with_context(|| format!("cannot read {}", path.display())),
    }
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

    /// Remove temporaries left by a killed run for the samples this run owns.
    fn remove_stray_temporaries(&self, wanted: &[u64], shard: Shard, single: bool) -> Result<()> {
        for sub in ["sharp", "degraded"] {
            let dir = self.root.join(sub);
            for entry in fs::read_dir(&dir).with_context(|| format!("listing {}", dir.display()))? {
                let entry = entry?;
                let name = entry.file_name();
                let Some(name) = name.to_str() else { continue };
                // dgmn-io's temporaries: `.<final name>.<pid>-<n>.tmp`.
                if !dgmn_io::is_temporary_name(name) {
                    continue;
                }
                let Some(idx) = name[1..]
                    .split_once(".png.")
                    .and_then(|(stem, _)| stem.parse::<u64>().ok())
                else {
                    continue;
                };
                let ours = if single {
                    wanted.contains(&idx)
                } else {
                    shard.contains(idx)
                };
                if ours {
                    let p = entry.path();
                    fs::remove_file(&p)
                        .with_context(|| format!("cannot remove stray {}", p.display()))?;
                }
            }
        }
        Ok(())
    }

    fn is_complete(&self, i: u64) -> bool {
        png_is_complete(&self.sharp(i), self.size, self.bits)
            && png_is_complete(&self.degraded(i), self.size, self.bits)
    }
}

/// Whether `path` is a whole grayscale PNG of `size`×`size` and `bits` bits:
/// signature, `IHDR` (width, height, bit depth, colour type 0) and a final
/// `IEND` chunk. Reads 33 + 12 bytes, not the image.
fn png_is_complete(path: &Path, size: usize, bits: u8) -> bool {
    const SIG: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    const IEND: [u8; 12] = [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82];
    let check = || -> std::io::Result<bool> {
        let mut f = fs::File::open(path)?;
        let mut head = [0u8; 33];
        f.read_exact(&mut head)?;
        if head[..8] != SIG || &head[12..16] != b"IHDR" {
            return Ok(false);
        }
        let w = u32::from_be_bytes([head[16], head[17], head[18], head[19]]) as usize;
        let h = u32::from_be_bytes([head[20], head[21], head[22], head[23]]) as usize;
        if w != size || h != size || head[24] != bits || head[25] != 0 {
            return Ok(false);
        }
        let mut tail = [0u8; 12];
        f.seek(SeekFrom::End(-12))?;
        f.read_exact(&mut tail)?;
        Ok(tail == IEND)
    };
    check().unwrap_or(false)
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
    if scale::merge(dir, &info)? {
        return Ok(());
    }
    let mut parts: Vec<(Shard, PathBuf)> = Vec::new();
    for entry in fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
        let entry = entry?;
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
        texts.push((p.display().to_string(), t));
    }
    let count = info.config.count;
    let merged = manifest::merge_parts(&texts, count)?;
    let layout = Layout {
        root: dir.to_path_buf(),
        size: info.config.size,
        bits: info.bit_depth,
    };
    let incomplete: Vec<u64> = (0..count)
        .into_par_iter()
        .filter(|&i| !layout.is_complete(i))
        .collect();
    if !incomplete.is_empty() {
        bail!(
            "{} samples listed in the manifests have missing or incomplete files (first: {}); \
             rerun their shards",
            incomplete.len(),
            incomplete[0]
        );
    }
    let out = dir.join(MANIFEST_FILE);
    dgmn_io::write_atomic(&out, merged.as_bytes())?;
    eprintln!(
        "merged {} parts into {} ({count} samples)",
        parts.len(),
        out.display()
    );
    Ok(())
}
