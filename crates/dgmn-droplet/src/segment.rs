//! Ideal images derived from real photographs: threshold, fill holes, keep components, paint.

use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::backlight::{Backlight, BacklightField, fit_backlight};
use crate::morph::{
    bilinear, components, dilate, distance_to, erode, median, quantile, reach_from_border,
};
use crate::scene::{RimInfo, RimMode, SpotInfo, SpotMode, measure_rim, quick_edge_width};
use crate::{DropletError, Result};

/// Options of [`ideal_from_real`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentOptions {
    /// σ (px) of the Gaussian smoothing applied before thresholding (default 1.0; 0 = none).
    /// It suppresses sensor noise and JPEG artefacts without moving edges noticeably.
    pub smooth_sigma: f64,
    /// A fixed threshold in image units; `None` (default) = Otsu's threshold of the smoothed
    /// image ([`otsu_threshold`]).
    pub threshold: Option<f32>,
    /// Fill holes (default true): every pixel that the background cannot reach from the image
    /// border (4-connected) becomes droplet — this is what puts the bright central spot of a
    /// backlit transparent drop inside the droplet.
    pub fill_holes: bool,
    /// Radius (px) of a morphological closing (square structuring element) applied to the dark
    /// mask before filling holes (default 2). It seals thin bright gaps, such as the lit core of
    /// a ligament that reaches the image border, so they are filled too; 0 disables it.
    pub close_radius: usize,
    /// Components (8-connected) smaller than this many pixels are dropped as specks (default 30,
    /// about a 6-px disc; the smallest real drop in the test photographs covers ~500 px).
    pub min_area_px: usize,
    /// Width (px) of the band around the mask's outline excluded when measuring the background
    /// and droplet levels, so that blurred edges do not bias them (default 3).
    pub level_band_px: usize,
    /// Quantile of the droplet's dark core pixels, in the lightly smoothed image, taken as the
    /// droplet level (default 0.05; 0.5 is the median). A blurred dark droplet is never darker
    /// than its true level, and once the blur reaches the core (the paper's OLED droplets blur
    /// over ~30 px) the median lies far above it: on the fixture X1 the median gives 0.16
    /// against a true level of 0.078, the 5 % quantile 0.075. Smoothing (σ = `smooth_sigma`)
    /// keeps the noise's pull on a low quantile small (about −1.6 smoothed-noise σ on a flat
    /// core).
    pub droplet_quantile: f32,
    /// Anti-alias the painted edge (default true): on the outline, the droplet coverage of a
    /// pixel is the fraction of 4×4 sub-pixel samples of the (bilinearly interpolated) smoothed
    /// image that fall below the threshold, so the outline keeps sub-pixel position without
    /// reintroducing the photograph's blur.
    pub antialias: bool,
    /// The backlight of the sharp scene (default: a degree-2 polynomial fitted to the
    /// background, see [`crate::backlight`]); [`Backlight::Flat`] is the paper's one level.
    pub backlight: Backlight,
    /// The bright central spot (default [`SpotMode::Model`], see [`crate::scene`] and
    /// [`crate::spot`]).
    pub spot: SpotMode,
    /// The bright rim ring (default [`RimMode::Auto`], see [`crate::scene`]).
    pub rim: RimMode,
    /// Largest fraction of the frame the droplet mask may cover (default 0.6). A larger dark
    /// region means the photograph is not a shadowgraph of droplets on a bright backlight (for
    /// instance bright drops on a dark field, which must be inverted first).
    pub max_mask_fraction: f32,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        SegmentOptions {
            smooth_sigma: 1.0,
            threshold: None,
            fill_holes: true,
            close_radius: 2,
            min_area_px: 30,
            level_band_px: 3,
            droplet_quantile: 0.05,
            antialias: true,
            backlight: Backlight::default(),
            spot: SpotMode::default(),
            rim: RimMode::default(),
            max_mask_fraction: 0.6,
        }
    }
}

impl SegmentOptions {
    /// The paper's ideal: one background level, the spot filled dark, no rim (what the
    /// paper-protocol studies use).
    pub fn paper() -> Self {
        Self {
            backlight: Backlight::Flat,
            spot: SpotMode::None,
            rim: RimMode::None,
            ..Self::default()
        }
    }

