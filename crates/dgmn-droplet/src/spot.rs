//! The bright spot of a backlit drop as a model: the focus of a ball lens.
//!
//! # The model
//!
//! A transparent drop in a backlight is a ball lens. Rays through its centre leave it nearly
//! undeviated and reach the camera; rays at a larger impact parameter `b = R sin i` are bent by
//! `δ = 2 (i − arcsin(sin i / n))` (refractive index `n`) and miss the lens's aperture once `δ`
//! exceeds its acceptance angle `θ`. So the drop shows a bright central disc of radius
//! `r_s = R sin i*`, where `2 (i* − arcsin(sin i*/n)) = θ`, inside a dark annulus: `r_s / R`
//! depends on the liquid and the optics, **not on the drop's size**, which is what the
//! photographs show (on the InkJetDroplet frames `r_s / R` = 0.22–0.34 for drops of 25 to
//! 130 px). A drop flattened or stretched by its oscillation is an ellipsoid, and its spot an
//! ellipse with the drop's axes. A backlight not on the optical axis moves the spot off the
//! centre by a fixed fraction of `R`. The lens's spherical aberration and the extent of the
//! source soften its edge.
//!
//! [`SpotModel`] has these parameters, all relative to the drop so that one model serves every
//! drop of a camera:
//!
//! * `ratio_major`, `ratio_minor`: the semi-axes of the spot's half-maximum ellipse over the
//!   drop's, along the drop's major and minor axes;
//! * `offset_x`, `offset_y`: the spot centre minus the drop's centroid, in units of the drop's
//!   mean radius `R = √(a b)`, in image axes;
//! * `level`: the transmission `I/B` at the spot's centre; above 1 where the lens concentrates
//!   the light, and above what a saturated photograph can show (the camera clips it, and so
//!   does the sharp image, which is at most 1);
//! * `shape`: the exponent β of the profile, 2 for a Gaussian spot, large for a flat disc.
//!
//! The transmission inside a drop is `τ(x) = τ_d + (level − τ_d) · 2^(−ρ(x)^β)`, `ρ` the
//! normalised elliptical radius of `x` in the half-maximum ellipse (a generalised Gaussian: on
//! the InkJetDroplet frames the spots fall off over a whole radius, β ≈ 2–3, and saturate in
//! their core).
//!
//! # Measuring it ([`measure_spot`])
//!
//! On the photograph's transmission `I/B` (lightly smoothed) inside the drop body, away from its
//! outline: the spot is the connected region above half-way between `τ_d` and the 99th
//! percentile, nearest the centre; its second moments give the ellipse (semi-axes `2√λ` of a
//! uniform ellipse) and the offset. The profile (medians in 0.1-wide bins of ρ) is fitted by
//! least squares over a grid of the ellipse's scale `c`, `β` and `level`. The model is the
//! sharp spot: before it is compared it is blurred as the photograph was (a Gaussian of
//! σ = W/2.563 for the 10–90 % edge width `W`, in units of ρ, across a fine grid of ρ mirrored
//! at 0) and clipped where the photograph clips (bins within 2 % of the brightest only bound
//! the model from below; the sensor clips after the optics blur). So a saturated core is fitted
//! with a sharp level above the clip whose blurred shoulders are the photograph's, rather than a
//! level at the clip that the camera's blur would lower again.

use crate::morph::{components, dilate, erode};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// An ellipse: centre, semi-axes `a ≥ b` (px) and the direction of `a` (degrees, 0° along
/// +x, 90° along +y).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ellipse {
    /// Centre column.
    pub cx: f64,
    /// Centre row.
    pub cy: f64,
    /// Major semi-axis, px.
    pub a: f64,
    /// Minor semi-axis, px.
    pub b: f64,
    /// Direction of the major axis, degrees.
    pub angle_deg: f64,
}

