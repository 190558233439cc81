//! Manifest parts and their merge (`dgmn synth --merge`): a part's identity line, the dataset identity it
//! is checked against, and the join of the parts into `manifest.csv`.

use std::fs;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::error::{Context, Result, refused};
use super::lock::{self, Role, WriterLock};
use super::{Layout, MergeSummary, Observer, check_written, scale};
use crate::DatasetInfo;
use crate::manifest::{self, MANIFEST_FILE};
use crate::shard::Shard;

/// The first line of a manifest part: the identity of its dataset ([`dataset_identity`]),
/// checked by `--merge`. Whole manifests have none.
const IDENTITY_PREFIX: &str = "# dgmn-synth dataset ";

/// The preamble of the manifest of `shard`: the identity line for a part, nothing for a
/// whole manifest.
pub(super) fn part_preamble(shard: Shard, identity: &str) -> String {
    if shard.is_whole() {
        String::new()
    } else {
        format!("{IDENTITY_PREFIX}{identity}\n")
    }
}

/// The identity of the dataset in `dir`: a 64-bit FNV-1a hash of its `dataset.toml` and
/// `layout.toml` bytes (16 hex digits). Every shard of one dataset reads the same files, so
/// their parts carry the same identity; a part of another seed or other settings does not.
pub(super) fn dataset_identity(dir: &Path) -> Result<String> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for name in ["dataset.toml", scale::LAYOUT_FILE] {
        let path = dir.join(name);
        let bytes = match fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && name != "dataset.toml" => {
                Vec::new()
            }
            Err(e) => return Err(e).ctx(|| format!("cannot read {}", path.display())),
        };
        for b in bytes.iter().chain(b"\0") {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    Ok(format!("{h:016x}"))
}

/// Join the manifest parts of the dataset in `dir` into `manifest.csv` (see
/// [`merge`](super::merge)).
pub(super) fn merge(dir: &Path, observer: &dyn Observer) -> Result<MergeSummary> {
    let info_path = dir.join("dataset.toml");
    let text = fs::read_to_string(&info_path).ctx(|| {
        format!(
            "cannot read {} (is {} a dataset made by `dgmn synth`?)",
            info_path.display(),
            dir.display()
        )
    })?;
    let info = DatasetInfo::from_toml(&text)
        .map_err(super::WriteError::from)
        .ctx(|| format!("{} is malformed", info_path.display()))?;
    let lock = WriterLock::acquire(dir, Role::Merge)?;
    super::warn_unlocked(&lock, dir, observer);
    lock::remove_stray(dir, lock.held(), |t| t == MANIFEST_FILE)?;
    let identity = dataset_identity(dir)?;
    let texts = read_parts(dir, &identity)?;
    let count = info.config.count;
    let merged = manifest::merge_parts(&texts, count)?;
    let incomplete = match super::webdataset::merge_incomplete(dir, &info, &merged)? {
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
        return Err(refused(format!(
            "{} listed in the manifests {} missing or incomplete (first: {}); rerun their shards",
            if incomplete.len() == 1 {
                "1 item".to_string()
            } else {
                format!("{} items", incomplete.len())
            },
            if incomplete.len() == 1 { "is" } else { "are" },
            incomplete[0]
        )));
    }
    let out = dir.join(MANIFEST_FILE);
    dgmn_io::write_atomic(&out, merged.as_bytes())?;
    check_written(dir, [out.clone()])?;
    Ok(MergeSummary {
        parts: texts.len(),
        manifest: out,
        count,
    })
}

/// The manifest parts of `dir` (`(path, CSV text)`, their identity lines removed), every shard
/// of one count present, each of the dataset `identity`; a part of another dataset is
/// refused by name.
fn read_parts(dir: &Path, identity: &str) -> Result<Vec<(String, String)>> {
    let mut parts: Vec<(Shard, PathBuf)> = Vec::new();
    for entry in fs::read_dir(dir).ctx(|| format!("listing {}", dir.display()))? {
        let entry = entry.ctx(|| format!("listing {}", dir.display()))?;
        if let Some(s) = entry
            .file_name()
            .to_str()
            .and_then(manifest::parse_part_file_name)
        {
            parts.push((s, entry.path()));
        }
    }
    if parts.is_empty() {
        return Err(refused(format!(
            "no manifest parts (manifest.part-K-of-M.csv) in {}",
            dir.display()
        )));
    }
    parts.sort_by_key(|(s, _)| (s.m(), s.k()));
    let m = parts[0].0.m();
    if let Some((s, _)) = parts.iter().find(|(s, _)| s.m() != m) {
        return Err(refused(format!(
            "manifest parts of different shard counts in {} ({}/{m} and {s}); \
             remove the stale ones",
            dir.display(),
            parts[0].0.k()
        )));
    }
    let missing: Vec<String> = (1..=m)
        .filter(|k| !parts.iter().any(|(s, _)| s.k() == *k))
        .map(|k| format!("{k}/{m}"))
        .collect();
    if !missing.is_empty() {
        return Err(refused(format!(
            "shards {} have not written their manifest parts yet",
            missing.join(", ")
        )));
    }
    let mut texts = Vec::new();
    for (_, p) in &parts {
        let t = fs::read_to_string(p).ctx(|| format!("cannot read {}", p.display()))?;
        let (first, rest) = t.split_once('\n').unwrap_or((t.as_str(), ""));
        match first.strip_prefix(IDENTITY_PREFIX) {
            Some(id) if id.trim() == identity => {}
            Some(id) => {
                return Err(refused(format!(
                    "{} belongs to another dataset (identity {}, while {}'s dataset.toml and \
                 layout.toml give {identity}: another seed or other settings); it is not merged. \
                 Remove it and rerun its shard with this dataset's settings",
                    p.display(),
                    id.trim(),
                    dir.display()
                )));
            }
            None => {
                return Err(refused(format!(
                    "{} records no dataset identity (a part of another dataset, or written by \
                     an older dgmn); rerun its shard to write it again, then merge",
                    p.display()
                )));
            }
        }
        texts.push((p.display().to_string(), rest.to_string()));
    }
    Ok(texts)
}