    /// Check the options.
    pub fn validate(&self) -> Result<()> {
        self.backlight.validate()?;
        if !(self.max_mask_fraction.is_finite() && self.max_mask_fraction > 0.0) {
            return Err(DropletError::InvalidParameter {
                name: "max_mask_fraction",
                detail: format!("{} (must be in (0, 1])", self.max_mask_fraction),
            });
        }
        if !(self.smooth_sigma.is_finite() && (0.0..=50.0).contains(&self.smooth_sigma)) {
            return Err(DropletError::InvalidParameter {
                name: "smooth_sigma",
                detail: format!("{} (must be in [0, 50])", self.smooth_sigma),
            });
        }
        if let Some(t) = self.threshold
            && !(t > 0.0 && t < 1.0)
        {
            return Err(DropletError::InvalidParameter {
                name: "threshold",
                detail: format!(
                    "{t} is outside (0, 1): gray values lie in [0, 1], so a threshold of 1 or \
                     more marks every pixel dark and one of 0 or less none"
                ),
            });
        }
        if !(self.droplet_quantile.is_finite() && (0.0..=1.0).contains(&self.droplet_quantile)) {
            return Err(DropletError::InvalidParameter {
                name: "droplet_quantile",
                detail: format!("{} (must be in [0, 1])", self.droplet_quantile),
            });
        }
        if self.close_radius > 50 || self.level_band_px > 50 {
            return Err(DropletError::InvalidParameter {
                name: "close_radius / level_band_px",
                detail: format!(
                    "{} / {} (at most 50)",
                    self.close_radius, self.level_band_px
                ),
            });
        }
        Ok(())
    }
}

/// One kept droplet component (8-connected region of the final mask).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Component {
    /// Area in pixels.
    pub area: usize,
    /// Bounding box `[row0, col0, row1, col1)` (end exclusive).
    pub bbox: [usize; 4],
    /// Centroid column `x` (px).
    pub centroid_x: f64,
    /// Centroid row `y` (px).
    pub centroid_y: f64,
    /// Whether the component touches the image border (cut by the crop).
    pub touches_border: bool,
}

impl Component {
    /// Diameter of the disc with the same area, `2 √(area/π)`.
    pub fn equivalent_diameter(&self) -> f64 {
        2.0 * (self.area as f64 / std::f64::consts::PI).sqrt()
    }
}

/// The result of [`ideal_from_real`].
#[derive(Debug, Clone, PartialEq)]
pub struct IdealFromReal {
    /// The ideal image: `background` outside the droplets, `droplet` inside, anti-aliased edges.
    pub ideal: Array2<f32>,
    /// The droplet mask (true = droplet), holes filled, specks removed.
    pub mask: Array2<bool>,
    /// Background level of the photograph (median outside the mask and its edge band).
    pub background: f32,
    /// Droplet level (the `droplet_quantile` of the smoothed dark pixels inside the mask, away
    /// from its edge).
    pub droplet: f32,
    /// The threshold used (image units).
    pub threshold: f32,
    /// Kept components, largest first.
    pub components: Vec<Component>,
    /// Pixels added by hole filling and closing (e.g. the bright central spot).
    pub filled_px: usize,
    /// The backlight field `B` of the sharp scene (flat: `background` everywhere).
    pub backlight: BacklightField,
    /// The droplet's transmission `τ_d`: its level relative to the backlight.
    pub transmission: f32,
    /// The dark interior of the largest drop body in the photograph (`None` for a drop too
    /// small to have one, and for the paper's flat ideal).
    pub core: Option<crate::spot::CoreLevel>,
    /// The profile across the main drop's outline in the photograph (`None` when no drop away
    /// from the border is found, and for the paper's flat ideal).
    pub edge: Option<crate::edge::EdgeProfile>,
    /// The bright spot, if the options keep one and the photograph has one.
    pub spot: Option<SpotInfo>,
    /// The rim ring, if the options keep one and the photograph has one.
    pub rim: Option<RimInfo>,
    /// A quick estimate of the outline's 10–90 % edge width (px): the pixels between the two
    /// levels divided by the outline length. It sets the margins of the background samples.
    pub edge_width_px: f32,
    /// Things worth knowing about the photograph (a droplet cut by the border, a backlight fit
    /// of lower degree than asked), in words.
    pub notes: Vec<String>,
}

fn check_input(img: &Array2<f32>) -> Result<()> {
    let (rows, cols) = img.dim();
    if rows == 0 || cols == 0 {
        return Err(DropletError::EmptyImage { rows, cols });
    }
    if let Some((i, &v)) = img.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(DropletError::NonFiniteImage {
            row: i / cols,
            col: i % cols,
            value: v,
        });
    }
    Ok(())
}