impl Ellipse {
    /// The ellipse of a uniform region with these moments: `n` pixels, centroid, and central
    /// second moments `sxx`, `syy`, `sxy` (per pixel).
    pub fn from_moments(cx: f64, cy: f64, sxx: f64, syy: f64, sxy: f64) -> Ellipse {
        let tr = sxx + syy;
        let det = (sxx * syy - sxy * sxy).max(0.0);
        let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
        let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
        // A uniform ellipse of semi-axes a, b has variances a²/4 and b²/4 along its axes.
        Ellipse {
            cx,
            cy,
            a: 2.0 * l1.sqrt(),
            b: 2.0 * l2.sqrt(),
            angle_deg: 0.5 * (2.0 * sxy).atan2(sxx - syy).to_degrees(),
        }
    }

    /// The ellipse of the pixels of `mask` (`None` when empty).
    pub fn of_mask(mask: &Array2<bool>) -> Option<Ellipse> {
        let (mut n, mut sx, mut sy, mut sxx, mut syy, mut sxy) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
        for ((r, c), &m) in mask.indexed_iter() {
            if m {
                let (x, y) = (c as f64, r as f64);
                n += 1.0;
                sx += x;
                sy += y;
                sxx += x * x;
                syy += y * y;
                sxy += x * y;
            }
        }
        if n == 0.0 {
            return None;
        }
        let (cx, cy) = (sx / n, sy / n);
        Some(Ellipse::from_moments(
            cx,
            cy,
            sxx / n - cx * cx,
            syy / n - cy * cy,
            sxy / n - cx * cy,
        ))
    }

    /// Mean radius `√(a b)`.
    pub fn mean_radius(&self) -> f64 {
        (self.a * self.b).sqrt()
    }

    /// Coordinates of `(x, y)` in the ellipse's frame: along the major and the minor axis.
    pub fn local(&self, x: f64, y: f64) -> (f64, f64) {
        let t = self.angle_deg.to_radians();
        let (dx, dy) = (x - self.cx, y - self.cy);
        (dx * t.cos() + dy * t.sin(), -dx * t.sin() + dy * t.cos())
    }

    /// The normalised elliptical radius of `(x, y)` (1 on the ellipse).
    pub fn rho(&self, x: f64, y: f64) -> f64 {
        let (u, v) = self.local(x, y);
        ((u / self.a.max(1e-9)).powi(2) + (v / self.b.max(1e-9)).powi(2)).sqrt()
    }

    /// The rows `r0..r1` and columns `c0..c1` of an `h × w` image that can hold pixels within
    /// the normalised radius `rho` (a square about the centre, a pixel wider, clipped to the
    /// image).
    pub fn bbox(&self, rho: f64, (h, w): (usize, usize)) -> [usize; 4] {
        let reach = self.a.max(self.b) * rho + 1.0;
        let lo = |v: f64| (v - reach).floor().max(0.0) as usize;
        let hi = |v: f64, n: usize| ((v + reach).ceil().max(0.0) as usize).min(n);
        [lo(self.cy), hi(self.cy, h), lo(self.cx), hi(self.cx, w)]
    }
}

/// The bright spot of a camera's drops (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpotModel {
    /// Spot semi-axis over the drop's, along the drop's major axis.
    pub ratio_major: f64,
    /// Spot semi-axis over the drop's, along its minor axis.
    pub ratio_minor: f64,
    /// Spot centre minus drop centroid along x, in drop mean radii.
    pub offset_x: f64,
    /// Spot centre minus drop centroid along y, in drop mean radii.
    pub offset_y: f64,
    /// Transmission `I/B` at the spot's centre.
    pub level: f32,
    /// The profile's exponent β (2 = Gaussian; large = a flat disc).
    pub shape: f64,
}

