//! The two O(N²·D) kernels of SABO/MISABO, vectorised at run time with
//! `pulp` and pinned bit for bit to the plain reference loops (tests
//! below): the signed row sum of the SABO move and the DLH neighbourhood
//! search.

use pulp::{Simd, WithSimd};

/// Agents per group in [`Neighbours`] (two AVX2 registers per lane).
const NB_GROUP: usize = 8;

/// The population transposed (`d` rows of `np` agents, `np` = `N` rounded up
/// to [`NB_GROUP`], padding zero), kept in step with the population row by
/// row, for the DLH neighbourhood search; with every agent's largest
/// `|x_k|`, which bounds all distances at once (see [`Neighbours`]).
pub(super) struct Transposed {
    data: Vec<f64>,
    np: usize,
    /// `max_k |x_jk|` of every agent `j`.
    amax: Vec<f64>,
}

impl Transposed {
    pub(super) fn new(n: usize, d: usize) -> Self {
        let np = n.div_ceil(NB_GROUP) * NB_GROUP;
        Self {
            data: vec![0.0; d * np],
            np,
            amax: vec![0.0; n],
        }
    }

    /// Copy every row of `pop` (`n × d`).
    pub(super) fn load(&mut self, pop: &[f64], d: usize) {
        for (j, row) in pop.chunks_exact(d).enumerate() {
            self.set_row(j, row);
        }
    }

    /// Agent `j` moved to `row`.
    #[inline]
    pub(super) fn set_row(&mut self, j: usize, row: &[f64]) {
        let mut m = 0.0f64;
        let mut finite = true;
        for (k, &x) in row.iter().enumerate() {
            self.data[k * self.np + j] = x;
            m = m.max(x.abs());
            finite &= x.is_finite();
        }
        self.amax[j] = if finite { m } else { f64::NAN };
    }

    /// An upper bound of every squared distance the search computes: the
    /// search's own sum (same lanes, same order) of `D` terms
    /// `(2M)·(2M)`, `M` the largest `|x_jk|` of the population. Each
    /// computed `t = x_ik − x_jk` has `|t| ≤ 2M` (rounding is monotone and
    /// `2M` is exact), so each `t·t ≤ (2M)·(2M)` and each rounded partial
    /// sum of non-negative terms is at most the same sum of the bounds.
    /// NaN if a coordinate is not finite (then nothing is certified).
    pub(super) fn distance_bound(&self, d: usize) -> f64 {
        let mut m = 0.0f64;
        for &a in &self.amax {
            if a.is_nan() {
                return f64::NAN;
            }
            m = m.max(a);
        }
        let q = (2.0 * m) * (2.0 * m);
        let mut lanes = [0.0f64; 4];
        let full = d / 8 * 8;
        for k in 0..full {
            lanes[k % 4] += q;
        }
        for _ in full..d {
            lanes[0] += q;
        }
        (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
    }
}

/// The DLH neighbourhood of agent `i`: every `j` (in increasing order) with
/// `j == i` or `‖X_i − X_j‖² ≤ r2`, run under `pulp`'s runtime dispatch.
///
/// The squared distance of every pair is the one of the reference loop
/// (see the tests), bit for bit: four lanes, lane `l` taking dimensions `l`
/// then `l + 4` of every 8-dimension block, the remainder (`D mod 8`
/// dimensions) going to lane 0, and `(lane0 + lane1) + (lane2 + lane3)`,
/// each term `t·t` with `t = X_i,k − X_j,k`. What changes is only that
/// [`NB_GROUP`] agents `j` are computed side by side from the transposed
/// population (so one SIMD register holds one lane of several agents and
/// there are no horizontal sums), every distance in full, and the index
/// is written unconditionally (the count advances only for neighbours), so
/// there are no unpredictable branches but one per group and 8-block: the
/// group is left as soon as every agent in it is farther than the radius
/// (partial sums of squares never exceed the full sum, so this changes
/// nothing found; the earlier version left each pair likewise). And when
/// [`Transposed::distance_bound`] is within the radius, every agent is a
/// neighbour without computing a distance: this is what a population that
/// has collapsed onto the origin (`|x| < 2⁻⁵³⁹`, where every `t·t`
/// underflows to 0 and the SABO step leaves agents in place, radius 0)
/// meets, as Table 2's functions with their optimum at the centre do for
/// most of a run. Rust never
/// contracts `a + t * t`
/// to a fused multiply-add, so the bits do not depend on the instruction
/// set.
pub(super) struct Neighbours<'a> {
    /// The agent's position.
    pub xi: &'a [f64],
    /// The transposed population.
    pub pt: &'a Transposed,
    /// Population size.
    pub n: usize,
    /// The agent's index.
    pub i: usize,
    /// Squared radius.
    pub r2: f64,
    /// The neighbours found.
    pub out: &'a mut Vec<usize>,
}

