//! Edge profiles across a droplet's outline, their widths, and the blur ellipse.
//!
//! An [`EdgeFrame`] fixes *where* to look, once, from the sharp scene of a photograph
//! ([`dgmn_droplet::IdealFromReal`]): points along the outline (every `spacing_px`, away from
//! the image border), their outward normals (from the mask smoothed with σ = 2 px), the
//! sub-pixel outline position along each normal (where the ideal crosses half-way between the
//! droplet and the backlight), how far each profile may run inward (until the spot or the
//! other side) and outward (until another drop or the border), and the two levels that
//! normalise it: the droplet's transmission `τ_d` and the backlight field `B`. Any image of the
//! same scene — the photograph, a synthetic render — is then profiled at the same places:
//! `p(t) = (I(t)/B(t) − τ_d) / (1 − τ_d)`, 0 in the droplet, 1 in the backlight.
//!
//! [`edge_stats`] takes the **median profile** over the points (noise averages out, outliers
//! such as a ligament do not move it), its **10–90 % width** (from the 50 % crossing nearest the
//! outline, outward to the first 90 % and inward to the first 10 % crossing, linearly
//! interpolated), the same per **direction** of the normal (`sectors` bins over the
//! half-circle: a point-symmetric blur treats `n` and `−n` alike), and the **blur ellipse**: the
//! 2×2 covariance `C` with `σ_n² = nᵀ C n` fitted by least squares to the sector widths
//! (`σ_n = w / 2.5631`, the 10–90 width of a Gaussian edge). A motion blur of length `L` along
//! θ adds `L²/12 · u uᵀ` to `C`, so the major axis of `C` is the flight direction and
//! `√(12 (λ₁ − λ₂))` estimates `L`.

use crate::stats::median;
use crate::{MeasureError, Result, check_image};
use dgmn_droplet::{IdealFromReal, gaussian_smooth};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// The 10–90 % width of a Gaussian edge in units of its σ: `2 · 1.28155`.
pub const GAUSSIAN_WIDTH_PER_SIGMA: f64 = 2.563_103;

/// Options of the edge measurements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EdgeOptions {
    /// Spacing of the outline points (px, default 2).
    pub spacing_px: f64,
    /// Sample step along the normal (px, default 0.25).
    pub step_px: f64,
    /// Longest profile on either side of the outline (px, default 60).
    pub max_half_length_px: f64,
    /// Direction sectors over the half-circle (default 12, i.e. 15° each).
    pub sectors: usize,
    /// Points a sector needs to report a width (default 6).
    pub min_sector_points: usize,
}

impl Default for EdgeOptions {
    fn default() -> Self {
        Self {
            spacing_px: 2.0,
            step_px: 0.25,
            max_half_length_px: 60.0,
            sectors: 12,
            min_sector_points: 6,
        }
    }
}

/// One outline point of an [`EdgeFrame`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OutlinePoint {
    /// Row of the outline (sub-pixel).
    pub y: f64,
    /// Column of the outline (sub-pixel).
    pub x: f64,
    /// Outward normal, row component.
    pub ny: f64,
    /// Outward normal, column component.
    pub nx: f64,
    /// How far the profile may run inward (px).
    pub inner: f64,
    /// How far the profile may run outward (px).
    pub outer: f64,
}

impl OutlinePoint {
    /// The normal's direction in degrees in `[0, 180)` (0 = +x, 90 = +y).
    pub fn normal_angle_deg(&self) -> f64 {
        self.ny.atan2(self.nx).to_degrees().rem_euclid(180.0)
    }
}

/// Where and how edge profiles are taken (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeFrame {
    /// The outline points.
    pub points: Vec<OutlinePoint>,
    /// The backlight field `B`.
    pub backlight: Array2<f32>,
    /// The droplet transmission `τ_d`.
    pub transmission: f32,
    /// Options the frame was made with.
    pub options: EdgeOptions,
}

