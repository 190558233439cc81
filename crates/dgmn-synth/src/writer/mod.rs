//! The dataset writer: a paired (sharp, degraded) dataset on disk, resumable, sharded and
//! merged. `dgmn synth` parses its arguments into [`WriteOptions`], calls [`write`] (or
//! [`merge`]) and prints the [`WriteSummary`]; Python calls the same functions.
//!
//! Layout of `DATASET/`:
//!
//! ```text
//! dataset.toml                 generator settings and version (checked on every rerun)
//! layout.toml                  format and folder source (only for webdataset or folder datasets)
//! sharp/000123.png             the ideal image of sample 123
//! degraded/000123.png          its DGMN degradation
//! shard-000000.tar             WebDataset tar shards (--format webdataset) instead of the folders
//! manifest.csv                 one row per sample (whole runs, or after a merge)
//! manifest.part-K-of-M.csv     the rows of shard K of M, after a `# dgmn-synth dataset ID` line
//! .lock, .lock-shard-K-of-M    one writer per dataset or shard (`lock`), no data
//! ```
//!
//! Writers: a whole run, `--index` and a merge hold `.lock` exclusively, a shard holds it
//! shared and its `.lock-shard-K-of-M` exclusively; a second writer is refused at once.
//! `dataset.toml`, `layout.toml` and the folders are created or checked under `.lock-setup`,
//! so shards may start together in any order. Before reporting success a run checks that the
//! files it reports exist. A manifest part carries the dataset's identity (a hash of
//! `dataset.toml` and `layout.toml`); a merge refuses a part of another dataset.
//!
//! Identity: a rerun checks `dataset.toml` against its settings and refuses other settings;
//! samples without a `dataset.toml` are refused ([`crate::DatasetInfo::check_identity`]).
//!
//! Resume rule: a sample is complete when both of its PNGs exist under their final names and
//! each passes [`crate::verify::check_sample_png`]: every byte is read and every chunk CRC
//! checked, the header is the dataset's size and bit depth. Files are written by
//! `dgmn_io::write_atomic` (a hidden `.<name>.<pid>-<n>.tmp` in the same directory, then a
//! rename), so a killed job leaves at most stray temporaries, which a rerun of the shard that
//! owns them removes (its locks keep every live writer of them away). Raising the `stop` flag
//! ends the run after the samples being written ([`WriteError::Stopped`], with the count).
//! Manifest rows are rebuilt from the deterministic plan, never accumulated, so a resumed run
//! writes the same manifest as an uninterrupted one.
//!
//! Progress and notes reach the caller through an [`Observer`]; nothing here prints.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use dgmn_io::{BitDepth, PngCompression};

use crate::SynthConfig;
use crate::folder::CropMode;
use crate::shard::Shard;

mod droplets;
mod error;
mod layout;
mod lock;
mod merge;
mod scale;
mod webdataset;

pub use error::{Result, WriteError};
pub use layout::Png;
pub use scale::LAYOUT_FILE;

use layout::Layout;
use lock::{Role, WriterLock};

/// Where the sharp images come from.
#[derive(Debug, Clone, PartialEq)]
pub enum SampleSource {
    /// Generated scenes (procedural droplets or a camera's scenes, as the config says).
    Droplets,
    /// Crops of the images in a folder (PNG, JPEG, TIFF; sub-folders included): sample `i`
    /// crops image `i mod n` (`--sharp-dir`).
    Folder {
        /// The folder.
        dir: PathBuf,
        /// Which window of a source image a sample crops.
        crop: CropMode,
    },
}

/// How the samples are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `sharp/` and `degraded/` folders of PNGs.
    Png,
    /// WebDataset tar shards of `shard_size` samples each.
    WebDataset {
        /// Samples per tar shard (at least 1).
        shard_size: u64,
    },
}