impl WithSimd for Neighbours<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) {
        let Self {
            xi,
            pt,
            n,
            i,
            r2,
            out,
        } = self;
        let d = xi.len();
        let np = pt.np;
        out.clear();
        if pt.distance_bound(d) <= r2 {
            out.extend(0..n);
            return;
        }
        out.resize(np, 0);
        let mut m = 0;
        'group: for g in 0..np / NB_GROUP {
            let base = g * NB_GROUP;
            let has_i = (base..base + NB_GROUP).contains(&i);
            let col = |k: usize| -> &[f64; NB_GROUP] {
                pt.data[k * np + base..k * np + base + NB_GROUP]
                    .try_into()
                    .unwrap()
            };
            let mut lanes = [[0.0f64; NB_GROUP]; 4];
            let mut k0 = 0;
            while k0 + 8 <= d {
                for h in [0, 4] {
                    for (q, lane) in lanes.iter_mut().enumerate() {
                        let k = k0 + h + q;
                        let (xk, c) = (xi[k], col(k));
                        for jj in 0..NB_GROUP {
                            let t = xk - c[jj];
                            lane[jj] += t * t;
                        }
                    }
                }
                k0 += 8;
                // Partial sums only grow: once every agent of the group is
                // already farther than the radius, none is a neighbour.
                let mut all_out = !has_i;
                for jj in 0..NB_GROUP {
                    let p = (lanes[0][jj] + lanes[1][jj]) + (lanes[2][jj] + lanes[3][jj]);
                    all_out &= (p > r2) | (base + jj >= n);
                }
                if all_out {
                    continue 'group;
                }
            }
            for k in k0..d {
                let (xk, c) = (xi[k], col(k));
                for jj in 0..NB_GROUP {
                    let t = xk - c[jj];
                    lanes[0][jj] += t * t;
                }
            }
            for jj in 0..NB_GROUP {
                let j = base + jj;
                let d2 = (lanes[0][jj] + lanes[1][jj]) + (lanes[2][jj] + lanes[3][jj]);
                out[m] = j;
                m += usize::from(j < n && ((j == i) | (d2 <= r2)));
            }
        }
        out.truncate(m);
    }
}

/// Most SIMD registers [`signed_row_sum`] keeps as accumulators at once.
const ROW_SUM_REGS: usize = 8;

/// `acc = Σ_j s_j · pop[j, ..]` over the rows `j = rows[t]` with signs
/// `s_j = signs[t]` (a transposed matrix-vector product), `rows` in
/// increasing order.
///
/// Every `acc[k]` is `((0 + s_0·x_0k) + s_1·x_1k) + …` in increasing `j`,
/// one multiplication and one addition per term, exactly as the reference
/// loop over all `N` rows (see the tests) provided the rows left out have
/// `s_j = 0` and finite `x_j`: such a term is `±0`, and adding `±0` never
/// changes a sum that starts at `+0`, because such a sum is never `−0`
/// (with round-to-nearest `a + b = −0` needs `a = b = −0`, and an exact
/// cancellation gives `+0`). Only the blocking differs: the row loop runs
/// once per chunk of up to [`ROW_SUM_REGS`] SIMD registers (32 dimensions
/// with AVX2, chosen at run time by `pulp`; 8 with the scalar fallback), so
/// the accumulators stay in registers and form independent dependency
/// chains. Explicit `mul` then `add` (never fused), so the bits do not
/// depend on the instruction set.
#[inline]
pub(super) fn signed_row_sum(
    pop: &[f64],
    rows: &[usize],
    signs: &[f64],
    d: usize,
    acc: &mut [f64],
) {
    debug_assert_eq!(rows.len(), signs.len());
    pulp::Arch::new().dispatch(SignedRowSum {
        pop,
        rows,
        signs,
        d,
        acc,
    });
}

