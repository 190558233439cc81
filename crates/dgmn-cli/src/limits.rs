//! Limits of the command line that follow from the machine, checked before anything is
//! allocated or started (README, "Exit codes, bad input and limits"):
//!
//! * **threads** ([`check_threads`]): `--threads N` at most [`THREADS_PER_CORE`] (64) × the
//!   cores `std::thread::available_parallelism` reports (128 on 2 cores); more only costs
//!   start-up time (100000 threads took 75–154 s to start before an error) and memory for
//!   their stacks. A larger value is a usage error (exit 2) naming the cap.
//! * **pixels** ([`check_pixels`]): the images a command holds at once, times the bytes per
//!   pixel of what it computes on them, estimated from the headers before anything is decoded
//!   and refused above [`MAX_WORKING_BYTES`] (4 GiB, the renderers' rule in
//!   `dgmn_degrade::budget`).

use anyhow::Result;
use std::path::Path;

/// Threads per core `--threads` may ask for.
pub const THREADS_PER_CORE: usize = 64;

/// The most working memory a command's images and their metric or fit may need: 4 GiB
/// (`dgmn_degrade::MAX_WORKING_BYTES`, the renderers' limit).
pub const MAX_WORKING_BYTES: u64 = dgmn_degrade::MAX_WORKING_BYTES;

/// Bytes per pixel of a photograph in `dgmn fit` (measured: a 4000×4000 photograph took
/// 3.5 GB, about 220 B/px) and `dgmn compare` (both images, their segmentation, edge profiles
/// and smoothed copies), rounded up.
pub const FIT_BYTES_PER_PIXEL: u64 = 256;

/// The largest `--threads` on this machine: [`THREADS_PER_CORE`] × the available cores.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    THREADS_PER_CORE.saturating_mul(cores)
}

/// Check `--threads N` (`opt` names the option) against [`max_threads`]; `None` (all cores)
/// passes. Use it before building a thread pool.
///
/// # Errors
/// A [`crate::exit::Usage`] error (exit 2) naming the cap.
pub fn check_threads(opt: &str, threads: Option<usize>) -> Result<()> {
    let cap = max_threads();
    match threads {
        Some(n) if n > cap => Err(crate::exit::usage(format!(
            "{opt} {n} is above the limit of {cap} ({THREADS_PER_CORE} per core × {} cores); \
             more threads than that only cost start-up time and memory",
            cap / THREADS_PER_CORE
        ))),
        _ => Ok(()),
    }
}

/// `bytes` in GiB or MiB for messages.
pub fn human(bytes: u64) -> String {
    dgmn_degrade::budget::gib(bytes)
}

/// Refuse work on a `rows × cols` image whose estimated memory, `bytes_per_pixel` per pixel
/// (`what` says for what, `hint` how to make it smaller), is above [`MAX_WORKING_BYTES`].
///
/// # Errors
/// A message naming the file, its size, the estimate and the limit.
pub fn check_pixels(
    path: &Path,
    (rows, cols): (usize, usize),
    bytes_per_pixel: u64,
    what: &str,
    hint: &str,
) -> Result<()> {
    let px = (rows as u64).saturating_mul(cols as u64);
    let bytes = px.saturating_mul(bytes_per_pixel);
    if bytes > MAX_WORKING_BYTES {
        anyhow::bail!(
            "{}: a {cols}×{rows} image is too large for {what}: about {} of memory \
             ({bytes_per_pixel} B/px), above the limit of {} (at most {} Mpx; estimated before \
             decoding); {hint}",
            path.display(),
            human(bytes),
            human(MAX_WORKING_BYTES),
            MAX_WORKING_BYTES / bytes_per_pixel / 1_000_000,
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_and_pixels() {
        assert!(check_threads("--threads", None).is_ok());
        assert!(check_threads("--threads", Some(max_threads())).is_ok());
        let e = check_threads("--threads", Some(max_threads() + 1)).unwrap_err();
        assert!(e.is::<crate::exit::Usage>(), "{e}");
        assert!(e.to_string().contains(&max_threads().to_string()), "{e}");
        let p = Path::new("x.png");
        assert!(check_pixels(p, (4096, 4096), 256, "a fit", "crop it").is_ok());
        let e = check_pixels(p, (4097, 4096), 256, "a fit", "crop it").unwrap_err();
        assert!(e.to_string().contains("4.0 GiB") && e.to_string().contains("crop it"));
    }
}