/// Gaussian smoothing with σ in px: separable, kernel radius `⌊3σ + 0.5⌋`, borders replicated,
/// computed as `scipy.ndimage.gaussian_filter(img, σ, mode="nearest", truncate=3.0)` does for
/// float32 data (columns first, f64 accumulation, float32 intermediate). σ = 0 returns a copy.
pub fn gaussian_smooth(img: &Array2<f32>, sigma: f64) -> Array2<f32> {
    if sigma <= 0.0 || img.is_empty() {
        return img.clone();
    }
    let radius = (3.0 * sigma + 0.5).floor() as usize;
    let mut k: Vec<f64> = (0..=radius)
        .map(|i| (-0.5 / (sigma * sigma) * (i * i) as f64).exp())
        .collect();
    let total: f64 = k[0] + 2.0 * k[1..].iter().sum::<f64>();
    k.iter_mut().for_each(|v| *v /= total);
    let (h, w) = img.dim();
    // Replicate padding and the symmetric correlation (outer pairs first, as scipy), summed
    // in f64 per output value in the same order along both axes. The vertical pass runs over
    // whole rows (one f64 accumulator per column), so it reads memory in order.
    let row_of = |r: isize| -> usize { r.clamp(0, h as isize - 1) as usize };
    let src = img.as_standard_layout();
    let src = src.as_slice().expect("standard layout");
    let mut tmp = vec![0.0f32; h * w];
    let mut acc = vec![0.0f64; w];
    for r in 0..h {
        let centre = &src[r * w..(r + 1) * w];
        for (a, &v) in acc.iter_mut().zip(centre) {
            *a = v as f64 * k[0];
        }
        for j in (1..=radius).rev() {
            let up = &src[row_of(r as isize - j as isize) * w..][..w];
            let down = &src[row_of(r as isize + j as isize) * w..][..w];
            let kj = k[j];
            for ((a, &u), &d) in acc.iter_mut().zip(up).zip(down) {
                *a += (u as f64 + d as f64) * kj;
            }
        }
        for (t, &a) in tmp[r * w..(r + 1) * w].iter_mut().zip(&acc) {
            *t = a as f32;
        }
    }
    let mut out = Array2::<f32>::zeros((h, w));
    let mut line = Vec::with_capacity(w + 2 * radius);
    for r in 0..h {
        let vals = &tmp[r * w..(r + 1) * w];
        line.clear();
        line.extend(std::iter::repeat_n(vals[0], radius));
        line.extend_from_slice(vals);
        line.extend(std::iter::repeat_n(vals[w - 1], radius));
        let mut row = out.row_mut(r);
        for (i, o) in row.iter_mut().enumerate() {
            let c = i + radius;
            let mut a = line[c] as f64 * k[0];
            for j in (1..=radius).rev() {
                a += (line[c - j] as f64 + line[c + j] as f64) * k[j];
            }
            *o = a as f32;
        }
    }
    out
}

