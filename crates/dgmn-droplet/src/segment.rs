//! Ideal images derived from real photographs: threshold, fill holes, keep components, paint.

use ndarray::Array2;
use serde::{Deserialize, Serialize};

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
        }
    }
}

impl SegmentOptions {
    /// Check the options.
    pub fn validate(&self) -> Result<()> {
        if !(self.smooth_sigma.is_finite() && (0.0..=50.0).contains(&self.smooth_sigma)) {
            return Err(DropletError::InvalidParameter {
                name: "smooth_sigma",
                detail: format!("{} (must be in [0, 50])", self.smooth_sigma),
            });
        }
        if let Some(t) = self.threshold
            && !t.is_finite()
        {
            return Err(DropletError::InvalidParameter {
                name: "threshold",
                detail: format!("{t} (must be finite)"),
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
    let mut line = Vec::new();
    let mut smooth_line = |src: &mut dyn Iterator<Item = f32>, n: usize, out: &mut Vec<f32>| {
        // Replicate-padded line, then the symmetric correlation (outer pairs first, as scipy).
        line.clear();
        let vals: Vec<f32> = src.collect();
        line.extend(std::iter::repeat_n(vals[0], radius));
        line.extend_from_slice(&vals);
        line.extend(std::iter::repeat_n(vals[n - 1], radius));
        out.clear();
        for i in 0..n {
            let c = i + radius;
            let mut acc = line[c] as f64 * k[0];
            for j in (1..=radius).rev() {
                acc += (line[c - j] as f64 + line[c + j] as f64) * k[j];
            }
            out.push(acc as f32);
        }
    };
    let mut tmp = Array2::<f32>::zeros((h, w));
    let mut buf = Vec::new();
    for c in 0..w {
        smooth_line(&mut img.column(c).iter().copied(), h, &mut buf);
        for (r, &v) in buf.iter().enumerate() {
            tmp[[r, c]] = v;
        }
    }
    let mut out = Array2::<f32>::zeros((h, w));
    for r in 0..h {
        smooth_line(&mut tmp.row(r).iter().copied(), w, &mut buf);
        for (c, &v) in buf.iter().enumerate() {
            out[[r, c]] = v;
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

/// Square dilation (Chebyshev radius `r`) of a boolean mask, separable.
fn dilate(mask: &Array2<bool>, r: usize) -> Array2<bool> {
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
fn erode(mask: &Array2<bool>, r: usize) -> Array2<bool> {
    let inv = mask.mapv(|v| !v);
    dilate(&inv, r).mapv(|v| !v)
}

/// Flood-fill the `passable` pixels 4-connected to the border pixels that are `seeds`;
/// returns the reached set.
fn reach_from_border(passable: &Array2<bool>, seeds: &Array2<bool>) -> Array2<bool> {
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
fn components(mask: &Array2<bool>) -> (Array2<u32>, Vec<Component>) {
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
fn quantile(mut v: Vec<f32>, q: f32) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_unstable_by(|a, b| a.total_cmp(b));
    let pos = f64::from(q.clamp(0.0, 1.0)) * (v.len() - 1) as f64;
    let (i, frac) = (pos as usize, (pos - pos.floor()) as f32);
    let j = (i + 1).min(v.len() - 1);
    Some(v[i] + (v[j] - v[i]) * frac)
}

fn median(mut v: Vec<f32>) -> Option<f32> {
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

fn bilinear(img: &Array2<f32>, y: f64, x: f64) -> f32 {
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

    // Levels.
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
    let collect_dark = |region: &Array2<bool>| -> Vec<f32> {
        ndarray::Zip::from(&smooth)
            .and(region)
            .and(&dark)
            .fold(Vec::new(), |mut v, &x, &m, &d| {
                if m && d {
                    v.push(x);
                }
                v
            })
    };
    let mut dk_vals = collect_dark(&core);
    if dk_vals.is_empty() {
        dk_vals = collect_dark(&mask);
    }
    let droplet = quantile(dk_vals, opts.droplet_quantile)
        .ok_or_else(|| DropletError::NoDroplet("the mask holds no dark pixel".into()))?;
    if droplet >= background {
        return Err(DropletError::NoDroplet(format!(
            "the segmented region (level {droplet}) is not darker than the background ({background})"
        )));
    }

    // Paint.
    let mut ideal = Array2::<f32>::from_elem((h, w), background);
    for r in 0..h {
        for c in 0..w {
            let m = mask[[r, c]];
            let mut cov = if m { 1.0f32 } else { 0.0 };
            if opts.antialias {
                let boundary = {
                    let mut b = false;
                    for (dr, dc) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)] {
                        let (rr, cc) = (r as isize + dr, c as isize + dc);
                        if rr >= 0 && cc >= 0 && rr < h as isize && cc < w as isize {
                            b |= mask[[rr as usize, cc as usize]] != m;
                        }
                    }
                    b
                };
                // Only the outer outline is anti-aliased; outline pixels of removed specks stay
                // background.
                let next_to_kept = m || {
                    let mut any = false;
                    for (dr, dc) in [(-1isize, 0isize), (1, 0), (0, -1), (0, 1)] {
                        let (rr, cc) = (r as isize + dr, c as isize + dc);
                        if rr >= 0 && cc >= 0 && rr < h as isize && cc < w as isize {
                            any |= mask[[rr as usize, cc as usize]];
                        }
                    }
                    any
                };
                if boundary && next_to_kept {
                    let mut n = 0u32;
                    for sy in 0..4 {
                        for sx in 0..4 {
                            let y = r as f64 + (sy as f64 - 1.5) / 4.0;
                            let x = c as f64 + (sx as f64 - 1.5) / 4.0;
                            n += u32::from(bilinear(&smooth, y, x) <= threshold);
                        }
                    }
                    cov = n as f32 / 16.0;
                    // Keep the mask and the painting consistent: a mask pixel is at least half
                    // dark, a background pixel less than half (at most 7/16).
                    cov = if m { cov.max(0.5) } else { cov.min(7.0 / 16.0) };
                }
            }
            ideal[[r, c]] = background + (droplet - background) * cov;
        }
    }

    Ok(IdealFromReal {
        ideal,
        mask,
        background,
        droplet,
        threshold,
        components: kept,
        filled_px,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
