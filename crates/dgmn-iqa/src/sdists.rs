//! `sdists`: a weight-free structure-and-texture distance in DISTS's own form.
//!
//! DISTS (Ding et al. 2020) compares, per feature channel, the global means (structure term
//! `(2μxμy + c1)/(μx² + μy² + c1)`) and the global (co)variances (texture term
//! `(2σxy + c2)/(σx² + σy² + c2)`) of the two images' feature maps, and reports one minus their
//! weighted sum. `sdists` keeps that form but replaces the learned VGG16 features and weights by a
//! fixed filter bank, so it needs no download.
//!
//! **Filter bank.** A Gaussian pyramid of [`LEVELS`] = 4 levels: level 0 is the image, level
//! `l + 1` is level `l` blurred with the binomial kernel `[1, 4, 6, 4, 1]/16` (separable, edges
//! replicated) and decimated by 2 (sides `⌈s/2⌉`). Levels whose smaller side is under 3 are
//! dropped. At each level, on the interior pixels (one-pixel border excluded), 9 channels:
//! 1. the level image `g` itself;
//! 2. to 9. four oriented central differences — 0° `(g[r, c+1] − g[r, c−1])/2`, 90°
//!    `(g[r+1, c] − g[r−1, c])/2`, 45° `(g[r−1, c+1] − g[r+1, c−1])/(2√2)`, 135°
//!    `(g[r+1, c+1] − g[r−1, c−1])/(2√2)` — each half-wave rectified into its positive and its
//!    negative part (`max(d, 0)`, `max(−d, 0)`), so that every channel is non-negative, as VGG's
//!    ReLU features are.
//!
//! **Weights.** Every channel's structure and texture term gets the same weight `1/(2·N)` for the
//! `N` channels present (36 for images of at least 24×24), c1 = c2 = 1e-6 as in DISTS. Each term is
//! clipped to [0, 1] (a negative covariance counts as 0), so the distance
//! `Σ_c α(1 − S1_c) + β(1 − S2_c)` lies in [0, 1], is exactly 0 for identical images and exactly
//! symmetric (both images go through the same code path).

use ndarray::Array2;

use crate::filters::{moments_f32, with_scratch_f32};
use crate::{IqaError, Metric, PreparedMetric, check_candidate, check_image, check_pair};

/// Number of pyramid levels.
pub const LEVELS: usize = 4;
/// Channels per level (the level image and 4 orientations × 2 signs).
pub const CHANNELS_PER_LEVEL: usize = 9;
const MAX_CHANNELS: usize = LEVELS * CHANNELS_PER_LEVEL;
/// Stabilising constant of the structure term (as DISTS).
pub const C1: f64 = 1e-6;
/// Stabilising constant of the texture term (as DISTS).
pub const C2: f64 = 1e-6;

/// `sdists` distance of two images (0 = identical, ≤ 1), see the module docs.
pub fn sdists(a: &Array2<f32>, b: &Array2<f32>) -> Result<f64, IqaError> {
    check_pair(a, b)?;
    let p = PreparedSdists::new(a)?;
    p.distance(b)
}

/// The weight-free DISTS-form metric ([`Metric`] name `sdists`; the droplet tables use it, `dgmn fit` defaults to MS-SSIM).
#[derive(Debug, Clone, Copy, Default)]
pub struct Sdists;

impl Sdists {
    /// The metric (no parameters: the filter bank and weights are fixed).
    pub fn new() -> Self {
        Sdists
    }
}

impl Metric for Sdists {
    fn name(&self) -> &str {
        "sdists"
    }
    fn prepare(&self, reference: &Array2<f32>) -> Result<Box<dyn PreparedMetric>, IqaError> {
        check_image(reference, "reference")?;
        Ok(Box::new(PreparedSdists::new(reference)?))
    }
}

/// Pyramid level sizes for an image (levels with smaller side < 3 dropped).
fn level_sizes(rows: usize, cols: usize) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    let (mut r, mut c) = (rows, cols);
    while v.len() < LEVELS && r.min(c) >= 3 {
        v.push((r, c));
        (r, c) = (r.div_ceil(2), c.div_ceil(2));
    }
    v
}

