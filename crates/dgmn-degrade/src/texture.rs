//! The spatial texture of a camera's noise: white (eq. 1 as printed), correlated by a small
//! kernel, or shaped by the camera's JPEG coding.
//!
//! A photograph's noise is rarely white: demosaicing, a sensor's crosstalk and above all JPEG
//! compression correlate neighbouring pixels (on the JPEG frames of `../shared/droplets` the
//! lag-1 correlation of the background noise is ≈ 0.5). DGMN's noise σ(I)·z with white `z`
//! reproduces the noise *level* of such a photograph but not its *texture*, and a classifier
//! tells the two apart from the noise alone. [`NoiseTexture`] adds the texture:
//!
//! * [`NoiseTexture::White`]: `z` white (the default; the paper's eq. 1).
//! * [`NoiseTexture::Kernel`]: `z = k ⋆ n` with `n` white and `k` a small kernel with
//!   `Σ k² = 1`, so every pixel keeps unit variance (the noise level function is unchanged)
//!   and the autocorrelation of `z` is `k ⋆ k`. [`NoiseTexture::kernel_from_correlation`]
//!   makes `k` from a measured autocorrelation (spectral factorisation).
//! * [`NoiseTexture::Jpeg`]: after the noise, the image is coded as the camera codes it: 8-bit
//!   samples, the 8 × 8 block DCT of JPEG (ITU-T T.81, A.3.3), quantisation by the camera's
//!   own luminance table (read from its files, `dgmn_io::jpeg_luma_table`), and the inverse. Entropy
//!   coding is lossless, so this is exactly what JPEG does to the pixel values, up to the
//!   rounding of an implementation's integer DCT. The noise model's σ is then the *sensor's*
//!   noise before coding ([`jpeg_noise_gain`] calibrates it against the coded σ that a
//!   photograph shows).
//!
//! The stages are plain `f32` arithmetic in a fixed order (no fused operations), so they give
//! the same bits on every instruction set. A noise-free render (no noise seed) is neither
//! filtered nor coded: the texture belongs to the noise.

use crate::error::{DegradeError, Result};
use crate::normals::fill_standard_normals;
use ndarray::{Array2, ArrayView2, ArrayViewMut2};
use serde::{Deserialize, Serialize};

/// Largest side of a texture kernel.
pub const MAX_TEXTURE_KERNEL: usize = 9;

/// How the noise of a render is textured (see the module documentation).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum NoiseTexture {
    /// White noise.
    #[default]
    White,
    /// The normals correlated by a kernel of odd side `size` (row-major `taps`, `Σ taps² =
    /// 1`).
    Kernel {
        /// Side of the kernel (odd, at most [`MAX_TEXTURE_KERNEL`]).
        size: usize,
        /// The `size²` taps, row-major.
        taps: Vec<f32>,
    },
    /// The camera's JPEG coding of 8-bit samples with a luminance quantisation table.
    Jpeg {
        /// The 64 quantisation steps in natural (row-major) order, `table[8·v + u]` for
        /// vertical frequency `v` and horizontal frequency `u`.
        table: Vec<u16>,
        /// The column and row (0–7) of the image's first pixel within its 8 × 8 block (a crop
        /// of a JPEG frame keeps the frame's block grid).
        #[serde(default)]
        grid_offset: [usize; 2],
        /// An optional kernel that correlates the sensor noise before coding (`size`, taps
        /// as in [`NoiseTexture::Kernel`]); empty = white sensor noise.
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        pre_kernel: Vec<f32>,
    },
}

impl NoiseTexture {
    /// Whether this is white noise (the default, which files leave out).
    pub fn is_white(&self) -> bool {
        matches!(self, NoiseTexture::White)
    }

    /// Whether two textures code the same way, whatever their JPEG block grid's offset (the
    /// offset depends on where a window lies in its frame, not on the camera).
    pub fn same_coding(&self, other: &NoiseTexture) -> bool {
        self.at_grid_origin() == other.at_grid_origin()
    }

