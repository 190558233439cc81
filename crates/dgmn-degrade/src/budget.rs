//! Limits that follow from the image and the machine: how large a kernel
//! may be for an image, and how much memory a renderer or a PSF needs,
//! estimated **before** anything is allocated.
//!
//! * **Kernels against the image** ([`kernel_side_limit`]): a kernel side
//!   above `4 · max(rows, cols) + 1` is refused. From every pixel such a
//!   kernel reaches more than one image width past the edges, where the
//!   renderer's edge-replicated padding is all there is: it cannot add
//!   anything but a pull toward the border's mean. Table 3's largest
//!   kernels (131 px) pass for any image of at least 33 px.
//! * **Memory** ([`render_bytes`], [`psf_bytes`]): the FFT grids, spectra
//!   and kernel buffers are counted from the same sizes the code allocates,
//!   and a plan above [`MAX_WORKING_BYTES`] (4 GiB) is refused with the
//!   estimate in the message. For scale: a 230×230 renderer with Table 3's
//!   largest kernels needs about 5 MiB, a 4096×4096 one about 0.4 GiB.

use crate::error::{DegradeError, Result};
use dgmn_optics::good_fft_size;

/// The most working memory one renderer (with one thread's scratch) or
/// one composite PSF may need: 4 GiB.
pub const MAX_WORKING_BYTES: u64 = 4 << 30;

/// The largest kernel side for a `rows × cols` image: `4 · max(rows, cols) + 1`
/// (see the module docs).
pub fn kernel_side_limit(rows: usize, cols: usize) -> usize {
    rows.max(cols).saturating_mul(4).saturating_add(1)
}

/// Check a kernel side against [`kernel_side_limit`].
///
/// # Errors
/// [`DegradeError::KernelTooLargeForImage`].
pub fn check_kernel_for_image(
    name: &'static str,
    size: usize,
    rows: usize,
    cols: usize,
) -> Result<()> {
    let limit = kernel_side_limit(rows, cols);
    if size > limit {
        return Err(DegradeError::KernelTooLargeForImage {
            name,
            size,
            limit,
            rows,
            cols,
        });
    }
    Ok(())
}

/// `bytes` in human units for messages (`3.2 GiB`, `512 MiB`).
pub fn gib(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= (1u64 << 30) as f64 {
        format!("{:.1} GiB", b / (1u64 << 30) as f64)
    } else {
        format!("{:.0} MiB", (b / (1u64 << 20) as f64).ceil())
    }
}

fn sq(n: usize) -> u64 {
    (n as u64).saturating_mul(n as u64)
}

/// Bytes of one `f32` complex spectrum of the real 2-D FFT of `nr × nc`.
fn spectrum_bytes(nr: usize, nc: usize) -> u64 {
    ((nc / 2 + 1) as u64)
        .saturating_mul(nr as u64)
        .saturating_mul(8)
}

/// Estimated bytes of a [`crate::Renderer`] for `rows × cols` images and
/// kernels up to `max_kd`, `max_gk` and a motion kernel of side `max_mv`,
/// with one [`crate::RenderScratch`] (`mixture` Gaussian components): the
/// cached ideal spectrum, two scratch spectra, the FFT rows, the kernel
/// buffers, the 1-D factors and the noise normals, as allocated.
pub fn render_bytes(
    rows: usize,
    cols: usize,
    max_kd: usize,
    max_gk: usize,
    max_mv: usize,
    mixture: usize,
) -> u64 {
    let cmax = max_kd
        .saturating_add(max_gk)
        .saturating_add(max_mv)
        .saturating_sub(2);
    let pad = cmax / 2;
    let nr = good_fft_size(rows.saturating_add(2 * pad));
    let nc = good_fft_size(cols.saturating_add(2 * pad));
    let spectra = spectrum_bytes(nr, nc).saturating_mul(3);
    let rows_buf = ((nr + nc) as u64).saturating_mul(8 * 4);
    let kernels = (sq(max_kd) + sq(max_mv) + sq(max_kd + max_mv)).saturating_mul(8);
    let factors = ((nc / 2 + 1 + nr) as u64)
        .saturating_mul(4)
        .saturating_mul(mixture as u64);
    let images = (rows as u64)
        .saturating_mul(cols as u64)
        .saturating_mul(4 * 3);
    spectra
        .saturating_add(rows_buf)
        .saturating_add(kernels)
        .saturating_add(factors)
        .saturating_add(images)
}

/// Estimated peak bytes of [`crate::psf`] for kernels of sides `kd`, `gk`
/// and (if any) `mv`: the three kernels plus the largest full convolution
/// (FFT spectra in `f64` and the result) of their composition.
pub fn psf_bytes(kd: usize, gk: usize, mv: Option<usize>) -> u64 {
    let conv = |a: usize, b: usize| -> u64 {
        let out = a + b - 1;
        let result = sq(out).saturating_mul(8);
        if sq(a).saturating_mul(sq(b)) <= 1 << 20 {
            result
        } else {
            let n = good_fft_size(out);
            ((n / 2 + 1) as u64)
                .saturating_mul(n as u64)
                .saturating_mul(16 * 2)
                .saturating_add(result)
        }
    };
    let mut total = (sq(kd) + sq(gk) + sq(mv.unwrap_or(0))).saturating_mul(8);
    let mut peak = conv(kd, gk);
    if let Some(m) = mv {
        peak = peak.max(
            sq(kd + gk - 1)
                .saturating_mul(8)
                .saturating_add(conv(kd + gk - 1, m)),
        );
    }
    total = total.saturating_add(peak);
    total
}

/// Check an estimate against [`MAX_WORKING_BYTES`].
///
/// # Errors
/// [`DegradeError::TooMuchMemory`] naming `what`.
pub fn check_bytes(what: impl FnOnce() -> String, bytes: u64) -> Result<()> {
    if bytes > MAX_WORKING_BYTES {
        return Err(DegradeError::TooMuchMemory {
            what: what(),
            bytes,
            limit: MAX_WORKING_BYTES,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_and_estimates() {
        assert_eq!(kernel_side_limit(230, 100), 921);
        assert!(check_kernel_for_image("kd", 921, 230, 230).is_ok());
        let e = check_kernel_for_image("kd", 923, 230, 230).unwrap_err();
        assert!(e.to_string().contains("921"), "{e}");
        // Table 3's largest kernels on 230×230: a few MiB.
        let b = render_bytes(230, 230, 131, 121, 53, 3);
        assert!(b > 1 << 20 && b < 16 << 20, "{b}");
        let big = render_bytes(4096, 4096, 131, 121, 53, 3);
        assert!(big < MAX_WORKING_BYTES, "{}", gib(big));
        assert!(render_bytes(230, 230, 100_001, 71, 53, 3) > MAX_WORKING_BYTES);
        assert!(psf_bytes(8191, 8191, Some(4099)) > MAX_WORKING_BYTES);
        assert!(psf_bytes(131, 121, Some(53)) < 16 << 20);
        assert_eq!(gib(3 << 30), "3.0 GiB");
        assert!(check_bytes(|| "x".into(), MAX_WORKING_BYTES + 1).is_err());
    }
}
