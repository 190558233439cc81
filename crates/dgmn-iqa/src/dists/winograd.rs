//! Winograd convolutions F(m×m, 3×3) for VGG16's 3×3, stride-1, zero-padding-1 convolutions
//! (Lavin & Gray 2016), in two sizes: F(2×2, 3×3) ([`F2`]: 16 multiplications per 2×2 output
//! tile and input channel instead of 36) and F(4×4, 3×3) ([`F4`]: 36 per 4×4 tile instead of
//! 144).
//!
//! With the α×α input tile `d` (α = m + 2; input rows `m·i − 1 … m·i + m`, columns likewise,
//! zero outside the image) and the 3×3 filter `g`, the tile's m×m output is
//! `Y = Aᵀ [(G g Gᵀ) ⊙ (Bᵀ d B)] A`. For F(2×2, 3×3)
//!
//! ```text
//! Bᵀ = [1  0 −1  0]     G = [1    0    0 ]     Aᵀ = [1 1  1  0]
//!      [0  1  1  0]         [1/2  1/2  1/2]          [0 1 −1 −1]
//!      [0 −1  1  0]         [1/2 −1/2  1/2]
//!      [0  1  0 −1]         [0    0    1 ]
//! ```
//!
//! and for F(4×4, 3×3) (interpolation points 0, ±1, ±2, ∞)
//!
//! ```text
//! Bᵀ = [4  0 −5  0  1  0]   G = [ 1/4    0     0  ]   Aᵀ = [1 1  1 1  1 0]
//!      [0 −4 −4  1  1  0]       [−1/6 −1/6  −1/6 ]        [0 1 −1 2 −2 0]
//!      [0  4 −4 −1  1  0]       [−1/6  1/6  −1/6 ]        [0 1  1 4  4 0]
//!      [0 −2 −1  2  1  0]       [1/24  1/12  1/6 ]        [0 1 −1 8 −8 1]
//!      [0  2 −1 −2  1  0]       [1/24 −1/12  1/6 ]
//!      [0  4  0 −5  0  1]       [ 0     0     1  ]
//! ```
//!
//! Summed over input channels, each of the α² positions ξ of the transformed tile is one GEMM
//! `M[ξ] = U[ξ] · V[ξ]` of the transformed filters `U[ξ]` (`cout × cin`, computed once per
//! weights, in `f64` and rounded once) and the transformed input tiles `V[ξ]` (`cin × tiles`).
//! F(2×2, 3×3)'s transforms only add, subtract and halve, so it is as well conditioned as the
//! direct convolution; F(4×4, 3×3)'s larger coefficients leave features ≈ 2–5e-6 of the largest
//! feature from the direct convolution's, against ≈ 1e-6 (`winograd_features_match_im2col_features`
//! in `mod.rs`), and both distances within ≈ 1e-7 of it (`tests/dists_paths.rs`).
//!
//! Every column of a GEMM is one tile of one image, and the α² GEMMs of a chunk run as column
//! blocks side by side on rayon's threads (`gemm.rs`), each over the whole inner dimension, so the
//! features of an image do not depend on the other images of a batch, on where the tile chunks or
//! column blocks fall, or on the thread count.

use std::sync::OnceLock;

use faer::{MatMut, MatRef};
use rayon::prelude::*;

use super::Conv;
use super::gemm::{self, Gemm};

/// Elements of the transformed input (and of the products) per chunk of tile rows.
const CHUNK_ELEMS: usize = 1 << 22;

/// Smallest input channel count worth the transforms: VGG16's first convolution (3 input
/// channels, 1 % of the multiply-adds) stays on im2col, where its GEMM has 27-long dot products
/// instead of α² GEMMs of depth 3.
const MIN_CIN: usize = 16;

/// One Winograd size F(m×m, 3×3): `M` = m outputs and `A` = α = m + 2 inputs per tile side.
pub(super) trait Tile<const M: usize, const A: usize> {
    /// `G` (α × 3).
    const G: [[f64; 3]; A];
    /// `Bᵀ d` of one line of α inputs.
    fn bt(d: [f32; A]) -> [f32; A];
    /// `Aᵀ m` of one line of α products.
    fn at(m: [f32; A]) -> [f32; M];
    /// The cache of this size's transformed filters in `conv`.
    fn cache(conv: &Conv) -> &OnceLock<Vec<f32>>;
}