    /// Whether two textures are one camera's coding: the same kind and, for JPEG coding, the
    /// same table, whatever the block grid's offset and the sensor's correlation before the
    /// coding (`pre_kernel`, which a camera model estimates from each photograph and pools).
    pub fn same_codec(&self, other: &NoiseTexture) -> bool {
        match (self, other) {
            (NoiseTexture::Jpeg { table: a, .. }, NoiseTexture::Jpeg { table: b, .. }) => a == b,
            _ => self.same_coding(other),
        }
    }

    /// The same texture with a JPEG block grid starting at the image's first pixel.
    pub fn at_grid_origin(&self) -> NoiseTexture {
        match self {
            NoiseTexture::Jpeg {
                table, pre_kernel, ..
            } => NoiseTexture::Jpeg {
                table: table.clone(),
                grid_offset: [0, 0],
                pre_kernel: pre_kernel.clone(),
            },
            other => other.clone(),
        }
    }

    /// A short description for summaries.
    pub fn describe(&self) -> String {
        match self {
            NoiseTexture::White => "white".into(),
            NoiseTexture::Kernel { size, .. } => format!("correlated by a {size}×{size} kernel"),
            NoiseTexture::Jpeg {
                table, pre_kernel, ..
            } => {
                let q = jpeg_quality_estimate(table)
                    .map(|q| format!(" (≈ IJG quality {q})"))
                    .unwrap_or_default();
                let pre = if pre_kernel.is_empty() {
                    String::new()
                } else {
                    let s = (pre_kernel.len() as f64).sqrt().round() as usize;
                    format!(", sensor noise correlated by a {s}×{s} kernel")
                };
                format!("JPEG coding with the camera's luminance table{q}{pre}")
            }
        }
    }

