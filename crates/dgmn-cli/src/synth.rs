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

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use dgmn_io::BitDepth;
use dgmn_synth::manifest::{self, MANIFEST_FILE};
use dgmn_synth::shard::Shard;
use dgmn_synth::{DatasetInfo, Generator, Planner};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::exit::{Interrupted, usage};

mod config;
mod layout;
mod lock;
mod merge;
mod scale;

use config::{build_config, parse_png_compression};
use layout::{Buffers, Layout, Png, prepare_dataset};
use lock::{Role, WriterLock};
use merge::{dataset_identity, merge, part_preamble};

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

/// `e` with what the run kept; "rerun the same command to go on" only when a rerun can get
/// past `e` (`exit::is_resumable`): bad input fails on every rerun.
pub(crate) fn kept(e: anyhow::Error, what: String) -> anyhow::Error {
    if crate::exit::is_resumable(&e) {
        e.context(format!("{what}; rerun the same command to go on"))
    } else {
        e.context(what)
    }
}

/// Refuse to report success when a file this run reports is not there (the directory was
/// removed or moved while the run wrote it).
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
