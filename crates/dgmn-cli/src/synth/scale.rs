//! `dgmn synth` at scale: degraded crops of a folder of sharp images
//! (`--sharp-dir`), WebDataset tar shards (`--format webdataset`), and the
//! merge of their manifest parts. The droplet PNG layout stays in the
//! parent module; this one adds sources and formats around it.
//!
//! `DATASET/layout.toml` records what is not in `dataset.toml`: the format
//! (`png` or `webdataset` with its `shard_size`) and, for folder datasets,
//! the crop mode and the source images (name and size). It is written on the
//! first run and checked on every rerun, so a resumed job never mixes
//! layouts or source folders. A dataset without it is a droplet PNG dataset.
//!
//! WebDataset: tar shard `t` (`shard-000000.tar`, …) holds samples
//! `t·N .. (t+1)·N` (N = `--shard-size`) as `NNNNNN.sharp.png`,
//! `NNNNNN.degraded.png` and `NNNNNN.json` (the manifest row as an object),
//! in index order, with fixed headers (mode 0644, mtime 0, uid/gid 0), so
//! the bytes depend only on the samples. Each shard is written to a hidden
//! temporary and renamed when whole; on a rerun a shard is kept only if its member list,
//! every header checksum, every PNG's chunk CRCs, every JSON member (byte for byte its
//! regenerated manifest row) and its end-of-archive blocks (and nothing after them) check
//! out; any other is redone, and the run says which check failed. With `--shard K/M` machine `K`
//! writes the tar shards `t` with `t mod M = K − 1`.
//!
//! Resume and interruption follow the parent module's rules: a kept PNG
//! passes `dgmn_synth::verify::check_sample_png` (every chunk CRC), a kept
//! tar shard passes the checks above; Ctrl-C, `SIGTERM` and `SIGHUP` stop taking new samples
//! (a tar shard being written is dropped between two batches and its temporary removed),
//! exit 128 + the signal and say how many were finished.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use dgmn_synth::manifest::{self, MANIFEST_FILE};
use dgmn_synth::shard::Shard;
use dgmn_synth::{
    CropMode, DatasetInfo, FolderGenerator, FolderPlanner, Generator, Planner, SourceImage,
};
use ndarray::{Array2, Axis};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::lock::{self, WriterLock};
use super::{Args, Layout};
use crate::exit::Interrupted;

/// The extra layout record of a dataset.
pub(super) const LAYOUT_FILE: &str = "layout.toml";

/// Samples rendered in parallel before they are appended to a tar shard.
const BATCH: usize = 64;

/// `layout.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LayoutInfo {
    /// `png` or `webdataset`.
    pub format: String,
    /// Samples per tar shard (webdataset only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard_size: Option<u64>,
    /// The folder source (only with `--sharp-dir`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub folder: Option<FolderInfo>,
}

/// The folder part of `layout.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FolderInfo {
    /// `random` or `center`.
    pub crop: CropMode,
    /// The source images in sample order.
    pub sources: Vec<SourceImage>,
}

/// Where samples come from.
enum Source {
    Droplets(Planner),
    Folder {
        planner: FolderPlanner,
        root: PathBuf,
    },
}

impl Source {
    fn count(&self) -> u64 {
        match self {
            Source::Droplets(p) => p.config().count,
            Source::Folder { planner, .. } => planner.config().count,
        }
    }

    fn header(&self) -> String {
        match self {
            Source::Droplets(p) => p.manifest_header(),
            Source::Folder { planner, .. } => planner.manifest_header(),
        }
    }

    fn row(&self, i: u64) -> Result<String> {
        Ok(match self {
            Source::Droplets(p) => p.manifest_row(&p.plan(i)?),
            Source::Folder { planner, .. } => planner.manifest_row(&planner.plan(i)?),
        })
    }
}

/// One thread's generator.
enum Gen {
    Droplets(Generator),
    Folder(FolderGenerator),
}

impl Gen {
    fn new(src: &Source) -> Result<Self> {
        Ok(match src {
            Source::Droplets(p) => Gen::Droplets(Generator::new(p)?),
            Source::Folder { planner, .. } => Gen::Folder(FolderGenerator::new(planner)?),
        })
    }