/// Blur with `[1,4,6,4,1]/16` (edge replicate) and decimate by 2: `src` is `rows × cols`, `dst`
/// receives `⌈rows/2⌉ × ⌈cols/2⌉`; `tmp` needs `⌈rows/2⌉ · cols` elements.
fn pyr_down(src: &[f32], rows: usize, cols: usize, tmp: &mut [f32], dst: &mut [f32]) {
    const K: [f32; 5] = [1.0 / 16.0, 4.0 / 16.0, 6.0 / 16.0, 4.0 / 16.0, 1.0 / 16.0];
    let (nr, nc) = (rows.div_ceil(2), cols.div_ceil(2));
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    for r in 0..nr {
        let out = &mut tmp[r * cols..(r + 1) * cols];
        out.fill(0.0);
        for (k, &w) in K.iter().enumerate() {
            let sr = clamp(2 * r as isize + k as isize - 2, rows);
            let row = &src[sr * cols..(sr + 1) * cols];
            for c in 0..cols {
                out[c] += w * row[c];
            }
        }
    }
    for r in 0..nr {
        let row = &tmp[r * cols..(r + 1) * cols];
        for c in 0..nc {
            let mut s = 0.0;
            for (k, &w) in K.iter().enumerate() {
                s += w * row[clamp(2 * c as isize + k as isize - 2, cols)];
            }
            dst[r * nc + c] = s;
        }
    }
}

/// Computes the 9 channel rows of interior row `r` of a level image `g` (`rows × cols`) into
/// `ch` (9 slices of `cols − 2`).
fn channel_row(g: &[f32], cols: usize, r: usize, ch: &mut [f32]) {
    let w = cols - 2;
    let up = &g[(r - 1) * cols..r * cols];
    let mid = &g[r * cols..(r + 1) * cols];
    let dn = &g[(r + 1) * cols..(r + 2) * cols];
    let inv_diag = 1.0 / (2.0 * std::f32::consts::SQRT_2);
    let (c0, rest) = ch.split_at_mut(w);
    let (p0, rest) = rest.split_at_mut(w);
    let (n0, rest) = rest.split_at_mut(w);
    let (p90, rest) = rest.split_at_mut(w);
    let (n90, rest) = rest.split_at_mut(w);
    let (p45, rest) = rest.split_at_mut(w);
    let (n45, rest) = rest.split_at_mut(w);
    let (p135, n135) = rest.split_at_mut(w);
    // Equal-length slices so that the loop has no bounds checks and vectorises.
    let (ml, mc, mr) = (&mid[..w], &mid[1..w + 1], &mid[2..w + 2]);
    let (ul, uc, ur) = (&up[..w], &up[1..w + 1], &up[2..w + 2]);
    let (dl, dc, dr) = (&dn[..w], &dn[1..w + 1], &dn[2..w + 2]);
    let (c0, p0, n0, p90, n90) = (
        &mut c0[..w],
        &mut p0[..w],
        &mut n0[..w],
        &mut p90[..w],
        &mut n90[..w],
    );
    let (p45, n45, p135, n135) = (&mut p45[..w], &mut n45[..w], &mut p135[..w], &mut n135[..w]);
    for i in 0..w {
        c0[i] = mc[i];
        let d0 = 0.5 * (mr[i] - ml[i]);
        let d90 = 0.5 * (dc[i] - uc[i]);
        let d45 = inv_diag * (ur[i] - dl[i]);
        let d135 = inv_diag * (dr[i] - ul[i]);
        p0[i] = d0.max(0.0);
        n0[i] = (-d0).max(0.0);
        p90[i] = d90.max(0.0);
        n90[i] = (-d90).max(0.0);
        p45[i] = d45.max(0.0);
        n45[i] = (-d45).max(0.0);
        p135[i] = d135.max(0.0);
        n135[i] = (-d135).max(0.0);
    }
}

/// Per-channel sums of one image's features (and cross sums with the reference's).
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    s: f64,
    ss: f64,
    sx: f64,
}

/// `sdists` with the reference's filter-bank features and their sums cached.
#[derive(Debug, Clone)]
pub struct PreparedSdists {
    rows: usize,
    cols: usize,
    levels: Vec<(usize, usize)>,
    /// Reference features per level: `9 × (rows−2) × (cols−2)`, channel rows interleaved by image
    /// row (`[row][channel][col]`).
    feats: Vec<Vec<f32>>,
    ref_sums: [Sums; MAX_CHANNELS],
    weight: f64,
}

impl PreparedSdists {
    fn new(reference: &Array2<f32>) -> Result<Self, IqaError> {
        let (rows, cols) = reference.dim();
        let levels = level_sizes(rows, cols);
        if levels.is_empty() {
            return Err(IqaError::TooSmall {
                metric: "sdists",
                min: 3,
                rows,
                cols,
            });
        }
        let mut feats = Vec::with_capacity(levels.len());
        let r = reference.as_standard_layout();
        let mut sums = [Sums::default(); MAX_CHANNELS];
        for_each_level(r.as_slice().expect("standard"), &levels, |l, _row, ch| {
            if feats.len() <= l {
                feats.push(Vec::new());
            }
            feats[l].extend_from_slice(ch);
        });
        let mut p = Self {
            rows,
            cols,
            weight: 1.0 / (2 * levels.len() * CHANNELS_PER_LEVEL) as f64,
            levels,
            feats,
            ref_sums: [Sums::default(); MAX_CHANNELS],
        };
        // The reference's own sums through the same path as a candidate's (bit-identical).
        for_each_level(r.as_slice().expect("standard"), &p.levels, |l, row, ch| {
            accumulate(&p.feats, &p.levels, l, row, ch, &mut sums);
        });
        p.ref_sums = sums;
        Ok(p)
    }
}

