//! One writer per dataset or shard, and the temporaries of writers that are gone.
//!
//! Advisory locks (`flock` through `fd-lock`) on hidden files of the dataset directory:
//!
//! * `.lock`: a whole run, `--index` and `--merge` hold it exclusively; a shard holds it
//!   shared, so shards run side by side but never beside a whole run or a merge;
//! * `.lock-shard-K-of-M`: shard `K/M` holds it exclusively, so one shard has one writer; a
//!   shard refuses to start while a shard of another count `M'` is live (the two would
//!   write the same samples);
//! * `.lock-setup`: held for milliseconds, waited for, around the creation and the check of
//!   the shared files (`dataset.toml`, `layout.toml`, the folders), so shards that start
//!   together create them once and check them in turn.
//!
//! A writer refused by a held lock fails at once ([`WriteError::Refused`]) naming the directory. The lock
//! files stay (removing a lock file races with the next writer); they hold no data.
//!
//! A temporary (`.<name>.<pid>-<n>.tmp`) belongs to the writer that holds the lock of its
//! sample, tar shard or file: a run removes the temporaries of what it owns, which no live
//! writer can be writing. Where the file system cannot lock, a run warns and removes only
//! temporaries whose process is not alive on this machine (`/proc/PID`).

use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use fd_lock::RwLock;

use super::error::{Context, Result, WriteError, refused};
use crate::shard::Shard;

/// The lock file of the dataset.
const DATASET_LOCK: &str = ".lock";
/// The lock file held while the shared files are created and checked.
const SETUP_LOCK: &str = ".lock-setup";

/// The lock file of shard `K/M`.
fn shard_lock_name(shard: Shard) -> String {
    format!(".lock-shard-{}-of-{}", shard.k(), shard.m())
}

/// `(K, M)` of a shard lock file name.
fn parse_shard_lock_name(name: &str) -> Option<(u32, u32)> {
    let (k, m) = name.strip_prefix(".lock-shard-")?.split_once("-of-")?;
    Some((k.parse().ok()?, m.parse().ok()?))
}

/// What a writer does to a dataset.
#[derive(Debug, Clone, Copy)]
pub(super) enum Role {
    /// A whole run or `--index`: the only writer.
    Whole,
    /// `--shard K/M`: beside the other shards of the same count.
    Shard(Shard),
    /// `--merge`: the only writer.
    Merge,
}

/// The locks a writer holds until it ends (dropped with the process).
pub(super) struct WriterLock {
    /// Whether every lock was taken (false where the file system cannot lock).
    held: bool,
    _guards: Vec<Guard>,
}

/// A lock taken on a leaked [`RwLock`] (it lives as long as the process).
enum Guard {
    Write(#[allow(dead_code)] fd_lock::RwLockWriteGuard<'static, fs::File>),
    Read(#[allow(dead_code)] fd_lock::RwLockReadGuard<'static, fs::File>),
}

fn open_lock_file(path: &Path) -> Result<fs::File> {
    fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .ctx(|| format!("cannot create the lock file {}", path.display()))
}

/// Whether `e` says that the file system does not lock (rather than that the lock is held).
fn unsupported(e: &std::io::Error) -> bool {
    e.kind() != ErrorKind::WouldBlock
}

fn busy(dir: &Path, what: &str) -> WriteError {
    refused(format!(
        "another `dgmn synth` is writing {} ({what}); one writer per dataset or shard: wait \
         until it ends, or write another --out",
        dir.display()
    ))
}

impl WriterLock {
    /// Take the locks of `role` on dataset `dir` (created if missing), refusing at once if
    /// another writer holds them. Where the file system cannot lock, [`WriterLock::held`] is
    /// false (the caller warns).
    pub(super) fn acquire(dir: &Path, role: Role) -> Result<WriterLock> {
        fs::create_dir_all(dir).ctx(|| format!("cannot create {}", dir.display()))?;
        let mut guards = Vec::new();
        let mut held = true;
        let dataset: &'static mut RwLock<fs::File> = Box::leak(Box::new(RwLock::new(
            open_lock_file(&dir.join(DATASET_LOCK))?,
        )));
        match role {
            Role::Whole | Role::Merge => match dataset.try_write() {
                Ok(g) => guards.push(Guard::Write(g)),
                Err(e) if unsupported(&e) => held = false,
                Err(_) => {
                    return Err(busy(
                        dir,
                        "a run, a shard or a merge holds its .lock; shards and merges need the \
                         dataset to themselves",
                    ));
                }
            },
            Role::Shard(s) => {
                match dataset.try_read() {
                    Ok(g) => guards.push(Guard::Read(g)),
                    Err(e) if unsupported(&e) => held = false,
                    Err(_) => {
                        return Err(busy(
                            dir,
                            &format!(
                                "a whole run, --index or --merge holds its .lock, so shard {s} \
                                 cannot start"
                            ),
                        ));
                    }
                }
                let path = dir.join(shard_lock_name(s));
                let lock: &'static mut RwLock<fs::File> =
                    Box::leak(Box::new(RwLock::new(open_lock_file(&path)?)));
                match lock.try_write() {
                    Ok(g) => guards.push(Guard::Write(g)),
                    Err(e) if unsupported(&e) => held = false,
                    Err(_) => {
                        return Err(busy(
                            dir,
                            &format!("shard {s} is already running: {} is held", path.display()),
                        ));
                    }
                }
            }
        }
        Ok(WriterLock {
            held,
            _guards: guards,
        })
    }

    /// Whether the locks were taken (false where the file system cannot lock).
    pub(super) fn held(&self) -> bool {
        self.held
    }
}