struct SignedRowSum<'a> {
    pop: &'a [f64],
    rows: &'a [usize],
    signs: &'a [f64],
    d: usize,
    acc: &'a mut [f64],
}

impl WithSimd for SignedRowSum<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self {
            pop,
            rows,
            signs,
            d,
            acc,
        } = self;
        let lanes = S::F64_LANES;
        let mut k0 = 0;
        while k0 < d {
            let w = (d - k0).min(ROW_SUM_REGS * lanes);
            let c = RowChunk {
                pop,
                rows,
                signs,
                d,
                k0,
                w,
            };
            match w.div_ceil(lanes) {
                1 => c.run::<S, 1>(simd, acc),
                2 => c.run::<S, 2>(simd, acc),
                3 => c.run::<S, 3>(simd, acc),
                4 => c.run::<S, 4>(simd, acc),
                5 => c.run::<S, 5>(simd, acc),
                6 => c.run::<S, 6>(simd, acc),
                7 => c.run::<S, 7>(simd, acc),
                _ => c.run::<S, ROW_SUM_REGS>(simd, acc),
            }
            k0 += w;
        }
    }
}

/// Dimensions `k0..k0 + w` of [`signed_row_sum`].
struct RowChunk<'a> {
    pop: &'a [f64],
    rows: &'a [usize],
    signs: &'a [f64],
    d: usize,
    k0: usize,
    w: usize,
}