/// F(2×2, 3×3).
pub(super) struct F2;

impl Tile<2, 4> for F2 {
    const G: [[f64; 3]; 4] = [
        [1.0, 0.0, 0.0],
        [0.5, 0.5, 0.5],
        [0.5, -0.5, 0.5],
        [0.0, 0.0, 1.0],
    ];

    #[inline(always)]
    fn bt([d0, d1, d2, d3]: [f32; 4]) -> [f32; 4] {
        [d0 - d2, d1 + d2, d2 - d1, d1 - d3]
    }

    #[inline(always)]
    fn at([m0, m1, m2, m3]: [f32; 4]) -> [f32; 2] {
        [m0 + m1 + m2, m1 - m2 - m3]
    }

    fn cache(conv: &Conv) -> &OnceLock<Vec<f32>> {
        &conv.wino2
    }
}

/// F(4×4, 3×3).
pub(super) struct F4;

impl Tile<4, 6> for F4 {
    const G: [[f64; 3]; 6] = [
        [0.25, 0.0, 0.0],
        [-1.0 / 6.0, -1.0 / 6.0, -1.0 / 6.0],
        [-1.0 / 6.0, 1.0 / 6.0, -1.0 / 6.0],
        [1.0 / 24.0, 1.0 / 12.0, 1.0 / 6.0],
        [1.0 / 24.0, -1.0 / 12.0, 1.0 / 6.0],
        [0.0, 0.0, 1.0],
    ];

    #[inline(always)]
    fn bt([d0, d1, d2, d3, d4, d5]: [f32; 6]) -> [f32; 6] {
        [
            4.0 * d0 - 5.0 * d2 + d4,
            -4.0 * (d1 + d2) + (d3 + d4),
            4.0 * (d1 - d2) + (d4 - d3),
            2.0 * (d3 - d1) + (d4 - d2),
            2.0 * (d1 - d3) + (d4 - d2),
            4.0 * d1 - 5.0 * d3 + d5,
        ]
    }

    #[inline(always)]
    fn at([m0, m1, m2, m3, m4, m5]: [f32; 6]) -> [f32; 4] {
        let (a, b) = (m1 + m2, m1 - m2);
        let (c, d) = (m3 + m4, m3 - m4);
        [m0 + a + c, b + 2.0 * d, a + 4.0 * c, b + 8.0 * d + m5]
    }

    fn cache(conv: &Conv) -> &OnceLock<Vec<f32>> {
        &conv.wino4
    }
}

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

/// `U[ξ] = G g Gᵀ` of every filter, laid out `[ξ][cout][cin]` (ξ = α·row + column of the α×α
/// transformed filter). `w` is `[cout][cin·9]` with `[ky][kx]` innermost.
pub(super) fn transform_filters<T: Tile<M, A>, const M: usize, const A: usize>(
    w: &[f32],
    cin: usize,
    cout: usize,
) -> Vec<f32> {
    let per = cout * cin;
    let mut u = vec![0f32; A * A * per];
    u.par_chunks_mut(per).enumerate().for_each(|(xi, dst)| {
        let (a, b) = (xi / A, xi % A);
        for (k, d) in dst.iter_mut().enumerate() {
            let g = &w[k * 9..k * 9 + 9];
            let mut acc = 0f64;
            for ky in 0..3 {
                for kx in 0..3 {
                    acc += T::G[a][ky] * g[ky * 3 + kx] as f64 * T::G[b][kx];
                }
            }
            *d = acc as f32;
        }
    });
    u
}

/// 3×3 convolution (zero padding 1) + bias + ReLU of `input` (`cin × batch × h × w`) into `out`
/// (`cout × batch × h × w`) by Winograd F(m×m, 3×3), over chunks of tile rows of all images.
pub(super) fn conv3x3_relu<T: Tile<M, A>, const M: usize, const A: usize>(
    input: &[f32],
    batch: usize,
    h: usize,
    w: usize,
    conv: &Conv,
    out: &mut Vec<f32>,
    scratch: &mut Scratch,
) {
    conv3x3_relu_chunked::<T, M, A>(input, batch, h, w, conv, out, scratch, CHUNK_ELEMS);
}

