//! [`SceneStats`]: the scene of one crop holding a drop, by estimators that no fitting metric
//! uses (the estimators are described in the [module docs](super)).

use dgmn_droplet::linalg::{self, Pivot};
use dgmn_droplet::{IdealFromReal, SegmentOptions, distance_to_mask, gaussian_smooth};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::edges::{EdgeOptions, edge_frame, edge_stats};
use crate::noise::{NoiseEstimate, NoiseOptions, estimate_noise, flat_mask};
use crate::texture::{NoiseCorrelation, estimate_correlation};
use crate::{Result, check_image, clipped_sigma};

/// The smallest background region (pixels) the background statistics are measured over.
pub const MIN_BACKGROUND_PX: usize = 200;
/// σ (px) of the smoothing of the background before its unevenness is taken.
pub const UNEVENNESS_SIGMA: f64 = 8.0;
/// Erosion (px) of the main drop's mask before its level is taken.
pub const CORE_EROSION_PX: f32 = 3.0;

/// A statistic that could not be measured on an image, and why.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Unmeasured {
    /// The statistic's name (one of [`SceneStats::NAMES`]).
    pub statistic: String,
    /// Why it could not be measured.
    pub reason: String,
}

/// The scene statistics of one image holding a drop (see the [module docs](super) for each
/// estimator). A statistic that cannot be measured is `None`, with the reason in
/// [`Self::unmeasured`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneStats {
    /// Median of the pixels farther than `max(10, 3 × edge width)` px from the drop mask.
    pub background: Option<f64>,
    /// Median of the main drop's dark core (its mask eroded by 3 px, the bright spot left out).
    pub droplet: Option<f64>,
    /// The main drop's bright-spot pixels over its area (0 when it has none).
    pub spot_fraction: Option<f64>,
    /// `(p95 − p5) / median` of the background smoothed with σ = 8 px.
    pub unevenness: Option<f64>,
    /// Noise σ of the background ([`estimate_noise`] over the background region).
    pub noise_sigma: Option<f64>,
    /// Lag-1 correlation of the background noise (mean of horizontal and vertical).
    pub noise_lag1: Option<f64>,
    /// Lag-2 correlation of the background noise (mean of `ρ(0, 2)` and `ρ(2, 0)`).
    pub noise_lag2: Option<f64>,
    /// 10–90 % edge width across the outline (px).
    pub edge_width: Option<f64>,
    /// Equivalent diameter of the largest component (px).
    pub drop_size: Option<f64>,
    /// Axis ratio (major / minor, ≥ 1) of the largest component's second moments.
    pub aspect: Option<f64>,
    /// Number of components (drops) of the mask.
    pub objects: Option<f64>,
    /// The statistics that could not be measured, with the reasons.
    pub unmeasured: Vec<Unmeasured>,
}

impl SceneStats {
    /// The statistics' names, in the order of [`Self::values`].
    pub const NAMES: [&'static str; 11] = [
        "background",
        "droplet",
        "spot_fraction",
        "unevenness",
        "noise_sigma",
        "noise_lag1",
        "noise_lag2",
        "edge_width",
        "drop_size",
        "aspect",
        "objects",
    ];

    /// The statistics in the order of [`Self::NAMES`].
    pub fn values(&self) -> [Option<f64>; 11] {
        [
            self.background,
            self.droplet,
            self.spot_fraction,
            self.unevenness,
            self.noise_sigma,
            self.noise_lag1,
            self.noise_lag2,
            self.edge_width,
            self.drop_size,
            self.aspect,
            self.objects,
        ]
    }

    /// The statistic `name` (one of [`Self::NAMES`]); `None` when unmeasured or unknown.
    pub fn get(&self, name: &str) -> Option<f64> {
        Self::NAMES
            .iter()
            .position(|n| *n == name)
            .and_then(|i| self.values()[i])
    }

    /// Why `name` was not measured, if it was not.
    pub fn reason(&self, name: &str) -> Option<&str> {
        self.unmeasured
            .iter()
            .find(|u| u.statistic == name)
            .map(|u| u.reason.as_str())
    }

