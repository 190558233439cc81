//! Helpers shared by the end-to-end tests of the `dgmn` binary (`mod common;` in each test
//! file): the binary as a [`Command`], fixtures, a params file, reading an [`Output`]'s text
//! and exit code, and the success and failure assertions.
//!
//! The fault corpus (`tests/faults`) has its own harness (`tests/faults/common.rs`).

// Not every test file uses every helper.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The job-array variables of Slurm and Kubernetes that `--shard auto` reads.
pub const ENGINE_VARS: [&str; 6] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
];

/// The binary under test, without the job-array variables ([`ENGINE_VARS`]) and the
/// `RUST_BACKTRACE` of the machine running the tests.
pub fn dgmn() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_dgmn"));
    for v in ENGINE_VARS {
        c.env_remove(v);
    }
    c.env_remove("RUST_BACKTRACE");
    c
}

/// A photograph of the shared fixtures (`fixtures/droplets/NAME`).
pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/droplets")
        .join(name)
}

/// The degradation parameters of [`params_file`].
pub const PARAMS: &str = "na = 0.1\nkd = 31\nks = 0.5\ngk = 31\ngs = 3.0\nkv = 40\ntheta = 90.0\n";

/// `dir/params.toml` holding [`PARAMS`].
pub fn params_file(dir: &Path) -> PathBuf {
    params_file_with(dir, PARAMS)
}

/// `dir/params.toml` holding `toml`.
pub fn params_file_with(dir: &Path, toml: &str) -> PathBuf {
    let p = dir.join("params.toml");
    fs::write(&p, toml).unwrap();
    p
}

/// The exit code of a run (-1 when a signal ended it).
pub fn exit_code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

/// A run's standard output.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A run's standard error.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A run's standard output followed by its standard error.
pub fn text(o: &Output) -> String {
    format!("{}{}", stdout(o), stderr(o))
}

/// A run that exited with `want` and did not panic; its [`text`].
#[track_caller]
pub fn code(o: &Output, want: i32) -> String {
    let t = text(o);
    assert_eq!(o.status.code(), Some(want), "exit code: {t}");
    assert!(!t.contains("panicked"), "{t}");
    t
}

/// A successful run; its standard output.
#[track_caller]
pub fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "failed: {}\n{}\n{}",
        o.status,
        stdout(o),
        stderr(o)
    );
    stdout(o)
}

/// A successful run; its standard error (what `--quiet` still prints).
#[track_caller]
pub fn ok_stderr(o: &Output) -> String {
    ok(o);
    stderr(o)
}

/// A failed run that did not panic; its standard error.
#[track_caller]
pub fn fail(o: &Output) -> String {
    let err = stderr(o);
    assert!(!o.status.success(), "dgmn should have failed: {err}");
    assert!(
        !err.contains("panicked"),
        "panic instead of an error: {err}"
    );
    err
}

/// Every file under `dir` (relative path → bytes); lock files (`.lock*`) and manifest parts
/// (`manifest.part-*`) are left out: they hold no data, and a one-machine run and shards
/// leave different ones.
pub fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if !name.starts_with(".lock") && !rel.starts_with("manifest.part-") {
                out.insert(rel, fs::read(&p).unwrap());
            }
        }
    }
    out
}
