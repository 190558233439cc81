//! Datasets with a `layout.toml`: degraded crops of a folder of sharp images
//! ([`SampleSource::Folder`], `--sharp-dir`) and WebDataset tar shards
//! ([`Format::WebDataset`], `--format webdataset`; [`super::webdataset`]). The droplet PNG
//! layout is [`super::droplets`]; this module adds sources and formats around it.
//!
//! `DATASET/layout.toml` records what is not in `dataset.toml`: the format
//! (`png` or `webdataset` with its `shard_size`) and, for folder datasets,
//! the crop mode and the source images (name and size). It is written on the
//! first run and checked on every rerun, so a resumed job never mixes
//! layouts or source folders. A dataset without it is a droplet PNG dataset.
//!
//! With a shard `K/M` machine `K` writes the tar shards `t` with `t mod M = K − 1`.
//!
//! Resume and interruption follow the parent module's rules: a kept PNG
//! passes [`crate::verify::check_sample_png`] (every chunk CRC), a kept
//! tar shard passes [`super::webdataset`]'s checks; a raised `stop` flag stops taking new
//! samples (a tar shard being written is dropped between two batches and its temporary
//! removed) and the error says how many were finished.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use ndarray::{Array2, Axis};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::error::{Context, Result, WriteError, refused};
use super::layout::{Layout, prepare_dataset};
use super::lock::{self, WriterLock};
use super::merge::{dataset_identity, part_preamble};
use super::webdataset::{TarState, check_tar, remove_stray_tars, row_json, tar_path, write_tar};
use super::{
    Format, Note, Observer, SampleSource, Unit, WriteOptions, WriteSummary, check_written, partial,
    remove_stray_shared, role_of, stopped, thread_pool,
};
use crate::manifest::{self, MANIFEST_FILE};
use crate::{
    CropMode, DatasetInfo, FolderGenerator, FolderPlanner, Generator, Planner, SourceImage,
};

/// The extra layout record of a dataset (`DATASET/layout.toml`).
pub const LAYOUT_FILE: &str = "layout.toml";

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
pub(super) enum Source {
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

    pub(super) fn header(&self) -> String {
        match self {
            Source::Droplets(p) => p.manifest_header(),
            Source::Folder { planner, .. } => planner.manifest_header(),
        }
    }

    pub(super) fn row(&self, i: u64) -> Result<String> {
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
                    .ctx(|| format!("sample {i}: reading its sharp image"))?;
                let (s, d) = g.generate(planner, &plan, img.view().insert_axis(Axis(0)))?;
                Ok((s.index_axis_move(Axis(0), 0), d.index_axis_move(Axis(0), 0)))
            }
            _ => unreachable!("a generator is made for its own source"),
        }
    }
}

/// A pool of per-thread generators (rayon tasks take one and give it back).
pub(super) struct Pool<'a> {
    src: &'a Source,
    free: Mutex<Vec<Gen>>,
}

impl Pool<'_> {
    pub(super) fn render(&self, i: u64) -> Result<(Array2<f32>, Array2<f32>)> {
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

/// The `layout.toml` of `dir`, if it has one.
pub(super) fn read_layout(dir: &Path) -> Result<Option<LayoutInfo>> {
    let path = dir.join(LAYOUT_FILE);
    match fs::read_to_string(&path) {
        Ok(t) => Ok(Some(toml::from_str(&t).map_err(|source| {
            WriteError::Toml {
                context: format!("{} is malformed", path.display()),
                source,
            }
        })?)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).ctx(|| format!("cannot read {}", path.display())),
    }
}

/// Refuse to resume a dataset of another layout with the droplet PNG path.
pub(super) fn check_default_layout(out: &Path) -> Result<()> {
    if let Some(l) = read_layout(out)? {
        return Err(refused(format!(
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
        )));
    }
    Ok(())
}

/// The source images of folder `root` (name relative to it, `/`-separated, and size).
fn list_sources(root: &Path) -> Result<Vec<SourceImage>> {
    let list = dgmn_io::list_images(root).ctx(|| format!("--sharp-dir {}", root.display()))?;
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
        return Err(refused(format!(
            "--sharp-dir {}: no PNG, TIFF or JPEG images",
            root.display()
        )));
    }
    Ok(sources)
}