fn bilinear(img: &Array2<f32>, y: f64, x: f64) -> Option<f64> {
    let (h, w) = img.dim();
    if !(y >= 0.0 && x >= 0.0 && y <= (h - 1) as f64 && x <= (w - 1) as f64) {
        return None;
    }
    let (y0, x0) = (y.floor() as usize, x.floor() as usize);
    let (y1, x1) = ((y0 + 1).min(h - 1), (x0 + 1).min(w - 1));
    let (fy, fx) = (y - y0 as f64, x - x0 as f64);
    let g = |r: usize, c: usize| f64::from(img[[r, c]]);
    let top = g(y0, x0) * (1.0 - fx) + g(y0, x1) * fx;
    let bot = g(y1, x0) * (1.0 - fx) + g(y1, x1) * fx;
    Some(top * (1.0 - fy) + bot * fy)
}

/// Build the frame of a photograph's sharp scene.
///
/// # Errors
/// [`MeasureError::TooFewSamples`] when the outline has fewer than 8 usable points (a droplet
/// almost entirely cut by the border, or smaller than a few pixels).
pub fn edge_frame(scene: &IdealFromReal, opts: &EdgeOptions) -> Result<EdgeFrame> {
    let mask = &scene.mask;
    let (h, w) = mask.dim();
    let ok = opts.spacing_px.is_finite()
        && opts.spacing_px > 0.0
        && opts.step_px.is_finite()
        && opts.step_px > 0.0
        && opts.step_px <= 2.0
        && opts.max_half_length_px.is_finite()
        && opts.max_half_length_px >= 2.0
        && opts.sectors > 0;
    if !ok {
        return Err(MeasureError::InvalidOption {
            name: "edge options",
            reason: format!("{opts:?}"),
        });
    }
    let b = &scene.backlight.field;
    let tau = scene.transmission;
    let norm = |y: f64, x: f64| -> Option<f64> {
        let v = bilinear(&scene.ideal, y, x)?;
        let bb = bilinear(b, y, x)?.max(1e-6);
        Some((v / bb - f64::from(tau)) / (1.0 - f64::from(tau)).max(1e-6))
    };
    let soft = gaussian_smooth(&mask.mapv(|m| if m { 1.0f32 } else { 0.0 }), 2.0);
    // Boundary pixels away from the border, thinned to the spacing.
    let mut cand = Vec::new();
    for r in 2..h.saturating_sub(2) {
        for c in 2..w.saturating_sub(2) {
            if mask[[r, c]]
                && (!mask[[r - 1, c]]
                    || !mask[[r + 1, c]]
                    || !mask[[r, c - 1]]
                    || !mask[[r, c + 1]])
            {
                cand.push((r, c));
            }
        }
    }
    let mut kept: Vec<(usize, usize)> = Vec::new();
    let s2 = opts.spacing_px * opts.spacing_px;
    for &(r, c) in &cand {
        if kept.iter().rev().take(64).all(|&(kr, kc)| {
            let (dy, dx) = (r as f64 - kr as f64, c as f64 - kc as f64);
            dy * dy + dx * dx >= s2
        }) {
            kept.push((r, c));
        }
    }
    let step = opts.step_px;
    let maxl = opts.max_half_length_px;
    let mut points = Vec::new();
    for (r, c) in kept {
        let gy = 0.5 * (f64::from(soft[[r + 1, c]]) - f64::from(soft[[r - 1, c]]));
        let gx = 0.5 * (f64::from(soft[[r, c + 1]]) - f64::from(soft[[r, c - 1]]));
        let gn = (gy * gy + gx * gx).sqrt();
        if gn < 1e-6 {
            continue;
        }
        let (ny, nx) = (-gy / gn, -gx / gn);
        // The ideal's half-way crossing nearest the boundary pixel, within ±2 px.
        let mut t0 = None;
        let mut prev: Option<(f64, f64)> = None;
        let mut t = -2.0;
        while t <= 2.0 + 1e-9 {
            if let Some(v) = norm(r as f64 + t * ny, c as f64 + t * nx) {
                if let Some((pt, pv)) = prev
                    && (pv - 0.5) * (v - 0.5) <= 0.0
                    && pv != v
                {
                    let tc = pt + (0.5 - pv) / (v - pv) * (t - pt);
                    if t0.is_none_or(|old: f64| tc.abs() < old.abs()) {
                        t0 = Some(tc);
                    }
                }
                prev = Some((t, v));
            }
            t += step;
        }
        let Some(t0) = t0 else { continue };
        let (y, x) = (r as f64 + t0 * ny, c as f64 + t0 * nx);
        // Room: inward while the ideal stays dark, outward while it stays bright.
        let walk = |sign: f64| -> f64 {
            let mut d = step;
            while d <= maxl {
                match norm(y + sign * d * ny, x + sign * d * nx) {
                    Some(v) if (sign < 0.0 && v < 0.5) || (sign > 0.0 && v >= 0.5) => d += step,
                    _ => break,
                }
            }
            d - step
        };
        let (inner, outer) = (walk(-1.0), walk(1.0));
        if inner < 1.0 || outer < 1.0 {
            continue;
        }
        points.push(OutlinePoint {
            y,
            x,
            ny,
            nx,
            inner,
            outer,
        });
    }
    if points.len() < 8 {
        return Err(MeasureError::TooFewSamples {
            what: "edge profiles",
            reason: format!(
                "only {} usable outline points (need 8): the droplet is too small or cut by the border",
                points.len()
            ),
        });
    }
    Ok(EdgeFrame {
        points,
        backlight: b.clone(),
        transmission: tau,
        options: opts.clone(),
    })
}