    /// Check the kernel or table.
    ///
    /// # Errors
    /// A kernel of even or too large a side, taps of the wrong count, non-finite taps or taps
    /// whose squares do not sum to 1 (within 1e-3); a table without 64 entries or with a zero
    /// step; a grid offset above 7.
    pub fn validate(&self) -> Result<()> {
        let bad =
            |name: &'static str, reason: String| DegradeError::InvalidTexture { name, reason };
        let check_kernel = |name: &'static str, size: usize, taps: &[f32]| -> Result<()> {
            if size % 2 == 0 || size > MAX_TEXTURE_KERNEL {
                return Err(bad(
                    name,
                    format!("side {size} (must be odd and at most {MAX_TEXTURE_KERNEL})"),
                ));
            }
            if taps.len() != size * size {
                return Err(bad(
                    name,
                    format!("{} taps for a {size}×{size} kernel", taps.len()),
                ));
            }
            if let Some(t) = taps.iter().find(|t| !t.is_finite()) {
                return Err(bad(name, format!("a non-finite tap {t}")));
            }
            let e: f64 = taps.iter().map(|&t| f64::from(t) * f64::from(t)).sum();
            if (e - 1.0).abs() > 1e-3 {
                return Err(bad(
                    name,
                    format!("Σ taps² = {e} (must be 1, so that the noise level is kept)"),
                ));
            }
            Ok(())
        };
        match self {
            NoiseTexture::White => Ok(()),
            NoiseTexture::Kernel { size, taps } => check_kernel("texture kernel", *size, taps),
            NoiseTexture::Jpeg {
                table,
                grid_offset,
                pre_kernel,
            } => {
                if table.len() != 64 {
                    return Err(bad(
                        "JPEG table",
                        format!("{} entries (must be 64)", table.len()),
                    ));
                }
                if let Some(i) = table.iter().position(|&q| q == 0) {
                    return Err(bad("JPEG table", format!("step {i} is 0")));
                }
                if grid_offset.iter().any(|&o| o > 7) {
                    return Err(bad(
                        "JPEG grid offset",
                        format!("{grid_offset:?} (each must be 0 to 7)"),
                    ));
                }
                if !pre_kernel.is_empty() {
                    let s = (pre_kernel.len() as f64).sqrt().round() as usize;
                    check_kernel("JPEG pre-kernel", s, pre_kernel)?;
                }
                Ok(())
            }
        }
    }

    /// The kernel whose autocorrelation is closest to `corr` (the standardised noise's
    /// autocorrelation `corr[(dy + r)·(2r + 1) + (dx + r)]` at lags `|dy|, |dx| ≤ r`, 1 at the
    /// centre, symmetric), by spectral factorisation: the correlation is padded to a 32 × 32
    /// torus, its power spectrum clipped at 0, and the kernel is the inverse transform of the
    /// spectrum's square root (zero phase), cut to `(2r + 1)²` taps and renormalised to `Σ k²
    /// = 1`. The cut and the clipping make the result approximate; its own autocorrelation is
    /// [`kernel_autocorrelation`].
    ///
    /// # Errors
    /// A correlation of the wrong length (not an odd square of side ≤ [`MAX_TEXTURE_KERNEL`])
    /// or with non-finite values.
    pub fn kernel_from_correlation(corr: &[f64]) -> Result<NoiseTexture> {
        let side = (corr.len() as f64).sqrt().round() as usize;
        if side * side != corr.len() || side % 2 == 0 || side > MAX_TEXTURE_KERNEL {
            return Err(DegradeError::InvalidTexture {
                name: "noise correlation",
                reason: format!(
                    "{} values (must be an odd square of side at most {MAX_TEXTURE_KERNEL})",
                    corr.len()
                ),
            });
        }
        if corr.iter().any(|v| !v.is_finite()) {
            return Err(DegradeError::InvalidTexture {
                name: "noise correlation",
                reason: "a non-finite value".into(),
            });
        }
        let r = side / 2;
        const N: usize = 32;
        let ri = r as isize;
        // The 2-D power spectrum of the (symmetrised) correlation on an N × N torus: a real
        // cosine sum because the correlation is even.
        let at = |dy: isize, dx: isize| -> f64 {
            let a = corr[((dy + ri) as usize) * side + (dx + ri) as usize];
            let b = corr[((-dy + ri) as usize) * side + (-dx + ri) as usize];
            0.5 * (a + b)
        };
        let cos_tab: Vec<f64> = (0..N)
            .map(|k| dgmn_optim::trig::cos_pi(2.0 * k as f64 / N as f64))
            .collect();
        let cosn = |k: isize| cos_tab[k.rem_euclid(N as isize) as usize];
        let mut amp = vec![0f64; N * N];
        for fy in 0..N as isize {
            for fx in 0..N as isize {
                let mut s = 0.0;
                for dy in -ri..=ri {
                    for dx in -ri..=ri {
                        s += at(dy, dx) * cosn(fy * dy + fx * dx);
                    }
                }
                amp[(fy as usize) * N + fx as usize] = s.max(0.0).sqrt();
            }
        }
        let mut taps = vec![0f64; side * side];
        for dy in -ri..=ri {
            for dx in -ri..=ri {
                let mut s = 0.0;
                for fy in 0..N as isize {
                    for fx in 0..N as isize {
                        s += amp[(fy as usize) * N + fx as usize] * cosn(fy * dy + fx * dx);
                    }
                }
                taps[((dy + ri) as usize) * side + (dx + ri) as usize] = s;
            }
        }
        let e: f64 = taps.iter().map(|t| t * t).sum();
        if e.is_nan() || e <= 0.0 {
            return Ok(NoiseTexture::White);
        }
        let norm = e.sqrt();
        let taps: Vec<f32> = taps.iter().map(|t| (t / norm) as f32).collect();
        Ok(NoiseTexture::Kernel { size: side, taps })
    }
}

/// The 5 × 5 separable kernel `k(y, x) ∝ g(t_y, y)·g(t_x, x)` with `g(t, ·) = [t⁴, t, 1, t,
/// t⁴]` (a sampled Gaussian whose neighbour weight is `t`: `t = e^{−1/(2σ²)}`), scaled to
/// `Σ k² = 1`: a sensor's correlation before coding that may differ along rows and columns
/// (demosaicing, crosstalk, a line-wise readout). `t_x = t_y = 0` is the identity (white
/// noise); each `t` is clamped to `[0, 1]`.
pub fn separable_pre_kernel(t_x: f64, t_y: f64) -> Vec<f32> {
    let g = |t: f64| {
        let t = if t.is_finite() {
            t.clamp(0.0, 1.0)
        } else {
            0.0
        };
        [t.powi(4), t, 1.0, t, t.powi(4)]
    };
    let (gx, gy) = (g(t_x), g(t_y));
    let taps: Vec<f64> = gy
        .iter()
        .flat_map(|&y| gx.iter().map(move |&x| x * y))
        .collect();
    let e = taps.iter().map(|t| t * t).sum::<f64>().sqrt();
    taps.iter().map(|t| (t / e) as f32).collect()
}

