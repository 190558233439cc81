//! Winograd F(2×2, 3×3) for VGG16's 3×3, stride-1, zero-padding-1 convolutions (Lavin & Gray
//! 2016): 16 multiplications per 2×2 output tile and input channel instead of 36.
//!
//! With the 4×4 input tile `d` (input rows `2i−1 … 2i+2`, columns `2j−1 … 2j+2`, zero outside the
//! image) and the 3×3 filter `g`, the tile's 2×2 output is `Y = Aᵀ [(G g Gᵀ) ⊙ (Bᵀ d B)] A` with
//!
//! ```text
//! Bᵀ = [1  0 −1  0]     G = [1    0    0 ]     Aᵀ = [1 1  1  0]
//!      [0  1  1  0]         [1/2  1/2  1/2]          [0 1 −1 −1]
//!      [0 −1  1  0]         [1/2 −1/2  1/2]
//!      [0  1  0 −1]         [0    0    1 ]
//! ```
//!
//! Summed over input channels, each of the 16 positions ξ of the 4×4 transformed tile is one GEMM
//! `M[ξ] = U[ξ] · V[ξ]` of the transformed filters `U[ξ]` (`cout × cin`, computed once per
//! weights, in `f64` and rounded once) and the transformed input tiles `V[ξ]` (`cin × tiles`). The
//! input transform only adds and subtracts, the filter transform multiplies by 1/2 (exact in
//! binary), and the output transform adds: the method is as well conditioned as the direct
//! convolution (the two paths agree to ≈ 1e-7 relative per feature, `tests/dists_paths.rs`).
//!
//! Every column of a GEMM is one tile of one image, and the 16 GEMMs of a chunk run as column
//! blocks side by side on rayon's threads (`gemm.rs`), each over the whole inner dimension, so the
//! features of an image do not depend on the other images of a batch, on where the tile chunks or
//! column blocks fall, or on the thread count.

use faer::{MatMut, MatRef};
use rayon::prelude::*;

use super::Conv;
use super::gemm::{self, Gemm};

/// Elements of the transformed input (and of the products) per chunk of tile rows.
const CHUNK_ELEMS: usize = 1 << 22;

/// Smallest input channel count worth the transforms: VGG16's first convolution (3 input
/// channels, 1 % of the multiply-adds) stays on im2col, where its GEMM has 27-long dot products
/// instead of 16 GEMMs of depth 3.
const MIN_CIN: usize = 16;

/// `G` of F(2×2, 3×3).
const G: [[f64; 3]; 4] = [
    [1.0, 0.0, 0.0],
    [0.5, 0.5, 0.5],
    [0.5, -0.5, 0.5],
    [0.0, 0.0, 1.0],
];

/// Whether the Winograd path computes this convolution.
pub(super) fn suits(conv: &Conv) -> bool {
    conv.cin >= MIN_CIN
}

/// Reusable buffers of the Winograd convolutions.
#[derive(Debug, Default)]
pub(super) struct Scratch {
    /// Transformed input tiles, `[cin][ξ][tile]`.
    v: Vec<f32>,
    /// Products, `[ξ][cout][tile]`: each ξ's GEMM writes one contiguous block.
    m: Vec<f32>,
}

/// `U[ξ] = G g Gᵀ` of every filter, laid out `[ξ][cout][cin]` (ξ = 4·row + column of the 4×4
/// transformed filter). `w` is `[cout][cin·9]` with `[ky][kx]` innermost.
pub(super) fn transform_filters(w: &[f32], cin: usize, cout: usize) -> Vec<f32> {
    let per = cout * cin;
    let mut u = vec![0f32; 16 * per];
    u.par_chunks_mut(per).enumerate().for_each(|(xi, dst)| {
        let (a, b) = (xi / 4, xi % 4);
        for (k, d) in dst.iter_mut().enumerate() {
            let g = &w[k * 9..k * 9 + 9];
            let mut acc = 0f64;
            for ky in 0..3 {
                for kx in 0..3 {
                    acc += G[a][ky] * g[ky * 3 + kx] as f64 * G[b][kx];
                }
            }
            *d = acc as f32;
        }
    });
    u
}