/// Everything [`write`] needs: the dataset's settings and where and how to write it.
#[derive(Debug, Clone)]
pub struct WriteOptions {
    /// The dataset directory (created if missing).
    pub out: PathBuf,
    /// The generator settings (`dataset.toml`).
    pub config: SynthConfig,
    /// Where the sharp images come from.
    pub source: SampleSource,
    /// How the samples are stored.
    pub format: Format,
    /// The part of the dataset this run writes ([`Shard::WHOLE`] for all of it).
    pub shard: Shard,
    /// Write only this sample again (overwriting its files, or its whole tar shard), and
    /// return its manifest row instead of writing a manifest.
    pub index: Option<u64>,
    /// The PNG encoding of both images.
    pub png: Png,
    /// Worker threads (`None`: all cores). Samples do not depend on it.
    pub threads: Option<usize>,
}

impl WriteOptions {
    /// The whole dataset of `config` in `out`, generated scenes, PNG folders of 16-bit images
    /// (`auto` compression), all cores.
    pub fn new(out: impl Into<PathBuf>, config: SynthConfig) -> Self {
        WriteOptions {
            out: out.into(),
            config,
            source: SampleSource::Droplets,
            format: Format::Png,
            shard: Shard::WHOLE,
            index: None,
            png: Png {
                depth: BitDepth::Sixteen,
                compression: PngCompression::Auto,
            },
            threads: None,
        }
    }

    /// Whether this run needs a `layout.toml` (a folder source or tar shards).
    pub fn has_layout_file(&self) -> bool {
        self.source != SampleSource::Droplets || self.format != Format::Png
    }
}

/// What a run counts in its progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// Samples (PNG folders).
    Samples,
    /// Tar shards (WebDataset).
    TarShards,
}

impl fmt::Display for Unit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Unit::Samples => "samples",
            Unit::TarShards => "tar shards",
        })
    }
}

/// Something a caller may want to tell its user while a run goes on.
#[derive(Debug, Clone, PartialEq)]
pub enum Note {
    /// The file system of `dir` cannot lock files: nothing keeps a second writer away.
    Unlocked {
        /// The dataset directory.
        dir: PathBuf,
    },
    /// A rerun keeps `skipped` of the `wanted` samples.
    Resuming {
        /// Samples already complete.
        skipped: u64,
        /// Samples this run owns.
        wanted: u64,
    },
    /// A tar shard on disk fails a check and is written again.
    Redo {
        /// The tar shard.
        path: PathBuf,
        /// The check it failed.
        why: String,
    },
}

impl fmt::Display for Note {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Note::Unlocked { dir } => write!(
                f,
                "warning: the file system of {} cannot lock files, so nothing keeps a second \
                 `dgmn synth` from writing the same dataset or shard; run one writer per shard",
                dir.display()
            ),
            Note::Resuming { skipped, wanted } => write!(
                f,
                "resuming: {skipped} of {wanted} samples already complete (every byte of their \
                 files checked)"
            ),
            Note::Redo { path, why } => write!(f, "{}: {why}; writing it again", path.display()),
        }
    }
}

/// The progress of a run, as it goes (a progress bar, a log). Called from worker threads.
pub trait Observer: Sync {
    /// The run is about to write `total` units (samples or tar shards).
    fn start(&self, total: u64, unit: Unit) {
        let _ = (total, unit);
    }
    /// One more unit is written.
    fn advance(&self) {}
    /// Writing is over (done, stopped or failed); called before the result is returned.
    fn finish(&self) {}
    /// A note for the user.
    fn note(&self, note: &Note) {
        let _ = note;
    }
}

/// An [`Observer`] that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Observer for Silent {}

/// A run stopped by its `stop` flag: what it kept. Its message says how to resume.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stopped {
    /// Units (samples or tar shards) written in this run.
    pub written: u64,
    /// Units complete now (kept from before and written).
    pub complete: u64,
    /// Units this run owns.
    pub total: u64,
    message: String,
}

