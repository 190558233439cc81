//! Pixel-grid helpers of the segmentation: morphology, flood fill, connected components,
//! quantiles, bilinear sampling and the exact Euclidean distance transform.

use crate::segment::Component;
use ndarray::Array2;

/// Square dilation (Chebyshev radius `r`) of a boolean mask, separable.
pub(crate) fn dilate(mask: &Array2<bool>, r: usize) -> Array2<bool> {
    if r == 0 {
        return mask.clone();
    }
    let (h, w) = mask.dim();
    let mut tmp = Array2::from_elem((h, w), false);
    for row in 0..h {
        for col in 0..w {
            let (a, b) = (col.saturating_sub(r), (col + r).min(w - 1));
            tmp[[row, col]] = (a..=b).any(|c| mask[[row, c]]);
        }
    }
    let mut out = Array2::from_elem((h, w), false);
    for row in 0..h {
        let (a, b) = (row.saturating_sub(r), (row + r).min(h - 1));
        for col in 0..w {
            out[[row, col]] = (a..=b).any(|rr| tmp[[rr, col]]);
        }
    }
    out
}

/// Square erosion; pixels beyond the border count as background for the purpose of keeping
/// shapes that touch the border (the border is replicated).
pub(crate) fn erode(mask: &Array2<bool>, r: usize) -> Array2<bool> {
    let inv = mask.mapv(|v| !v);
    dilate(&inv, r).mapv(|v| !v)
}

/// Flood-fill the `passable` pixels 4-connected to the border pixels that are `seeds`;
/// returns the reached set.
pub(crate) fn reach_from_border(passable: &Array2<bool>, seeds: &Array2<bool>) -> Array2<bool> {
    let (h, w) = passable.dim();
    let mut reached = Array2::from_elem((h, w), false);
    let mut stack: Vec<(usize, usize)> = Vec::new();
    let push = |r: usize, c: usize, reached: &mut Array2<bool>, stack: &mut Vec<(usize, usize)>| {
        if passable[[r, c]] && !reached[[r, c]] {
            reached[[r, c]] = true;
            stack.push((r, c));
        }
    };
    let border = (0..w)
        .flat_map(|c| [(0, c), (h - 1, c)])
        .chain((0..h).flat_map(|r| [(r, 0), (r, w - 1)]));
    for (r, c) in border {
        if seeds[[r, c]] {
            push(r, c, &mut reached, &mut stack);
        }
    }
    while let Some((r, c)) = stack.pop() {
        if r > 0 {
            push(r - 1, c, &mut reached, &mut stack);
        }
        if r + 1 < h {
            push(r + 1, c, &mut reached, &mut stack);
        }
        if c > 0 {
            push(r, c - 1, &mut reached, &mut stack);
        }
        if c + 1 < w {
            push(r, c + 1, &mut reached, &mut stack);
        }
    }
    reached
}

/// 8-connected components of `mask`: (label image with 0 = none, components in label order).
pub(crate) fn components(mask: &Array2<bool>) -> (Array2<u32>, Vec<Component>) {
    let (h, w) = mask.dim();
    let mut labels = Array2::<u32>::zeros((h, w));
    let mut comps = Vec::new();
    let mut stack = Vec::new();
    for r0 in 0..h {
        for c0 in 0..w {
            if !mask[[r0, c0]] || labels[[r0, c0]] != 0 {
                continue;
            }
            let label = comps.len() as u32 + 1;
            labels[[r0, c0]] = label;
            stack.push((r0, c0));
            let mut comp = Component {
                area: 0,
                bbox: [r0, c0, r0 + 1, c0 + 1],
                centroid_x: 0.0,
                centroid_y: 0.0,
                touches_border: false,
            };
            let (mut sx, mut sy) = (0.0f64, 0.0f64);
            while let Some((r, c)) = stack.pop() {
                comp.area += 1;
                sx += c as f64;
                sy += r as f64;
                comp.bbox = [
                    comp.bbox[0].min(r),
                    comp.bbox[1].min(c),
                    comp.bbox[2].max(r + 1),
                    comp.bbox[3].max(c + 1),
                ];
                if r == 0 || c == 0 || r + 1 == h || c + 1 == w {
                    comp.touches_border = true;
                }
                for dr in -1isize..=1 {
                    for dc in -1isize..=1 {
                        let (rr, cc) = (r as isize + dr, c as isize + dc);
                        if rr < 0 || cc < 0 || rr >= h as isize || cc >= w as isize {
                            continue;
                        }
                        let (rr, cc) = (rr as usize, cc as usize);
                        if mask[[rr, cc]] && labels[[rr, cc]] == 0 {
                            labels[[rr, cc]] = label;
                            stack.push((rr, cc));
                        }
                    }
                }
            }
            comp.centroid_x = sx / comp.area as f64;
            comp.centroid_y = sy / comp.area as f64;
            comps.push(comp);
        }
    }
    (labels, comps)
}