    /// `(sharp, degraded)` of sample `i`.
    fn render(&mut self, src: &Source, i: u64) -> Result<(Array2<f32>, Array2<f32>)> {
        match (self, src) {
            (Gen::Droplets(g), Source::Droplets(p)) => {
                let (s, d) = g.generate(&p.plan(i)?)?;
                Ok((s.clone(), d.clone()))
            }
            (Gen::Folder(g), Source::Folder { planner, root }) => {
                let plan = planner.plan(i)?;
                let path = root.join(&planner.sources()[plan.source].name);
                let img = dgmn_io::read_gray(&path)
                    .with_context(|| format!("sample {i}: reading its sharp image"))?;
                let (s, d) = g.generate(planner, &plan, img.view().insert_axis(Axis(0)))?;
                Ok((s.index_axis_move(Axis(0), 0), d.index_axis_move(Axis(0), 0)))
            }
            _ => unreachable!("a generator is made for its own source"),
        }
    }
}

/// A pool of per-thread generators (rayon tasks take one and give it back).
struct Pool<'a> {
    src: &'a Source,
    free: Mutex<Vec<Gen>>,
}

impl Pool<'_> {
    fn render(&self, i: u64) -> Result<(Array2<f32>, Array2<f32>)> {
        let taken = self.free.lock().map(|mut v| v.pop()).unwrap_or(None);
        let mut g = match taken {
            Some(g) => g,
            None => Gen::new(self.src)?,
        };
        let r = g.render(self.src, i);
        if let Ok(mut v) = self.free.lock() {
            v.push(g);
        }
        r
    }
}

/// Whether `args` need this module (a folder source or a non-PNG format).
pub(super) fn wanted(args: &Args) -> bool {
    args.sharp_dir.is_some() || args.format != "png"
}

fn read_layout(dir: &Path) -> Result<Option<LayoutInfo>> {
    let path = dir.join(LAYOUT_FILE);
    match fs::read_to_string(&path) {
        Ok(t) => {
            Ok(Some(toml::from_str(&t).with_context(|| {
                format!("{} is malformed", path.display())
            })?))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("cannot read {}", path.display())),
    }
}

/// Refuse to resume a dataset of another layout with the droplet PNG path.
pub(super) fn check_default_layout(out: &Path) -> Result<()> {
    if let Some(l) = read_layout(out)? {
        bail!(
            "{} is a {}{} dataset ({}); rerun it with the same --format/--sharp-dir, or use a \
             new --out directory",
            out.display(),
            l.format,
            if l.folder.is_some() {
                " sharp-folder"
            } else {
                ""
            },
            LAYOUT_FILE
        );
    }
    Ok(())
}