/// The autocorrelation `Σ k(p) k(p + d)` of a kernel of odd side `size` at lags `|dy|, |dx| ≤
/// r` (the layout of [`NoiseTexture::kernel_from_correlation`]'s input).
pub fn kernel_autocorrelation(size: usize, taps: &[f32], r: usize) -> Vec<f64> {
    let side = 2 * r + 1;
    let h = (size / 2) as isize;
    let mut out = vec![0.0; side * side];
    let tap = |y: isize, x: isize| -> f64 {
        if y.abs() > h || x.abs() > h {
            0.0
        } else {
            f64::from(taps[((y + h) as usize) * size + (x + h) as usize])
        }
    };
    for dy in -(r as isize)..=r as isize {
        for dx in -(r as isize)..=r as isize {
            let mut s = 0.0;
            for y in -h..=h {
                for x in -h..=h {
                    s += tap(y, x) * tap(y + dy, x + dx);
                }
            }
            out[((dy + r as isize) as usize) * side + (dx + r as isize) as usize] = s;
        }
    }
    out
}

/// Fill `out` with the normals of `seed` correlated by the kernel (`size`, `taps`): white
/// normals are drawn for the image grown by `size / 2` on every side (row-major, from the
/// seed, as [`fill_standard_normals`] draws them) and correlated with the kernel, so pixels
/// at the border are as textured as the rest. `pad` is a reusable buffer.
pub fn fill_textured_normals(
    mut out: ArrayViewMut2<'_, f32>,
    seed: u64,
    size: usize,
    taps: &[f32],
    pad: &mut Array2<f32>,
) {
    let (h, w) = out.dim();
    let r = size / 2;
    if pad.dim() != (h + 2 * r, w + 2 * r) {
        *pad = Array2::zeros((h + 2 * r, w + 2 * r));
    }
    fill_standard_normals(pad.view_mut(), seed);
    correlate_valid(pad.view(), size, taps, out.view_mut());
}

/// `out[y, x] = Σ k[i, j] · src[y + i, x + j]` for the `(H − size + 1) × (W − size + 1)`
/// output, in a fixed order (rows of the kernel outside, columns inside, one output row at a
/// time so the inner loop runs along contiguous memory).
fn correlate_valid(
    src: ArrayView2<'_, f32>,
    size: usize,
    taps: &[f32],
    mut out: ArrayViewMut2<'_, f32>,
) {
    let (h, w) = out.dim();
    let src = src.as_standard_layout();
    let sw = src.ncols();
    let data = src.as_slice().unwrap_or(&[]);
    for y in 0..h {
        let mut row = out.row_mut(y);
        row.fill(0.0);
        for i in 0..size {
            let line = &data[(y + i) * sw..(y + i + 1) * sw];
            for j in 0..size {
                let k = taps[i * size + j];
                if k == 0.0 {
                    continue;
                }
                for (a, &v) in row.iter_mut().zip(&line[j..j + w]) {
                    *a += k * v;
                }
            }
        }
    }
}

/// The orthonormal 8-point DCT-II basis `C[u][x] = c(u) cos((2x + 1)uπ/16)`, `c(0) = √(1/8)`,
/// `c(u) = √(2/8)`: `C f Cᵀ` is JPEG's forward DCT (T.81, A.3.3) and `Cᵀ F C` its inverse.
/// The cosines come from `dgmn_optim::trig::cos_pi`, the same bits on every platform.
fn dct_basis() -> [[f32; 8]; 8] {
    let mut c = [[0f32; 8]; 8];
    for (u, row) in c.iter_mut().enumerate() {
        let cu = if u == 0 {
            (1.0f64 / 8.0).sqrt()
        } else {
            (2.0f64 / 8.0).sqrt()
        };
        for (x, v) in row.iter_mut().enumerate() {
            *v = (cu * dgmn_optim::trig::cos_pi(((2 * x + 1) * u) as f64 / 16.0)) as f32;
        }
    }
    c
}