/// Run `f` holding the setup lock of `dir` (waiting for it): the shared files are created
/// and checked by one writer at a time. For a shard, a live shard of another count is
/// refused here.
pub(super) fn setup<T>(dir: &Path, role: Role, f: impl FnOnce() -> Result<T>) -> Result<T> {
    let mut lock = RwLock::new(open_lock_file(&dir.join(SETUP_LOCK))?);
    // Where the file system cannot lock, `WriterLock::acquire` has warned.
    let _guard = lock.write().ok();
    if let Role::Shard(s) = role {
        check_other_splits(dir, s)?;
    }
    f()
}

/// Refuse shard `s` while a shard of another count holds its lock.
fn check_other_splits(dir: &Path, s: Shard) -> Result<()> {
    for entry in fs::read_dir(dir).ctx(|| format!("listing {}", dir.display()))? {
        let entry = entry.ctx(|| format!("listing {}", dir.display()))?;
        let Some(name) = entry.file_name().to_str().map(str::to_string) else {
            continue;
        };
        let Some((k, m)) = parse_shard_lock_name(&name) else {
            continue;
        };
        if m == s.m() {
            continue;
        }
        let Ok(f) = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(entry.path())
        else {
            continue;
        };
        let mut probe = RwLock::new(f);
        if matches!(probe.try_write(), Err(e) if e.kind() == ErrorKind::WouldBlock) {
            return Err(refused(format!(
                "shard {k}/{m} of {} is running, and shards of {m} and of {} would write the \
                 same samples; use the same shard count M for every shard of a dataset",
                dir.display(),
                s.m()
            )));
        }
    }
    Ok(())
}

/// The file a temporary (`.<name>.<pid>-<n>.tmp`) stands for, and its process id.
pub(super) fn parse_temporary(name: &str) -> Option<(&str, u32)> {
    if !dgmn_io::is_temporary_name(name) {
        return None;
    }
    let rest = name.strip_prefix('.')?.strip_suffix(".tmp")?;
    let (target, tag) = rest.rsplit_once('.')?;
    let pid = tag.split_once('-').map_or(tag, |(p, _)| p).parse().ok()?;
    Some((target, pid))
}

/// Whether process `pid` (another than this one) is alive on this machine; `false` where
/// that cannot be known (no `/proc`).
fn alive(pid: u32) -> bool {
    pid != std::process::id()
        && Path::new("/proc/self").exists()
        && Path::new("/proc").join(pid.to_string()).exists()
}

/// Remove the temporaries in `dir` whose target file `owns` accepts and whose writer is gone:
/// with `lock` held, every such temporary (no live writer owns what the lock covers);
/// without it, those whose process is not alive here. Returns how many were removed.
pub(super) fn remove_stray(dir: &Path, locked: bool, owns: impl Fn(&str) -> bool) -> Result<usize> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == ErrorKind::NotFound => return Ok(0),
        Err(e) => return Err(e).ctx(|| format!("listing {}", dir.display())),
    };
    let mut removed = 0;
    for entry in entries {
        let entry = entry.ctx(|| format!("listing {}", dir.display()))?;
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some((target, pid)) = parse_temporary(name) else {
            continue;
        };
        if !owns(target) || (!locked && alive(pid)) {
            continue;
        }
        let p: PathBuf = entry.path();
        match fs::remove_file(&p) {
            Ok(()) => removed += 1,
            Err(e) if e.kind() == ErrorKind::NotFound => {}
            Err(e) => {
                return Err(e).ctx(|| format!("cannot remove the stray {}", p.display()));
            }
        }
    }
    Ok(removed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names() {
        assert_eq!(
            parse_temporary(".000012.png.4242-3.tmp"),
            Some(("000012.png", 4242))
        );
        assert_eq!(
            parse_temporary(".manifest.part-2-of-8.csv.77-0.tmp"),
            Some(("manifest.part-2-of-8.csv", 77))
        );
        assert_eq!(parse_temporary("000012.png"), None);
        assert_eq!(parse_shard_lock_name(".lock-shard-3-of-8"), Some((3, 8)));
        assert_eq!(parse_shard_lock_name(".lock"), None);
    }
}