/// 3×3 convolution (zero padding 1) + bias + ReLU of `input` (`cin × batch × h × w`) into `out`
/// (`cout × batch × h × w`) by Winograd F(2×2, 3×3), over chunks of tile rows of all images.
pub(super) fn conv3x3_relu(
    input: &[f32],
    batch: usize,
    h: usize,
    w: usize,
    conv: &Conv,
    out: &mut Vec<f32>,
    scratch: &mut Scratch,
) {
    conv3x3_relu_chunked(input, batch, h, w, conv, out, scratch, CHUNK_ELEMS);
}

/// [`conv3x3_relu`] with chunks of tile rows sized to `chunk_elems` transformed elements.
fn conv3x3_relu_chunked(
    input: &[f32],
    batch: usize,
    h: usize,
    w: usize,
    conv: &Conv,
    out: &mut Vec<f32>,
    scratch: &mut Scratch,
    chunk_elems: usize,
) {
    let (cin, cout) = (conv.cin, conv.cout);
    let u = conv
        .wino
        .get_or_init(|| transform_filters(conv.w.as_slice().expect("standard"), cin, cout));
    let n = batch * h * w;
    let (th, tw) = (h.div_ceil(2), w.div_ceil(2));
    let tile_rows = batch * th;
    let rows_per_chunk = (chunk_elems / (16 * cin.max(cout) * tw)).clamp(1, tile_rows);
    let max_tiles = rows_per_chunk * tw;
    out.resize(cout * n, 0.0);
    let Scratch { v, m } = scratch;
    v.resize(cin * 16 * max_tiles, 0.0);
    m.resize(cout * 16 * max_tiles, 0.0);
    let geom = Geometry { h, w, th, tw };
    let mut r0 = 0;
    while r0 < tile_rows {
        let r1 = (r0 + rows_per_chunk).min(tile_rows);
        let tc = (r1 - r0) * tw;
        let v = &mut v[..cin * 16 * tc];
        let m = &mut m[..cout * 16 * tc];
        v.par_chunks_mut(16 * tc).enumerate().for_each(|(ci, vc)| {
            input_tiles(&input[ci * n..(ci + 1) * n], &geom, r0..r1, vc);
        });
        let gemms = m
            .chunks_exact_mut(cout * tc)
            .enumerate()
            .map(|(xi, mx)| Gemm {
                a: MatRef::from_row_major_slice(
                    &u[xi * cout * cin..(xi + 1) * cout * cin],
                    cout,
                    cin,
                ),
                b: MatRef::from_row_major_slice_with_stride(&v[xi * tc..], cin, tc, 16 * tc),
                c: MatMut::from_row_major_slice_mut(mx, cout, tc),
            })
            .collect();
        gemm::run(gemms);
        let m = &*m;
        out.par_chunks_mut(n)
            .zip(conv.b.par_iter())
            .enumerate()
            .for_each(|(co, (o, &bias))| {
                let mc = std::array::from_fn(|xi| {
                    let s = (xi * cout + co) * tc;
                    &m[s..s + tc]
                });
                output_tiles(mc, bias, &geom, r0..r1, o);
            });
        r0 = r1;
    }
}

/// Image and tile-grid sizes of one layer.
struct Geometry {
    h: usize,
    w: usize,
    /// Tile rows and columns per image.
    th: usize,
    tw: usize,
}

