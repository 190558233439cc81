//! What a backlit photograph shows besides a dark silhouette, kept in its sharp scene: the bright
//! central spot and the bright rim ring.
//!
//! * **The spot.** A transparent droplet in collimated backlight is a ball lens: it focuses the
//!   light behind it into a bright spot near its centre, often saturated. The segmentation fills
//!   it into the droplet mask (it is enclosed by the dark annulus). [`SpotMode::Copy`] keeps the
//!   photograph's own (lightly smoothed) brightness wherever it rises above the droplet level
//!   near the spot; [`SpotMode::Model`] (the default) paints the ball-lens model of
//!   [`crate::spot`] measured from the photograph; [`SpotMode::Level`] paints the spot region at its median level with an
//!   anti-aliased boundary; [`SpotMode::None`] paints it dark (the paper's filled silhouette).
//! * **The rim.** Just outside the outline, photographs of transparent drops show a thin ring
//!   brighter than the backlight (light refracted at grazing incidence and the coherent edge
//!   fringe of a partially coherent source). No DGMN kernel can make it: every kernel is
//!   non-negative with unit sum, so a blurred pixel is a weighted mean of the sharp scene around
//!   it and can never exceed the brightest backlight near it. [`RimMode::Auto`] measures the mean
//!   excess brightness `B⁻¹I − 1` of the photograph against the distance to the outline
//!   (0.5-px bins), keeps it when it forms a significant bump, and paints that radial profile
//!   into the sharp scene. The measured bump has already passed once through the camera's blur,
//!   so a blurred render of it is slightly lower and wider than the photograph's.

use crate::morph::dilate;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// How the bright central spot of a photographed droplet enters its ideal image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SpotMode {
    /// Painted dark like the rest of the droplet (the paper's filled silhouette).
    None,
    /// The spot region painted at its median brightness, anti-aliased.
    Level,
    /// The photograph's smoothed brightness kept where it exceeds the droplet level near the
    /// spot (photograph pixels in the ideal: the camera's blur and half its noise there).
    Copy,
    /// The ball-lens model of [`crate::spot`], measured from the photograph and painted in
    /// every drop body that shows a spot (default): no photograph pixel enters the ideal.
    #[default]
    Model,
}

impl std::str::FromStr for SpotMode {
    type Err = crate::DropletError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "none" => Ok(Self::None),
            "level" => Ok(Self::Level),
            "copy" => Ok(Self::Copy),
            "model" => Ok(Self::Model),
            _ => Err(crate::DropletError::InvalidParameter {
                name: "spot",
                detail: format!("`{s}` (expected model, copy, level or none)"),
            }),
        }
    }
}

impl std::fmt::Display for SpotMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::None => "none",
            Self::Level => "level",
            Self::Copy => "copy",
            Self::Model => "model",
        })
    }
}

/// Whether a bright rim ring outside the outline enters the ideal image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RimMode {
    /// No ring (the paper's ideal).
    None,
    /// Measure the ring's radial profile and keep it when it is significant (default).
    #[default]
    Auto,
}

impl std::str::FromStr for RimMode {
    type Err = crate::DropletError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "none" => Ok(Self::None),
            "auto" => Ok(Self::Auto),
            _ => Err(crate::DropletError::InvalidParameter {
                name: "rim",
                detail: format!("`{s}` (expected none or auto)"),
            }),
        }
    }
}

impl std::fmt::Display for RimMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::None => "none",
            Self::Auto => "auto",
        })
    }
}

/// The spot found in a photograph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpotInfo {
    /// Pixels of the spot region (brighter than the threshold inside the droplet).
    pub area_px: usize,
    /// Median brightness of the region relative to the backlight (`I / B`).
    pub transmission: f32,
    /// Brightest smoothed pixel of the region relative to the backlight.
    pub peak: f32,
    /// How it was painted.
    pub mode: SpotMode,
    /// The ball-lens model measured in the largest drop body ([`SpotMode::Model`]).
    #[serde(default)]
    pub model: Option<crate::spot::SpotMeasurement>,
    /// How many drop bodies the model was painted in.
    #[serde(default)]
    pub bodies: usize,
}

/// The rim ring found in a photograph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RimInfo {
    /// Peak excess brightness over the backlight (`I / B − 1`, e.g. 0.03 = 3 %).
    pub peak_excess: f32,
    /// Distance of the peak from the outline (px).
    pub peak_offset_px: f32,
    /// Full width of the bump where it exceeds half its peak (px).
    pub width_px: f32,
    /// The painted radial profile: `(distance from the outline px, excess)`, 0.5-px steps.
    pub profile: Vec<(f32, f32)>,
}