impl SpotModel {
    /// Check the parameters.
    ///
    /// # Errors
    /// Ratios outside `(0, 1)`, offsets beyond one radius, a level outside `[0, 20]`, a shape
    /// outside `[0.5, 20]`.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |detail: String| {
            Err(crate::DropletError::InvalidParameter {
                name: "spot model",
                detail,
            })
        };
        for (n, v) in [
            ("ratio_major", self.ratio_major),
            ("ratio_minor", self.ratio_minor),
        ] {
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                return bad(format!("{n} = {v} (must be in (0, 1))"));
            }
        }
        for (n, v) in [("offset_x", self.offset_x), ("offset_y", self.offset_y)] {
            if !(v.is_finite() && v.abs() <= 1.0) {
                return bad(format!("{n} = {v} (must be within one radius)"));
            }
        }
        if !(self.level.is_finite() && self.level >= 0.0 && self.level <= 20.0) {
            return bad(format!("level = {} (must be in [0, 20])", self.level));
        }
        if !(self.shape.is_finite() && (0.5..=20.0).contains(&self.shape)) {
            return bad(format!("shape = {} (must be in [0.5, 20])", self.shape));
        }
        Ok(())
    }

    /// The spot's ellipse in a drop of ellipse `drop`.
    pub fn ellipse_in(&self, drop: &Ellipse) -> Ellipse {
        let r = drop.mean_radius();
        Ellipse {
            cx: drop.cx + self.offset_x * r,
            cy: drop.cy + self.offset_y * r,
            a: (self.ratio_major * drop.a).max(0.25),
            b: (self.ratio_minor * drop.b).max(0.25),
            angle_deg: drop.angle_deg,
        }
    }

    /// The spot's weight `2^(−ρ^β)` at normalised elliptical radius ρ (1 at the centre, ½ on
    /// the half-maximum ellipse).
    pub fn weight(&self, rho: f64) -> f64 {
        (-std::f64::consts::LN_2 * rho.powf(self.shape)).exp()
    }

    /// The transmission inside a drop at `(x, y)` for the spot ellipse `spot` (from
    /// [`SpotModel::ellipse_in`]) and the drop's own transmission `tau_d`; averaged over 4 × 4
    /// points of the pixel for spots under 4 px across.
    pub fn transmission(&self, spot: &Ellipse, tau_d: f32, x: f64, y: f64) -> f32 {
        self.transmission_by(spot.b, |x, y| spot.rho(x, y), tau_d, x, y)
    }

    /// [`SpotModel::transmission`] for a spot of minor semi-axis `spot_b` whose normalised
    /// radius is `rho` (a prepared ellipse's, in the renderer).
    pub(crate) fn transmission_by(
        &self,
        spot_b: f64,
        rho: impl Fn(f64, f64) -> f64,
        tau_d: f32,
        x: f64,
        y: f64,
    ) -> f32 {
        let w = if spot_b >= 2.0 {
            self.weight(rho(x, y))
        } else {
            let mut s = 0.0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let (xx, yy) = (x + (sx as f64 - 1.5) / 4.0, y + (sy as f64 - 1.5) / 4.0);
                    s += self.weight(rho(xx, yy));
                }
            }
            s / 16.0
        };
        tau_d + (self.level - tau_d) * w as f32
    }
}

/// What [`measure_spot`] measured besides the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpotMeasurement {
    /// The model.
    pub model: SpotModel,
    /// The drop body it was measured in.
    pub drop: Ellipse,
    /// The half-maximum spot region's ellipse.
    pub spot: Ellipse,
    /// The mean radius of the photograph's (blurred) half-maximum region, px.
    pub apparent_radius_px: f64,
    /// The blur σ removed, px.
    pub blur_sigma_px: f64,
    /// Whether the photograph's spot is clipped (its core at the brightest level).
    pub saturated: bool,
    /// Pixels of the half-maximum region.
    pub area_px: usize,
    /// RMS of the fitted profile against the measured one, in transmission.
    pub profile_rms: f64,
    /// The measured radial profile: `(ρ, median transmission)` in 0.1-wide bins of the
    /// normalised elliptical radius of the half-maximum moment ellipse.
    pub profile: Vec<(f64, f64)>,
    /// The photograph's bright pixels inside the drop ([`bright_counts`]): what a render of
    /// the model must show for its spot to be the photograph's (absent in older reports).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bright: Option<BrightCounts>,
}

/// The pixel value a spot's pixel counts as clipped at (the sensor's white, less the noise's
/// reach below it in an 8-bit file: 0.97 ≈ 247/255).
pub const BRIGHT_CLIP_LEVEL: f32 = 0.97;