/// `V = Bᵀ d B` of the tiles in tile rows `rows` (over the stacked images) of one input channel
/// `plane` (`batch × h × w`) into `vc` (`[ξ][tile]`, tiles of the chunk row by row).
fn input_tiles(plane: &[f32], g: &Geometry, rows: std::ops::Range<usize>, vc: &mut [f32]) {
    let Geometry { h, w, th, tw } = *g;
    let tc = rows.len() * tw;
    let wp = 2 * tw + 2;
    // The four input rows of a tile row, zero-padded by one column left and up to `wp` right.
    let mut d = [
        vec![0f32; wp],
        vec![0f32; wp],
        vec![0f32; wp],
        vec![0f32; wp],
    ];
    let mut t = [
        vec![0f32; wp],
        vec![0f32; wp],
        vec![0f32; wp],
        vec![0f32; wp],
    ];
    let mut vrows: Vec<&mut [f32]> = vc.chunks_exact_mut(tc).collect();
    for (k, tr) in rows.clone().enumerate() {
        let (img, i) = (tr / th, tr % th);
        for (dy, row) in d.iter_mut().enumerate() {
            let y = (2 * i + dy) as isize - 1;
            if y < 0 || y >= h as isize {
                row.fill(0.0);
            } else {
                let s = (img * h + y as usize) * w;
                row[1..w + 1].copy_from_slice(&plane[s..s + w]);
            }
        }
        // Bᵀ d: rows d0 − d2, d1 + d2, d2 − d1, d1 − d3.
        let [d0, d1, d2, d3] = &d;
        let [t0, t1, t2, t3] = &mut t;
        for x in 0..wp {
            let (a, b, c, e) = (d0[x], d1[x], d2[x], d3[x]);
            t0[x] = a - c;
            t1[x] = b + c;
            t2[x] = c - b;
            t3[x] = b - e;
        }
        // (Bᵀ d) B per tile: columns x0 − x2, x1 + x2, x2 − x1, x1 − x3.
        let tb = k * tw;
        for (r, tr) in t.iter().enumerate() {
            let [v0, v1, v2, v3] = &mut vrows[4 * r..4 * r + 4] else {
                unreachable!("16 rows")
            };
            let (v0, v1) = (&mut v0[tb..tb + tw], &mut v1[tb..tb + tw]);
            let (v2, v3) = (&mut v2[tb..tb + tw], &mut v3[tb..tb + tw]);
            for j in 0..tw {
                let x = &tr[2 * j..2 * j + 4];
                v0[j] = x[0] - x[2];
                v1[j] = x[1] + x[2];
                v2[j] = x[2] - x[1];
                v3[j] = x[1] - x[3];
            }
        }
    }
}