/// Code `img` (values in `[0, 1]`) as a JPEG of 8-bit samples with the luminance table
/// `table` (natural order) would: each value is quantised to `round(255 v)`, level-shifted by
/// 128, transformed by 8 × 8 blocks on the grid whose first block starts `grid_offset =
/// [column, row]` pixels before the image (blocks cut by the image's edges are completed by
/// replicating the edge pixels, as JPEG encoders pad), each coefficient rounded to a multiple
/// of its step, transformed back, rounded and clamped to `0..=255` and divided by 255. In
/// place.
///
/// # Errors
/// An invalid table or offset (see [`NoiseTexture::validate`]); an empty image.
pub fn jpeg_code(
    img: ArrayViewMut2<'_, f32>,
    table: &[u16],
    grid_offset: [usize; 2],
) -> Result<()> {
    NoiseTexture::Jpeg {
        table: table.to_vec(),
        grid_offset,
        pre_kernel: Vec::new(),
    }
    .validate()?;
    let (h, w) = img.dim();
    if h == 0 || w == 0 {
        return Err(DegradeError::EmptyImage { rows: h, cols: w });
    }
    let mut coder = JpegCoder::new(table);
    coder.code(img, grid_offset);
    Ok(())
}

/// `x` rounded to the nearest integer, halves away from zero (as `f32::round`), for `|x| <
/// 2²²` (the stage's values are below 2¹²): `(|x| + 2²³) − 2²³` rounds `|x|` to the nearest
/// integer with ties to even (both operations are exact but for that rounding), a tie rounded
/// down is moved up, and the sign is put back. Plain `f32` operations, so the loops vectorise
/// (libm's `roundf` was a tenth of a fit's time; an integer conversion does not vectorise).
#[inline(always)]
fn round_half_away(x: f32) -> f32 {
    const M: f32 = 8_388_608.0; // 2²³
    let a = x.abs();
    let n = (a + M) - M;
    let n = if a - n == 0.5 { n + 1.0 } else { n };
    n.copysign(x)
}

/// The JPEG stage's constants (basis, steps) and strip buffers.
struct JpegCoder {
    c: [[f32; 8]; 8],
    /// `qt[v][u]`: the step of coefficient `(u, v)` (vertical `u`, horizontal `v`) in the
    /// transposed layout the coder quantises in.
    qt: [[f32; 8]; 8],
    a: Vec<f32>,
    b: Vec<f32>,
}

/// `dst[x][8k + u] = src[u][8k + x]` for every 8 × 8 block `k` of two 8-row strips.
fn transpose_blocks(src: &[f32], dst: &mut [f32], pw: usize) {
    let rows: [&[f32]; 8] = std::array::from_fn(|u| &src[u * pw..(u + 1) * pw]);
    for (x, drow) in dst.chunks_exact_mut(pw).take(8).enumerate() {
        for (k, d) in drow.chunks_exact_mut(8).enumerate() {
            for (u, e) in d.iter_mut().enumerate() {
                *e = rows[u][8 * k + x];
            }
        }
    }
}

/// `out[i] = Σ_j m[i][j] · inp[j]` for the eight rows of two 8-row strips (each row `pw`
/// long): the 1-D DCT (or its inverse, with `m` transposed) along the strips' columns. The
/// inner loop runs along a row; the first term initialises the sum.
fn column_transform(m: &[[f32; 8]; 8], inp: &[f32], out: &mut [f32], pw: usize) {
    let rows: [&[f32]; 8] = std::array::from_fn(|j| &inp[j * pw..(j + 1) * pw]);
    for (mi, o) in m.iter().zip(out.chunks_exact_mut(pw)) {
        for (d, &v) in o.iter_mut().zip(rows[0]) {
            *d = mi[0] * v;
        }
        for (&k, row) in mi.iter().zip(&rows).skip(1) {
            for (d, &v) in o.iter_mut().zip(row.iter()) {
                *d += k * v;
            }
        }
    }
}

impl JpegCoder {
    fn new(table: &[u16]) -> Self {
        let mut qt = [[0f32; 8]; 8];
        for (i, &s) in table.iter().enumerate().take(64) {
            qt[i % 8][i / 8] = f32::from(s);
        }
        Self {
            c: dct_basis(),
            qt,
            a: Vec::new(),
            b: Vec::new(),
        }
    }

