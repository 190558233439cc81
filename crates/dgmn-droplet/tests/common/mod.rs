//! Shared helpers of the integration tests.

use std::path::PathBuf;

/// Repository root (two levels above this crate).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The real photographs' folder (`DGMN_DROPLETS` or `../shared/droplets` beside the
/// repository), or `None` with a message when it is absent.
pub fn photos_dir(test: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("DGMN_DROPLETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("../shared/droplets"));
    if dir.join("x1.png").is_file() {
        Some(dir)
    } else {
        eprintln!(
            "SKIPPED {test}: real droplet photographs not found at {} (set DGMN_DROPLETS)",
            dir.display()
        );
        None
    }
}