/// `Y = Aᵀ M A` + bias, ReLU of one output channel's products (`mrows[ξ]`, one per tile of the
/// chunk) into its plane `o` (`batch × h × w`); the second row or column of a tile past the image
/// edge is dropped.
fn output_tiles(
    mrows: [&[f32]; 16],
    bias: f32,
    g: &Geometry,
    rows: std::ops::Range<usize>,
    o: &mut [f32],
) {
    let Geometry { h, w, th, tw } = *g;
    let mut top = vec![0f32; 2 * tw];
    let mut bot = vec![0f32; 2 * tw];
    for (k, tr) in rows.enumerate() {
        let (img, i) = (tr / th, tr % th);
        let tb = k * tw;
        let mk: [&[f32]; 16] = std::array::from_fn(|q| &mrows[q][tb..tb + tw]);
        for j in 0..tw {
            let e = |q: usize| mk[q][j];
            // Aᵀ M: rows m0 + m1 + m2 and m1 − m2 − m3, per column c.
            let s0: [f32; 4] = std::array::from_fn(|c| e(c) + e(4 + c) + e(8 + c));
            let s1: [f32; 4] = std::array::from_fn(|c| e(4 + c) - e(8 + c) - e(12 + c));
            top[2 * j] = (s0[0] + s0[1] + s0[2] + bias).max(0.0);
            top[2 * j + 1] = (s0[1] - s0[2] - s0[3] + bias).max(0.0);
            bot[2 * j] = (s1[0] + s1[1] + s1[2] + bias).max(0.0);
            bot[2 * j + 1] = (s1[1] - s1[2] - s1[3] + bias).max(0.0);
        }
        let y = 2 * i;
        let s = (img * h + y) * w;
        o[s..s + w].copy_from_slice(&top[..w]);
        if y + 1 < h {
            o[s + w..s + 2 * w].copy_from_slice(&bot[..w]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use proptest::prelude::*;
    use std::sync::OnceLock;

    /// Direct 3×3 convolution (zero padding 1) + bias + ReLU in f64.
    fn direct(input: &[f32], batch: usize, h: usize, w: usize, conv: &Conv) -> Vec<f64> {
        let n = batch * h * w;
        let mut out = vec![0f64; conv.cout * n];
        for co in 0..conv.cout {
            for b in 0..batch {
                for y in 0..h {
                    for x in 0..w {
                        let mut acc = conv.b[co] as f64;
                        for ci in 0..conv.cin {
                            for ky in 0..3 {
                                for kx in 0..3 {
                                    let (sy, sx) = (y as isize + ky - 1, x as isize + kx - 1);
                                    if sy < 0 || sx < 0 || sy >= h as isize || sx >= w as isize {
                                        continue;
                                    }
                                    let v = input[ci * n + (b * h + sy as usize) * w + sx as usize];
                                    let g = conv.w[[co, ci * 9 + (ky * 3 + kx) as usize]];
                                    acc += v as f64 * g as f64;
                                }
                            }
                        }
                        out[co * n + (b * h + y) * w + x] = acc.max(0.0);
                    }
                }
            }
        }
        out
    }

    fn layer(cin: usize, cout: usize, seed: u64) -> Conv {
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) as f32 / (1u64 << 24) as f32) - 0.5
        };
        let w = Array2::from_shape_fn((cout, cin * 9), |_| next());
        let b = (0..cout).map(|_| 0.1 * next()).collect();
        Conv {
            cin,
            cout,
            w,
            b,
            wino: OnceLock::new(),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Winograd equals the direct convolution on any image size (odd sizes drop the spare
        /// tile row and column, 1×1 images are all padding), batch and channel counts, and a
        /// chunk boundary anywhere.
        #[test]
        fn winograd_equals_direct_convolution(
            h in 1usize..12, w in 1usize..12, batch in 1usize..4,
            cin in 1usize..24, cout in 1usize..20, seed in 0u64..1000,
            chunk in prop_oneof![Just(CHUNK_ELEMS), 1usize..20_000],
        ) {
            let conv = layer(cin, cout, seed);
            let n = batch * h * w;
            let input: Vec<f32> = (0..cin * n)
                .map(|i| (((i as u64 * 2654435761 + seed) % 1000) as f32 / 500.0) - 1.0)
                .collect();
            let mut out = Vec::new();
            let mut scratch = Scratch::default();
            conv3x3_relu_chunked(&input, batch, h, w, &conv, &mut out, &mut scratch, chunk);
            let want = direct(&input, batch, h, w, &conv);
            let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (k, (&g, &e)) in out.iter().zip(&want).enumerate() {
                prop_assert!(
                    (g as f64 - e).abs() <= 2e-6 * scale * (cin as f64).sqrt(),
                    "element {k}: winograd {g} direct {e}"
                );
            }
        }
    }

    #[test]
    fn filter_transform_of_a_delta_is_exact() {
        // g = centre tap 1: G g Gᵀ = outer(G[:,1], G[:,1]).
        let mut w = vec![0f32; 9];
        w[4] = 1.0;
        let u = transform_filters(&w, 1, 1);
        let gc = [0.0f32, 0.5, -0.5, 0.0];
        for xi in 0..16 {
            assert_eq!(u[xi], gc[xi / 4] * gc[xi % 4], "ξ = {xi}");
        }
    }
}