impl RowChunk<'_> {
    /// `R` registers, the last one possibly partial (`w` in
    /// `((R − 1)·lanes, R·lanes]`).
    #[inline(always)]
    fn run<S: Simd, const R: usize>(&self, simd: S, acc: &mut [f64]) {
        let lanes = S::F64_LANES;
        let (k0, w, d) = (self.k0, self.w, self.d);
        let nfull = (R - 1) * lanes;
        debug_assert!(w > nfull && w <= R * lanes);
        let mut a = [simd.splat_f64s(0.0); R];
        for (&j, &s) in self.rows.iter().zip(self.signs) {
            let sv = simd.splat_f64s(s);
            let start = j * d + k0;
            if start + R * lanes <= self.pop.len() {
                // Whole registers; the lanes past `w` read the next row and
                // are never stored.
                let (full, _) = S::as_simd_f64s(&self.pop[start..start + R * lanes]);
                for r in 0..R {
                    a[r] = simd.add_f64s(a[r], simd.mul_f64s(sv, full[r]));
                }
            } else {
                let row = &self.pop[start..start + w];
                let (full, _) = S::as_simd_f64s(&row[..nfull]);
                for r in 0..R - 1 {
                    a[r] = simd.add_f64s(a[r], simd.mul_f64s(sv, full[r]));
                }
                let x = simd.partial_load_f64s(&row[nfull..]);
                a[R - 1] = simd.add_f64s(a[R - 1], simd.mul_f64s(sv, x));
            }
        }
        let out = &mut acc[k0..k0 + w];
        for r in 0..R - 1 {
            simd.partial_store_f64s(&mut out[r * lanes..(r + 1) * lanes], a[r]);
        }
        simd.partial_store_f64s(&mut out[nfull..], a[R - 1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The straightforward loop: `acc[k] = Σ_j s_j·x_jk` in increasing `j`.
    fn row_sum_ref(pop: &[f64], signs: &[f64], d: usize) -> Vec<f64> {
        let mut acc = vec![0.0; d];
        for (j, &s) in signs.iter().enumerate() {
            for k in 0..d {
                acc[k] += s * pop[j * d + k];
            }
        }
        acc
    }

    /// The neighbourhood test as it was before the transposed kernel:
    /// four lanes, early exit per 8-block.
    fn within_ref(a: &[f64], b: &[f64], r2: f64) -> bool {
        let mut lanes = [0.0f64; 4];
        let mut ca = a.chunks_exact(8);
        let mut cb = b.chunks_exact(8);
        for (x, y) in (&mut ca).zip(&mut cb) {
            for l in 0..8 {
                let t = x[l] - y[l];
                lanes[l & 3] += t * t;
            }
            if (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) > r2 {
                return false;
            }
        }
        for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
            let t = x - y;
            lanes[0] += t * t;
        }
        (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) <= r2
    }

    fn neighbours_ref(pop: &[f64], d: usize, i: usize, r2: f64) -> Vec<usize> {
        let n = pop.len() / d;
        let xi = &pop[i * d..(i + 1) * d];
        (0..n)
            .filter(|&j| j == i || within_ref(xi, &pop[j * d..(j + 1) * d], r2))
            .collect()
    }

    fn neighbours_new(pop: &[f64], d: usize, i: usize, r2: f64) -> Vec<usize> {
        let n = pop.len() / d;
        let mut pt = Transposed::new(n, d);
        pt.load(pop, d);
        let mut out = Vec::new();
        let nb = Neighbours {
            xi: &pop[i * d..(i + 1) * d],
            pt: &pt,
            n,
            i,
            r2,
            out: &mut out,
        };
        pulp::Arch::new().dispatch(nb);
        out
    }

    /// A population of `n × d` values over many magnitudes (so sums round)
    /// and signs in {−1, 0, +1}.
    fn case() -> impl Strategy<Value = (usize, usize, Vec<f64>, Vec<f64>)> {
        (1usize..70, 1usize..75).prop_flat_map(|(n, d)| {
            (
                Just(n),
                Just(d),
                prop::collection::vec(
                    (-1.0f64..1.0, -8i32..8).prop_map(|(m, e)| m * 2f64.powi(e)),
                    n * d,
                ),
                prop::collection::vec(prop::sample::select(vec![-1.0, 0.0, 1.0]), n),
            )
        })
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The rows with a non-zero sign, and their signs.
    fn nonzero(signs: &[f64]) -> (Vec<usize>, Vec<f64>) {
        signs
            .iter()
            .enumerate()
            .filter(|(_, s)| **s != 0.0)
            .map(|(j, &s)| (j, s))
            .unzip()
    }

    /// [`signed_row_sum`] over the non-zero rows, and its scalar fallback.
    fn row_sum_new(pop: &[f64], signs: &[f64], d: usize) -> [Vec<f64>; 2] {
        let (rows, nz) = nonzero(signs);
        let mut acc = vec![f64::NAN; d];
        signed_row_sum(pop, &rows, &nz, d, &mut acc);
        let mut scalar = vec![f64::NAN; d];
        pulp::WithSimd::with_simd(
            SignedRowSum {
                pop,
                rows: &rows,
                signs: &nz,
                d,
                acc: &mut scalar,
            },
            pulp::Scalar::new(),
        );
        [acc, scalar]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        #[test]
        fn row_sum_is_the_reference_bit_for_bit((n, d, pop, signs) in case(), zeros in 0usize..4) {
            // Signed zeros and exact cancellations in the population, so
            // that leaving out the zero-sign rows is tested where it could
            // matter (a `−0` term or sum).
            let mut pop = pop;
            for (v, x) in pop.iter_mut().enumerate() {
                if v % 5 == zeros {
                    *x = if v % 2 == 0 { -0.0 } else { 0.0 };
                }
            }
            if n >= 2 && zeros % 2 == 1 {
                let (first, rest) = pop.split_at_mut(d);
                for (y, x) in rest[..d].iter_mut().zip(first.iter()) {
                    *y = -*x;
                }
            }
            let reference = row_sum_ref(&pop, &signs, d);
            // The SIMD path, then the scalar fallback (machines without AVX2).
            for acc in row_sum_new(&pop, &signs, d) {
                prop_assert_eq!(bits(&acc), bits(&reference), "n {} d {}", n, d);
            }
        }

        #[test]
        fn neighbours_are_the_reference_ones(
            (n, d, pop, _s) in case(),
            pick in 0usize..1000,
            scale in prop::sample::select(vec![0.0, 0.01, 0.1, 0.5, 1.0, 2.0, 10.0]),
        ) {
            let i = pick % n;
            // Radii around the actual distances, some exactly equal to one.
            let xi = &pop[i * d..(i + 1) * d];
            let j = (pick / 7) % n;
            let exact = {
                let xj = &pop[j * d..(j + 1) * d];
                let mut lanes = [0.0f64; 4];
                let full = d / 8 * 8;
                for k in 0..full { let t = xi[k] - xj[k]; lanes[k % 4] += t * t; }
                for k in full..d { let t = xi[k] - xj[k]; lanes[0] += t * t; }
                (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
            };
            for r2 in [exact, exact * scale, scale * d as f64, f64::NAN, f64::INFINITY] {
                prop_assert_eq!(neighbours_new(&pop, d, i, r2), neighbours_ref(&pop, d, i, r2), "r2 {}", r2);
            }
            if j != i {
                prop_assert!(neighbours_new(&pop, d, i, exact).contains(&j));
            }
        }
    }

    #[test]
    fn collapsed_populations_are_certified_as_the_reference_finds() {
        // Populations within 2⁻⁵⁴⁰ of the origin (every t·t underflows, the
        // certificate holds at radius 0), just above it (it does not, and
        // the distances decide), with signed zeros and subnormals; and one
        // NaN coordinate (nothing certified).
        for (scale, d) in [
            (2f64.powi(-541), 30),
            (2f64.powi(-530), 30),
            (1e-320, 7),
            (0.0, 9),
        ] {
            let n = 13;
            let pop: Vec<f64> = (0..n * d)
                .map(|v| match v % 5 {
                    0 => -0.0,
                    1 => scale,
                    2 => -scale * 0.75,
                    _ => scale * ((v * 37 % 11) as f64 / 11.0 - 0.5),
                })
                .collect();
            let mut pt = Transposed::new(n, d);
            pt.load(&pop, d);
            let certified = pt.distance_bound(d) <= 0.0;
            assert_eq!(certified, scale < 2f64.powi(-538), "scale {scale:e}");
            for i in [0, 5, n - 1] {
                for r2 in [0.0, 5e-324, 1e-300] {
                    assert_eq!(
                        neighbours_new(&pop, d, i, r2),
                        neighbours_ref(&pop, d, i, r2),
                        "scale {scale:e} i {i} r2 {r2:e}"
                    );
                }
            }
            let mut bad = pop.clone();
            bad[d + 3] = f64::NAN;
            let mut pt = Transposed::new(n, d);
            pt.load(&bad, d);
            assert!(pt.distance_bound(d).is_nan());
            assert_eq!(
                neighbours_new(&bad, d, 0, 0.0),
                neighbours_ref(&bad, d, 0, 0.0)
            );
        }
    }

    #[test]
    fn row_sum_fixed_shapes() {
        // D = 30 (the protocol), D a multiple of 8, D > 32, N = 50.
        for (n, d) in [(50, 30), (50, 32), (7, 33), (3, 65), (50, 8), (2, 1)] {
            let pop: Vec<f64> = (0..n * d)
                .map(|v| ((v * 7919) % 1013) as f64 / 97.0 - 5.0)
                .collect();
            let signs: Vec<f64> = (0..n).map(|j| [1.0, -1.0, 0.0][j * 5 % 3]).collect();
            for acc in row_sum_new(&pop, &signs, d) {
                assert_eq!(
                    bits(&acc),
                    bits(&row_sum_ref(&pop, &signs, d)),
                    "n {n} d {d}"
                );
            }
        }
    }
}
