//! Whether the real droplet photographs are present (`DGMN_DROPLETS`, or
//! `../shared/droplets` beside the repository): the tests that need them are
//! then compiled as ordinary tests, otherwise as `#[ignore]`d ones, so that
//! `cargo test` reports them as "ignored, real photographs not found"
//! instead of passing silently.
//!
//! The check runs when the crate is built: it is redone when
//! `DGMN_DROPLETS` changes or the photographs' folder changes; after adding
//! the photographs to a build that did not have them, `touch` this file.

use std::path::PathBuf;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(dgmn_photos)");
    println!("cargo::rerun-if-env-changed=DGMN_DROPLETS");
    println!("cargo::rerun-if-changed=build.rs");
    let dir = std::env::var_os("DGMN_DROPLETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"))
                .join("../../../shared/droplets")
        });
    // Watch the folder only when it exists: a missing path would make
    // cargo rebuild the crate on every run.
    if dir.is_dir() {
        println!("cargo::rerun-if-changed={}", dir.display());
    }
    if dir.join("x1.png").is_file() {
        println!("cargo::rustc-cfg=dgmn_photos");
    }
}