/// A normalised edge profile (0 = droplet, 1 = backlight) against the offset from the outline
/// (negative = inside).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EdgeProfile {
    /// Offsets (px).
    pub offsets: Vec<f64>,
    /// Median normalised value at each offset.
    pub values: Vec<f64>,
    /// Points contributing at each offset.
    pub counts: Vec<usize>,
}

impl EdgeProfile {
    /// The 10–90 % width (px) of the profile, `None` when it does not cross both levels.
    pub fn width_10_90(&self) -> Option<f64> {
        let (t, v) = (&self.offsets, &self.values);
        let n = v.len();
        if n < 3 {
            return None;
        }
        // The 50 % crossing nearest offset 0.
        let mut best: Option<(usize, f64)> = None;
        for k in 0..n - 1 {
            if (v[k] - 0.5) * (v[k + 1] - 0.5) <= 0.0 && v[k] != v[k + 1] {
                let tc = t[k] + (0.5 - v[k]) / (v[k + 1] - v[k]) * (t[k + 1] - t[k]);
                if best.is_none_or(|(_, b)| tc.abs() < b.abs()) {
                    best = Some((k, tc));
                }
            }
        }
        let (k50, _) = best?;
        let cross = |level: f64, ks: &mut dyn Iterator<Item = usize>| -> Option<f64> {
            for k in ks {
                if k + 1 >= n {
                    break;
                }
                if (v[k] - level) * (v[k + 1] - level) <= 0.0 && v[k] != v[k + 1] {
                    return Some(t[k] + (level - v[k]) / (v[k + 1] - v[k]) * (t[k + 1] - t[k]));
                }
            }
            None
        };
        let hi = cross(0.9, &mut (k50..n - 1))?;
        let lo = cross(0.1, &mut (0..=k50).rev())?;
        Some(hi - lo)
    }
}

/// The width of the edge in one direction sector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SectorWidth {
    /// Centre of the sector: the normal's direction (degrees, `[0, 180)`).
    pub angle_deg: f64,
    /// 10–90 % width of the sector's median profile (px).
    pub width_px: f64,
    /// Outline points in the sector.
    pub points: usize,
}

/// The blur ellipse fitted to the sector widths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BlurEllipse {
    /// Direction of the major axis (degrees, `[0, 180)`): the flight direction if the
    /// anisotropy comes from motion.
    pub direction_deg: f64,
    /// σ along the major axis (px).
    pub major_sigma_px: f64,
    /// σ along the minor axis (px).
    pub minor_sigma_px: f64,
    /// `√(12 (λ₁ − λ₂))`: the length of a line motion blur that would explain the
    /// anisotropy (px).
    pub motion_length_px: f64,
    /// Whether the anisotropy is clear (major/minor σ ≥ 1.15 with sectors covering at least
    /// 90° of directions); when false the direction means little.
    pub significant: bool,
    /// Sectors used.
    pub sectors: usize,
}

