//! What the fault tests need from the machine, found when the crate is built, so that a case
//! the machine cannot run is compiled as an `#[ignore]`d test with its reason (`cargo test`
//! reports it as ignored) instead of passing silently:
//!
//! * `cfg(dgmn_no_dev_full)`: there is no `/dev/full` (the full-stdout/stderr cases);
//! * `cfg(dgmn_no_tmpfs)`: a tmpfs cannot be mounted in an unprivileged user and mount
//!   namespace (`unshare -r -m`; the full-disk case).
//!
//! The checks are redone when this file changes (`touch` it after enabling namespaces).

use std::path::PathBuf;
use std::process::{Command, Stdio};

fn main() {
    println!("cargo::rustc-check-cfg=cfg(dgmn_no_dev_full)");
    println!("cargo::rustc-check-cfg=cfg(dgmn_no_tmpfs)");
    println!("cargo::rerun-if-changed=build.rs");
    if !std::path::Path::new("/dev/full").exists() {
        println!("cargo::rustc-cfg=dgmn_no_dev_full");
    }
    let probe = PathBuf::from(std::env::var_os("OUT_DIR").expect("cargo sets it")).join("tmpfs");
    let _ = std::fs::create_dir_all(&probe);
    let mounted = Command::new("unshare")
        .args([
            "-r", "-m", "mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs",
        ])
        .arg(&probe)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        println!("cargo::rustc-cfg=dgmn_no_tmpfs");
    }
}