impl RimInfo {
    /// The painted excess at distance `d` (px) outside the outline (linear interpolation, 0
    /// beyond the profile).
    pub fn excess_at(&self, d: f32) -> f32 {
        let p = &self.profile;
        if p.is_empty() || d < p[0].0 || d > p[p.len() - 1].0 {
            return 0.0;
        }
        let i = p.partition_point(|&(x, _)| x <= d).min(p.len() - 1).max(1);
        let ((x0, y0), (x1, y1)) = (p[i - 1], p[i]);
        if x1 <= x0 {
            y0
        } else {
            y0 + (y1 - y0) * (d - x0) / (x1 - x0)
        }
    }
}

/// Measure the rim: `excess[k]`, `counts[k]` and `var[k]` are the mean, count and variance of
/// `I/B − 1` over the pixels at distance `(k + 0.5) · 0.5` px (bin `k`) outside the outline.
/// `reach` is the distance (px) up to which a ring is looked for; bins beyond it (up to
/// `reach + 10`) give the baseline. Returns `None` when there is no significant bump.
pub(crate) fn detect_rim(
    excess: &[f64],
    counts: &[usize],
    var: &[f64],
    reach: f32,
) -> Option<RimInfo> {
    const BIN: f32 = 0.5;
    let n = excess.len();
    let k_reach = ((reach / BIN) as usize).min(n);
    if k_reach < 4 {
        return None;
    }
    let base: Vec<f64> = (k_reach..n)
        .filter(|&k| counts[k] > 0)
        .map(|k| excess[k])
        .collect();
    let baseline = if base.is_empty() {
        0.0
    } else {
        let mut b = base;
        b.sort_by(f64::total_cmp);
        b[b.len() / 2]
    };
    // Smooth over 3 bins (weights by count).
    let sm: Vec<f64> = (0..k_reach)
        .map(|k| {
            let (mut s, mut c) = (0.0, 0.0);
            for j in k.saturating_sub(1)..=(k + 1).min(n - 1) {
                s += excess[j] * counts[j] as f64;
                c += counts[j] as f64;
            }
            if c > 0.0 { s / c - baseline } else { 0.0 }
        })
        .collect();
    let (kp, &peak) = sm.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let se = {
        let (mut v, mut c) = (0.0, 0.0);
        for j in kp.saturating_sub(1)..=(kp + 1).min(n - 1) {
            if counts[j] > 1 && var[j].is_finite() {
                v += var[j] * counts[j] as f64;
                c += counts[j] as f64;
            }
        }
        if c > 1.0 {
            (v / c / c).sqrt()
        } else {
            f64::INFINITY
        }
    };
    // Significant, at least 0.5 % of the backlight, and a bump: it falls back below half its
    // peak beyond it within the search reach (a plateau is a backlight misfit, not a ring).
    if !(peak > 0.005 && peak > 5.0 * se) {
        return None;
    }
    let half = 0.5 * peak;
    let after = (kp..k_reach).find(|&k| sm[k] < half)?;
    let before = (0..=kp).rev().find(|&k| sm[k] < half).unwrap_or(0);
    let start = (0..=kp).rev().find(|&k| sm[k] <= 0.0).unwrap_or(0);
    let end = (kp..k_reach).find(|&k| sm[k] <= 0.0).unwrap_or(k_reach - 1);
    let centre = |k: usize| (k as f32 + 0.5) * BIN;
    let mut profile: Vec<(f32, f32)> = (start..=end)
        .map(|k| (centre(k), sm[k].max(0.0) as f32))
        .collect();
    if let Some(first) = profile.first_mut() {
        first.1 = 0.0;
    }
    if let Some(last) = profile.last_mut() {
        last.1 = 0.0;
    }
    Some(RimInfo {
        peak_excess: peak as f32,
        peak_offset_px: centre(kp),
        width_px: (after - before) as f32 * BIN,
        profile,
    })
}

