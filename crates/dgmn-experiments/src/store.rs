//! Append-only raw-results store: one JSON object per line, one line per
//! finished run, flushed as soon as it is written.
//!
//! On [`RawStore::open`] the existing lines are read back. A last line that
//! is incomplete (no final newline, or not valid JSON) is the trace of an
//! interrupted write: the file is truncated to the last complete line and
//! the run it described is simply redone. A corrupt line anywhere else is a
//! typed error ([`ExpError::CorruptStore`]), never silently dropped.
//!
//! Records carry a run key (see [`Keyed`]); runs whose key is already in the
//! store are skipped by the runners, so the key must contain every setting
//! that affects the result.

use crate::error::{ExpError, Result};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A record with a run key.
pub trait Keyed {
    /// The key that identifies the run (every result-affecting setting).
    fn key(&self) -> &str;
}

/// What [`RawStore::open`] found in an existing file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OpenReport {
    /// Complete records read.
    pub records: usize,
    /// Whether a half-written last line was found and cut off.
    pub repaired_tail: bool,
    /// Records whose key appeared earlier in the file (kept: the first).
    pub duplicates: usize,
}

/// An open raw-results file and the records already in it.
pub struct RawStore<R> {
    path: PathBuf,
    file: Mutex<File>,
    records: HashMap<String, R>,
    report: OpenReport,
}

