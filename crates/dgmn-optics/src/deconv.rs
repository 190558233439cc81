//! Richardson–Lucy deconvolution with a known PSF (Richardson 1972, Lucy 1974): the
//! maximum-likelihood estimate of a non-negative scene under Poisson noise, by the
//! multiplicative update `u ← u · (hᵀ ∗ (d / (h ∗ u)))`. Stopping after a few tens of
//! iterations regularises it (it converges from the smooth start toward the data, sharp
//! features first). Used to sharpen a blurred photograph before its droplet is segmented
//! again with the fitted PSF (`dgmn_fit::job`).

use crate::error::{OpticsError, Result};
use crate::fft::FftConvolver;
use crate::kernel::Kernel;
use ndarray::{Array2, ArrayView2};

/// `iterations` Richardson–Lucy updates of `image` (values `> 0`; smaller ones are raised to
/// `1e-6`) blurred by `psf`, starting from the image's mean. Borders are edge-replicated.
/// Plans are made once; each iteration costs four FFTs of the padded image.
///
/// # Errors
/// An empty or non-finite image, or zero iterations.
pub fn richardson_lucy(
    image: ArrayView2<'_, f32>,
    psf: &Kernel,
    iterations: usize,
) -> Result<Array2<f32>> {
    let (h, w) = image.dim();
    if h == 0 || w == 0 {
        return Err(OpticsError::EmptyImage { rows: h, cols: w });
    }
    if iterations == 0 {
        return Err(OpticsError::InvalidKernel(
            "Richardson–Lucy needs at least one iteration".into(),
        ));
    }
    let (kr, kc) = psf.dim();
    let conv = FftConvolver::new(h, w, kr, kc)?;
    let mut work = conv.new_work();
    let mut k = conv.new_spectrum();
    let mut kt = conv.new_spectrum();
    conv.kernel_spectrum(psf.view(), &mut work, &mut k)?;
    let a = psf.view();
    let flipped = Array2::from_shape_fn((kr, kc), |(r, c)| a[[kr - 1 - r, kc - 1 - c]]);
    conv.kernel_spectrum(flipped.view(), &mut work, &mut kt)?;
    let data = image.mapv(|v| v.max(1e-6));
    if let Some(((row, col), _)) = data.indexed_iter().find(|(_, v)| !v.is_finite()) {
        return Err(OpticsError::NonFiniteImage { row, col });
    }
    let mean = data.iter().map(|&v| f64::from(v)).sum::<f64>() / (h * w) as f64;
    let mut est = Array2::from_elem((h, w), mean as f32);
    let mut spec = conv.new_spectrum();
    let mut tmp = Array2::<f32>::zeros((h, w));
    for _ in 0..iterations {
        conv.image_spectrum(est.view(), &mut work, &mut spec)?;
        spec.mul_assign(&k)?;
        conv.inverse(&mut spec, &mut work, tmp.view_mut())?;
        ndarray::Zip::from(&mut tmp)
            .and(&data)
            .for_each(|t, &d| *t = d / t.max(1e-6));
        conv.image_spectrum(tmp.view(), &mut work, &mut spec)?;
        spec.mul_assign(&kt)?;
        conv.inverse(&mut spec, &mut work, tmp.view_mut())?;
        ndarray::Zip::from(&mut est)
            .and(&tmp)
            .for_each(|e, &c| *e = (*e * c.max(0.0)).max(1e-6));
    }
    Ok(est)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::defocus::gaussian_kernel;

    /// A blurred step is sharpened: its 25–75 % width shrinks, its levels stay.
    #[test]
    fn sharpens_a_blurred_edge() {
        let sharp = Array2::from_shape_fn((64, 64), |(_, c)| if c < 32 { 0.1f32 } else { 0.9 });
        let k = gaussian_kernel(21, 3.0).unwrap();
        let conv = FftConvolver::new(64, 64, 21, 21).unwrap();
        let blurred = conv.convolve(sharp.view(), &k).unwrap();
        let width = |img: &Array2<f32>| {
            let row = img.row(32);
            let a = row.iter().position(|&v| v > 0.3).unwrap();
            let b = row.iter().position(|&v| v > 0.7).unwrap();
            b - a
        };
        let rl = richardson_lucy(blurred.view(), &k, 40).unwrap();
        assert!(
            width(&rl) < width(&blurred),
            "{} vs {}",
            width(&rl),
            width(&blurred)
        );
        assert!((rl[[32, 5]] - 0.1).abs() < 0.02 && (rl[[32, 58]] - 0.9).abs() < 0.02);
        assert!(richardson_lucy(blurred.view(), &k, 0).is_err());
    }
}
