//! The VGG16 forward pass of DISTS: the two convolution paths, bias + ReLU, L2 pooling.

use faer::MatRef;
use rayon::prelude::*;

use super::gemm::{self, Gemm};
use super::winograd;
use super::{Conv, ConvPath, DistsWeights, MEAN, STAGE_CONVS, STD};

/// Elements of an im2col band (bands of output rows are sized to stay near this).
const BAND_ELEMS: usize = 1 << 21;

/// Reusable buffers of one forward pass.
#[derive(Debug, Default)]
pub(super) struct Workspace {
    a: Vec<f32>,
    b: Vec<f32>,
    /// im2col band.
    col: Vec<f32>,
    /// Winograd transformed input tiles and products.
    wino: winograd::Scratch,
}

pub(super) struct Net<'a> {
    pub(super) w: &'a DistsWeights,
    pub(super) path: ConvPath,
}

impl Net<'_> {
    /// Runs VGG16 on `batch` grayscale images stored one after another in `x`
    /// (each repeated to 3 channels) and calls `on_stage(stage 1..5, features, c, (h, w))` after
    /// each stage. Features are laid out `[c][batch][h·w]`: the batch is processed as one tall
    /// image of `batch·h` rows whose convolutions never reach across an image boundary, so every
    /// layer is one set of GEMMs per band of rows (or of Winograd tiles) over all images.
    pub(super) fn forward(
        &self,
        x: &[f32],
        batch: usize,
        rows: usize,
        cols: usize,
        ws: &mut Workspace,
        mut on_stage: impl FnMut(usize, &[f32], usize, (usize, usize)),
    ) {
        let (mut h, mut w) = (rows, cols);
        let Workspace { a, b, col, wino } = ws;
        // Normalised 3-channel input.
        a.clear();
        for c in 0..3 {
            a.extend(x.iter().map(|&v| (v - MEAN[c]) / STD[c]));
        }
        let mut ch = 3;
        let mut conv_idx = 0;
        for (stage, &n_convs) in STAGE_CONVS.iter().enumerate() {
            if stage > 0 {
                let (h2, w2) = l2pool(&a[..ch * batch * h * w], ch * batch, h, w, b);
                std::mem::swap(a, b);
                (h, w) = (h2, w2);
            }
            for _ in 0..n_convs {
                let conv = &self.w.convs[conv_idx];
                debug_assert_eq!(conv.cin, ch);
                let input = &a[..ch * batch * h * w];
                match self.path {
                    ConvPath::Winograd if winograd::suits(conv) => {
                        winograd::conv3x3_relu::<winograd::F2, 2, 4>(
                            input, batch, h, w, conv, b, wino,
                        );
                    }
                    ConvPath::Winograd4 if winograd::suits(conv) => {
                        winograd::conv3x3_relu::<winograd::F4, 4, 6>(
                            input, batch, h, w, conv, b, wino,
                        );
                    }
                    _ => conv3x3_relu(input, batch, h, w, conv, b, col),
                }
                std::mem::swap(a, b);
                ch = conv.cout;
                conv_idx += 1;
            }
            on_stage(stage + 1, &a[..ch * batch * h * w], ch, (h, w));
        }
    }
}