impl<R: Keyed + Serialize + DeserializeOwned> RawStore<R> {
    /// Open (creating it and its directory if needed) the store at `path`,
    /// reading the records already there and repairing a half-written last
    /// line.
    ///
    /// # Errors
    /// I/O errors, or [`ExpError::CorruptStore`] for a corrupt line that is
    /// not the last one.
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        if let Some(dir) = path.parent()
            && !dir.as_os_str().is_empty()
        {
            std::fs::create_dir_all(dir).map_err(|e| ExpError::io(dir, e))?;
        }
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(ExpError::io(&path, e)),
        };
        let (records, keep_len, report) = parse_lines::<R>(&path, &bytes)?;
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| ExpError::io(&path, e))?;
        if keep_len < bytes.len() {
            file.set_len(keep_len as u64)
                .map_err(|e| ExpError::io(&path, e))?;
        }
        Ok(Self {
            path,
            file: Mutex::new(file),
            records,
            report,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// What was found when the file was opened.
    pub fn open_report(&self) -> OpenReport {
        self.report
    }

    /// Whether a run with this key is recorded (before this session).
    pub fn contains(&self, key: &str) -> bool {
        self.records.contains_key(key)
    }

    /// The record of a key read when the file was opened.
    pub fn get(&self, key: &str) -> Option<&R> {
        self.records.get(key)
    }

    /// Number of records read when the file was opened.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether the file held no record when opened.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// Take the records read at open time (the store stays usable for
    /// appending).
    pub fn take_records(&mut self) -> HashMap<String, R> {
        std::mem::take(&mut self.records)
    }

    /// Append one record as one line and flush it. Safe to call from many
    /// threads: a mutex serialises whole lines.
    ///
    /// # Errors
    /// Serialisation or I/O errors.
    pub fn append(&self, record: &R) -> Result<()> {
        let mut line = serde_json::to_vec(record)?;
        line.push(b'\n');
        let mut file = self
            .file
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        file.write_all(&line)
            .and_then(|()| file.flush())
            .map_err(|e| ExpError::io(&self.path, e))
    }
}

/// Parse the complete lines of `bytes`; returns the records, the length of
/// the valid prefix to keep, and the report.
fn parse_lines<R: Keyed + DeserializeOwned>(
    path: &Path,
    bytes: &[u8],
) -> Result<(HashMap<String, R>, usize, OpenReport)> {
    let mut records = HashMap::new();
    let mut report = OpenReport::default();
    let mut start = 0usize;
    let mut line_no = 0usize;
    while start < bytes.len() {
        line_no += 1;
        let (end, complete) = match bytes[start..].iter().position(|&b| b == b'\n') {
            Some(p) => (start + p, true),
            None => (bytes.len(), false),
        };
        let next = if complete { end + 1 } else { end };
        let is_last = next >= bytes.len();
        let text = &bytes[start..end];
        if text.iter().all(|b| b.is_ascii_whitespace()) {
            if is_last && !complete {
                return Ok((records, start, report));
            }
            start = next;
            continue;
        }
        match serde_json::from_slice::<R>(text) {
            Ok(r) if complete => {
                report.records += 1;
                let key = r.key().to_owned();
                match records.entry(key) {
                    std::collections::hash_map::Entry::Occupied(_) => report.duplicates += 1,
                    std::collections::hash_map::Entry::Vacant(v) => {
                        v.insert(r);
                    }
                }
            }
            // A last line without its newline was cut short while writing,
            // even if it happens to parse: redo it.
            Ok(_) => {
                report.repaired_tail = true;
                return Ok((records, start, report));
            }
            Err(e) => {
                if is_last {
                    report.repaired_tail = true;
                    return Ok((records, start, report));
                }
                return Err(ExpError::CorruptStore {
                    path: path.to_path_buf(),
                    line: line_no,
                    message: e.to_string(),
                });
            }
        }
        start = next;
    }
    Ok((records, bytes.len(), report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Rec {
        key: String,
        v: f64,
    }
    impl Keyed for Rec {
        fn key(&self) -> &str {
            &self.key
        }
    }

    fn rec(k: &str, v: f64) -> Rec {
        Rec { key: k.into(), v }
    }

    #[test]
    fn append_and_reopen() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("raw/x.jsonl");
        {
            let s = RawStore::<Rec>::open(&p).unwrap();
            assert!(s.is_empty());
            s.append(&rec("a", 1.0)).unwrap();
            s.append(&rec("b", 0.1 + 0.2)).unwrap();
        }
        let s = RawStore::<Rec>::open(&p).unwrap();
        assert_eq!(s.len(), 2);
        // Floats round-trip exactly.
        assert_eq!(s.get("b").unwrap().v, 0.1 + 0.2);
        assert!(!s.open_report().repaired_tail);
    }

    #[test]
    fn half_written_last_line_is_cut_and_redone() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.jsonl");
        let a = serde_json::to_string(&rec("a", 1.0)).unwrap();
        let b = serde_json::to_string(&rec("b", 2.0)).unwrap();
        std::fs::write(&p, format!("{a}\n{}", &b[..b.len() / 2])).unwrap();
        {
            let s = RawStore::<Rec>::open(&p).unwrap();
            assert_eq!(s.len(), 1);
            assert!(s.open_report().repaired_tail);
            assert!(!s.contains("b"));
            s.append(&rec("b", 2.0)).unwrap();
        }
        assert_eq!(std::fs::read_to_string(&p).unwrap(), format!("{a}\n{b}\n"));
    }

    #[test]
    fn complete_json_without_newline_is_redone() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.jsonl");
        let a = serde_json::to_string(&rec("a", 1.0)).unwrap();
        std::fs::write(&p, &a).unwrap();
        let s = RawStore::<Rec>::open(&p).unwrap();
        assert_eq!(s.len(), 0);
        assert!(s.open_report().repaired_tail);
        assert_eq!(std::fs::read(&p).unwrap().len(), 0);
    }

    #[test]
    fn corrupt_middle_line_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.jsonl");
        let a = serde_json::to_string(&rec("a", 1.0)).unwrap();
        std::fs::write(&p, format!("{a}\n{{garbage\n{a}\n")).unwrap();
        match RawStore::<Rec>::open(&p) {
            Err(ExpError::CorruptStore { line, .. }) => assert_eq!(line, 2),
            Err(e) => panic!("unexpected error {e}"),
            Ok(_) => panic!("corrupt middle line accepted"),
        }
    }

    #[test]
    fn duplicates_keep_the_first() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.jsonl");
        let a1 = serde_json::to_string(&rec("a", 1.0)).unwrap();
        let a2 = serde_json::to_string(&rec("a", 2.0)).unwrap();
        std::fs::write(&p, format!("{a1}\n{a2}\n\n")).unwrap();
        let s = RawStore::<Rec>::open(&p).unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(s.open_report().duplicates, 1);
        assert_eq!(s.get("a").unwrap().v, 1.0);
    }
}