/// How many pixels of a drop are bright: inside the drop's ellipse, at least
/// [`BRIGHT_CLIP_LEVEL`] (the clipped core of its spot) and at least `half_level` (the spot
/// above half its height: half-way from the drop's dark level to the spot's 99th percentile or
/// the clip level, whichever is lower). Counted in pixel values, so that a render can be
/// counted the same way ([`count_bright`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BrightCounts {
    /// The half-height level, pixel value.
    pub half_level: f32,
    /// Pixels at or above `half_level`.
    pub half_px: usize,
    /// Pixels at or above [`BRIGHT_CLIP_LEVEL`].
    pub clip_px: usize,
    /// Pixels inside the drop's ellipse.
    pub drop_px: usize,
    /// The foot's level, pixel value: [`FOOT_FRACTION`] of the way from the drop's dark level
    /// to the spot's top (absent in older reports).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub foot_level: Option<f32>,
    /// Pixels at or above `foot_level` within [`FOOT_RHO`] of the drop's centre
    /// ([`count_foot`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub foot_px: Option<usize>,
}

/// The spot's foot level, as the fraction of the way from the drop's dark level to the spot's
/// top (its 99th percentile or the clip, whichever is lower): where the spot's flank leaves
/// the dark interior. The half-height and clip counts fix the spot's size and level but not
/// its flank: a Gaussian profile clipped far above the clip and a flat-topped one can share
/// both and differ in how far their light reaches into the dark ring (on the InkJetDroplet
/// frames the fitted profiles' light reached 2–3 px further out than the photographs' at
/// 12–20 grey levels). Counted on photographs and renders alike, the camera's noise adds to
/// both counts.
pub const FOOT_FRACTION: f32 = 0.05;

/// The foot is counted within this normalised elliptical radius of the drop: clear of the
/// outline's blur and of the light of its inner rim.
pub const FOOT_RHO: f64 = 0.8;

/// The pixels of `img` at or above `level` within [`FOOT_RHO`] of `drop`'s centre.
pub fn count_foot(img: &Array2<f32>, drop: &Ellipse, level: f32) -> usize {
    let [r0, r1, c0, c1] = drop.bbox(FOOT_RHO, img.dim());
    let mut n = 0;
    for r in r0..r1 {
        for c in c0..c1 {
            if img[[r, c]] >= level && drop.rho(c as f64, r as f64) <= FOOT_RHO {
                n += 1;
            }
        }
    }
    n
}

/// The pixels of `img` inside `drop` at or above each of `levels`, and the pixels inside.
pub fn count_bright(img: &Array2<f32>, drop: &Ellipse, levels: [f32; 2]) -> ([usize; 2], usize) {
    let (mut n, mut inside) = ([0usize; 2], 0usize);
    for ((r, c), &v) in img.indexed_iter() {
        if drop.rho(c as f64, r as f64) <= 1.0 {
            inside += 1;
            for (k, l) in levels.iter().enumerate() {
                n[k] += usize::from(v >= *l);
            }
        }
    }
    (n, inside)
}

/// The [`BrightCounts`] of a photograph `img` (pixel values) in `drop`, whose dark level is
/// `dark` (pixel value). `None` when the drop holds no pixel.
pub fn bright_counts(img: &Array2<f32>, drop: &Ellipse, dark: f32) -> Option<BrightCounts> {
    let mut vals: Vec<f32> = img
        .indexed_iter()
        .filter(|((r, c), _)| drop.rho(*c as f64, *r as f64) <= 1.0)
        .map(|(_, v)| *v)
        .collect();
    if vals.is_empty() {
        return None;
    }
    vals.sort_by(f32::total_cmp);
    let p99 = vals[((vals.len() - 1) as f64 * 0.99).round() as usize];
    let top = p99.min(BRIGHT_CLIP_LEVEL);
    let half_level = dark + 0.5 * (top - dark);
    let ([half_px, clip_px], drop_px) = count_bright(img, drop, [half_level, BRIGHT_CLIP_LEVEL]);
    let foot_level = dark + FOOT_FRACTION * (top - dark);
    Some(BrightCounts {
        half_level,
        half_px,
        clip_px,
        drop_px,
        foot_level: Some(foot_level),
        foot_px: Some(count_foot(img, drop, foot_level)),
    })
}