/// The `q` quantile (linear interpolation between order statistics, as NumPy's default);
/// `q = 0.5` is the median.
pub(crate) fn quantile(mut v: Vec<f32>, q: f32) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(|a, b| a.total_cmp(b));
    let pos = f64::from(q.clamp(0.0, 1.0)) * (v.len() - 1) as f64;
    let (i, frac) = (pos as usize, (pos - pos.floor()) as f32);
    let j = (i + 1).min(v.len() - 1);
    Some(v[i] + (v[j] - v[i]) * frac)
}

pub(crate) fn median(mut v: Vec<f32>) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let m = *m;
    if v.len() % 2 == 1 {
        Some(m)
    } else {
        let lower = v[..mid].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        Some(0.5 * (lower + m))
    }
}

pub(crate) fn bilinear(img: &Array2<f32>, y: f64, x: f64) -> f32 {
    let (h, w) = img.dim();
    let y = y.clamp(0.0, (h - 1) as f64);
    let x = x.clamp(0.0, (w - 1) as f64);
    let (y0, x0) = (y.floor() as usize, x.floor() as usize);
    let (y1, x1) = ((y0 + 1).min(h - 1), (x0 + 1).min(w - 1));
    let (fy, fx) = ((y - y0 as f64) as f32, (x - x0 as f64) as f32);
    let top = img[[y0, x0]] * (1.0 - fx) + img[[y0, x1]] * fx;
    let bot = img[[y1, x0]] * (1.0 - fx) + img[[y1, x1]] * fx;
    top * (1.0 - fy) + bot * fy
}

/// Exact Euclidean distance (px) from every pixel to the nearest `true` pixel of `mask`
/// (0 on the mask; `f32::INFINITY` everywhere when the mask is empty): the separable
/// lower-envelope algorithm of Felzenszwalb & Huttenlocher (2012), "Distance transforms of
/// sampled functions", on squared distances, rows then columns.
pub fn distance_to(mask: &Array2<bool>) -> Array2<f32> {
    let (h, w) = mask.dim();
    const BIG: f64 = 1e20;
    let mut f = Array2::<f64>::from_shape_fn((h, w), |(r, c)| if mask[[r, c]] { 0.0 } else { BIG });
    let n = h.max(w);
    let (mut v, mut z, mut d, mut line) = (
        vec![0usize; n],
        vec![0f64; n + 1],
        vec![0f64; n],
        vec![0f64; n],
    );
    let mut pass = |line: &mut [f64], d: &mut [f64]| {
        let len = line.len();
        let mut k = 0usize;
        v[0] = 0;
        z[0] = f64::NEG_INFINITY;
        z[1] = f64::INFINITY;
        for q in 1..len {
            loop {
                let p = v[k];
                let s = ((line[q] + (q * q) as f64) - (line[p] + (p * p) as f64))
                    / (2.0 * q as f64 - 2.0 * p as f64);
                if s <= z[k] && k > 0 {
                    k -= 1;
                } else {
                    k += 1;
                    v[k] = q;
                    z[k] = s;
                    z[k + 1] = f64::INFINITY;
                    break;
                }
            }
        }
        k = 0;
        for q in 0..len {
            while z[k + 1] < q as f64 {
                k += 1;
            }
            let p = v[k];
            d[q] = (q as f64 - p as f64).powi(2) + line[p];
        }
        line.copy_from_slice(&d[..len]);
    };
    for r in 0..h {
        for c in 0..w {
            line[c] = f[[r, c]];
        }
        pass(&mut line[..w], &mut d[..w]);
        for c in 0..w {
            f[[r, c]] = line[c];
        }
    }
    for c in 0..w {
        for r in 0..h {
            line[r] = f[[r, c]];
        }
        pass(&mut line[..h], &mut d[..h]);
        for r in 0..h {
            f[[r, c]] = line[r];
        }
    }
    f.mapv(|v| {
        if v >= BIG * 0.5 {
            f32::INFINITY
        } else {
            v.sqrt() as f32
        }
    })
}

/// The 8-connected components of `mask`: a label image (0 = not in the mask, `k` = the
/// `k`-th component in raster order of its first pixel) and each component's area in pixels.
pub fn label_components(mask: &Array2<bool>) -> (Array2<u32>, Vec<usize>) {
    let (labels, comps) = components(mask);
    (labels, comps.iter().map(|c| c.area).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The transform against brute force on a few scattered points.
    #[test]
    fn distance_transform_is_exact() {
        let (h, w) = (23, 31);
        let pts = [(3usize, 4usize), (20, 2), (11, 29), (12, 13)];
        let mut mask = Array2::from_elem((h, w), false);
        for &(r, c) in &pts {
            mask[[r, c]] = true;
        }
        let d = distance_to(&mask);
        for r in 0..h {
            for c in 0..w {
                let want = pts
                    .iter()
                    .map(|&(pr, pc)| {
                        ((r as f64 - pr as f64).powi(2) + (c as f64 - pc as f64).powi(2)).sqrt()
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!((f64::from(d[[r, c]]) - want).abs() < 1e-4, "({r},{c})");
            }
        }
        assert!(distance_to(&Array2::from_elem((3, 3), false))[[1, 1]].is_infinite());
    }
}