/// 3×3 convolution (zero padding 1) + bias + ReLU by im2col (the reference path) of `input` (`cin × batch × h × w`) into `out`
/// (`cout × batch × h × w`), by im2col over bands of the `batch·h` output rows and a GEMM per band.
pub(super) fn conv3x3_relu(
    input: &[f32],
    batch: usize,
    h: usize,
    w: usize,
    conv: &Conv,
    out: &mut Vec<f32>,
    col: &mut Vec<f32>,
) {
    let (cin, cout) = (conv.cin, conv.cout);
    let n = batch * h * w;
    let total_rows = batch * h;
    let k = cin * 9;
    out.resize(cout * n, 0.0);
    let band_rows = (BAND_ELEMS / (k * w)).clamp(1, total_rows);
    col.resize(k * band_rows * w, 0.0);
    let mut t0 = 0;
    while t0 < total_rows {
        let t1 = (t0 + band_rows).min(total_rows);
        let np = (t1 - t0) * w;
        let colb = &mut col[..k * np];
        colb.par_chunks_mut(9 * np)
            .enumerate()
            .for_each(|(ci, dst)| {
                let src = &input[ci * n..(ci + 1) * n];
                for ky in 0..3 {
                    for kx in 0..3 {
                        let d = &mut dst[(ky * 3 + kx) * np..(ky * 3 + kx + 1) * np];
                        for t in t0..t1 {
                            let drow = &mut d[(t - t0) * w..(t - t0 + 1) * w];
                            // Row r of image b; its source row must stay inside image b.
                            let (img, r) = (t / h, t % h);
                            let sr = r as isize + ky as isize - 1;
                            if sr < 0 || sr >= h as isize {
                                drow.fill(0.0);
                                continue;
                            }
                            let s0 = (img * h + sr as usize) * w;
                            let srow = &src[s0..s0 + w];
                            match kx {
                                0 => {
                                    drow[0] = 0.0;
                                    drow[1..].copy_from_slice(&srow[..w - 1]);
                                }
                                1 => drow.copy_from_slice(srow),
                                _ => {
                                    drow[..w - 1].copy_from_slice(&srow[1..]);
                                    drow[w - 1] = 0.0;
                                }
                            }
                        }
                    }
                }
            });
        gemm::run(vec![Gemm {
            a: MatRef::from_row_major_slice(conv.w.as_slice().expect("standard"), cout, k),
            b: MatRef::from_row_major_slice(colb, k, np),
            c: gemm::row_major_mut(&mut out[t0 * w..], cout, np, n),
        }]);
        t0 = t1;
    }
    out[..cout * n]
        .par_chunks_mut(n)
        .zip(conv.b.par_iter())
        .for_each(|(ch, &b)| {
            for v in ch {
                *v = (*v + b).max(0.0);
            }
        });
}

/// L2 pooling of `input` (`c × h × w`) into `out`: `sqrt(conv(x², hann3) + 1e-12)`, stride 2, zero
/// padding 1. Returns the output size `((h − 1)/2 + 1, (w − 1)/2 + 1)`.
///
/// Each channel's squares go into a zero-bordered plane first, so the 3×3 sum has no branches
/// (the border adds exact zeros: the same sum, term by term, as skipping the padding).
pub(super) fn l2pool(
    input: &[f32],
    c: usize,
    h: usize,
    w: usize,
    out: &mut Vec<f32>,
) -> (usize, usize) {
    const G: [f32; 3] = [0.25, 0.5, 0.25];
    let (h2, w2) = ((h - 1) / 2 + 1, (w - 1) / 2 + 1);
    // Padded plane: rows −1 … 2·h2 − 1 and columns −1 … 2·w2 − 1 of the image (≥ h, w).
    let (hp, wp) = (2 * h2 + 1, 2 * w2 + 1);
    out.resize(c * h2 * w2, 0.0);
    out[..c * h2 * w2]
        .par_chunks_mut(h2 * w2)
        .enumerate()
        .for_each_init(
            || vec![0f32; hp * wp],
            |sq, (ci, o)| {
                let src = &input[ci * h * w..(ci + 1) * h * w];
                for (r, row) in src.chunks_exact(w).enumerate() {
                    let dst = &mut sq[(r + 1) * wp + 1..(r + 1) * wp + 1 + w];
                    for (d, &v) in dst.iter_mut().zip(row) {
                        *d = v * v;
                    }
                }
                for (i, orow) in o.chunks_exact_mut(w2).enumerate() {
                    let rows: [&[f32]; 3] =
                        std::array::from_fn(|a| &sq[(2 * i + a) * wp..(2 * i + a + 1) * wp]);
                    for (j, ov) in orow.iter_mut().enumerate() {
                        let mut acc = 0f32;
                        for (row, &ga) in rows.iter().zip(&G) {
                            for (b, &gb) in G.iter().enumerate() {
                                acc += (ga * gb) * row[2 * j + b];
                            }
                        }
                        *ov = (acc + 1e-12).sqrt();
                    }
                }
            },
        );
    (h2, w2)
}