/// The annulus of a drop's normalised elliptical radius ρ in which [`core_level`] measures its
/// dark interior: beyond the spot's reach (ρ ≥ 0.6: the spots of the InkJetDroplet frames end
/// by ρ ≈ 0.45) and short of the outline's blur (ρ ≤ 0.85: 7 px inside a drop of 50 px radius,
/// 1.6 of the 10–90 % edge widths of those frames; `dgmn-camera` uses it only where the
/// camera's blur leaves the annulus's level as the sharp scene's).
pub const CORE_RHO: [f64; 2] = [0.6, 0.85];

/// Fewer annulus pixels than this give no [`CoreLevel`] (a drop too small to have an interior).
pub const CORE_MIN_PX: usize = 30;

/// The dark interior of a drop in pixel values: the 10–90 % trimmed mean of the pixels whose
/// normalised elliptical radius lies in [`CORE_RHO`] (robust as a median, and smooth in the
/// drop's level where a median of 8-bit values moves in steps of 1/255). Measured the same way on a photograph and on a
/// render ([`core_level`]), it closes the drop's transmission in loop (`dgmn-camera`): the
/// fit's `τ_d` is a low quantile of the smoothed core, right for a small blurred drop, dark by
/// 5–15 % for a large sharp one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CoreLevel {
    /// The annulus, `[ρ_in, ρ_out]`.
    pub rho: [f64; 2],
    /// The 10–90 % trimmed mean of its pixel values.
    pub level: f32,
    /// Its pixels.
    pub px: usize,
}

/// The [`CoreLevel`] of `img` (pixel values) in `drop` over [`CORE_RHO`]; `None` with fewer
/// than [`CORE_MIN_PX`] pixels in the annulus.
pub fn core_level(img: &Array2<f32>, drop: &Ellipse) -> Option<CoreLevel> {
    let [r0, r1] = CORE_RHO;
    // Only the drop's bounding box can hold annulus pixels.
    let [y0, y1, c0, c1] = drop.bbox(r1, img.dim());
    let mut vals = Vec::new();
    for r in y0..y1 {
        for c in c0..c1 {
            let rho = drop.rho(c as f64, r as f64);
            if (r0..=r1).contains(&rho) {
                vals.push(img[[r, c]]);
            }
        }
    }
    if vals.len() < CORE_MIN_PX {
        return None;
    }
    let px = vals.len();
    vals.sort_by(f32::total_cmp);
    let (lo, hi) = (px / 10, px - px / 10);
    let level = (vals[lo..hi].iter().map(|&v| f64::from(v)).sum::<f64>() / (hi - lo) as f64) as f32;
    Some(CoreLevel {
        rho: CORE_RHO,
        level,
        px,
    })
}

/// The drop bodies of a mask: the mask opened (eroded, then dilated, square) by a radius of a
/// fifth of each component's equivalent radius (at least 2 px), which cuts ligaments and necks
/// thinner than the drops they join, then the ellipses of the pieces of at least `min_area`
/// pixels, largest first.
pub fn drop_bodies(mask: &Array2<bool>, min_area: usize) -> Vec<(Ellipse, Array2<bool>)> {
    let (labels, comps) = components(mask);
    let mut out = Vec::new();
    for (k, comp) in comps.iter().enumerate() {
        if comp.area < min_area.max(1) {
            continue;
        }
        let r = ((comp.area as f64 / std::f64::consts::PI).sqrt() * 0.2).max(2.0) as usize;
        // Work in the component's bounding box grown by the radius.
        let [r0, c0, r1, c1] = comp.bbox;
        let (h, w) = mask.dim();
        let (y0, x0) = (r0.saturating_sub(r + 1), c0.saturating_sub(r + 1));
        let (y1, x1) = ((r1 + r + 1).min(h), (c1 + r + 1).min(w));
        let sub = Array2::from_shape_fn((y1 - y0, x1 - x0), |(y, x)| {
            labels[[y0 + y, x0 + x]] == k as u32 + 1
        });
        let opened = dilate(&erode(&sub, r), r);
        let (pl, pieces) = components(&opened);
        for (j, p) in pieces.iter().enumerate() {
            if p.area < min_area.max(1) {
                continue;
            }
            let piece = Array2::from_shape_fn((h, w), |(y, x)| {
                y >= y0 && y < y1 && x >= x0 && x < x1 && pl[[y - y0, x - x0]] == j as u32 + 1
            });
            if let Some(e) = Ellipse::of_mask(&piece) {
                out.push((e, piece));
            }
        }
    }
    out.sort_by(|a, b| {
        let (aa, ab) = (a.0.a * a.0.b, b.0.a * b.0.b);
        ab.total_cmp(&aa)
    });
    out
}

