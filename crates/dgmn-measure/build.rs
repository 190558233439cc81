//! Whether the real camera frames are present (`DGMN_DROPLETS`, or `../shared/droplets` beside
//! the repository, with its `frames/` folder of whole JPEG frames): the tests that need them are
//! then compiled as ordinary tests, otherwise as `#[ignore]`d ones, so that `cargo test` reports
//! them as "ignored, real frames not found" instead of passing silently.
//!
//! The check runs when the crate is built: it is redone when `DGMN_DROPLETS` changes or the
//! folder changes; after adding the frames to a build that did not have them, `touch` this file.

use std::path::PathBuf;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(dgmn_frames)");
    println!("cargo::rerun-if-env-changed=DGMN_DROPLETS");
    println!("cargo::rerun-if-changed=build.rs");
    let dir = std::env::var_os("DGMN_DROPLETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets it"))
                .join("../../../shared/droplets")
        });
    // Watch the folder only when it exists: a missing path would make cargo rebuild the crate
    // on every run.
    let frames = dir.join("frames");
    if frames.is_dir() {
        println!("cargo::rerun-if-changed={}", frames.display());
        let any_jpeg = std::fs::read_dir(&frames).is_ok_and(|d| {
            d.flatten().any(|e| {
                e.path()
                    .extension()
                    .is_some_and(|x| x.eq_ignore_ascii_case("jpg"))
            })
        });
        if any_jpeg {
            println!("cargo::rustc-cfg=dgmn_frames");
        }
    }
}