/// Otsu's threshold, computed as scikit-image's `threshold_otsu` does for a float32 image:
/// a 256-bin histogram spanning `[min, max]`, the threshold being the centre of the bin that
/// maximises the between-class variance (pixels `> threshold` are the bright class). A constant
/// image returns its value. The arithmetic follows numpy/scikit-image step by step (float32
/// histogram edges and sums), so the result is bit-identical to scikit-image 0.26 on the
/// goldens in `fixtures/droplet/otsu_goldens.json`.
///
/// # Errors
/// [`DropletError::EmptyImage`], [`DropletError::NonFiniteImage`].
pub fn otsu_threshold(img: &Array2<f32>) -> Result<f32> {
    check_input(img)?;
    const NBINS: usize = 256;
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &v in img.iter() {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo == hi {
        return Ok(lo);
    }
    // Histogram exactly as numpy's `np.histogram(a, bins=256)` bins float32 data (edges from
    // `np.linspace` in float32 arithmetic, indices `(v − lo) / (hi − lo) · 256` in float32,
    // then numpy's corrections against the edges).
    let delta = hi - lo;
    let step = delta / NBINS as f32;
    let mut edges = [0f32; NBINS + 1];
    for (i, e) in edges.iter_mut().enumerate() {
        *e = i as f32 * step + lo;
    }
    edges[NBINS] = hi;
    let mut hist = [0u64; NBINS];
    for &v in img.iter() {
        let f = (v - lo) / delta * NBINS as f32;
        let mut i = (f as usize).min(NBINS - 1);
        if v < edges[i] {
            i -= 1;
        }
        if i != NBINS - 1 && v >= edges[i + 1] {
            i += 1;
        }
        hist[i] += 1;
    }
    let centers: Vec<f32> = (0..NBINS)
        .map(|i| (edges[i] + edges[i + 1]) / 2.0)
        .collect();
    // Between-class variance for a split after bin i, evaluated as scikit-image 0.26 does:
    // counts cast to float32 and every cumulative sum, mean and product in float32 (forward
    // sums for class 1, backward sums for class 2); the first maximum wins.
    let counts: Vec<f32> = hist.iter().map(|&c| c as f32).collect();
    let mut cum2 = [0f32; NBINS];
    let mut w2 = [0f32; NBINS];
    let (mut acc, mut wacc) = (0f32, 0f32);
    for i in (0..NBINS).rev() {
        acc += counts[i] * centers[i];
        wacc += counts[i];
        cum2[i] = acc;
        w2[i] = wacc;
    }
    let (mut w1, mut cum1) = (0f32, 0f32);
    let (mut best, mut best_i) = (f32::NEG_INFINITY, 0usize);
    for i in 0..NBINS - 1 {
        w1 += counts[i];
        cum1 += counts[i] * centers[i];
        let mean1 = cum1 / w1;
        let mean2 = cum2[i + 1] / w2[i + 1];
        let diff = mean1 - mean2;
        let var = w1 * w2[i + 1] * (diff * diff);
        if var > best {
            best = var;
            best_i = i;
        }
    }
    Ok(centers[best_i])
}

/// Derive an ideal (sharp) image from a real photograph of dark droplets on a bright backlit
/// background.
///
/// Steps: (1) Gaussian smoothing (σ = `smooth_sigma`); (2) threshold (Otsu unless fixed):
/// pixels `≤ threshold` are dark; (3) closing of the dark mask (`close_radius`); (4) hole
/// filling: everything the background cannot reach from the border is droplet (the bright
/// spot); (5) 8-connected components below `min_area_px` are dropped; (6) levels: background =
/// median of the photograph outside the mask dilated by `level_band_px`, droplet = the
/// `droplet_quantile` (default 5 %) of the smoothed dark pixels inside the mask eroded by
/// `level_band_px`; (7) paint `background` / `droplet`,
/// with anti-aliased outline pixels if `antialias`.
///
/// # Errors
/// [`DropletError::EmptyImage`], [`DropletError::NonFiniteImage`], invalid options, and
/// [`DropletError::NoDroplet`] for a flat image, no component above the area threshold, or a
/// "droplet" that is not darker than the background.
pub fn ideal_from_real(img: &Array2<f32>, opts: &SegmentOptions) -> Result<IdealFromReal> {
    check_input(img)?;
    opts.validate()?;
    let (h, w) = img.dim();
    let smooth = gaussian_smooth(img, opts.smooth_sigma);
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for &v in smooth.iter() {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if hi - lo < 1e-6 {
        return Err(DropletError::NoDroplet(format!(
            "the image is flat (all values ≈ {lo})"
        )));
    }
    let threshold = match opts.threshold {
        Some(t) => t,
        None => otsu_threshold(&smooth)?,
    };
    let dark = smooth.mapv(|v| v <= threshold);
    let filled = if opts.fill_holes {
        // Seeds of the background flood fill: border pixels outside the *closed* dark mask.
        // The closing seals thin bright gaps that reach the border (the lit core of a
        // ligament cut by the crop), so they are not seeds; the fill itself runs through the
        // unclosed bright pixels, so the closing never bridges two neighbouring drops.
        let closed = if opts.close_radius > 0 {
            erode(&dilate(&dark, opts.close_radius), opts.close_radius)
        } else {
            dark.clone()
        };
        let seeds = ndarray::Zip::from(&closed)
            .and(&dark)
            .map_collect(|&cl, &d| !(cl || d));
        let passable = dark.mapv(|v| !v);
        let outside = reach_from_border(&passable, &seeds);
        outside.mapv(|v| !v)
    } else {
        dark.clone()
    };
    let (labels, comps) = components(&filled);
    let keep: Vec<bool> = comps
        .iter()
        .map(|c| c.area >= opts.min_area_px.max(1))
        .collect();
    let mask = labels.mapv(|l| l > 0 && keep[(l - 1) as usize]);
    let mut kept: Vec<Component> = comps
        .into_iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(c, _)| c)
        .collect();
    if kept.is_empty() {
        return Err(DropletError::NoDroplet(format!(
            "no dark region of at least {} px below the threshold {threshold}",
            opts.min_area_px
        )));
    }
    kept.sort_by_key(|c| std::cmp::Reverse(c.area));
    let filled_px = ndarray::Zip::from(&mask)
        .and(&dark)
        .fold(0usize, |n, &m, &d| n + usize::from(m && !d));
    let covered = mask.iter().filter(|m| **m).count() as f32 / (h * w) as f32;
    if covered > opts.max_mask_fraction
        && let Some(t) = opts.threshold
    {
        return Err(DropletError::NoDroplet(format!(
            "the fixed threshold {t} marks {:.0} % of the frame dark (at most {:.0} % allowed): \
             it is above the backlight's level; choose one between the droplet's and the \
             backlight's gray levels, or leave it out (Otsu's threshold)",
            100.0 * covered,
            100.0 * opts.max_mask_fraction
        )));
    }
    if covered > opts.max_mask_fraction {
        return Err(DropletError::NoDroplet(format!(
            "the dark region covers {:.0} % of the frame (at most {:.0} % allowed): dgmn expects dark \
             droplets on a bright backlight; a photograph of bright droplets on a dark field must \
             be inverted first",
            100.0 * covered,
            100.0 * opts.max_mask_fraction
        )));
    }
    let mut notes = Vec::new();
    let cut = kept.iter().filter(|c| c.touches_border).count();
    if cut > 0 {
        notes.push(format!(
            "{cut} of {} droplet(s) touch the image border: the ideal keeps them cut by the crop, \
             and their outline at the border is not measured",
            kept.len()
        ));
    }

    // Flat levels (the paper's ideal, and the reported `background`/`droplet`).
    let near = dilate(&mask, opts.level_band_px);
    let mut bg_vals: Vec<f32> =
        ndarray::Zip::from(img)
            .and(&near)
            .fold(Vec::new(), |mut v, &x, &n| {
                if !n {
                    v.push(x);
                }
                v
            });
    if bg_vals.is_empty() {
        bg_vals = ndarray::Zip::from(img)
            .and(&mask)
            .fold(Vec::new(), |mut v, &x, &m| {
                if !m {
                    v.push(x);
                }
                v
            });
    }
    let background = median(bg_vals)
        .ok_or_else(|| DropletError::NoDroplet("the droplet mask covers the whole image".into()))?;
    let core = erode(&mask, opts.level_band_px);
    let collect_dark = |region: &Array2<bool>, scale: Option<&Array2<f32>>| -> Vec<f32> {
        let mut v = Vec::new();
        for ((idx, &x), (&m, &d)) in smooth.indexed_iter().zip(region.iter().zip(dark.iter())) {
            if m && d {
                v.push(match scale {
                    Some(b) => x / b[idx].max(1e-6),
                    None => x,
                });
            }
        }
        v
    };
    let mut core_region = core.clone();
    if collect_dark(&core, None).is_empty() {
        core_region = mask.clone();
    }
    let droplet = quantile(collect_dark(&core_region, None), opts.droplet_quantile)
        .ok_or_else(|| DropletError::NoDroplet("the mask holds no dark pixel".into()))?;
    if droplet >= background {
        return Err(DropletError::NoDroplet(format!(
            "the segmented region (level {droplet}) is not darker than the background ({background})"
        )));
    }

    let paper_ideal = matches!(opts.backlight, Backlight::Flat)
        && opts.spot == SpotMode::None
        && opts.rim == RimMode::None;
    let coverage = |r: usize, c: usize, m: bool| -> f32 {
        let mut cov = if m { 1.0f32 } else { 0.0 };
        if !opts.antialias {
            return cov;
        }
        let mut boundary = false;
        let mut any_kept = m;
        for (dr, dc) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)] {
            let (rr, cc) = (r as isize + dr, c as isize + dc);
            if rr >= 0 && cc >= 0 && rr < h as isize && cc < w as isize {
                let nb = mask[[rr as usize, cc as usize]];
                boundary |= nb != m;
                any_kept |= nb;
            }
        }
        // Only the outer outline is anti-aliased; outline pixels of removed specks stay
        // background.
        if boundary && any_kept {
            let mut n = 0u32;
            for sy in 0..4 {
                for sx in 0..4 {
                    let y = r as f64 + (sy as f64 - 1.5) / 4.0;
                    let x = c as f64 + (sx as f64 - 1.5) / 4.0;
                    n += u32::from(bilinear(&smooth, y, x) <= threshold);
                }
            }
            cov = n as f32 / 16.0;
            // Keep the mask and the painting consistent: a mask pixel is at least half dark, a
            // background pixel less than half (at most 7/16).
            cov = if m { cov.max(0.5) } else { cov.min(7.0 / 16.0) };
        }
        cov
    };

    if paper_ideal {
        // The paper's ideal, painted exactly as before the photo options existed.
        let mut ideal = Array2::<f32>::from_elem((h, w), background);
        for r in 0..h {
            for c in 0..w {
                let cov = coverage(r, c, mask[[r, c]]);
                ideal[[r, c]] = background + (droplet - background) * cov;
            }
        }
        return Ok(IdealFromReal {
            ideal,
            mask,
            background,
            droplet,
            threshold,
            components: kept,
            filled_px,
            backlight: BacklightField {
                field: Array2::from_elem((h, w), background),
                coefficients: Vec::new(),
                residual_sigma: 0.0,
                samples: 0,
                degree: 0,
            },
            transmission: droplet / background,
            core: None,
            edge: None,
            spot: None,
            rim: None,
            edge_width_px: f32::NAN,
            notes,
        });
    }

    // The backlight field: first from pixels 10 px beyond the outline, then with a margin of
    // 1.5 edge widths (the blurred edge's dark tail must not pull the field down).
    let dist_out = distance_to(&mask);
    let dist_in = distance_to(&mask.mapv(|m| !m));
    let band = opts.level_band_px as f32;
    let samples_beyond = |d: f32| dist_out.mapv(|v| v > d);
    let prelim = fit_backlight(img, &samples_beyond(band + 7.0), opts.backlight)
        .or_else(|_| fit_backlight(img, &samples_beyond(band), opts.backlight))?;
    let tau0 = droplet / background;
    let edge_width = quick_edge_width(
        &smooth,
        &mask,
        &dark,
        &dist_out,
        &dist_in,
        &prelim.field,
        tau0,
    );
    let margin = band + (1.5 * edge_width).max(3.0);
    let backlight = match fit_backlight(img, &samples_beyond(margin), opts.backlight) {
        Ok(f) if f.samples >= 200 => f,
        _ => prelim,
    };
    if let Backlight::Polynomial { degree } = opts.backlight
        && backlight.degree < degree
    {
        notes.push(format!(
            "the background left around the droplet holds too few pixels for a degree-{degree} \
             backlight; degree {} was fitted",
            backlight.degree
        ));
    }
    let b = &backlight.field;
    let transmission = quantile(collect_dark(&core_region, Some(b)), opts.droplet_quantile)
        .ok_or_else(|| DropletError::NoDroplet("the mask holds no dark pixel".into()))?;

    // The drop bodies (ligaments and necks cut off), largest first, and the dark interior of
    // the largest, for a closed loop on the drop's transmission (dgmn-camera).
    let bodies = crate::spot::drop_bodies(&mask, opts.min_area_px.max(30));
    let core = bodies
        .first()
        .and_then(|(e, _)| crate::spot::core_level(img, e));
    // The profile across the main drop's outline, drawn at the threshold's transmission.
    let edge = crate::edge::edge_profile(img, b, threshold / background.max(1e-6));

    // The spot: mask pixels brighter than the threshold, away from the outline.
    let spot_region = ndarray::Zip::from(&mask)
        .and(&dark)
        .and(&dist_in)
        .map_collect(|&m, &d, &di| m && !d && di >= 2.0);
    let spot_px = spot_region.iter().filter(|v| **v).count();
    let spot = if opts.spot != SpotMode::None && spot_px >= 4 {
        let ratios: Vec<f32> = ndarray::Zip::from(&smooth).and(b).and(&spot_region).fold(
            Vec::new(),
            |mut v, &x, &bb, &s| {
                if s {
                    v.push(x / bb.max(1e-6));
                }
                v
            },
        );
        let peak = ratios.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        Some(SpotInfo {
            area_px: spot_px,
            transmission: median(ratios).unwrap_or(transmission),
            peak,
            mode: opts.spot,
            model: None,
            bodies: 0,
        })
    } else {
        None
    };
    // The ball-lens model: measured in the largest drop body, painted in every body with a
    // spot of its own in the photograph.
    let mut spot = spot;
    let mut model_bodies: Vec<(crate::spot::Ellipse, Array2<bool>, crate::spot::Ellipse)> =
        Vec::new();
    let mut model: Option<crate::spot::SpotModel> = None;
    if let Some(s) = spot.as_mut()
        && s.mode == SpotMode::Model
    {
        let ratio = ndarray::Zip::from(&smooth)
            .and(b)
            .map_collect(|&v, &bb| v / bb.max(1e-6));
        if let Some((e0, m0)) = bodies.first()
            && let Some(mut meas) =
                crate::spot::measure_spot(&ratio, m0, e0, transmission, f64::from(edge_width))
        {
            // The photograph's bright pixels in the drop, for a closed loop on renders of the
            // model (dgmn-camera): the dark level is τ_d times the backlight at the drop.
            let (cr, cc) = (
                (e0.cy.round().max(0.0) as usize).min(h - 1),
                (e0.cx.round().max(0.0) as usize).min(w - 1),
            );
            meas.bright = crate::spot::bright_counts(img, e0, transmission * b[[cr, cc]]);
            let m = meas.model;
            for (e, body) in bodies.iter().cloned() {
                let has_spot = ndarray::Zip::from(&body)
                    .and(&spot_region)
                    .fold(0usize, |n, &bm, &sr| n + usize::from(bm && sr))
                    >= 2;
                if has_spot {
                    let se = m.ellipse_in(&e);
                    model_bodies.push((e, body, se));
                }
            }
            s.bodies = model_bodies.len();
            s.model = Some(meas);
            model = Some(m);
        }
    }
    // Where the copied spot may be painted: near the spot, inside the droplet, 3 px away from
    // its outline (the outline's blur is what the fit measures).
    let spot_zone = match &spot {
        Some(s) if s.mode == SpotMode::Copy => {
            let z = dilate(&spot_region, 3);
            ndarray::Zip::from(&z)
                .and(&mask)
                .and(&dist_in)
                .map_collect(|&z, &m, &di| z && m && di >= 3.0)
        }
        _ => Array2::from_elem((h, w), false),
    };

    // The rim: mean excess over the backlight against the distance outside the outline.
    let rim = if opts.rim == RimMode::Auto {
        measure_rim(img, &dist_out, b, edge_width)
    } else {
        None
    };

    // Paint I_s = B · τ.
    let spot_level_cov = |r: usize, c: usize| -> f32 {
        if spot_region[[r, c]] {
            return 1.0;
        }
        if !opts.antialias || !mask[[r, c]] {
            return 0.0;
        }
        let mut next = false;
        for (dr, dc) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)] {
            let (rr, cc) = (r as isize + dr, c as isize + dc);
            if rr >= 0 && cc >= 0 && rr < h as isize && cc < w as isize {
                next |= spot_region[[rr as usize, cc as usize]];
            }
        }
        if !next {
            return 0.0;
        }
        let mut n = 0u32;
        for sy in 0..4 {
            for sx in 0..4 {
                let y = r as f64 + (sy as f64 - 1.5) / 4.0;
                let x = c as f64 + (sx as f64 - 1.5) / 4.0;
                n += u32::from(bilinear(&smooth, y, x) > threshold);
            }
        }
        (n as f32 / 16.0).min(7.0 / 16.0)
    };
    let mut ideal = Array2::<f32>::zeros((h, w));
    for r in 0..h {
        for c in 0..w {
            let m = mask[[r, c]];
            let cov = coverage(r, c, m);
            let outside = 1.0
                + rim
                    .as_ref()
                    .map_or(0.0, |ri| ri.excess_at(dist_out[[r, c]]));
            let inside = match &spot {
                Some(s) if s.mode == SpotMode::Model => match (
                    &model,
                    model_bodies.iter().find(|(_, body, _)| body[[r, c]]),
                ) {
                    (Some(m), Some((_, _, se))) => {
                        m.transmission(se, transmission, c as f64, r as f64)
                    }
                    _ => transmission,
                },
                Some(s) if s.mode == SpotMode::Copy && spot_zone[[r, c]] => {
                    transmission.max(smooth[[r, c]] / b[[r, c]].max(1e-6))
                }
                Some(s) if s.mode == SpotMode::Level => {
                    let k = spot_level_cov(r, c);
                    transmission + (s.transmission - transmission) * k
                }
                _ => transmission,
            };
            let tau = outside * (1.0 - cov) + inside * cov;
            ideal[[r, c]] = (b[[r, c]] * tau).clamp(0.0, 1.0);
        }
    }

    Ok(IdealFromReal {
        ideal,
        mask,
        background,
        droplet: transmission * background,
        threshold,
        components: kept,
        filled_px,
        backlight,
        transmission,
        core,
        edge,
        spot,
        rim,
        edge_width_px: edge_width,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::morph::{median, quantile};

    #[test]
    fn quantile_interpolates_like_numpy() {
        let v = vec![4.0, 1.0, 3.0, 2.0, 5.0];
        assert_eq!(quantile(v.clone(), 0.5), Some(3.0));
        assert_eq!(quantile(v.clone(), 0.0), Some(1.0));
        assert_eq!(quantile(v.clone(), 1.0), Some(5.0));
        assert_eq!(quantile(v, 0.1), Some(1.4)); // numpy.quantile([1,2,3,4,5], 0.1)
        assert_eq!(quantile(vec![], 0.5), None);
    }

    /// A dark disc (level 0.1) on a bright background (0.9), blurred with σ = 8 px and noisy
    /// (σ = 0.01): the default 5 % quantile recovers the droplet level far better than the
    /// median of the core, which the blur lightens.
    #[test]
    fn droplet_level_of_a_blurred_disc() {
        let (h, w) = (160, 160);
        let sharp = Array2::from_shape_fn((h, w), |(r, c)| {
            let d = ((r as f32 - 80.0).powi(2) + (c as f32 - 80.0).powi(2)).sqrt();
            if d < 30.0 { 0.1 } else { 0.9 }
        });
        let blurred = gaussian_smooth(&sharp, 8.0);
        let mut state = 7u64;
        let noisy = blurred.mapv(|v| {
            // Sum of 12 uniforms − 6: an approximately standard normal.
            let mut z = -6.0f32;
            for _ in 0..12 {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                z += (state >> 40) as f32 / (1u64 << 24) as f32;
            }
            v + 0.01 * z
        });
        let new = ideal_from_real(&noisy, &SegmentOptions::default()).unwrap();
        let old = ideal_from_real(
            &noisy,
            &SegmentOptions {
                droplet_quantile: 0.5,
                ..SegmentOptions::default()
            },
        )
        .unwrap();
        let (e_new, e_old) = ((new.droplet - 0.1).abs(), (old.droplet - 0.1).abs());
        assert!(e_new < 0.04, "5 % quantile {} (true 0.1)", new.droplet);
        assert!(
            e_new < 0.5 * e_old,
            "quantile {} vs median {}",
            new.droplet,
            old.droplet
        );
        assert!(
            (new.background - 0.9).abs() < 0.02,
            "background {}",
            new.background
        );
        let bad = SegmentOptions {
            droplet_quantile: 1.5,
            ..SegmentOptions::default()
        };
        assert!(ideal_from_real(&noisy, &bad).is_err());
    }

    #[test]
    fn median_odd_and_even() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(vec![]), None);
    }

    #[test]
    fn otsu_splits_two_levels() {
        let img = Array2::from_shape_fn((10, 10), |(r, _)| if r < 4 { 0.1 } else { 0.9 });
        let t = otsu_threshold(&img).unwrap();
        assert!(t > 0.1 && t < 0.9, "{t}");
    }

    #[test]
    fn ring_is_filled_and_speck_removed() {
        let mut img = Array2::from_elem((40, 40), 0.9f32);
        for r in 0..40 {
            for c in 0..40 {
                let d = ((r as f64 - 20.0).powi(2) + (c as f64 - 20.0).powi(2)).sqrt();
                if d < 12.0 {
                    img[[r, c]] = if d < 5.0 { 0.95 } else { 0.1 };
                }
            }
        }
        img[[2, 2]] = 0.1; // a one-pixel speck
        let res = ideal_from_real(
            &img,
            &SegmentOptions {
                smooth_sigma: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(res.mask[[20, 20]], "centre (bright spot) must be filled");
        assert!(!res.mask[[2, 2]], "speck must be removed");
        assert_eq!(res.components.len(), 1);
        assert!((res.background - 0.9).abs() < 1e-6);
        assert!((res.droplet - 0.1).abs() < 1e-6);
        assert!(res.filled_px > 50);
    }
}