/// Edge measurements of one image in a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EdgeStats {
    /// 10–90 % width of the median profile (px); NaN when it does not cross both levels.
    pub width_px: f64,
    /// The median profile.
    pub profile: EdgeProfile,
    /// Widths per direction of the normal.
    pub sectors: Vec<SectorWidth>,
    /// The blur ellipse, when at least 3 sectors report a width.
    pub blur: Option<BlurEllipse>,
    /// Outline points used.
    pub points: usize,
}

fn median_profile(
    img: &Array2<f32>,
    frame: &EdgeFrame,
    pick: &dyn Fn(&OutlinePoint) -> bool,
) -> EdgeProfile {
    let step = frame.options.step_px;
    let maxl = frame.options.max_half_length_px;
    let nside = (maxl / step).round() as i64;
    let tau = f64::from(frame.transmission);
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); (2 * nside + 1) as usize];
    let mut used = 0usize;
    for p in frame.points.iter().filter(|p| pick(p)) {
        used += 1;
        for k in -nside..=nside {
            let t = k as f64 * step;
            if t < -p.inner || t > p.outer {
                continue;
            }
            let (y, x) = (p.y + t * p.ny, p.x + t * p.nx);
            if let (Some(v), Some(b)) = (bilinear(img, y, x), bilinear(&frame.backlight, y, x)) {
                cols[(k + nside) as usize].push((v / b.max(1e-6) - tau) / (1.0 - tau).max(1e-6));
            }
        }
    }
    let need = (used / 3).max(1);
    let (mut offsets, mut values, mut counts) = (Vec::new(), Vec::new(), Vec::new());
    for (k, col) in cols.iter_mut().enumerate() {
        if col.len() >= need {
            offsets.push((k as i64 - nside) as f64 * step);
            counts.push(col.len());
            values.push(median(col).unwrap_or(f64::NAN));
        }
    }
    EdgeProfile {
        offsets,
        values,
        counts,
    }
}

/// Measure the edges of `img` in `frame` (see the module docs).
///
/// # Errors
/// Empty or non-finite image, or one of another size than the frame's.
pub fn edge_stats(img: &Array2<f32>, frame: &EdgeFrame) -> Result<EdgeStats> {
    check_image(img, "image")?;
    if img.dim() != frame.backlight.dim() {
        return Err(MeasureError::ShapeMismatch {
            what: "image",
            got: img.dim(),
            expected: frame.backlight.dim(),
        });
    }
    let profile = median_profile(img, frame, &|_| true);
    let width_px = profile.width_10_90().unwrap_or(f64::NAN);
    let ns = frame.options.sectors;
    let sw = 180.0 / ns as f64;
    let mut sectors = Vec::new();
    for s in 0..ns {
        let (a0, a1) = (s as f64 * sw, (s + 1) as f64 * sw);
        let pick = |p: &OutlinePoint| {
            let a = p.normal_angle_deg();
            a >= a0 && a < a1
        };
        let n = frame.points.iter().filter(|p| pick(p)).count();
        if n < frame.options.min_sector_points {
            continue;
        }
        if let Some(wd) = median_profile(img, frame, &pick).width_10_90() {
            sectors.push(SectorWidth {
                angle_deg: 0.5 * (a0 + a1),
                width_px: wd,
                points: n,
            });
        }
    }
    let blur = fit_blur_ellipse(&sectors);
    Ok(EdgeStats {
        width_px,
        profile,
        sectors,
        blur,
        points: frame.points.len(),
    })
}