    /// Code `img` by strips of eight rows (one row of blocks). Every transform runs along
    /// whole rows of a strip: the vertical DCT, a transpose of each block, the vertical DCT
    /// again (the horizontal one), quantisation in that transposed layout, the inverse in the
    /// reverse order. Fixed order of operations: the same bits on every instruction set.
    fn code(&mut self, mut img: ArrayViewMut2<'_, f32>, [ox, oy]: [usize; 2]) {
        let (h, w) = img.dim();
        let pw = (w + ox).div_ceil(8) * 8;
        let mut ct = [[0f32; 8]; 8];
        for (x, row) in ct.iter_mut().enumerate() {
            for (v, e) in row.iter_mut().enumerate() {
                *e = self.c[v][x];
            }
        }
        let (c, qt) = (&self.c, &self.qt);
        self.a.resize(8 * pw, 0.0);
        self.b.resize(8 * pw, 0.0);
        let (a, b) = (&mut self.a, &mut self.b);
        let mut by = -(oy as isize);
        while by < h as isize {
            // The strip's samples, level-shifted; edge blocks padded by replication.
            for y in 0..8 {
                let r = (by + y as isize).clamp(0, h as isize - 1) as usize;
                let src = img.row(r);
                let row = &mut a[y * pw..(y + 1) * pw];
                let sample = |v: f32| round_half_away(v.clamp(0.0, 1.0) * 255.0) - 128.0;
                let (first, last) = (sample(src[0]), sample(src[w - 1]));
                row[..ox].fill(first);
                for (d, &v) in row[ox..ox + w].iter_mut().zip(src.iter()) {
                    *d = sample(v);
                }
                row[ox + w..].fill(last);
            }
            // F = (C·B)·Cᵀ, held transposed: b[v][8k + u] = F_k[u][v].
            column_transform(c, a, b, pw);
            transpose_blocks(b, a, pw);
            column_transform(c, a, b, pw);
            // Quantise and dequantise.
            for (qrow, row) in qt.iter().zip(b.chunks_exact_mut(pw)) {
                for blk in row.chunks_exact_mut(8) {
                    for (f, &step) in blk.iter_mut().zip(qrow) {
                        *f = round_half_away(*f / step) * step;
                    }
                }
            }
            // B = Cᵀ·(F·C): the horizontal inverse on the transposed layout, back, vertical.
            column_transform(&ct, b, a, pw);
            transpose_blocks(a, b, pw);
            column_transform(&ct, b, a, pw);
            for y in 0..8 {
                let r = by + y as isize;
                if r < 0 || r >= h as isize {
                    continue;
                }
                let mut dst = img.row_mut(r as usize);
                for (d, &v) in dst.iter_mut().zip(&a[y * pw + ox..y * pw + ox + w]) {
                    *d = round_half_away(v + 128.0).clamp(0.0, 255.0) / 255.0;
                }
            }
            by += 8;
        }
    }
}

/// The IJG quality (1–100) whose scaled standard luminance table (ITU-T T.81, K.1, scaled as
/// libjpeg's `jpeg_quality_scaling`) is closest to `table` in the mean absolute difference of
/// the steps; `None` for a table of another length. A description only: the stage always uses
/// the table itself.
pub fn jpeg_quality_estimate(table: &[u16]) -> Option<u32> {
    if table.len() != 64 {
        return None;
    }
    let mut best = (f64::INFINITY, 0);
    for q in 1..=100u32 {
        let t = ijg_luma_table(q);
        let d: f64 = t
            .iter()
            .zip(table)
            .map(|(&a, &b)| (f64::from(a) - f64::from(b)).abs())
            .sum();
        if d < best.0 {
            best = (d, q);
        }
    }
    Some(best.1)
}

/// The standard luminance table of T.81 (K.1), natural order.
pub const STD_LUMA_TABLE: [u16; 64] = [
    16, 11, 10, 16, 24, 40, 51, 61, 12, 12, 14, 19, 26, 58, 60, 55, 14, 13, 16, 24, 40, 57, 69, 56,
    14, 17, 22, 29, 51, 87, 80, 62, 18, 22, 37, 56, 68, 109, 103, 77, 24, 35, 55, 64, 81, 104, 113,
    92, 49, 64, 78, 87, 103, 121, 120, 101, 72, 92, 95, 98, 112, 100, 103, 99,
];

