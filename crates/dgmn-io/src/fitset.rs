//! A fit's output files as one set.
//!
//! `dgmn fit` writes a dozen files into its `--out` directory, one atomic rename each. A fit
//! killed in the middle of that (or a full disk, or two fits on one directory) would leave
//! `params.toml` of one fit beside `ideal.png` and `report.json` of another, and a reader
//! could not tell. So the writer first replaces [`FIT_SET_FILE`] by a marker saying the set
//! is being written, then writes the files, then writes [`FIT_SET_FILE`] again with the CRC-32
//! of every file (like a `SHA256SUMS`). A reader ([`check_fit_set`]) accepts the files it uses
//! only if they are listed there with those checksums; a directory without the file (a fit of
//! an older version, or one written by hand) is accepted unchecked.

use crate::{IoError, write_atomic};
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};

/// The name of the set file in a fit directory.
pub const FIT_SET_FILE: &str = "outputs.crc32";

const HEADER: &str = "# dgmn fit outputs: CRC-32 and name of every file of this fit";
const BEING_WRITTEN: &str = "# dgmn fit outputs: being written (an interrupted fit leaves this)";

/// What [`check_fit_set`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitSetStatus {
    /// The files checked are listed with these checksums.
    Verified,
    /// The directory has no set file (an older fit, or one written by hand).
    Unchecked,
}

/// Mark `dir`'s set as being written (before its files are replaced).
///
/// # Errors
/// The marker cannot be written.
pub fn begin_fit_set(dir: &Path) -> Result<(), IoError> {
    write_atomic(
        dir.join(FIT_SET_FILE),
        format!("{BEING_WRITTEN}\n").as_bytes(),
    )
}

/// Record the set of `files` (`(name, bytes)`, as written into `dir`).
///
/// # Errors
/// The set file cannot be written.
pub fn finish_fit_set(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), IoError> {
    let mut text = format!("{HEADER}\n");
    for (name, bytes) in files {
        let _ = writeln!(text, "{:08x}  {name}", crc32fast::hash(bytes));
    }
    write_atomic(dir.join(FIT_SET_FILE), text.as_bytes())
}

fn mixed(dir: &Path, detail: String) -> IoError {
    IoError::MixedFitSet {
        path: dir.to_path_buf(),
        detail,
    }
}

/// Check that the files `names` of the fit directory `dir` belong to one fit: each listed in
/// [`FIT_SET_FILE`] with its checksum. Reading the files costs one pass over their bytes.
///
/// # Errors
/// [`IoError::MixedFitSet`] when the set was being written (an interrupted fit), a file is
/// missing from the list, or its bytes are not those listed; an unreadable file.
pub fn check_fit_set(dir: &Path, names: &[&str]) -> Result<FitSetStatus, IoError> {
    let set = dir.join(FIT_SET_FILE);
    let text = match fs::read_to_string(&set) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(FitSetStatus::Unchecked),
        Err(e) => {
            return Err(IoError::Io {
                path: set,
                source: e,
            });
        }
    };
    if text.starts_with(BEING_WRITTEN) {
        return Err(mixed(
            dir,
            "its files were being written when that `dgmn fit` stopped (killed, or a full disk), \
             so they may come from two fits; rerun the fit with this --out"
                .into(),
        ));
    }
    if !text.starts_with(HEADER) {
        return Err(mixed(
            dir,
            format!("{FIT_SET_FILE} is not a dgmn fit set file"),
        ));
    }
    let mut listed: Vec<(u32, &str)> = Vec::new();
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let parsed = line
            .split_once("  ")
            .and_then(|(c, n)| u32::from_str_radix(c, 16).ok().map(|c| (c, n)));
        match parsed {
            Some(p) => listed.push(p),
            None => {
                return Err(mixed(
                    dir,
                    format!("{FIT_SET_FILE}: malformed line {line:?}"),
                ));
            }
        }
    }
    for &name in names {
        let Some(&(crc, _)) = listed.iter().find(|(_, n)| *n == name) else {
            return Err(mixed(
                dir,
                format!("{name} is not one of the fit's files listed in {FIT_SET_FILE}"),
            ));
        };
        let p: PathBuf = dir.join(name);
        let bytes = fs::read(&p).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                mixed(
                    dir,
                    format!("{name} is listed in {FIT_SET_FILE} but missing"),
                )
            } else {
                IoError::Io { path: p, source: e }
            }
        })?;
        if crc32fast::hash(&bytes) != crc {
            return Err(mixed(
                dir,
                format!(
                    "{name} is not the file this fit wrote (its CRC-32 differs from \
                     {FIT_SET_FILE}): the directory mixes two fits or the file was changed; \
                     rerun the fit with this --out"
                ),
            ));
        }
    }
    Ok(FitSetStatus::Verified)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn files() -> Vec<(String, Vec<u8>)> {
        vec![
            ("params.toml".into(), b"na = 0.1\n".to_vec()),
            ("report.json".into(), b"{}".to_vec()),
        ]
    }

    #[test]
    fn a_set_is_verified_and_a_mix_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        assert_eq!(
            check_fit_set(d, &["params.toml"]).unwrap(),
            FitSetStatus::Unchecked
        );
        begin_fit_set(d).unwrap();
        let e = check_fit_set(d, &["params.toml"]).unwrap_err().to_string();
        assert!(e.contains("being written") || e.contains("stopped"), "{e}");
        for (n, b) in files() {
            fs::write(d.join(n), b).unwrap();
        }
        finish_fit_set(d, &files()).unwrap();
        assert_eq!(
            check_fit_set(d, &["params.toml", "report.json"]).unwrap(),
            FitSetStatus::Verified
        );
        // Another fit's params.toml over this one's.
        fs::write(d.join("params.toml"), b"na = 0.2\n").unwrap();
        let e = check_fit_set(d, &["params.toml"]).unwrap_err().to_string();
        assert!(
            e.contains("params.toml") && e.contains("mixes two fits"),
            "{e}"
        );
        // A file the set does not list.
        let e = check_fit_set(d, &["ideal.png"]).unwrap_err().to_string();
        assert!(e.contains("ideal.png") && e.contains("not one of"), "{e}");
        fs::remove_file(d.join("report.json")).unwrap();
        let e = check_fit_set(d, &["report.json"]).unwrap_err().to_string();
        assert!(e.contains("missing"), "{e}");
    }
}
