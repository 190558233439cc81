//! The profile across a drop's outline, measured the same way on a photograph and on a render.
//!
//! [`edge_profile`] thresholds the lightly smoothed transmission `I/B` (σ = 1 px) at a given
//! ratio, fills the holes (the bright spot), keeps the largest object that does not touch the
//! image's border (the main drop, not the nozzle), and takes the interquartile mean of the
//! unsmoothed `I/B` in 1-px bins of the signed distance to that object's outline (negative
//! inside; a pixel's distance is the Euclidean distance to the nearest pixel on the other
//! side, less half a pixel), over `[EDGE_FROM, EDGE_TO)`: the ring's typical value, which a
//! bright crescent on one side of a drop does not pull up as it pulls a mean (and which moves
//! smoothly with the level, where a median of 8-bit values moves in steps). On the InkJetDroplet frames the profile shows what the blurred
//! outline of a flat drop does not: light let through 1–4 px inside the outline (the
//! transmission there is half again the interior's) and a thin bright halo 3–6 px outside.
//! `dgmn-camera` closes the scene's inner rim and rim ring in loop on it.

use crate::morph::{distance_to, label_components, reach_from_border};
use crate::segment::gaussian_smooth;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// The first bin's lower edge (px; inside the outline).
pub const EDGE_FROM: i32 = -8;
/// The last bin's upper edge (px; outside the outline).
pub const EDGE_TO: i32 = 12;
/// Bins with fewer pixels than this are not measured.
pub const EDGE_MIN_PX: usize = 20;

/// The typical transmission in 1-px bins of the signed distance to the main drop's outline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EdgeProfile {
    /// The transmission ratio the outline was drawn at.
    pub threshold_ratio: f32,
    /// The first bin's lower edge, px ([`EDGE_FROM`]).
    pub from: i32,
    /// The interquartile mean of `I/B` per bin, from `from` on (`None`: fewer than
    /// [`EDGE_MIN_PX`] pixels).
    pub mean: Vec<Option<f32>>,
    /// Pixels per bin.
    pub px: Vec<usize>,
}

impl EdgeProfile {
    /// The signed distance at the centre of bin `k`, px.
    pub fn centre(&self, k: usize) -> f32 {
        self.from as f32 + k as f32 + 0.5
    }
}

/// The [`EdgeProfile`] of `img` over the backlight `field` (same shape), the outline drawn
/// where the smoothed `I/B` crosses `threshold_ratio`; `None` when no object away from the
/// border is found or the shapes differ.
pub fn edge_profile(
    img: &Array2<f32>,
    field: &Array2<f32>,
    threshold_ratio: f32,
) -> Option<EdgeProfile> {
    if img.dim() != field.dim() || img.is_empty() || !threshold_ratio.is_finite() {
        return None;
    }
    let (h, w) = img.dim();
    let smooth = gaussian_smooth(img, 1.0);
    let dark = ndarray::Zip::from(&smooth)
        .and(field)
        .map_collect(|&v, &b| v < threshold_ratio * b.max(1e-6));
    // Holes: what the background cannot reach from the border.
    let open = dark.mapv(|d| !d);
    let outside = reach_from_border(&open, &open);
    let filled = outside.mapv(|o| !o);
    let (labels, sizes) = label_components(&filled);
    let mut on_border = vec![false; sizes.len() + 1];
    for c in 0..w {
        on_border[labels[[0, c]] as usize] = true;
        on_border[labels[[h - 1, c]] as usize] = true;
    }
    for r in 0..h {
        on_border[labels[[r, 0]] as usize] = true;
        on_border[labels[[r, w - 1]] as usize] = true;
    }
    let main = (1..=sizes.len())
        .filter(|&l| !on_border[l])
        .max_by_key(|&l| sizes[l - 1])? as u32;
    let mask = labels.mapv(|l| l == main);
    // Other objects (a satellite, the nozzle) and their surroundings are left out.
    let others = labels.mapv(|l| l != 0 && l != main);
    let near_other = distance_to(&others);
    let d_out = distance_to(&mask);
    let d_in = distance_to(&mask.mapv(|m| !m));
    let bins = (EDGE_TO - EDGE_FROM) as usize;
    let mut vals: Vec<Vec<f32>> = vec![Vec::new(); bins];
    for r in 0..h {
        for c in 0..w {
            if near_other[[r, c]] <= (EDGE_TO + 2) as f32 {
                continue;
            }
            let d = if mask[[r, c]] {
                -(d_in[[r, c]] - 0.5)
            } else {
                d_out[[r, c]] - 0.5
            };
            let k = (d - EDGE_FROM as f32).floor();
            if k >= 0.0 && (k as usize) < bins {
                vals[k as usize].push(img[[r, c]] / field[[r, c]].max(1e-6));
            }
        }
    }
    let px: Vec<usize> = vals.iter().map(Vec::len).collect();
    let mean = vals
        .into_iter()
        .map(|mut v| (v.len() >= EDGE_MIN_PX).then(|| interquartile_mean(&mut v)))
        .collect();
    Some(EdgeProfile {
        threshold_ratio,
        from: EDGE_FROM,
        mean,
        px,
    })
}

/// The mean of the values between the 25th and the 75th percentiles.
fn interquartile_mean(v: &mut [f32]) -> f32 {
    v.sort_by(f32::total_cmp);
    let (lo, hi) = (v.len() / 4, v.len() - v.len() / 4);
    let s: f64 = v[lo..hi].iter().map(|&x| f64::from(x)).sum();
    (s / (hi - lo) as f64) as f32
}
