//! The convolutions' GEMMs: `faer`'s single-threaded kernels run side by side on rayon's pool.
//!
//! `faer` (through the `gemm` crate) picks its kernels at run time and uses AVX-512 where the CPU
//! has it; `matrixmultiply`, which ndarray uses, stops at AVX2 + FMA, and its own threading gave
//! only 1.3× on two threads here. Every GEMM `C = A·B` of a layer is cut into column blocks and all
//! blocks of all of the layer's GEMMs (the 16 ξ of a Winograd chunk, or one im2col band) are spread
//! over rayon's threads, each block one single-threaded `faer` product. A column of `C` depends
//! only on `A` and the same column of `B`, and `faer` sums the inner dimension in the same order
//! whatever the width of the block (the test below cuts the columns every way), so the result is
//! the same bit for bit however the columns are cut and whatever the thread count.

use faer::{Accum, MatMut, MatRef, Par};
use rayon::prelude::*;

/// Fewest columns in a block: narrower blocks spend more in packing `A` than they save.
const MIN_BLOCK_COLS: usize = 64;

/// One GEMM of a layer: `c = a · b`.
pub(super) struct Gemm<'a> {
    /// Left factor (`m × k`).
    pub(super) a: MatRef<'a, f32>,
    /// Right factor (`k × n`).
    pub(super) b: MatRef<'a, f32>,
    /// Product (`m × n`), overwritten.
    pub(super) c: MatMut<'a, f32>,
}

/// A row-major `nrows × ncols` view of `slice` whose rows start `row_stride` elements apart.
///
/// Built as the transpose of a column-major view: faer 0.23.2's own
/// `MatMut::from_row_major_slice_with_stride_mut` swaps the two strides (it checks row-major
/// bounds but makes a column-major view, so a GEMM into it writes out of bounds; faer-rs pull
/// request #267, open). The test `strided_rows_land_where_they_should` pins this down.
pub(super) fn row_major_mut(
    slice: &mut [f32],
    nrows: usize,
    ncols: usize,
    row_stride: usize,
) -> MatMut<'_, f32> {
    MatMut::from_column_major_slice_with_stride_mut(slice, ncols, nrows, row_stride).transpose_mut()
}

/// Runs `gemms` (each `c = a · b`) in column blocks across rayon's threads, aiming at about four
/// blocks per thread over all of them.
pub(super) fn run(gemms: Vec<Gemm<'_>>) {
    let cols: usize = gemms.iter().map(|g| g.c.ncols()).sum();
    let want_blocks = 4 * rayon::current_num_threads();
    let block = cols.div_ceil(want_blocks).max(MIN_BLOCK_COLS);
    let mut blocks = Vec::new();
    for Gemm { a, mut b, mut c } in gemms {
        debug_assert_eq!(
            (a.nrows(), a.ncols(), b.ncols()),
            (c.nrows(), b.nrows(), c.ncols())
        );
        while c.ncols() > block {
            let (b0, b1) = b.split_at_col(block);
            let (c0, c1) = c.split_at_col_mut(block);
            blocks.push(Gemm { a, b: b0, c: c0 });
            (b, c) = (b1, c1);
        }
        blocks.push(Gemm { a, b, c });
    }
    blocks.into_par_iter().for_each(|Gemm { a, b, c }| {
        faer::linalg::matmul::matmul(c, Accum::Replace, a, b, 1.0f32, Par::Seq);
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn product(
        a: &[f32],
        b: &[f32],
        (m, k, n): (usize, usize, usize),
        cut: Option<usize>,
    ) -> Vec<f32> {
        let (a, b) = (
            MatRef::from_row_major_slice(a, m, k),
            MatRef::from_row_major_slice(b, k, n),
        );
        let mut c = vec![f32::NAN; m * n];
        let cm = MatMut::from_row_major_slice_mut(&mut c, m, n);
        match cut {
            None => run(vec![Gemm { a, b, c: cm }]),
            Some(w) => {
                // Hand-made blocks of `w` columns, each run as its own GEMM.
                let (mut b, mut cm) = (b, cm);
                let mut gemms = Vec::new();
                while cm.ncols() > w {
                    let (b0, b1) = b.split_at_col(w);
                    let (c0, c1) = cm.split_at_col_mut(w);
                    gemms.push(Gemm { a, b: b0, c: c0 });
                    (b, cm) = (b1, c1);
                }
                gemms.push(Gemm { a, b, c: cm });
                for g in gemms {
                    run(vec![g]);
                }
            }
        }
        c
    }

    #[test]
    fn strided_rows_land_where_they_should() {
        // A 3 × 4 view starting at element 2, rows 10 apart: element (i, j) is buf[2 + 10i + j].
        let mut buf = [0f32; 32];
        let mut v = row_major_mut(&mut buf[2..], 3, 4, 10);
        for i in 0..3 {
            for j in 0..4 {
                v[(i, j)] = (10 * i + j + 1) as f32;
            }
        }
        for (k, &x) in buf.iter().enumerate() {
            let inside = k >= 2 && (k - 2) % 10 < 4 && (k - 2) / 10 < 3;
            let want = if inside { (k - 1) as f32 } else { 0.0 };
            assert_eq!(x, want, "element {k}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(40))]
        /// Any cut of the columns and any thread count give the same bits as one GEMM over all
        /// of them, and the product is the product (against an f64 reference).
        #[test]
        fn column_blocks_are_bit_identical_to_one_gemm(
            m in 1usize..80, k in 1usize..600, n in 1usize..700, cut in 1usize..200,
            threads in 1usize..5, seed in 0u64..1000,
        ) {
            let f = |i: usize, s: u64| (((i as u64 * 2654435761 + s) % 2001) as f32 / 1000.0) - 1.0;
            let a: Vec<f32> = (0..m * k).map(|i| f(i, seed)).collect();
            let b: Vec<f32> = (0..k * n).map(|i| f(i, seed + 7)).collect();
            let whole = product(&a, &b, (m, k, n), None);
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let cut_up = pool.install(|| product(&a, &b, (m, k, n), Some(cut)));
            prop_assert!(whole.iter().zip(&cut_up).all(|(x, y)| x.to_bits() == y.to_bits()));
            for i in (0..m).step_by(7) {
                for j in (0..n).step_by(11) {
                    let exact: f64 = (0..k).map(|l| a[i * k + l] as f64 * b[l * n + j] as f64).sum();
                    prop_assert!((whole[i * n + j] as f64 - exact).abs() <= 1e-5 * (k as f64).sqrt());
                }
            }
        }
    }
}