/// [`super::write`] with a folder source and/or WebDataset tar shards.
pub(super) fn write(
    options: &WriteOptions,
    stop: &AtomicBool,
    observer: &dyn Observer,
) -> Result<WriteSummary> {
    let out = options.out.as_path();
    let shard = options.shard;
    let png = options.png;
    let bits = png.bits();
    let shard_size = match options.format {
        Format::Png => None,
        Format::WebDataset { shard_size } => Some(shard_size),
    };
    let webdataset = shard_size.is_some();
    if shard_size == Some(0) {
        return Err(refused(
            "--shard-size must be at least 1 sample per tar shard",
        ));
    }
    let config = options.config.clone();
    let (source, folder) = match &options.source {
        SampleSource::Droplets => (Source::Droplets(Planner::new(config.clone())?), None),
        SampleSource::Folder { dir: root, crop } => {
            let crop = *crop;
            let sources = list_sources(root)?;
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
    if let Some(i) = options.index
        && i >= count
    {
        return Err(WriteError::IndexOutside { index: i, count });
    }
    let layout_info = LayoutInfo {
        format: if webdataset { "webdataset" } else { "png" }.into(),
        shard_size,
        folder,
    };
    // Plan one generator before touching the directory (kernels too large
    // for the image or for memory are refused here).
    Gen::new(&source)?;
    let info = DatasetInfo::new(config, bits);
    let layout = Layout {
        root: out.to_path_buf(),
        size: info.config.size,
        bits,
    };
    let role = role_of(shard, options.index);
    let lock = WriterLock::acquire(out, role)?;
    super::warn_unlocked(&lock, out, observer);
    // Under the setup lock: whoever comes first writes dataset.toml and layout.toml, the
    // others check them (never the half-made state of another shard's start).
    lock::setup(out, role, || {
        remove_stray_shared(out, &lock)?;
        let existing = read_layout(out)?;
        if existing.is_none() && out.join("dataset.toml").exists() {
            return Err(refused(format!(
                "{} is a droplet PNG dataset (no {}); use a new --out directory",
                out.display(),
                LAYOUT_FILE
            )));
        }
        prepare_dataset(&layout, &info, !webdataset)?;
        match existing {
            Some(l) if l != layout_info => {
                return Err(refused(format!(
                    "{} was generated with another layout ({} differs: format, shard size, \
                     crop or the source images); use a new --out directory or the same settings",
                    out.display(),
                    LAYOUT_FILE
                )));
            }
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
    let identity = dataset_identity(out)?;
    let pool = thread_pool(options.threads)?;
    let gens = Pool {
        src: &source,
        free: Mutex::new(Vec::new()),
    };
    let t0 = Instant::now();
    let (owned, done, skipped): (Vec<u64>, u64, u64) = if let Some(n) = shard_size {
        let tars: Vec<u64> = match options.index {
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
        observer.start(tars.len() as u64, Unit::TarShards);
        for &t in &tars {
            let range = t * n..((t + 1) * n).min(count);
            let state = if options.index.is_none() {
                check_tar(&tar_path(out, t), range.clone(), &layout, &|i| {
                    Ok(row_json(&header, &source.row(i)?))
                })
            } else {
                TarState::Missing
            };
            if let TarState::Damaged(why) = &state {
                observer.note(&Note::Redo {
                    path: tar_path(out, t),
                    why: why.clone(),
                });
            }
            if state == TarState::Complete {
                skipped += 1;
            } else {
                if stop.load(Ordering::SeqCst) {
                    observer.finish();
                    return Err(tars_stopped(done, skipped, tars.len() as u64, ""));
                }
                let written =
                    pool.install(|| write_tar(out, t, range.clone(), &source, &gens, png, stop));
                match written {
                    Ok(true) => {}
                    Ok(false) => {
                        observer.finish();
                        return Err(tars_stopped(
                            done,
                            skipped,
                            tars.len() as u64,
                            "; the one being written was left out, its temporary removed",
                        ));
                    }
                    Err(e) => {
                        observer.finish();
                        return Err(partial(
                            e,
                            format!("{done} new tar shards were finished and are kept"),
                        ));
                    }
                }
                done += 1;
            }
            observer.advance();
        }
        observer.finish();
        let owned = tars
            .iter()
            .flat_map(|&t| t * n..((t + 1) * n).min(count))
            .collect();
        (owned, done, skipped)
    } else {
        let wanted: Vec<u64> = match options.index {
            Some(i) => vec![i],
            None => shard.indices(count).collect(),
        };
        layout.remove_stray_temporaries(role, &lock)?;
        let todo: Vec<u64> = if options.index.is_some() {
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
        observer.start(todo.len() as u64, Unit::Samples);
        // Counted once both files are written: the honest count after a stop or an error.
        let written = AtomicU64::new(0);
        // `None`: stopped.
        let result = pool.install(|| {
            todo.par_iter()
                .try_for_each(|&i| -> Result<(), Option<WriteError>> {
                    if stop.load(Ordering::SeqCst) {
                        return Err(None);
                    }
                    let (s, d) = gens.render(i)?;
                    let dp = png.encode(&d)?;
                    let sp = png.encode(&s)?;
                    dgmn_io::write_atomic(layout.degraded(i), &dp).map_err(WriteError::from)?;
                    dgmn_io::write_atomic(layout.sharp(i), &sp).map_err(WriteError::from)?;
                    written.fetch_add(1, Ordering::SeqCst);
                    observer.advance();
                    Ok(())
                })
        });
        observer.finish();
        let skipped = (wanted.len() - todo.len()) as u64;
        let done = written.load(Ordering::SeqCst);
        match result {
            Ok(()) => {}
            Err(None) => {
                return Err(stopped(
                    done,
                    done + skipped,
                    wanted.len() as u64,
                    format!(
                        "{done} new samples written in this run ({} of {} complete); rerun the \
                         same command to resume (complete samples are kept)",
                        done + skipped,
                        wanted.len()
                    ),
                ));
            }
            Err(Some(e)) => {
                return Err(partial(
                    e,
                    format!(
                        "{done} new samples were finished and are kept ({skipped} were already \
                         complete)"
                    ),
                ));
            }
        }
        (wanted, done, skipped)
    };
    let elapsed = t0.elapsed().as_secs_f64();
    let mut summary = WriteSummary {
        samples: owned.len() as u64,
        written: done,
        skipped,
        unit: if webdataset {
            Unit::TarShards
        } else {
            Unit::Samples
        },
        elapsed,
        threads: pool.current_num_threads(),
        manifest: None,
        row: None,
        files: Vec::new(),
    };

    if let Some(i) = options.index {
        let files = match shard_size {
            Some(n) => vec![tar_path(out, i / n)],
            None => vec![layout.sharp(i), layout.degraded(i)],
        };
        check_written(out, files.clone())?;
        summary.row = Some((source.header(), source.row(i)?));
        summary.files = files;
        return Ok(summary);
    }
    let mut text = part_preamble(shard, &identity);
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
    if let Some(n) = shard_size {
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
    check_written(out, reported)?;
    summary.manifest = Some(manifest_path);
    Ok(summary)
}

/// A WebDataset run stopped after writing `done` tar shards, with `skipped` kept from before,
/// of `total`; `detail` goes inside the count's parentheses.
fn tars_stopped(done: u64, skipped: u64, total: u64, detail: &str) -> WriteError {
    stopped(
        done,
        done + skipped,
        total,
        format!(
            "{done} new tar shards written in this run ({} of {total} complete{detail}); rerun \
             the same command to resume (complete shards are kept)",
            done + skipped
        ),
    )
}