/// The standard luminance table scaled to IJG quality `q` (1–100) as libjpeg does
/// (`jpeg_quality_scaling`, baseline steps clamped to 1–255), natural order.
pub fn ijg_luma_table(q: u32) -> [u16; 64] {
    let q = q.clamp(1, 100);
    let scale = if q < 50 { 5000 / q } else { 200 - 2 * q };
    let mut t = [0u16; 64];
    for (d, &s) in t.iter_mut().zip(&STD_LUMA_TABLE) {
        *d = ((u32::from(s) * scale + 50) / 100).clamp(1, 255) as u16;
    }
    t
}

/// How JPEG coding with `table` changes the σ of white (or `pre_kernel`-correlated) noise:
/// `(σ_sensor, σ_coded)` pairs for the sensor σ values `sigmas`, measured on a flat
/// 256 × 256 image at `level` (the noise drawn from `seed`, coded at grid offset 0). The coded
/// σ is what a photograph's noise level function shows; invert the curve to find the sensor
/// noise that gives it (the curve is increasing: JPEG removes a part of the noise that grows
/// with the quantisation steps). Deterministic.
///
/// # Errors
/// An invalid table or pre-kernel; a level outside `[0, 1]`.
pub fn jpeg_noise_gain(
    table: &[u16],
    pre_kernel: &[f32],
    level: f32,
    sigmas: &[f64],
    seed: u64,
) -> Result<Vec<(f64, f64)>> {
    NoiseTexture::Jpeg {
        table: table.to_vec(),
        grid_offset: [0, 0],
        pre_kernel: pre_kernel.to_vec(),
    }
    .validate()?;
    if !(level.is_finite() && (0.0..=1.0).contains(&level)) {
        return Err(DegradeError::InvalidTexture {
            name: "calibration level",
            reason: format!("{level} (must be in [0, 1])"),
        });
    }
    const N: usize = 256;
    let mut z = Array2::<f32>::zeros((N, N));
    if pre_kernel.is_empty() {
        fill_standard_normals(z.view_mut(), seed);
    } else {
        let s = (pre_kernel.len() as f64).sqrt().round() as usize;
        let mut pad = Array2::zeros((0, 0));
        fill_textured_normals(z.view_mut(), seed, s, pre_kernel, &mut pad);
    }
    let mut coder = JpegCoder::new(table);
    let mut out = Vec::with_capacity(sigmas.len());
    let mut img = Array2::<f32>::zeros((N, N));
    for &s in sigmas {
        ndarray::Zip::from(&mut img)
            .and(&z)
            .for_each(|v, &zz| *v = (level + s as f32 * zz).clamp(0.0, 1.0));
        coder.code(img.view_mut(), [0, 0]);
        let n = (N * N) as f64;
        let mean: f64 = img.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var: f64 = img
            .iter()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / (n - 1.0);
        out.push((s, var.sqrt()));
    }
    Ok(out)
}

/// Apply the texture's coding stage (JPEG) to a noisy render in place; white and kernel
/// textures have none. The texture must have been validated ([`NoiseTexture::validate`], which
/// planning a renderer does); this allocates nothing.
///
/// # Errors
/// An empty image, or a table that is not 64 steps.
pub fn apply_coding(img: ArrayViewMut2<'_, f32>, texture: &NoiseTexture) -> Result<()> {
    match texture {
        NoiseTexture::Jpeg {
            table, grid_offset, ..
        } => {
            let (h, w) = img.dim();
            if h == 0 || w == 0 {
                return Err(DegradeError::EmptyImage { rows: h, cols: w });
            }
            if table.len() != 64 || grid_offset.iter().any(|&o| o > 7) {
                return Err(DegradeError::InvalidTexture {
                    name: "JPEG table",
                    reason: format!("{} steps, grid offset {grid_offset:?}", table.len()),
                });
            }
            JpegCoder::new(table).code(img, *grid_offset);
            Ok(())
        }
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests;