/// [`conv3x3_relu`] with chunks of tile rows sized to `chunk_elems` transformed elements.
#[allow(clippy::too_many_arguments)]
fn conv3x3_relu_chunked<T: Tile<M, A>, const M: usize, const A: usize>(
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
    let u = T::cache(conv).get_or_init(|| {
        transform_filters::<T, M, A>(conv.w.as_slice().expect("standard"), cin, cout)
    });
    let n = batch * h * w;
    let (th, tw) = (h.div_ceil(M), w.div_ceil(M));
    let tile_rows = batch * th;
    let rows_per_chunk = (chunk_elems / (A * A * cin.max(cout) * tw)).clamp(1, tile_rows);
    let max_tiles = rows_per_chunk * tw;
    out.resize(cout * n, 0.0);
    let Scratch { v, m } = scratch;
    v.resize(cin * A * A * max_tiles, 0.0);
    m.resize(cout * A * A * max_tiles, 0.0);
    let geom = Geometry { h, w, th, tw };
    let mut r0 = 0;
    while r0 < tile_rows {
        let r1 = (r0 + rows_per_chunk).min(tile_rows);
        let tc = (r1 - r0) * tw;
        let v = &mut v[..cin * A * A * tc];
        let m = &mut m[..cout * A * A * tc];
        v.par_chunks_mut(A * A * tc)
            .enumerate()
            .for_each(|(ci, vc)| {
                input_tiles::<T, M, A>(&input[ci * n..(ci + 1) * n], &geom, r0..r1, vc);
            });
        let v = &*v;
        let gemms = m
            .chunks_exact_mut(cout * tc)
            .enumerate()
            .map(|(xi, mx)| Gemm {
                a: MatRef::from_row_major_slice(
                    &u[xi * cout * cin..(xi + 1) * cout * cin],
                    cout,
                    cin,
                ),
                b: MatRef::from_row_major_slice_with_stride(&v[xi * tc..], cin, tc, A * A * tc),
                c: MatMut::from_row_major_slice_mut(mx, cout, tc),
            })
            .collect();
        gemm::run(gemms);
        let m = &*m;
        out.par_chunks_mut(n)
            .zip(conv.b.par_iter())
            .enumerate()
            .for_each(|(co, (o, &bias))| {
                let mc: Vec<&[f32]> = (0..A * A)
                    .map(|xi| {
                        let s = (xi * cout + co) * tc;
                        &m[s..s + tc]
                    })
                    .collect();
                output_tiles::<T, M, A>(&mc, bias, &geom, r0..r1, o);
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

/// Columns or tiles the transforms handle at a time, one per SIMD lane: the same scalar
/// transform per lane (so the same result as one at a time), laid out for the vectoriser.
const L: usize = 16;

/// [`Tile::bt`] of `L` lines at once: `x[r][l]` is input `r` of line `l`.
#[inline(always)]
fn bt_lanes<T: Tile<M, A>, const M: usize, const A: usize>(x: &[[f32; L]; A]) -> [[f32; L]; A] {
    let mut o = [[0f32; L]; A];
    for l in 0..L {
        let y = T::bt(std::array::from_fn(|r| x[r][l]));
        for (or, &yr) in o.iter_mut().zip(&y) {
            or[l] = yr;
        }
    }
    o
}

/// [`Tile::at`] of `L` lines at once.
#[inline(always)]
fn at_lanes<T: Tile<M, A>, const M: usize, const A: usize>(x: &[[f32; L]; A]) -> [[f32; L]; M] {
    let mut o = [[0f32; L]; M];
    for l in 0..L {
        let y = T::at(std::array::from_fn(|r| x[r][l]));
        for (or, &yr) in o.iter_mut().zip(&y) {
            or[l] = yr;
        }
    }
    o
}

/// `V = Bᵀ d B` of the tiles in tile rows `rows` (over the stacked images) of one input channel
/// `plane` (`batch × h × w`) into `vc` (`[ξ][tile]`, tiles of the chunk row by row).
fn input_tiles<T: Tile<M, A>, const M: usize, const A: usize>(
    plane: &[f32],
    g: &Geometry,
    rows: std::ops::Range<usize>,
    vc: &mut [f32],
) {
    let Geometry { h, w, th, tw } = *g;
    let tc = rows.len() * tw;
    // Image column x at index x + 1; the last tile reads up to index M·tw + 1.
    let wp = M * tw + 2;
    // The α input rows of a tile row (zero-padded), and Bᵀ d.
    let mut d = vec![0f32; A * wp];
    let mut t = vec![0f32; A * wp];
    let mut vrows: Vec<&mut [f32]> = vc.chunks_exact_mut(tc).collect();
    for (k, tr) in rows.enumerate() {
        let (img, i) = (tr / th, tr % th);
        for (dy, row) in d.chunks_exact_mut(wp).enumerate() {
            let y = (M * i + dy) as isize - 1;
            if y < 0 || y >= h as isize {
                row.fill(0.0);
            } else {
                let s = (img * h + y as usize) * w;
                row[1..w + 1].copy_from_slice(&plane[s..s + w]);
            }
        }
        // Bᵀ d, L columns at a time.
        let mut x0 = 0;
        while x0 + L <= wp {
            let x = std::array::from_fn(|r| {
                d[r * wp + x0..r * wp + x0 + L].try_into().expect("L wide")
            });
            for (r, y) in bt_lanes::<T, M, A>(&x).iter().enumerate() {
                t[r * wp + x0..r * wp + x0 + L].copy_from_slice(y);
            }
            x0 += L;
        }
        for x in x0..wp {
            let col = T::bt(std::array::from_fn(|r| d[r * wp + x]));
            for (r, &c) in col.iter().enumerate() {
                t[r * wp + x] = c;
            }
        }
        // (Bᵀ d) B per tile, L tiles at a time.
        let tb = k * tw;
        for (r, trow) in t.chunks_exact(wp).enumerate() {
            let vr = &mut vrows[r * A..(r + 1) * A];
            let mut j0 = 0;
            while j0 + L <= tw {
                let seg = &trow[M * j0..][..M * (L - 1) + A];
                let x = std::array::from_fn(|c| std::array::from_fn(|l| seg[M * l + c]));
                for (c, y) in bt_lanes::<T, M, A>(&x).iter().enumerate() {
                    vr[c][tb + j0..tb + j0 + L].copy_from_slice(y);
                }
                j0 += L;
            }
            for j in j0..tw {
                let line = T::bt(trow[M * j..M * j + A].try_into().expect("α wide"));
                for (c, &x) in line.iter().enumerate() {
                    vr[c][tb + j] = x;
                }
            }
        }
    }
}

/// `Y = Aᵀ M A` + bias, ReLU of one output channel's products (`mrows[ξ]`, one per tile of the
/// chunk) into its plane `o` (`batch × h × w`); the rows and columns of a tile past the image
/// edge are dropped.
fn output_tiles<T: Tile<M, A>, const M: usize, const A: usize>(
    mrows: &[&[f32]],
    bias: f32,
    g: &Geometry,
    rows: std::ops::Range<usize>,
    o: &mut [f32],
) {
    let Geometry { h, w, th, tw } = *g;
    let ow = M * tw;
    let mut lines = vec![0f32; M * ow];
    for (k, tr) in rows.enumerate() {
        let (img, i) = (tr / th, tr % th);
        let tb = k * tw;
        // L tiles at a time: s[r][c][l] = (Aᵀ M)[r][c] of tile j0 + l, then (Aᵀ M) A.
        let mut j0 = 0;
        while j0 + L <= tw {
            let mut s = [[[0f32; L]; A]; M];
            for c in 0..A {
                let x = std::array::from_fn(|r| {
                    mrows[r * A + c][tb + j0..tb + j0 + L]
                        .try_into()
                        .expect("L wide")
                });
                for (sr, y) in s.iter_mut().zip(at_lanes::<T, M, A>(&x)) {
                    sr[c] = y;
                }
            }
            for (r, sr) in s.iter().enumerate() {
                let y = at_lanes::<T, M, A>(sr);
                let line = &mut lines[r * ow + M * j0..][..M * L];
                for l in 0..L {
                    for (c, yc) in y.iter().enumerate() {
                        line[M * l + c] = (yc[l] + bias).max(0.0);
                    }
                }
            }
            j0 += L;
        }
        for j in j0..tw {
            // Aᵀ M, column by column: s[r][c].
            let mut s = [[0f32; A]; M];
            for c in 0..A {
                let col = T::at(std::array::from_fn(|r| mrows[r * A + c][tb + j]));
                for (r, &x) in col.iter().enumerate() {
                    s[r][c] = x;
                }
            }
            for (r, sr) in s.iter().enumerate() {
                let y = T::at(*sr);
                for (c, &x) in y.iter().enumerate() {
                    lines[r * ow + M * j + c] = (x + bias).max(0.0);
                }
            }
        }
        for r in 0..M.min(h - M * i) {
            let s = (img * h + M * i + r) * w;
            o[s..s + w].copy_from_slice(&lines[r * ow..r * ow + w]);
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
            wino2: OnceLock::new(),
            wino4: OnceLock::new(),
        }
    }

    /// Largest error of F(m×m) against the direct convolution, relative to the output scale
    /// and √cin (the growth of a sum of cin·9 rounded products).
    fn relative_error<T: Tile<M, A>, const M: usize, const A: usize>(
        (h, w, batch, cin, cout, seed): (usize, usize, usize, usize, usize, u64),
        chunk: usize,
    ) -> f64 {
        let conv = layer(cin, cout, seed);
        let n = batch * h * w;
        let input: Vec<f32> = (0..cin * n)
            .map(|i| (((i as u64 * 2654435761 + seed) % 1000) as f32 / 500.0) - 1.0)
            .collect();
        let mut out = Vec::new();
        let mut scratch = Scratch::default();
        conv3x3_relu_chunked::<T, M, A>(&input, batch, h, w, &conv, &mut out, &mut scratch, chunk);
        let want = direct(&input, batch, h, w, &conv);
        let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        out.iter()
            .zip(&want)
            .map(|(&g, &e)| (g as f64 - e).abs() / (scale * (cin as f64).sqrt()))
            .fold(0.0, f64::max)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Both sizes equal the direct convolution on any image size (sizes that are not a
        /// multiple of m drop the spare tile rows and columns, 1×1 images are all padding),
        /// batch and channel counts, and a chunk boundary anywhere.
        #[test]
        fn winograd_equals_direct_convolution(
            h in 1usize..14, w in prop_oneof![1usize..14, 60usize..90], batch in 1usize..4,
            cin in 1usize..24, cout in 1usize..20, seed in 0u64..1000,
            chunk in prop_oneof![Just(CHUNK_ELEMS), 1usize..20_000],
        ) {
            let case = (h, w, batch, cin, cout, seed);
            let e2 = relative_error::<F2, 2, 4>(case, chunk);
            prop_assert!(e2 <= 2e-6, "F(2×2, 3×3): relative error {e2:e}");
            let e4 = relative_error::<F4, 4, 6>(case, chunk);
            prop_assert!(e4 <= 1e-5, "F(4×4, 3×3): relative error {e4:e}");
        }
    }

    #[test]
    fn filter_transform_of_a_delta_is_exact() {
        // g = centre tap 1: G g Gᵀ = outer(G[:,1], G[:,1]), rounded once from f64.
        let mut w = vec![0f32; 9];
        w[4] = 1.0;
        let u = transform_filters::<F2, 2, 4>(&w, 1, 1);
        let gc = [0.0f32, 0.5, -0.5, 0.0];
        for xi in 0..16 {
            assert_eq!(u[xi], gc[xi / 4] * gc[xi % 4], "F2, ξ = {xi}");
        }
        let u = transform_filters::<F4, 4, 6>(&w, 1, 1);
        let gc = F4::G.map(|r| r[1]);
        for xi in 0..36 {
            assert_eq!(u[xi], (gc[xi / 6] * gc[xi % 6]) as f32, "F4, ξ = {xi}");
        }
    }
}