/// The rim of a photograph `img` with backlight `b`: the mean excess `I/B − 1` in 0.5-px bins
/// of the distance `dist_out` outside the outline, up to `3 × edge_width + 6` px (8–40 px),
/// then [`detect_rim`].
pub(crate) fn measure_rim(
    img: &Array2<f32>,
    dist_out: &Array2<f32>,
    b: &Array2<f32>,
    edge_width: f32,
) -> Option<RimInfo> {
    let reach = (3.0 * edge_width + 6.0).clamp(8.0, 40.0);
    let nbins = ((reach + 10.0) / 0.5) as usize;
    let (mut sum, mut sum2, mut cnt) = (vec![0f64; nbins], vec![0f64; nbins], vec![0usize; nbins]);
    for ((idx, &d), &x) in dist_out.indexed_iter().zip(img.iter()) {
        if d <= 0.0 || !d.is_finite() {
            continue;
        }
        let k = (d / 0.5) as usize;
        if k >= nbins {
            continue;
        }
        let e = f64::from(x / b[idx].max(1e-6) - 1.0);
        sum[k] += e;
        sum2[k] += e * e;
        cnt[k] += 1;
    }
    let mean: Vec<f64> = (0..nbins)
        .map(|k| {
            if cnt[k] > 0 {
                sum[k] / cnt[k] as f64
            } else {
                0.0
            }
        })
        .collect();
    let var: Vec<f64> = (0..nbins)
        .map(|k| {
            if cnt[k] > 1 {
                (sum2[k] / cnt[k] as f64 - mean[k] * mean[k]).max(0.0)
            } else {
                f64::INFINITY
            }
        })
        .collect();
    detect_rim(&mean, &cnt, &var, reach)
}

/// The outline's 10–90 % edge width from areas: the pixels whose level lies between 10 % and
/// 90 % of the way from the droplet to the backlight, within 40 px of the outline (and away
/// from the spot), divided by the outline length (pixel edges between mask and background
/// × π/4, the mean projection factor of a randomly oriented unit edge).
pub(crate) fn quick_edge_width(
    smooth: &Array2<f32>,
    mask: &Array2<bool>,
    dark: &Array2<bool>,
    dist_out: &Array2<f32>,
    dist_in: &Array2<f32>,
    backlight: &Array2<f32>,
    tau_d: f32,
) -> f32 {
    let (h, w) = mask.dim();
    let spot_near = dilate(
        &ndarray::Zip::from(mask)
            .and(dark)
            .map_collect(|&m, &d| m && !d),
        3,
    );
    let mut between = 0usize;
    for ((idx, &s), &b) in smooth.indexed_iter().zip(backlight.iter()) {
        let near = if mask[idx] {
            dist_in[idx] <= 40.0
        } else {
            dist_out[idx] <= 40.0
        };
        if !near || spot_near[idx] {
            continue;
        }
        let t = (s / b.max(1e-6) - tau_d) / (1.0 - tau_d);
        if t > 0.1 && t < 0.9 {
            between += 1;
        }
    }
    let mut edges = 0usize;
    for r in 0..h {
        for c in 0..w {
            if c + 1 < w && mask[[r, c]] != mask[[r, c + 1]] {
                edges += 1;
            }
            if r + 1 < h && mask[[r, c]] != mask[[r + 1, c]] {
                edges += 1;
            }
        }
    }
    if edges == 0 {
        return 0.0;
    }
    between as f32 / (edges as f32 * std::f32::consts::FRAC_PI_4)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bins(f: impl Fn(f64) -> f64, n: usize) -> (Vec<f64>, Vec<usize>, Vec<f64>) {
        let e: Vec<f64> = (0..n).map(|k| f((k as f64 + 0.5) * 0.5)).collect();
        // Every third bin empty, as the distances of a pixel grid leave some 0.5-px bins.
        let c: Vec<usize> = (0..n).map(|k| if k % 3 == 1 { 0 } else { 400 }).collect();
        let v: Vec<f64> = c
            .iter()
            .map(|&c| if c > 1 { 1e-4 } else { f64::INFINITY })
            .collect();
        let e = e
            .iter()
            .zip(&c)
            .map(|(e, &c)| if c > 0 { *e } else { 0.0 })
            .collect();
        (e, c, v)
    }

    #[test]
    fn a_bump_is_a_rim_and_a_plateau_is_not() {
        let (e, c, v) = bins(
            |d| -0.2 * (-d).exp() + 0.03 * (-(d - 6.0).powi(2) / 4.0).exp(),
            80,
        );
        let rim = detect_rim(&e, &c, &v, 20.0).expect("a ring");
        assert!((rim.peak_offset_px - 6.0).abs() < 0.6, "{rim:?}");
        assert!((rim.peak_excess - 0.03).abs() < 0.004, "{rim:?}");
        assert!(rim.excess_at(6.0) > 0.02 && rim.excess_at(30.0) == 0.0);
        // A step up that never comes back (backlight misfit) is not a ring.
        let (e, c, v) = bins(|d| if d > 4.0 && d < 20.0 { 0.02 } else { 0.0 }, 40);
        assert!(detect_rim(&e, &c, &v, 19.0).is_none());
        // Noise-level wiggles are not a ring.
        let (e, c, v) = bins(|d| 0.0005 * (d * 3.0).sin(), 80);
        assert!(detect_rim(&e, &c, &v, 20.0).is_none());
    }
}