/// Least-squares blur covariance from sector widths (see the module docs).
pub fn fit_blur_ellipse(sectors: &[SectorWidth]) -> Option<BlurEllipse> {
    if sectors.len() < 3 {
        return None;
    }
    // Normal equations for (c11, c12, c22) with rows (cos², 2 cos sin, sin²).
    let mut ata = [[0.0f64; 3]; 3];
    let mut atb = [0.0f64; 3];
    for s in sectors {
        let phi = s.angle_deg.to_radians();
        let (c, sn) = (phi.cos(), phi.sin());
        let row = [c * c, 2.0 * c * sn, sn * sn];
        let y = (s.width_px / GAUSSIAN_WIDTH_PER_SIGMA).powi(2);
        let wt = s.points as f64;
        for i in 0..3 {
            atb[i] += wt * row[i] * y;
            for j in 0..3 {
                ata[i][j] += wt * row[i] * row[j];
            }
        }
    }
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&ata);
    if d.abs() < 1e-12 {
        return None;
    }
    let mut sol = [0.0; 3];
    for k in 0..3 {
        let mut m = ata;
        for i in 0..3 {
            m[i][k] = atb[i];
        }
        sol[k] = det(&m) / d;
    }
    let (c11, c12, c22) = (sol[0], sol[1], sol[2]);
    let mean = 0.5 * (c11 + c22);
    let rad = (0.25 * (c11 - c22).powi(2) + c12 * c12).sqrt();
    let (l1, l2) = ((mean + rad).max(0.0), (mean - rad).max(0.0));
    let direction = (0.5 * (2.0 * c12).atan2(c11 - c22))
        .to_degrees()
        .rem_euclid(180.0);
    // Coverage of directions: the largest gap between sector centres on the half-circle.
    let mut angles: Vec<f64> = sectors.iter().map(|s| s.angle_deg).collect();
    angles.sort_by(f64::total_cmp);
    let mut gap: f64 = 180.0 - angles[angles.len() - 1] + angles[0];
    for w in angles.windows(2) {
        gap = gap.max(w[1] - w[0]);
    }
    let (major, minor) = (l1.sqrt(), l2.sqrt());
    Some(BlurEllipse {
        direction_deg: direction,
        major_sigma_px: major,
        minor_sigma_px: minor,
        motion_length_px: (12.0 * (l1 - l2)).max(0.0).sqrt(),
        significant: gap <= 90.0 && major >= 1.15 * minor.max(1e-9),
        sectors: sectors.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn width_of_a_ramp_and_a_gaussian_edge() {
        let offsets: Vec<f64> = (-80..=80).map(|k| f64::from(k) * 0.25).collect();
        // A linear ramp of length 10 from 0 to 1: 10-90 width 8.
        let values = offsets
            .iter()
            .map(|t| ((t + 5.0) / 10.0).clamp(0.0, 1.0))
            .collect();
        let p = EdgeProfile {
            offsets: offsets.clone(),
            values,
            counts: vec![1; offsets.len()],
        };
        assert!((p.width_10_90().unwrap() - 8.0).abs() < 1e-9);
        let flat = EdgeProfile {
            offsets: offsets.clone(),
            values: vec![0.3; offsets.len()],
            counts: vec![1; offsets.len()],
        };
        assert_eq!(flat.width_10_90(), None);
    }

    #[test]
    fn ellipse_of_a_known_covariance() {
        // σ_n² = nᵀ C n with C = R diag(9, 1) Rᵀ, major axis at 30°.
        let th = 30f64.to_radians();
        let (l1, l2) = (9.0, 1.0);
        let sectors: Vec<SectorWidth> = (0..12)
            .map(|k| {
                let a = 7.5 + 15.0 * k as f64;
                let d = (a.to_radians() - th).cos().powi(2) * l1
                    + (a.to_radians() - th).sin().powi(2) * l2;
                SectorWidth {
                    angle_deg: a,
                    width_px: d.sqrt() * GAUSSIAN_WIDTH_PER_SIGMA,
                    points: 10,
                }
            })
            .collect();
        let e = fit_blur_ellipse(&sectors).unwrap();
        assert!((e.direction_deg - 30.0).abs() < 1e-6, "{e:?}");
        assert!((e.major_sigma_px - 3.0).abs() < 1e-6 && (e.minor_sigma_px - 1.0).abs() < 1e-6);
        assert!((e.motion_length_px - (12.0f64 * 8.0).sqrt()).abs() < 1e-6);
        assert!(e.significant);
        assert!(fit_blur_ellipse(&sectors[..2]).is_none());
    }
}
