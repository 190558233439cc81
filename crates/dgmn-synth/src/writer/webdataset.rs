//! WebDataset tar shards: tar shard `t` (`shard-000000.tar`, …) holds samples
//! `t·N .. (t+1)·N` (N = the shard size) as `NNNNNN.sharp.png`, `NNNNNN.degraded.png` and
//! `NNNNNN.json` (the manifest row as an object), in index order, with fixed headers (mode
//! 0644, mtime 0, uid/gid 0), so the bytes depend only on the samples. Each shard is written
//! to a hidden temporary and renamed when whole; on a rerun a shard is kept only if its member
//! list, every header checksum, every PNG's chunk CRCs, every JSON member (byte for byte its
//! regenerated manifest row) and its end-of-archive blocks (and nothing after them) check out
//! ([`check_tar`]); any other is redone, and the run says which check failed.

use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use super::error::{Context, Result, WriteError};
use super::layout::{Layout, Png};
use super::lock::{self, WriterLock};
use super::scale::{Pool, Source, read_layout};
use crate::DatasetInfo;

/// Samples rendered in parallel before they are appended to a tar shard.
const BATCH: usize = 64;

/// The file name of tar shard `t`.
pub(super) fn tar_name(t: u64) -> String {
    format!("shard-{t:06}.tar")
}

/// The path of tar shard `t` in `out`.
pub(super) fn tar_path(out: &Path, t: u64) -> PathBuf {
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
pub(super) enum TarState {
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
pub(super) fn check_tar(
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
    let check =
        |f: &mut fs::File| -> Result<Option<String>> {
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
                        crate::verify::check_sample_png(&name, &bytes, layout.size, layout.bits)
                    {
                        return Ok(Some(format!("{name} is damaged ({err})")));
                    }
                } else {
                    let i: u64 =
                        name.split('.').next().unwrap_or_default().parse().map_err(
                            |e: std::num::ParseIntError| WriteError::Refused(e.to_string()),
                        )?;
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
        Err(e) => TarState::Damaged(format!("unreadable ({})", e.chain_message())),
    }
}

/// Remove temporaries of the tar shards this run owns (a killed or stopped run's).
pub(super) fn remove_stray_tars(out: &Path, tars: &[u64], lock: &WriterLock) -> Result<()> {
    let names: std::collections::HashSet<String> = tars.iter().map(|&t| tar_name(t)).collect();
    lock::remove_stray(out, lock.held(), |target| names.contains(target))?;
    Ok(())
}

/// The manifest row as a JSON object (numbers as numbers, empty as null).
pub(super) fn row_json(header: &str, row: &str) -> Vec<u8> {
    let mut map = serde_json::Map::new();
    for (k, v) in header.split(',').zip(crate::manifest::split_csv(row)) {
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
pub(super) fn write_tar(
    out: &Path,
    t: u64,
    range: std::ops::Range<u64>,
    source: &Source,
    gens: &Pool<'_>,
    png: Png,
    stop: &AtomicBool,
) -> Result<bool> {
    let path = tar_path(out, t);
    let tmp = out.join(format!(".{}.{}-0.tmp", tar_name(t), std::process::id()));
    let header = source.header();
    let result = (|| -> Result<bool> {
        let f = fs::File::create(&tmp).ctx(|| format!("cannot create {}", tmp.display()))?;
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
        let w = b.into_inner().ctx(|| "finishing the tar archive")?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        fs::rename(&tmp, &path).ctx(|| format!("cannot rename to {}", path.display()))?;
        Ok(true)
    })();
    if !matches!(result, Ok(true)) {
        let _ = fs::remove_file(&tmp);
    }
    result.ctx(|| format!("writing {}", path.display()))
}

/// The check of `dgmn synth --merge` for a dataset with a `layout.toml`: what is missing or
/// incomplete (tar shards, or samples of a folder dataset), given the merged manifest; `None`
/// for a droplet PNG dataset (no `layout.toml`: the merge checks it).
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
                let row = rows.get(i as usize).ok_or_else(|| {
                    WriteError::Refused(format!("sample {i} has no manifest row"))
                })?;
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