/// Measure the spot model (see the module docs) from the transmission `ratio` (`I/B`, lightly
/// smoothed) in the drop body `body` (with its ellipse `drop`), the drop's transmission `tau_d`
/// and the photograph's 10–90 % edge width `edge_width_px` (its blur, removed from the
/// softness). `None` when the body holds no spot (fewer than 4 px above half-way, or a peak
/// not above `tau_d` by 0.05).
pub fn measure_spot(
    ratio: &Array2<f32>,
    body: &Array2<bool>,
    drop: &Ellipse,
    tau_d: f32,
    edge_width_px: f64,
) -> Option<SpotMeasurement> {
    let (h, w) = ratio.dim();
    // Inside, away from the outline's blur.
    let margin = (edge_width_px.max(1.0).ceil() as usize).min(8);
    let inner = erode(body, margin);
    let mut vals: Vec<f32> = ratio
        .iter()
        .zip(inner.iter())
        .filter(|(_, m)| **m)
        .map(|(v, _)| *v)
        .collect();
    if vals.len() < 16 {
        return None;
    }
    vals.sort_by(f32::total_cmp);
    let peak = vals[((vals.len() - 1) as f64 * 0.99).round() as usize];
    if peak < tau_d + 0.05 {
        return None;
    }
    let half = tau_d + 0.5 * (peak - tau_d);
    let above = ndarray::Zip::from(ratio)
        .and(&inner)
        .map_collect(|&v, &m| m && v > half);
    let (labels, comps) = components(&above);
    // The piece nearest the drop's centre, weighted by size.
    let best = comps
        .iter()
        .enumerate()
        .filter(|(_, c)| c.area >= 4)
        .min_by(|(_, a), (_, b)| {
            let d = |c: &crate::Component| {
                ((c.centroid_x - drop.cx).powi(2) + (c.centroid_y - drop.cy).powi(2)).sqrt()
                    / (c.area as f64).sqrt()
            };
            d(a).total_cmp(&d(b))
        })?;
    let lab = best.0 as u32 + 1;
    let region = labels.mapv(|l| l == lab);
    let spot_e = Ellipse::of_mask(&region)?;
    // The spot's second moments along the drop's axes.
    let (mut n, mut su, mut sv, mut suu, mut svv) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for ((r, c), &m) in region.indexed_iter() {
        if m {
            let (u, v) = drop.local(c as f64, r as f64);
            n += 1.0;
            su += u;
            sv += v;
            suu += u * u;
            svv += v * v;
        }
    }
    let (mu, mv) = (su / n, sv / n);
    let (ra, rb) = (
        2.0 * (suu / n - mu * mu).max(0.0).sqrt(),
        2.0 * (svv / n - mv * mv).max(0.0).sqrt(),
    );
    let rdrop = drop.mean_radius();
    let spot_ellipse = Ellipse {
        cx: spot_e.cx,
        cy: spot_e.cy,
        a: ra.max(0.5),
        b: rb.max(0.5),
        angle_deg: drop.angle_deg,
    };
    // Profile: medians of (τ − τ_d) in bins of ρ of width 0.1 up to ρ = 2.
    const NB: usize = 20;
    let mut bins: Vec<Vec<f32>> = vec![Vec::new(); NB];
    let near = dilate(&region, (2.0 * spot_ellipse.mean_radius()).ceil() as usize);
    for r in 0..h {
        for c in 0..w {
            if !inner[[r, c]] || !near[[r, c]] {
                continue;
            }
            let rho = spot_ellipse.rho(c as f64, r as f64);
            let k = (rho / 0.1) as usize;
            if k < NB {
                bins[k].push(ratio[[r, c]]);
            }
        }
    }
    let prof: Vec<(f64, f64)> = bins
        .iter_mut()
        .enumerate()
        .filter(|(_, b)| b.len() >= 3)
        .map(|(k, b)| {
            b.sort_by(f32::total_cmp);
            ((k as f64 + 0.5) * 0.1, f64::from(b[b.len() / 2]))
        })
        .collect();
    let top = prof.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    // Clipped: two or more bins of the profile within 2 % of the brightest smoothed pixel.
    let clip = f64::from(vals[vals.len() - 1]);
    let saturated = prof.iter().filter(|p| p.1 >= 0.98 * clip).count() >= 2;
    let td = f64::from(tau_d);
    // The photograph's profile is the sharp spot seen through the camera's blur (and the
    // smoothing): the model is blurred the same way before it is compared, a Gaussian of the
    // blur's σ in units of ρ across a fine grid of ρ (mirrored at ρ = 0), and then clipped
    // where the photograph clips (the sensor clips after the optics blur).
    let blur_sigma_px = edge_width_px.max(0.0) / 2.563;
    let blur_rho = blur_sigma_px / spot_ellipse.mean_radius().max(1e-9);
    const STEP: f64 = 0.02;
    let grid: Vec<f64> = (0..150).map(|j| (j as f64 + 0.5) * STEP).collect();
    let weights: Vec<Vec<f64>> = prof
        .iter()
        .map(|&(rho, _)| {
            let w: Vec<f64> = grid
                .iter()
                .map(|&g| {
                    if blur_rho < 1e-6 {
                        return f64::from(u8::from((g - rho).abs() < 0.5 * STEP));
                    }
                    let k = |d: f64| (-0.5 * (d / blur_rho).powi(2)).exp();
                    k(g - rho) + k(g + rho)
                })
                .collect();
            let sum: f64 = w.iter().sum::<f64>().max(1e-12);
            w.into_iter().map(|v| v / sum).collect()
        })
        .collect();
    let fit = |c: f64, beta: f64, lvl: f64| -> f64 {
        let model: Vec<f64> = grid
            .iter()
            .map(|&g| td + (lvl - td) * (-std::f64::consts::LN_2 * (g / c).powf(beta)).exp())
            .collect();
        let e: f64 = prof
            .iter()
            .zip(&weights)
            .map(|(&(_, t), w)| {
                let p: f64 = w.iter().zip(&model).map(|(a, b)| a * b).sum();
                let p = if saturated { p.min(clip) } else { p };
                (p - t).powi(2)
            })
            .sum();
        (e / prof.len().max(1) as f64).sqrt()
    };
    let mut best_s = (f64::INFINITY, 1.0, 2.0, top);
    for ci in 0..=40 {
        let c = 0.6 + 0.025 * ci as f64;
        for bi in 0..=28 {
            let beta = 1.0 + 0.25 * bi as f64;
            let nl = if saturated { 24 } else { 0 };
            for li in 0..=nl {
                let lvl = top * (1.0 + 0.05 * li as f64);
                let e = fit(c, beta, lvl);
                if e < best_s.0 {
                    best_s = (e, c, beta, lvl);
                }
            }
        }
    }
    let (c, beta, level) = (best_s.1, best_s.2, best_s.3 as f32);
    // The fit is of the sharp spot already: its scale `c` is the sharp half-maximum's.
    let apparent = spot_ellipse.mean_radius();
    let k = c;
    let (ra, rb) = (ra * k, rb * k);
    let spot_ellipse = Ellipse {
        a: (spot_ellipse.a * k).max(0.5),
        b: (spot_ellipse.b * k).max(0.5),
        ..spot_ellipse
    };
    let model = SpotModel {
        ratio_major: (ra / drop.a.max(1e-9)).clamp(0.01, 0.99),
        ratio_minor: (rb / drop.b.max(1e-9)).clamp(0.01, 0.99),
        offset_x: ((spot_e.cx - drop.cx) / rdrop).clamp(-1.0, 1.0),
        offset_y: ((spot_e.cy - drop.cy) / rdrop).clamp(-1.0, 1.0),
        level,
        shape: beta,
    };
    Some(SpotMeasurement {
        model,
        drop: *drop,
        spot: spot_ellipse,
        apparent_radius_px: apparent,
        blur_sigma_px,
        saturated,
        area_px: best.1.area,
        profile_rms: best_s.0,
        profile: prof,
        bright: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_of_a_disc_and_of_a_rotated_ellipse() {
        let disc = Array2::from_shape_fn((101, 101), |(r, c)| {
            (r as f64 - 50.0).powi(2) + (c as f64 - 50.0).powi(2) <= 30.0f64.powi(2)
        });
        let e = Ellipse::of_mask(&disc).unwrap();
        assert!(
            (e.a - 30.0).abs() < 0.5 && (e.b - 30.0).abs() < 0.5,
            "{e:?}"
        );
        let t = 30f64.to_radians();
        let ell = Array2::from_shape_fn((121, 121), |(r, c)| {
            let (dx, dy) = (c as f64 - 60.0, r as f64 - 55.0);
            let (u, v) = (dx * t.cos() + dy * t.sin(), -dx * t.sin() + dy * t.cos());
            (u / 40.0).powi(2) + (v / 20.0).powi(2) <= 1.0
        });
        let e = Ellipse::of_mask(&ell).unwrap();
        assert!(
            (e.a - 40.0).abs() < 0.6 && (e.b - 20.0).abs() < 0.6,
            "{e:?}"
        );
        assert!((e.angle_deg - 30.0).abs() < 0.5, "{e:?}");
        assert!((e.cx - 60.0).abs() < 0.05 && (e.cy - 55.0).abs() < 0.05);
        let exact = Ellipse {
            a: 40.0,
            b: 20.0,
            angle_deg: 30.0,
            ..e
        };
        let (x, y) = (e.cx + 40.0 * t.cos(), e.cy + 40.0 * t.sin());
        assert!((exact.rho(x, y) - 1.0).abs() < 1e-9);
        let (x, y) = (e.cx - 20.0 * t.sin(), e.cy + 20.0 * t.cos());
        assert!((exact.rho(x, y) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn bodies_cut_a_ligament() {
        // A disc of radius 30 with a 6-px-wide ligament 60 px long and a small head drop.
        let m = Array2::from_shape_fn((120, 220), |(r, c)| {
            let (y, x) = (r as f64, c as f64);
            (x - 160.0).powi(2) + (y - 60.0).powi(2) <= 900.0
                || ((y - 60.0).abs() <= 3.0 && x > 60.0 && x < 140.0)
                || (x - 50.0).powi(2) + (y - 60.0).powi(2) <= 144.0
        });
        let b = drop_bodies(&m, 30);
        assert_eq!(
            b.len(),
            2,
            "{:?}",
            b.iter().map(|x| x.0).collect::<Vec<_>>()
        );
        assert!(
            (b[0].0.cx - 160.0).abs() < 1.0 && (b[0].0.a - 30.0).abs() < 2.0,
            "{:?}",
            b[0].0
        );
        assert!(
            (b[1].0.cx - 50.0).abs() < 1.0 && (b[1].0.a - 12.0).abs() < 2.0,
            "{:?}",
            b[1].0
        );
    }

    #[test]
    fn the_foot_counts_the_spot_and_not_the_rim() {
        // A drop of radius 40 at 0.05 with a bright disc of radius 10 at its centre and a
        // bright ring at ρ 0.9–0.95 (an inner rim's light): the foot counts the disc only.
        let drop = Ellipse {
            cx: 60.0,
            cy: 50.0,
            a: 40.0,
            b: 40.0,
            angle_deg: 0.0,
        };
        let img = Array2::from_shape_fn((100, 120), |(r, c)| {
            let rho = drop.rho(c as f64, r as f64);
            if rho <= 0.25 {
                0.9
            } else if (0.9..=0.95).contains(&rho) {
                0.5
            } else if rho <= 1.0 {
                0.05
            } else {
                0.6
            }
        });
        let disc = img
            .indexed_iter()
            .filter(|((r, c), _)| drop.rho(*c as f64, *r as f64) <= 0.25)
            .count();
        let counts = bright_counts(&img, &drop, 0.05).unwrap();
        assert_eq!(counts.foot_px, Some(disc));
        let want = 0.05 + FOOT_FRACTION * (0.9 - 0.05);
        assert!((counts.foot_level.unwrap() - want).abs() < 1e-6);
        // The half-height count sees the ring as well.
        assert!(counts.half_px > disc);
    }
}