    /// All statistics unmeasured for one reason (no droplet).
    fn none(reason: &str) -> Self {
        SceneStats {
            background: None,
            droplet: None,
            spot_fraction: None,
            unevenness: None,
            noise_sigma: None,
            noise_lag1: None,
            noise_lag2: None,
            edge_width: None,
            drop_size: None,
            aspect: None,
            objects: None,
            unmeasured: Self::NAMES
                .iter()
                .map(|n| Unmeasured {
                    statistic: (*n).to_string(),
                    reason: reason.to_string(),
                })
                .collect(),
        }
    }
}

/// Everything measured on one image: the scene statistics and what the feature sets need.
#[derive(Debug, Clone)]
pub(crate) struct Measurement {
    /// The statistics.
    pub stats: SceneStats,
    /// Why no droplet was found (then every statistic is unmeasured).
    pub no_droplet: Option<String>,
    /// The main drop's centroid `(row, col)`.
    pub centroid: Option<(f64, f64)>,
    /// The background's noise texture.
    pub texture: Option<NoiseCorrelation>,
    /// The noise level function over the whole image.
    pub nlf: Option<NoiseEstimate>,
    /// The excess kurtosis of the lag-1 second differences over the flat background.
    pub kurtosis: Option<f64>,
}

/// The background's noise far from the drops, as the dataset test measures it (the region of
/// [`SceneStats::background`]: farther than `max(3 × edge width, 10)` px from every drop).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BackgroundNoise {
    /// The noise σ (`estimate_noise` on the region).
    pub sigma: f64,
    /// `ρ(0, 1)`, between horizontal neighbours (`estimate_correlation` on the region).
    pub horizontal: f64,
    /// `ρ(1, 0)`, between vertical neighbours.
    pub vertical: f64,
    /// The mean of `ρ(0, 2)` and `ρ(2, 0)`.
    pub lag2: f64,
    /// The excess kurtosis of the lag-1 second differences over the region's flat pixels.
    pub kurtosis: Option<f64>,
}

/// The background noise of `img` far from its drops ([`BackgroundNoise`]); `None` when the
/// image shows no drop or too small a background, or its noise cannot be measured there.
///
/// # Errors
/// An empty image or one with a non-finite value.
pub fn background_noise(img: &Array2<f32>) -> Result<Option<BackgroundNoise>> {
    let m = measure(img)?;
    Ok(match (m.stats.noise_sigma, m.texture) {
        (Some(sigma), Some(t)) => Some(BackgroundNoise {
            sigma,
            horizontal: t.horizontal,
            vertical: t.vertical,
            lag2: t.lag2,
            kurtosis: m.kurtosis,
        }),
        _ => None,
    })
}

/// The scene statistics of `img` (values in `[0, 1]`, a dark drop on a bright backlight).
///
/// # Errors
/// An empty image or one with a non-finite value. An image without a droplet is not an error:
/// every statistic is then `None` with the segmentation's reason.
pub fn scene_stats(img: &Array2<f32>) -> Result<SceneStats> {
    Ok(measure(img)?.stats)
}

/// 8-connected labels of `mask` (0 = outside, components from 1 in scan order) and their sizes.
fn label(mask: &Array2<bool>) -> (Array2<u32>, Vec<usize>) {
    let (h, w) = mask.dim();
    let mut labels = Array2::<u32>::zeros((h, w));
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    for r0 in 0..h {
        for c0 in 0..w {
            if !mask[[r0, c0]] || labels[[r0, c0]] != 0 {
                continue;
            }
            let id = sizes.len() as u32 + 1;
            let mut n = 0usize;
            labels[[r0, c0]] = id;
            stack.push((r0, c0));
            while let Some((r, c)) = stack.pop() {
                n += 1;
                for dr in -1isize..=1 {
                    for dc in -1isize..=1 {
                        let (rr, cc) = (r as isize + dr, c as isize + dc);
                        if rr < 0 || cc < 0 || rr >= h as isize || cc >= w as isize {
                            continue;
                        }
                        let p = [rr as usize, cc as usize];
                        if mask[p] && labels[p] == 0 {
                            labels[p] = id;
                            stack.push((p[0], p[1]));
                        }
                    }
                }
            }
            sizes.push(n);
        }
    }
    (labels, sizes)
}

/// The median of `v` (sorted in place); `None` when empty.
fn median_of(v: &mut [f64]) -> Option<f64> {
    crate::median(v)
}