/// Adds one interior row's channel moments to `sums` (index `l·9 + k`).
fn accumulate(
    feats: &[Vec<f32>],
    levels: &[(usize, usize)],
    l: usize,
    row: usize,
    ch: &[f32],
    sums: &mut [Sums; MAX_CHANNELS],
) {
    let w = levels[l].1 - 2;
    let base = (row - 1) * CHANNELS_PER_LEVEL * w;
    for k in 0..CHANNELS_PER_LEVEL {
        let y = &ch[k * w..(k + 1) * w];
        let x = &feats[l][base + k * w..base + (k + 1) * w];
        let (s, ss, sx) = moments_f32(y, x);
        let t = &mut sums[l * CHANNELS_PER_LEVEL + k];
        t.s += s;
        t.ss += ss;
        t.sx += sx;
    }
}

/// Builds the pyramid of `img` and calls `f(level, interior_row, channel_rows)` for every interior
/// row of every level, in a fixed order.
fn for_each_level(img: &[f32], levels: &[(usize, usize)], mut f: impl FnMut(usize, usize, &[f32])) {
    let (rows, cols) = levels[0];
    let pyr_len: usize = levels[1..].iter().map(|(r, c)| r * c).sum();
    let tmp_len = levels[..levels.len() - 1]
        .iter()
        .map(|(r, c)| r.div_ceil(2) * c)
        .max()
        .unwrap_or(0);
    let ch_len = CHANNELS_PER_LEVEL * (cols - 2);
    with_scratch_f32(pyr_len + tmp_len + ch_len, |buf| {
        let (pyr, rest) = buf.split_at_mut(pyr_len);
        let (tmp, ch) = rest.split_at_mut(tmp_len);
        // Build levels 1.. into `pyr`.
        let mut off = 0;
        for l in 1..levels.len() {
            let (pr, pc) = levels[l - 1];
            let (nr, nc) = levels[l];
            let (done, todo) = pyr.split_at_mut(off);
            let src: &[f32] = if l == 1 {
                img
            } else {
                &done[off - pr * pc..off]
            };
            pyr_down(
                src,
                pr,
                pc,
                &mut tmp[..pr.div_ceil(2) * pc],
                &mut todo[..nr * nc],
            );
            off += nr * nc;
        }
        let mut off = 0;
        for (l, &(r, c)) in levels.iter().enumerate() {
            let g: &[f32] = if l == 0 {
                &img[..rows * cols]
            } else {
                let s = &pyr[off..off + r * c];
                off += r * c;
                s
            };
            let chl = &mut ch[..CHANNELS_PER_LEVEL * (c - 2)];
            for row in 1..r - 1 {
                channel_row(g, c, row, chl);
                f(l, row, chl);
            }
        }
    })
}

/// Structure/texture term of DISTS, clipped to [0, 1].
fn term(a: f64, b: f64, c: f64, cross: f64) -> f64 {
    ((2.0 * cross + c) / (a + b + c)).clamp(0.0, 1.0)
}

impl PreparedMetric for PreparedSdists {
    fn distance(&self, candidate: &Array2<f32>) -> Result<f64, IqaError> {
        check_candidate((self.rows, self.cols), candidate)?;
        let cand = candidate.as_standard_layout();
        let mut sums = [Sums::default(); MAX_CHANNELS];
        for_each_level(
            cand.as_slice().expect("standard"),
            &self.levels,
            |l, row, ch| {
                accumulate(&self.feats, &self.levels, l, row, ch, &mut sums);
            },
        );
        let mut d = 0.0;
        let n_ch = self.levels.len() * CHANNELS_PER_LEVEL;
        for (i, (y, x)) in sums[..n_ch].iter().zip(&self.ref_sums[..n_ch]).enumerate() {
            let (r, c) = self.levels[i / CHANNELS_PER_LEVEL];
            let n = ((r - 2) * (c - 2)) as f64;
            let (mx, my) = (x.s / n, y.s / n);
            let vx = x.ss / n - mx * mx;
            let vy = y.ss / n - my * my;
            let cov = y.sx / n - mx * my;
            let s1 = term(mx * mx, my * my, C1, mx * my);
            let s2 = term(vx, vy, C2, cov);
            d += self.weight * (1.0 - s1) + self.weight * (1.0 - s2);
        }
        Ok(d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels() {
        assert_eq!(level_sizes(230, 230).len(), 4);
        assert_eq!(level_sizes(230, 230)[3], (29, 29));
        assert_eq!(level_sizes(5, 9), vec![(5, 9), (3, 5)]);
        assert!(level_sizes(2, 9).is_empty());
    }
}