/// `dgmn synth` with `--sharp-dir` and/or `--format webdataset`.
pub(super) fn run(
    args: &Args,
    out: &Path,
    shard: Shard,
    png: super::Png,
    stop: &AtomicBool,
) -> Result<()> {
    let webdataset = match args.format.as_str() {
        "png" => false,
        "webdataset" | "wds" => true,
        other => bail!("--format must be png or webdataset, got {other:?}"),
    };
    if webdataset && args.shard_size == 0 {
        bail!("--shard-size must be at least 1 sample per tar shard");
    }
    let config = super::build_config(args)?;
    let (source, folder) = match &args.sharp_dir {
        None => (Source::Droplets(Planner::new(config.clone())?), None),
        Some(root) => {
            let crop: CropMode = args.crop.parse()?;
            let list = dgmn_io::list_images(root)
                .with_context(|| format!("--sharp-dir {}", root.display()))?;
            let sources: Vec<SourceImage> = list
                .par_iter()
                .map(|rel| {
                    let (rows, cols) = dgmn_io::image_size(root.join(rel))?;
                    Ok(SourceImage {
                        name: rel
                            .components()
                            .map(|c| c.as_os_str().to_string_lossy().into_owned())
                            .collect::<Vec<_>>()
                            .join("/"),
                        rows,
                        cols,
                    })
                })
                .collect::<Result<_>>()?;
            if sources.is_empty() {
                bail!(
                    "--sharp-dir {}: no PNG, TIFF or JPEG images",
                    root.display()
                );
            }
            let planner = FolderPlanner::new(config.clone(), sources.clone(), crop)?;
            (
                Source::Folder {
                    planner,
                    root: root.clone(),
                },
                Some(FolderInfo { crop, sources }),
            )
        }
    };
    let count = source.count();
    if let Some(i) = args.index
        && i >= count
    {
        bail!("--index {i} is outside the dataset (--count {count} gives indices 0..{count})");
    }
    let layout_info = LayoutInfo {
        format: if webdataset { "webdataset" } else { "png" }.into(),
        shard_size: webdataset.then_some(args.shard_size),
        folder,
    };
    // Plan one generator before touching the directory (kernels too large
    // for the image or for memory are refused here).
    Gen::new(&source)?;
    let info = DatasetInfo::new(config, args.bit_depth);
    let layout = Layout {
        root: out.to_path_buf(),
        size: info.config.size,
        bits: args.bit_depth,
    };
    let role = super::role_of(shard, args.index);
    let lock = WriterLock::acquire(out, role)?;
    // Under the setup lock: whoever comes first writes dataset.toml and layout.toml, the
    // others check them (never the half-made state of another shard's start).
    lock::setup(out, role, || {
        super::remove_stray_shared(out, &lock)?;
        let existing = read_layout(out)?;
        if existing.is_none() && out.join("dataset.toml").exists() {
            bail!(
                "{} is a droplet PNG dataset (no {}); use a new --out directory",
                out.display(),
                LAYOUT_FILE
            );
        }
        super::prepare_dataset(&layout, &info, !webdataset)?;
        match existing {
            Some(l) if l != layout_info => bail!(
                "{} was generated with another layout ({} differs: format, shard size, crop or \
                 the source images); use a new --out directory or the same settings",
                out.display(),
                LAYOUT_FILE
            ),
            Some(_) => {}
            None => {
                dgmn_io::write_atomic(
                    out.join(LAYOUT_FILE),
                    toml::to_string(&layout_info)?.as_bytes(),
                )?;
            }
        }
        Ok(())
    })?;
    let identity = super::dataset_identity(out)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let gens = Pool {
        src: &source,
        free: Mutex::new(Vec::new()),
    };
    let t0 = Instant::now();
    let (owned, done, skipped): (Vec<u64>, u64, u64) = if webdataset {
        let n = args.shard_size;
        let tars: Vec<u64> = match args.index {
            Some(i) => vec![i / n],
            None => (0..count.div_ceil(n))
                .filter(|t| t % u64::from(shard.m()) == u64::from(shard.k() - 1))
                .collect(),
        };
        layout.remove_stray_temporaries(role, &lock)?;
        remove_stray_tars(out, &tars, &lock)?;
        let header = source.header();
        let mut done = 0;
        let mut skipped = 0;
        let bar = super::progress_bar(tars.len() as u64, args.quiet || args.index.is_some());
        for &t in &tars {
            let range = t * n..((t + 1) * n).min(count);
            let state = if args.index.is_none() {
                check_tar(&tar_path(out, t), range.clone(), &layout, &|i| {
                    Ok(row_json(&header, &source.row(i)?))
                })
            } else {
                TarState::Missing
            };
            if let TarState::Damaged(why) = &state {
                crate::note!("{}: {why}; writing it again", tar_path(out, t).display());
            }
            if state == TarState::Complete {
                skipped += 1;
            } else {
                if stop.load(Ordering::SeqCst) {
                    bar.finish_and_clear();
                    return Err(Interrupted::new(format!(
                        "{done} new tar shards written in this run ({} of {} complete); rerun \
                         the same command to resume (complete shards are kept)",
                        done + skipped,
                        tars.len()
                    ))
                    .into());
                }
                let written =
                    pool.install(|| write_tar(out, t, range.clone(), &source, &gens, png, stop));
                match written {
                    Ok(true) => {}
                    Ok(false) => {
                        bar.finish_and_clear();
                        return Err(Interrupted::new(format!(
                            "{done} new tar shards written in this run ({} of {} complete; the \
                             one being written was left out, its temporary removed); rerun the \
                             same command to resume (complete shards are kept)",
                            done + skipped,
                            tars.len()
                        ))
                        .into());
                    }
                    Err(e) => {
                        return Err(super::kept(
                            e,
                            format!("{done} new tar shards were finished and are kept"),
                        ));
                    }
                }
                done += 1;
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
        let owned = tars
            .iter()
            .flat_map(|&t| t * n..((t + 1) * n).min(count))
            .collect();
        (owned, done, skipped)
    } else {
        let wanted: Vec<u64> = match args.index {
            Some(i) => vec![i],
            None => shard.indices(count).collect(),
        };
        layout.remove_stray_temporaries(role, &lock)?;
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
        let bar = super::progress_bar(todo.len() as u64, args.quiet || args.index.is_some());
        // Counted once both files are written: the honest count after Ctrl-C or an error.
        let written = AtomicU64::new(0);
        let result = pool.install(|| {
            todo.par_iter().try_for_each(|&i| -> Result<()> {
                if stop.load(Ordering::SeqCst) {
                    bail!(Interrupted::new(String::new()));
                }
                let (s, d) = gens.render(i)?;
                let dp = png.encode(&d)?;
                let sp = png.encode(&s)?;
                dgmn_io::write_atomic(layout.degraded(i), &dp)?;
                dgmn_io::write_atomic(layout.sharp(i), &sp)?;
                written.fetch_add(1, Ordering::SeqCst);
                bar.inc(1);
                Ok(())
            })
        });
        bar.finish_and_clear();
        let skipped = (wanted.len() - todo.len()) as u64;
        let done = written.load(Ordering::SeqCst);
        if let Err(e) = result {
            if e.is::<Interrupted>() {
                return Err(Interrupted::new(format!(
                    "{done} new samples written in this run ({} of {} complete); rerun the same \
                     command to resume (complete samples are kept)",
                    done + skipped,
                    wanted.len()
                ))
                .into());
            }
            return Err(super::kept(
                e,
                format!(
                    "{done} new samples were finished and are kept ({skipped} were already \
                     complete)"
                ),
            ));
        }
        (wanted, done, skipped)
    };
    let elapsed = t0.elapsed().as_secs_f64();

    if let Some(i) = args.index {
        let written = if webdataset {
            vec![tar_path(out, i / args.shard_size)]
        } else {
            vec![layout.sharp(i), layout.degraded(i)]
        };
        super::check_written(out, written)?;
        crate::outln!("{}", source.header())?;
        crate::outln!("{}", source.row(i)?)?;
        return Ok(());
    }
    let mut text = super::part_preamble(shard, &identity);
    text.push_str(&source.header());
    text.push('\n');
    for &i in &owned {
        text.push_str(&source.row(i)?);
        text.push('\n');
    }
    let manifest_path = if shard.is_whole() {
        out.join(MANIFEST_FILE)
    } else {
        out.join(manifest::part_file_name(shard))
    };
    dgmn_io::write_atomic(&manifest_path, text.as_bytes())?;
    let mut reported = vec![
        out.join("dataset.toml"),
        out.join(LAYOUT_FILE),
        manifest_path.clone(),
    ];
    if webdataset {
        let n = args.shard_size;
        let mut tars: Vec<u64> = owned.iter().map(|i| i / n).collect();
        tars.dedup();
        reported.extend(tars.into_iter().map(|t| tar_path(out, t)));
    } else {
        reported.extend(
            owned
                .iter()
                .flat_map(|&i| [layout.sharp(i), layout.degraded(i)]),
        );
    }
    super::check_written(out, reported)?;
    let unit = if webdataset { "tar shards" } else { "samples" };
    crate::note!(
        "{} samples in {} ({done} {unit} written in {elapsed:.2} s, {skipped} already complete); \
         manifest: {}",
        owned.len(),
        out.display(),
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

fn tar_name(t: u64) -> String {
    format!("shard-{t:06}.tar")
}

fn tar_path(out: &Path, t: u64) -> PathBuf {
    out.join(tar_name(t))
}

/// The member names of the samples in `range`, in order.
fn member_names(range: std::ops::Range<u64>) -> Vec<String> {
    range
        .flat_map(|i| {
            let k = format!("{i:06}");
            [
                format!("{k}.sharp.png"),
                format!("{k}.degraded.png"),
                format!("{k}.json"),
            ]
        })
        .collect()
}

/// What a tar shard on disk is.
#[derive(Debug, Clone, PartialEq, Eq)]
enum TarState {
    /// No file.
    Missing,
    /// Every check passed: it is kept.
    Complete,
    /// The file is there but fails a check (which one): it is written again.
    Damaged(String),
}

/// Check a tar shard: it lists exactly the members of `range` in order; every PNG passes the
/// resume check (every chunk CRC, the dataset's size and bit depth); every JSON member is
/// byte for byte the manifest row `json(i)` of its sample; every header's checksum is right
/// (checked by `tar`); and the archive ends with its two zero blocks and nothing after them.
fn check_tar(
    path: &Path,
    range: std::ops::Range<u64>,
    layout: &Layout,
    json: &dyn Fn(u64) -> Result<Vec<u8>>,
) -> TarState {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = match fs::File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return TarState::Missing,
        Err(e) => return TarState::Damaged(format!("unreadable ({e})")),
    };
    let check = |f: &mut fs::File| -> Result<Option<String>> {
        let len = f.metadata()?.len();
        let expected = member_names(range.clone());
        let mut ar = tar::Archive::new(std::io::BufReader::new(&mut *f));
        let mut bytes = Vec::new();
        let mut end = 0u64;
        let mut n = 0usize;
        for e in ar.entries()? {
            let mut e = match e {
                Ok(e) => e,
                Err(e) => return Ok(Some(format!("a tar header is damaged ({e})"))),
            };
            let name = e.path()?.to_string_lossy().into_owned();
            if expected.get(n) != Some(&name) {
                return Ok(Some(format!(
                    "member {} is {name:?}, {} expected",
                    n + 1,
                    expected
                        .get(n)
                        .map_or("none".to_string(), |x| format!("{x:?}"))
                )));
            }
            n += 1;
            end = e.raw_file_position() + e.size().div_ceil(512) * 512;
            bytes.clear();
            if let Err(err) = e.read_to_end(&mut bytes) {
                return Ok(Some(format!("{name} is cut short ({err})")));
            }
            if name.ends_with(".png") {
                if let Err(err) =
                    dgmn_synth::verify::check_sample_png(&name, &bytes, layout.size, layout.bits)
                {
                    return Ok(Some(format!("{name} is damaged ({err})")));
                }
            } else {
                let i: u64 = name.split('.').next().unwrap_or_default().parse()?;
                if bytes != json(i)? {
                    return Ok(Some(format!("{name} differs from its manifest row")));
                }
            }
        }
        drop(ar);
        if n != expected.len() {
            return Ok(Some(format!(
                "{n} of its {} members are there",
                expected.len()
            )));
        }
        // The end-of-archive marker: two zero blocks, then the end of the file.
        if len != end + 1024 {
            return Ok(Some(format!(
                "{} bytes after its last member where the end-of-archive blocks are 1024",
                len.saturating_sub(end)
            )));
        }
        let mut tail = [0u8; 1024];
        f.seek(SeekFrom::Start(end))?;
        f.read_exact(&mut tail)?;
        if tail.iter().any(|&b| b != 0) {
            return Ok(Some("its end-of-archive blocks are not zero".into()));
        }
        Ok(None)
    };
    match check(&mut f) {
        Ok(None) => TarState::Complete,
        Ok(Some(why)) => TarState::Damaged(why),
        Err(e) => TarState::Damaged(format!("unreadable ({e:#})")),
    }
}

/// Remove temporaries of the tar shards this run owns (a killed or stopped run's).
fn remove_stray_tars(out: &Path, tars: &[u64], lock: &WriterLock) -> Result<()> {
    let names: std::collections::HashSet<String> = tars.iter().map(|&t| tar_name(t)).collect();
    lock::remove_stray(out, lock.held(), |target| names.contains(target))?;
    Ok(())
}

/// The manifest row as a JSON object (numbers as numbers, empty as null).
fn row_json(header: &str, row: &str) -> Vec<u8> {
    let mut map = serde_json::Map::new();
    for (k, v) in header.split(',').zip(split_csv(row)) {
        let val = if v.is_empty() {
            serde_json::Value::Null
        } else if let Ok(u) = v.parse::<u64>() {
            u.into()
        } else if let Some(n) = v
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .and_then(serde_json::Number::from_f64)
        {
            serde_json::Value::Number(n)
        } else {
            serde_json::Value::String(v)
        };
        map.insert(k.to_string(), val);
    }
    serde_json::to_vec(&serde_json::Value::Object(map)).unwrap_or_default()
}

/// Split one CSV line (RFC 4180 quotes, as the manifest writes them).
fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', true) => quoted = false,
            ('"', false) if cur.is_empty() => quoted = true,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

fn append(b: &mut tar::Builder<impl Write>, name: &str, data: &[u8]) -> std::io::Result<()> {
    let mut h = tar::Header::new_ustar();
    h.set_size(data.len() as u64);
    h.set_mode(0o644);
    h.set_mtime(0);
    h.set_uid(0);
    h.set_gid(0);
    h.set_entry_type(tar::EntryType::Regular);
    b.append_data(&mut h, name, data)
}

/// One encoded sample: index, sharp PNG, degraded PNG, JSON row.
type Encoded = (u64, Vec<u8>, Vec<u8>, Vec<u8>);

/// Render the samples of `range` and write tar shard `t` atomically. Returns `false` when
/// `stop` was set between two batches: the temporary is removed, the shard not written.
fn write_tar(
    out: &Path,
    t: u64,
    range: std::ops::Range<u64>,
    source: &Source,
    gens: &Pool<'_>,
    png: super::Png,
    stop: &AtomicBool,
) -> Result<bool> {
    let path = tar_path(out, t);
    let tmp = out.join(format!(".{}.{}-0.tmp", tar_name(t), std::process::id()));
    let header = source.header();
    let result = (|| -> Result<bool> {
        let f =
            fs::File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        let mut b = tar::Builder::new(BufWriter::new(f));
        let indices: Vec<u64> = range.collect();
        for chunk in indices.chunks(BATCH) {
            if stop.load(Ordering::SeqCst) {
                return Ok(false);
            }
            let encoded: Vec<Encoded> = chunk
                .par_iter()
                .map(|&i| -> Result<_> {
                    let (s, d) = gens.render(i)?;
                    Ok((
                        i,
                        png.encode(&s)?,
                        png.encode(&d)?,
                        row_json(&header, &source.row(i)?),
                    ))
                })
                .collect::<Result<_>>()?;
            for (i, s, d, j) in encoded {
                let k = format!("{i:06}");
                append(&mut b, &format!("{k}.sharp.png"), &s)?;
                append(&mut b, &format!("{k}.degraded.png"), &d)?;
                append(&mut b, &format!("{k}.json"), &j)?;
            }
        }
        let w = b.into_inner().context("finishing the tar archive")?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        fs::rename(&tmp, &path).with_context(|| format!("cannot rename to {}", path.display()))?;
        Ok(true)
    })();
    if !matches!(result, Ok(true)) {
        let _ = fs::remove_file(&tmp);
    }
    result.with_context(|| format!("writing {}", path.display()))
}

/// The check of `dgmn synth --merge` for a dataset with a `layout.toml`: what is missing or
/// incomplete (tar shards, or samples of a folder dataset), given the merged manifest; `None`
/// for a droplet PNG dataset (no `layout.toml`: the parent module checks it).
pub(super) fn merge_incomplete(
    dir: &Path,
    info: &DatasetInfo,
    merged: &str,
) -> Result<Option<Vec<String>>> {
    let Some(l) = read_layout(dir)? else {
        return Ok(None);
    };
    let count = info.config.count;
    let layout = Layout {
        root: dir.to_path_buf(),
        size: info.config.size,
        bits: info.bit_depth,
    };
    Ok(Some(match l.shard_size {
        Some(n) => {
            // The JSON members must be the merged manifest's rows.
            let mut lines = merged.lines();
            let header = lines.next().unwrap_or_default();
            let rows: Vec<&str> = lines.collect();
            let json = |i: u64| -> Result<Vec<u8>> {
                let row = rows
                    .get(i as usize)
                    .with_context(|| format!("sample {i} has no manifest row"))?;
                Ok(row_json(header, row))
            };
            (0..count.div_ceil(n))
                .filter_map(|t| {
                    match check_tar(
                        &tar_path(dir, t),
                        t * n..((t + 1) * n).min(count),
                        &layout,
                        &json,
                    ) {
                        TarState::Complete => None,
                        TarState::Missing => Some(format!("{} (missing)", tar_name(t))),
                        TarState::Damaged(why) => Some(format!("{} ({why})", tar_name(t))),
                    }
                })
                .collect()
        }
        None => (0..count)
            .into_par_iter()
            .filter(|&i| !layout.is_complete(i))
            .map(|i| format!("sample {i}"))
            .collect(),
    }))
}