impl fmt::Display for Stopped {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// What a finished run wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteSummary {
    /// Samples this run owns (the shard's, or 1 with `index`).
    pub samples: u64,
    /// Units (samples or tar shards) written in this run.
    pub written: u64,
    /// Units already complete and kept.
    pub skipped: u64,
    /// What `written` and `skipped` count.
    pub unit: Unit,
    /// Seconds spent generating and writing the samples.
    pub elapsed: f64,
    /// Worker threads used.
    pub threads: usize,
    /// The manifest written (`manifest.csv` or the shard's part); `None` with `index`.
    pub manifest: Option<PathBuf>,
    /// With `index`: the manifest header and the sample's row.
    pub row: Option<(String, String)>,
    /// With `index`: the files written (the two PNGs, or the tar shard).
    pub files: Vec<PathBuf>,
}

/// What [`merge`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MergeSummary {
    /// Manifest parts joined.
    pub parts: usize,
    /// The manifest written (`DATASET/manifest.csv`).
    pub manifest: PathBuf,
    /// Samples in it.
    pub count: u64,
}

/// Write the dataset (or the shard, or the one sample) that `options` describe, keeping the
/// complete samples already there (see the module docs). `stop` (e.g. raised by Ctrl-C) ends
/// the run after the samples being written.
///
/// # Errors
/// [`WriteError::Stopped`] when `stop` ended the run; [`WriteError::Partial`] when an error
/// ended it after some samples were finished; [`WriteError::IndexOutside`] for an `index`
/// outside the dataset; [`WriteError::Refused`] when the directory holds another dataset or
/// layout or another writer holds it; errors of the settings, the files and the disk.
pub fn write(
    options: &WriteOptions,
    stop: &AtomicBool,
    observer: &dyn Observer,
) -> Result<WriteSummary> {
    if options.has_layout_file() {
        scale::write(options, stop, observer)
    } else {
        droplets::write(options, stop, observer)
    }
}

/// Join the manifest parts of the dataset in `dir` into `dir/manifest.csv`, after checking that
/// every part is of this dataset, every shard of one count is there and every sample (or tar
/// shard) they list is complete.
///
/// # Errors
/// [`WriteError::Refused`] naming a missing, stale or foreign part or the first incomplete
/// sample; errors of the files.
pub fn merge(dir: &Path, observer: &dyn Observer) -> Result<MergeSummary> {
    merge::merge(dir, observer)
}

/// The pool of `threads` workers (all cores for `None`).
fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(WriteError::Threads)
}

/// Tell the observer when the locks could not be taken.
fn warn_unlocked(lock: &WriterLock, dir: &Path, observer: &dyn Observer) {
    if !lock.held() {
        observer.note(&Note::Unlocked {
            dir: dir.to_path_buf(),
        });
    }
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

/// `e` after `written` units were finished and kept.
fn partial(e: WriteError, kept: String) -> WriteError {
    WriteError::Partial {
        kept,
        source: Box::new(e),
    }
}

/// A stop after `written` of `total` units, `complete` of them complete now.
fn stopped(written: u64, complete: u64, total: u64, message: String) -> WriteError {
    WriteError::Stopped(Stopped {
        written,
        complete,
        total,
        message,
    })
}

/// Refuse to report success when a file this run reports is not there (the directory was
/// removed or moved while the run wrote it).
fn check_written(out: &Path, files: impl IntoIterator<Item = PathBuf>) -> Result<()> {
    let mut missing = files.into_iter().filter(|p| !p.is_file());
    if let Some(first) = missing.next() {
        let more = missing.count();
        return Err(error::refused(format!(
            "{} lost files while this run wrote it: {} {}is missing (was the directory removed \
             or moved?); rerun the same command to write them again",
            out.display(),
            first.display(),
            if more > 0 {
                format!("and {more} more ")
            } else {
                String::new()
            }
        )));
    }
    Ok(())
}