/// The `q`-quantile of sorted values with linear interpolation (numpy's default).
pub(crate) fn quantile_sorted(v: &[f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(v[lo] + (v[hi] - v[lo]) * (pos - lo as f64))
}

/// The excess kurtosis of the lag-1 second differences (rows and columns) at flat pixels of
/// `region`, over the values within 10 robust σ; `None` below 100 values.
fn second_difference_kurtosis(img: &Array2<f32>, flat: &Array2<bool>) -> Option<f64> {
    let (h, w) = img.dim();
    let mut e = Vec::new();
    for r in 0..h {
        for c in 0..w {
            if !flat[[r, c]] {
                continue;
            }
            let z = f64::from(img[[r, c]]);
            if c >= 1 && c + 1 < w && flat[[r, c - 1]] && flat[[r, c + 1]] {
                e.push(f64::from(img[[r, c - 1]]) - 2.0 * z + f64::from(img[[r, c + 1]]));
            }
            if r >= 1 && r + 1 < h && flat[[r - 1, c]] && flat[[r + 1, c]] {
                e.push(f64::from(img[[r - 1, c]]) - 2.0 * z + f64::from(img[[r + 1, c]]));
            }
        }
    }
    if e.len() < 100 {
        return None;
    }
    let s = clipped_sigma(&e)?;
    let mean = e.iter().sum::<f64>() / e.len() as f64;
    let kept: Vec<f64> = e
        .iter()
        .copied()
        .filter(|v| (v - mean).abs() <= 10.0 * s)
        .collect();
    let n = kept.len() as f64;
    let m = kept.iter().sum::<f64>() / n;
    let m2 = kept.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n;
    let m4 = kept.iter().map(|v| (v - m).powi(4)).sum::<f64>() / n;
    (m2 > 0.0).then(|| m4 / (m2 * m2) - 3.0)
}

/// The backlight: a degree-2 polynomial in `u = (col − w/2)/(w/2)`, `v = (row − h/2)/(h/2)`
/// fitted by least squares to the pixels of `region`, refitted once without the residuals
/// beyond 3 robust σ (dust, a neighbour's blurred tail); `None` with fewer than
/// [`MIN_BACKGROUND_PX`] pixels or a singular fit (a region on one line).
fn fit_backlight(img: &Array2<f32>, region: &Array2<bool>) -> Option<Array2<f32>> {
    let (h, w) = img.dim();
    let (hh, hw) = ((h as f64 / 2.0).max(0.5), (w as f64 / 2.0).max(0.5));
    let basis = |r: usize, c: usize| {
        let (u, v) = ((c as f64 - hw) / hw, (r as f64 - hh) / hh);
        [1.0, u, v, u * u, u * v, v * v]
    };
    let pts: Vec<(usize, usize)> = region
        .indexed_iter()
        .filter(|(_, m)| **m)
        .map(|(p, _)| p)
        .collect();
    if pts.len() < MIN_BACKGROUND_PX {
        return None;
    }
    let fit = |keep: &dyn Fn(usize) -> bool| -> Option<[f64; 6]> {
        let mut a = vec![vec![0.0; 6]; 6];
        let mut b = vec![0.0; 6];
        for (k, &(r, c)) in pts.iter().enumerate() {
            if !keep(k) {
                continue;
            }
            let x = basis(r, c);
            let y = f64::from(img[[r, c]]);
            for i in 0..6 {
                b[i] += x[i] * y;
                for j in 0..6 {
                    a[i][j] += x[i] * x[j];
                }
            }
        }
        let s = linalg::solve(a, b, Pivot::Relative(1e-12))?;
        Some([s[0], s[1], s[2], s[3], s[4], s[5]])
    };
    let eval = |k: &[f64; 6], r: usize, c: usize| {
        basis(r, c).iter().zip(k).map(|(x, k)| x * k).sum::<f64>()
    };
    let first = fit(&|_| true)?;
    let resid: Vec<f64> = pts
        .iter()
        .map(|&(r, c)| f64::from(img[[r, c]]) - eval(&first, r, c))
        .collect();
    let mut abs: Vec<f64> = resid.iter().map(|v| v.abs()).collect();
    let sigma = 1.4826 * median_of(&mut abs).unwrap_or(0.0);
    let coef = if sigma > 0.0 {
        fit(&|k| resid[k].abs() <= 3.0 * sigma).unwrap_or(first)
    } else {
        first
    };
    Some(Array2::from_shape_fn((h, w), |(r, c)| {
        eval(&coef, r, c) as f32
    }))
}

/// The 10–90 % edge width of `img` with the paper scene's mask and coverage, repainted on the
/// backlight `b` (`B·(1 − cov·(1 − τ))`, the bright spot `spot` painted as backlight so that
/// profiles stop at it as [`dgmn_droplet::ideal_from_real`]'s spot does), `τ` the 5 % quantile
/// of the dark core over `B`.
fn edge_width(
    img: &Array2<f32>,
    scene: &IdealFromReal,
    b: &Array2<f32>,
    core_dark: &Array2<bool>,
    smooth: &Array2<f32>,
    spot: &Array2<bool>,
) -> std::result::Result<f64, String> {
    let mut ratios: Vec<f64> = core_dark
        .indexed_iter()
        .filter(|(_, m)| **m)
        .map(|(p, _)| f64::from(smooth[p] / b[p].max(1e-6)))
        .collect();
    ratios.sort_by(f64::total_cmp);
    let tau = quantile_sorted(&ratios, 0.05)
        .unwrap_or_else(|| f64::from(scene.droplet) / f64::from(scene.background).max(1e-6))
        as f32;
    let (bg, dr) = (scene.background, scene.droplet);
    let span = (bg - dr).max(1e-6);
    let ideal = Array2::from_shape_fn(img.dim(), |p| {
        if spot[p] {
            return b[p];
        }
        let cov = ((bg - scene.ideal[p]) / span).clamp(0.0, 1.0);
        b[p] * (1.0 - cov * (1.0 - tau))
    });
    let mut repainted = scene.clone();
    repainted.ideal = ideal;
    repainted.backlight.field = b.clone();
    repainted.transmission = tau;
    let frame = edge_frame(&repainted, &EdgeOptions::default()).map_err(|e| e.to_string())?;
    let s = edge_stats(img, &frame).map_err(|e| e.to_string())?;
    if s.width_px.is_finite() {
        Ok(s.width_px)
    } else {
        Err("the median edge profile does not cross both 10 % and 90 %".into())
    }
}

/// Measure everything of one image (see the module docs).
pub(crate) fn measure(img: &Array2<f32>) -> Result<Measurement> {
    check_image(img, "image")?;
    // The paper's options: the same mask, threshold and components as the defaults, without
    // their backlight fit (the backlight is fitted here, to the far background).
    let scene = match dgmn_droplet::ideal_from_real(img, &SegmentOptions::paper()) {
        Ok(s) => s,
        Err(e) => {
            let reason = e.to_string();
            return Ok(Measurement {
                stats: SceneStats::none(&reason),
                no_droplet: Some(reason),
                centroid: None,
                texture: None,
                nlf: None,
                kurtosis: None,
            });
        }
    };
    Ok(measure_scene(img, &scene))
}

fn measure_scene(img: &Array2<f32>, scene: &IdealFromReal) -> Measurement {
    let (h, w) = img.dim();
    let mut unmeasured = Vec::new();
    let mut miss = |stat: &str, reason: String| {
        unmeasured.push(Unmeasured {
            statistic: stat.to_string(),
            reason,
        })
    };

    // The main drop: the largest 8-connected component of the mask.
    let (labels, sizes) = label(&scene.mask);
    let main_id = sizes
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
        .map(|(i, _)| i as u32 + 1);
    let main = labels.mapv(|l| Some(l) == main_id);
    let main_area = main.iter().filter(|m| **m).count();

    // Size, aspect, centroid of the main drop.
    let (mut sy, mut sx, mut syy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((r, c), &m) in main.indexed_iter() {
        if m {
            let (y, x) = (r as f64, c as f64);
            sy += y;
            sx += x;
            syy += y * y;
            sxx += x * x;
            sxy += x * y;
        }
    }
    let a = main_area.max(1) as f64;
    let (cy, cx) = (sy / a, sx / a);
    let (vyy, vxx, vxy) = (syy / a - cy * cy, sxx / a - cx * cx, sxy / a - cx * cy);
    let tr = vxx + vyy;
    let disc = ((vxx - vyy).powi(2) / 4.0 + vxy * vxy).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, tr / 2.0 - disc);
    let aspect = if l2 > 1e-9 {
        Some((l1 / l2).sqrt())
    } else {
        miss(
            "aspect",
            format!("the main drop ({main_area} px) has no extent across its major axis"),
        );
        None
    };
    let drop_size = Some(2.0 * (main_area as f64 / std::f64::consts::PI).sqrt());
    let objects = Some(sizes.len() as f64);

    // Masks: distance to the drops, the dark core, the bright spot of the segmentation.
    let smooth = gaussian_smooth(img, 1.0);
    let dist = distance_to_mask(&scene.mask);
    let dist_in = distance_to_mask(&main.mapv(|m| !m));
    let core = dist_in.mapv(|d| d > CORE_EROSION_PX);
    let core_dark = ndarray::Zip::from(&core)
        .and(&smooth)
        .map_collect(|&c, &v| c && v <= scene.threshold);
    let seg_spot = ndarray::Zip::from(&scene.mask)
        .and(&smooth)
        .map_collect(|&m, &v| m && v > scene.threshold);

    // Backlight and edge width: first against a backlight fitted beyond 10 px, then (when the
    // edge is wider than 10/3 px) against one fitted to the final background region.
    let flat = || Array2::from_elem((h, w), scene.background);
    let near = dist.mapv(|d| d > 10.0);
    let mut b = fit_backlight(img, &near).unwrap_or_else(flat);
    let mut width = edge_width(img, scene, &b, &core_dark, &smooth, &seg_spot);
    let ew = width.as_ref().copied().unwrap_or(f64::NAN);
    let margin = if ew.is_finite() {
        (3.0 * ew).max(10.0)
    } else {
        10.0
    };
    let region = dist.mapv(|d| f64::from(d) > margin);
    let region_px = region.iter().filter(|v| **v).count();
    if margin > 10.0
        && let Some(b2) = fit_backlight(img, &region)
    {
        b = b2;
        width = edge_width(img, scene, &b, &core_dark, &smooth, &seg_spot);
    }
    let edge_width = match width {
        Ok(v) => Some(v),
        Err(e) => {
            miss("edge_width", e);
            None
        }
    };

    let small_region = || {
        format!(
            "only {region_px} background pixels lie farther than {margin:.1} px from the drops \
             (need {MIN_BACKGROUND_PX})"
        )
    };
    let background = if region_px >= MIN_BACKGROUND_PX {
        let mut v: Vec<f64> = img
            .iter()
            .zip(region.iter())
            .filter(|(_, r)| **r)
            .map(|(&x, _)| f64::from(x))
            .collect();
        median_of(&mut v)
    } else {
        miss("background", small_region());
        None
    };

    // Unevenness: normalised convolution of the background with σ = 8 px.
    let unevenness = if region_px >= MIN_BACKGROUND_PX {
        let m = region.mapv(|r| if r { 1.0f32 } else { 0.0 });
        let num = gaussian_smooth(&(img * &m), UNEVENNESS_SIGMA);
        let den = gaussian_smooth(&m, UNEVENNESS_SIGMA);
        let mut v: Vec<f64> = region
            .indexed_iter()
            .filter(|(_, r)| **r)
            .filter(|&(p, _)| den[p] > 1e-3)
            .map(|(p, _)| f64::from(num[p] / den[p]))
            .collect();
        v.sort_by(f64::total_cmp);
        let med = quantile_sorted(&v, 0.5).unwrap_or(0.0);
        match (quantile_sorted(&v, 0.05), quantile_sorted(&v, 0.95)) {
            (Some(p5), Some(p95)) if med > 0.0 => Some((p95 - p5) / med),
            _ => {
                miss(
                    "unevenness",
                    "the smoothed background is not positive".into(),
                );
                None
            }
        }
    } else {
        miss("unevenness", small_region());
        None
    };

    // Noise of the background.
    let nopts = NoiseOptions::default();
    let (mut noise_sigma, mut texture, mut kurtosis) = (None, None, None);
    if region_px >= MIN_BACKGROUND_PX {
        match estimate_noise(img, Some(&region), &nopts) {
            Ok(nlf) => {
                noise_sigma = Some(nlf.sigma);
                match estimate_correlation(img, Some(&region), &nlf, &nopts) {
                    Ok(t) => texture = Some(t),
                    Err(e) => {
                        miss("noise_lag1", e.to_string());
                        miss("noise_lag2", e.to_string());
                    }
                }
            }
            Err(e) => {
                for s in ["noise_sigma", "noise_lag1", "noise_lag2"] {
                    miss(s, e.to_string());
                }
            }
        }
        if let Ok(flat) = flat_mask(img, Some(&region), &nopts) {
            kurtosis = second_difference_kurtosis(img, &flat);
        }
    } else {
        for s in ["noise_sigma", "noise_lag1", "noise_lag2"] {
            miss(s, small_region());
        }
    }
    let nlf = estimate_noise(img, None, &nopts).ok();

    // Droplet level and bright spot.
    let median_where = |pick: &dyn Fn((usize, usize)) -> bool| -> Option<f64> {
        let mut v: Vec<f64> = img
            .indexed_iter()
            .filter(|(p, _)| pick(*p))
            .map(|(_, &x)| f64::from(x))
            .collect();
        median_of(&mut v)
    };
    let (droplet, spot_fraction) = match median_where(&|p| core_dark[p]) {
        None => {
            let reason = format!(
                "the main drop ({main_area} px) has no dark core {CORE_EROSION_PX} px inside its \
                 outline"
            );
            miss("droplet", reason.clone());
            miss("spot_fraction", reason);
            (None, None)
        }
        Some(d1) => {
            let spot_at = |d: f64, p: (usize, usize)| {
                main[p] && f64::from(smooth[p]) > 0.5 * (d + f64::from(b[p]))
            };
            let d = median_where(&|p| core[p] && !spot_at(d1, p)).unwrap_or(d1);
            // The spot: the bright pixels' 8-connected components that do not reach the
            // outline (the mask's outline pixels lie at the segmentation threshold, which may
            // be above halfway).
            let bright = Array2::from_shape_fn((h, w), |p| spot_at(d, p));
            let (bl, bs) = label(&bright);
            let mut touches = vec![false; bs.len()];
            for (p, &l) in bl.indexed_iter() {
                if l > 0 && dist_in[p] <= 1.5 {
                    touches[(l - 1) as usize] = true;
                }
            }
            let spot: usize = bs
                .iter()
                .zip(&touches)
                .filter(|(_, t)| !**t)
                .map(|(n, _)| n)
                .sum();
            (Some(d), Some(spot as f64 / main_area.max(1) as f64))
        }
    };

    let stats = SceneStats {
        background,
        droplet,
        spot_fraction,
        unevenness,
        noise_sigma,
        noise_lag1: texture.as_ref().map(|t| t.lag1),
        noise_lag2: texture.as_ref().map(|t| t.lag2),
        edge_width,
        drop_size,
        aspect,
        objects,
        unmeasured,
    };
    Measurement {
        stats,
        no_droplet: None,
        centroid: Some((cy, cx)),
        texture,
        nlf,
        kurtosis,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_8_connected() {
        let mut m = Array2::from_elem((6, 6), false);
        m[[0, 0]] = true;
        m[[1, 1]] = true;
        m[[4, 4]] = true;
        let (l, s) = label(&m);
        assert_eq!(s, vec![2, 1]);
        assert_eq!(l[[1, 1]], 1);
        assert_eq!(l[[4, 4]], 2);
    }

    #[test]
    fn quantiles_interpolate_as_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile_sorted(&v, 0.5), Some(2.5));
        assert!((quantile_sorted(&v, 0.05).unwrap() - 1.15).abs() < 1e-12);
        assert_eq!(quantile_sorted(&[], 0.5), None);
    }

    #[test]
    fn a_flat_image_has_every_statistic_unmeasured() {
        let s = scene_stats(&Array2::from_elem((32, 32), 0.5)).unwrap();
        assert!(s.values().iter().all(Option::is_none));
        assert_eq!(s.unmeasured.len(), SceneStats::NAMES.len());
        assert!(s.reason("droplet").unwrap().contains("flat"), "{s:?}");
        assert!(scene_stats(&Array2::from_elem((0, 3), 0.5)).is_err());
    }
}
