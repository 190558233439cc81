//! Whole camera frames: find the drops, leave out what touches the frame's edge (the nozzle),
//! and choose the window a fit works in.
//!
//! A droplet camera's frame shows the nozzle at an edge, the main drop, often a ligament or
//! satellites behind it, dust, and a backlight that falls off steeply toward the corners (on
//! the InkJetDroplet frames from 0.6 in the centre to below 0.1 in the top-left corner), so no
//! global threshold separates drops from background. [`analyze_frame`]:
//!
//! 1. **Backlight.** The frame is averaged in `f × f` blocks (`f` so that the coarse image is
//!    about 256 px wide), closed by a grey-level closing (a max filter, then a min filter, both
//!    square, of half-width `closing_radius_px / f`) that fills every dark object narrower than
//!    the filter with the brightness around it, smoothed, and interpolated back (bilinear).
//!    Where this backlight is below `lit_fraction` of its median, the frame is unlit (vignetted
//!    corners) and nothing is looked for.
//! 2. **Objects.** Pixels darker than `object_level` of the backlight, holes filled (the bright
//!    spot inside a drop), 8-connected, at least `min_area_px`.
//! 3. **Kinds.** An object touching the frame's edge is an [`ObjectKind::Edge`] object (the
//!    nozzle, or something cut by the frame): never fitted. An object whose darkest (σ = 1 px
//!    smoothed) pixel is not below `drop_level` of the backlight is [`ObjectKind::Faint`] (dust,
//!    out-of-focus debris: a liquid drop in backlight is nearly opaque, as its rim refracts the
//!    light out of the lens; on the InkJetDroplet frames every drop reaches below 0.13 and every
//!    dust speck stays above 0.5). Of the rest, the largest is the **main drop**; one elongated
//!    more than `ligament_elongation` (axis ratio of the second moments) is a
//!    [`ObjectKind::Ligament`]; one smaller than `satellite_fraction` of the main drop's area a
//!    [`ObjectKind::Satellite`]; others are [`ObjectKind::Drop`]s.
//! 4. **Flight direction**: from the point of the largest edge object nearest to the main drop
//!    (the nozzle's tip) to the main drop's centroid; without an edge object, from the mean of
//!    the satellites and ligaments toward the main drop; otherwise unknown.
//! 5. **Nozzle**: the boundary and profile of the largest edge object behind the main drop
//!    ([`crate::nozzle`]), when the flight direction came from it.
//!
//! [`fit_window`] chooses a square window around an object that holds it with a margin and,
//! where it can, none of the edge objects' pixels.

use crate::morph::{components, reach_from_border};
use crate::segment::gaussian_smooth;
use crate::{DropletError, Result};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// Options of [`analyze_frame`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrameOptions {
    /// Half-width (px of the frame) of the closing that estimates the backlight (default 200:
    /// objects up to about 400 px across are filled).
    pub closing_radius_px: f64,
    /// Object pixels are darker than this fraction of the backlight (default 0.6).
    pub object_level: f32,
    /// A drop's darkest smoothed pixel is darker than this fraction of the backlight (default
    /// 0.4).
    pub drop_level: f32,
    /// Pixels whose backlight is below this fraction of the median backlight are unlit
    /// (default 0.25).
    pub lit_fraction: f32,
    /// Objects smaller than this are ignored (default 20 px).
    pub min_area_px: usize,
    /// An object elongated beyond this axis ratio is a ligament (default 2.5).
    pub ligament_elongation: f64,
    /// An object below this fraction of the main drop's area is a satellite (default 0.25).
    pub satellite_fraction: f64,
}

impl Default for FrameOptions {
    fn default() -> Self {
        Self {
            closing_radius_px: 200.0,
            object_level: 0.6,
            drop_level: 0.4,
            lit_fraction: 0.25,
            min_area_px: 20,
            ligament_elongation: 2.5,
            satellite_fraction: 0.25,
        }
    }
}

impl FrameOptions {
    /// Check the options.
    ///
    /// # Errors
    /// A level outside `(0, 1)`, `drop_level` above `object_level`, a radius that is not
    /// positive and finite.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, detail: String| {
            Err(DropletError::InvalidParameter { name, detail })
        };
        if !(self.closing_radius_px.is_finite() && self.closing_radius_px >= 1.0) {
            return bad(
                "closing_radius_px",
                format!("{} (must be at least 1 px)", self.closing_radius_px),
            );
        }
        for (name, v) in [
            ("object_level", self.object_level),
            ("drop_level", self.drop_level),
            ("lit_fraction", self.lit_fraction),
        ] {
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                return bad(name, format!("{v} (must be in (0, 1))"));
            }
        }
        if self.drop_level > self.object_level {
            return bad(
                "drop_level",
                format!(
                    "{} is above object_level {} (a drop's core is darker than its outline)",
                    self.drop_level, self.object_level
                ),
            );
        }
        if !(self.ligament_elongation.is_finite() && self.ligament_elongation >= 1.0) {
            return bad(
                "ligament_elongation",
                format!("{} (must be at least 1)", self.ligament_elongation),
            );
        }
        if !(self.satellite_fraction.is_finite() && (0.0..=1.0).contains(&self.satellite_fraction))
        {
            return bad(
                "satellite_fraction",
                format!("{} (must be in [0, 1])", self.satellite_fraction),
            );
        }
        Ok(())
    }
}

/// What an object of a frame is (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    /// The largest drop.
    MainDrop,
    /// Another drop of comparable size.
    Drop,
    /// A small drop.
    Satellite,
    /// An elongated dark object (a ligament, possibly with drops on it).
    Ligament,
    /// Touches the frame's edge (the nozzle, or an object cut by the frame).
    Edge,
    /// Never dark enough for a liquid drop (dust, debris).
    Faint,
}

impl ObjectKind {
    /// The kind in words.
    pub fn name(self) -> &'static str {
        match self {
            Self::MainDrop => "main drop",
            Self::Drop => "drop",
            Self::Satellite => "satellite",
            Self::Ligament => "ligament",
            Self::Edge => "at the frame's edge",
            Self::Faint => "faint (dust?)",
        }
    }

    /// Whether a fit may be centred on it.
    pub fn is_drop(self) -> bool {
        matches!(
            self,
            Self::MainDrop | Self::Drop | Self::Satellite | Self::Ligament
        )
    }
}

/// One object of a frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameObject {
    /// Its number in the frame's list, from 1 (`dgmn fit --drop N`).
    pub number: usize,
    /// What it is.
    pub kind: ObjectKind,
    /// Pixels (holes filled).
    pub area: usize,
    /// Bounding box `[x0, y0, width, height]`, frame pixels.
    pub bbox: [usize; 4],
    /// Centroid `x` (column), px.
    pub cx: f64,
    /// Centroid `y` (row), px.
    pub cy: f64,
    /// Diameter of the disc of the same area, px.
    pub equivalent_diameter: f64,
    /// Ratio of the major to the minor axis of the second moments (1 = round).
    pub elongation: f64,
    /// Direction of the major axis, degrees in `(−90, 90]` (0° along +x, 90° along +y).
    pub orientation_deg: f64,
    /// The darkest smoothed level relative to the backlight.
    pub min_level: f32,
    /// Whether it touches the frame's edge.
    pub touches_edge: bool,
}

/// The objects of a frame and what was concluded from them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameAnalysis {
    /// Frame width, px.
    pub width: usize,
    /// Frame height, px.
    pub height: usize,
    /// The objects: drops first (largest first), then faint and edge objects.
    pub objects: Vec<FrameObject>,
    /// Index into `objects` of the main drop, if there is one.
    pub main: Option<usize>,
    /// Flight direction, degrees (0° along +x, 90° along +y), if it could be inferred.
    pub flight_deg: Option<f64>,
    /// How the flight direction was found.
    pub flight_from: String,
    /// Median backlight over the lit frame.
    pub backlight_median: f32,
    /// The block size of the backlight estimate, px.
    pub block: usize,
    /// The nozzle's boundary and profile near the main drop, if the flight direction came from
    /// an edge object with a straight boundary there ([`crate::nozzle::measure_nozzle`]).
    #[serde(default)]
    pub nozzle: Option<crate::nozzle::NozzleEdge>,
    /// The mask of edge objects (for [`fit_window`]); not serialised.
    #[serde(skip)]
    pub edge_mask: Array2<bool>,
    /// Per pixel, the [`FrameObject::number`] of the object it belongs to (holes filled), or
    /// 0 (background and objects below `min_area_px`); not serialised.
    #[serde(skip)]
    pub labels: Array2<u32>,
}

impl FrameAnalysis {
    /// The main drop, if any.
    pub fn main_drop(&self) -> Option<&FrameObject> {
        self.main.map(|i| &self.objects[i])
    }

    /// One line per object, for summaries.
    pub fn describe(&self) -> Vec<String> {
        self.objects
            .iter()
            .map(|o| {
                format!(
                    "{}: {} at ({:.0}, {:.0}), {:.0} px across{}",
                    o.number,
                    o.kind.name(),
                    o.cx,
                    o.cy,
                    o.equivalent_diameter,
                    if o.elongation > 1.3 {
                        format!(
                            ", elongated {:.1}:1 along {:.0}°",
                            o.elongation, o.orientation_deg
                        )
                    } else {
                        String::new()
                    }
                )
            })
            .collect()
    }
}

/// Separable running max (`max = true`) or min of half-width `r` along rows then columns,
/// edges clamped (van Herk–Gil–Werman would be O(1) per pixel; the coarse image is small).
fn square_filter(img: &Array2<f32>, r: usize, max: bool) -> Array2<f32> {
    let (h, w) = img.dim();
    let pick = |a: f32, b: f32| if max { a.max(b) } else { a.min(b) };
    let init = if max {
        f32::NEG_INFINITY
    } else {
        f32::INFINITY
    };
    let mut tmp = Array2::<f32>::zeros((h, w));
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r).min(w - 1));
            tmp[[y, x]] = (a..=b).fold(init, |m, xx| pick(m, img[[y, xx]]));
        }
    }
    let mut out = Array2::<f32>::zeros((h, w));
    for y in 0..h {
        let (a, b) = (y.saturating_sub(r), (y + r).min(h - 1));
        for x in 0..w {
            out[[y, x]] = (a..=b).fold(init, |m, yy| pick(m, tmp[[yy, x]]));
        }
    }
    out
}

/// The backlight of a frame (step 1 of the module docs) and the block size used.
pub fn frame_backlight(img: &Array2<f32>, closing_radius_px: f64) -> (Array2<f32>, usize) {
    let (h, w) = img.dim();
    let f = (h.max(w) as f64 / 256.0).ceil().max(1.0) as usize;
    let (ch, cw) = (h.div_ceil(f), w.div_ceil(f));
    let mut coarse = Array2::<f32>::zeros((ch, cw));
    for cy in 0..ch {
        for cx in 0..cw {
            let (y0, y1) = (cy * f, ((cy + 1) * f).min(h));
            let (x0, x1) = (cx * f, ((cx + 1) * f).min(w));
            let mut s = 0.0f64;
            for y in y0..y1 {
                for x in x0..x1 {
                    s += f64::from(img[[y, x]]);
                }
            }
            coarse[[cy, cx]] = (s / ((y1 - y0) * (x1 - x0)) as f64) as f32;
        }
    }
    let r = ((closing_radius_px / f as f64).round() as usize).max(1);
    let closed = square_filter(&square_filter(&coarse, r, true), r, false);
    let smooth = gaussian_smooth(&closed, (r as f64 / 2.0).max(1.0));
    // Bilinear back to the frame, block centres at (k + ½)·f − ½.
    let mut out = Array2::<f32>::zeros((h, w));
    let at = |y: f64, x: f64| -> f32 {
        let yy = y.clamp(0.0, (ch - 1) as f64);
        let xx = x.clamp(0.0, (cw - 1) as f64);
        let (y0, x0) = (yy.floor() as usize, xx.floor() as usize);
        let (y1, x1) = ((y0 + 1).min(ch - 1), (x0 + 1).min(cw - 1));
        let (ty, tx) = ((yy - y0 as f64) as f32, (xx - x0 as f64) as f32);
        let top = smooth[[y0, x0]] * (1.0 - tx) + smooth[[y0, x1]] * tx;
        let bot = smooth[[y1, x0]] * (1.0 - tx) + smooth[[y1, x1]] * tx;
        top * (1.0 - ty) + bot * ty
    };
    for y in 0..h {
        let cy = (y as f64 + 0.5) / f as f64 - 0.5;
        for x in 0..w {
            out[[y, x]] = at(cy, (x as f64 + 0.5) / f as f64 - 0.5);
        }
    }
    (out, f)
}

/// Find and classify the objects of a frame (see the module docs).
///
/// # Errors
/// An empty or non-finite image; invalid options; a frame with no lit pixel.
pub fn analyze_frame(img: &Array2<f32>, opts: &FrameOptions) -> Result<FrameAnalysis> {
    opts.validate()?;
    let (h, w) = img.dim();
    if h == 0 || w == 0 {
        return Err(DropletError::EmptyImage { rows: h, cols: w });
    }
    if let Some((i, &v)) = img.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(DropletError::NonFiniteImage {
            row: i / w,
            col: i % w,
            value: v,
        });
    }
    let (b, block) = frame_backlight(img, opts.closing_radius_px);
    let mut bvals: Vec<f32> = b.iter().copied().collect();
    let mid = bvals.len() / 2;
    let bmed = *bvals.select_nth_unstable_by(mid, f32::total_cmp).1;
    if bmed.is_nan() || bmed <= 0.0 {
        return Err(DropletError::NoDroplet(
            "the frame is dark: no backlight to find drops against".into(),
        ));
    }
    let lit_min = opts.lit_fraction * bmed;
    let smooth = gaussian_smooth(img, 1.0);
    let ratio = ndarray::Zip::from(img)
        .and(&b)
        .map_collect(|&v, &bb| if bb > lit_min { v / bb } else { 1.0 });
    let sratio = ndarray::Zip::from(&smooth)
        .and(&b)
        .map_collect(|&v, &bb| if bb > lit_min { v / bb } else { 1.0 });
    let dark = ratio.mapv(|r| r < opts.object_level);
    // Fill holes: what the border cannot reach through non-object pixels.
    let passable = dark.mapv(|d| !d);
    let outside = reach_from_border(&passable, &passable);
    let filled = outside.mapv(|o| !o);
    let (labels, comps) = components(&filled);
    let mut objects: Vec<FrameObject> = Vec::new();
    // The component of each object, to number the label image after sorting.
    let mut comp_of: Vec<usize> = Vec::new();
    // Per component: moments and the darkest level.
    let n = comps.len();
    let mut mom = vec![[0f64; 5]; n]; // Σx, Σy, Σxx, Σyy, Σxy
    let mut minl = vec![f32::INFINITY; n];
    for ((r, c), &l) in labels.indexed_iter() {
        if l == 0 {
            continue;
        }
        let k = (l - 1) as usize;
        let (x, y) = (c as f64, r as f64);
        let m = &mut mom[k];
        m[0] += x;
        m[1] += y;
        m[2] += x * x;
        m[3] += y * y;
        m[4] += x * y;
        minl[k] = minl[k].min(sratio[[r, c]]);
    }
    for (k, comp) in comps.iter().enumerate() {
        if comp.area < opts.min_area_px.max(1) {
            continue;
        }
        let a = comp.area as f64;
        let m = mom[k];
        let (cx, cy) = (m[0] / a, m[1] / a);
        let (sxx, syy, sxy) = (m[2] / a - cx * cx, m[3] / a - cy * cy, m[4] / a - cx * cy);
        let tr = sxx + syy;
        let det = (sxx * syy - sxy * sxy).max(0.0);
        let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
        let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(1e-9));
        let elongation = (l1 / l2).sqrt();
        let mut orientation_deg = 0.5 * (2.0 * sxy).atan2(sxx - syy).to_degrees();
        if orientation_deg <= -90.0 {
            orientation_deg += 180.0;
        }
        let kind = if comp.touches_border {
            ObjectKind::Edge
        } else if minl[k] >= opts.drop_level {
            ObjectKind::Faint
        } else {
            ObjectKind::Drop
        };
        comp_of.push(k);
        objects.push(FrameObject {
            number: 0,
            kind,
            area: comp.area,
            bbox: [
                comp.bbox[1],
                comp.bbox[0],
                comp.bbox[3] - comp.bbox[1],
                comp.bbox[2] - comp.bbox[0],
            ],
            cx,
            cy,
            equivalent_diameter: 2.0 * (a / std::f64::consts::PI).sqrt(),
            elongation,
            orientation_deg,
            min_level: minl[k],
            touches_edge: comp.touches_border,
        });
    }
    // Drops first (largest first), then faint, then edge objects.
    let rank = |k: ObjectKind| match k {
        ObjectKind::Edge => 2,
        ObjectKind::Faint => 1,
        _ => 0,
    };
    let mut order: Vec<usize> = (0..objects.len()).collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (&objects[i], &objects[j]);
        rank(a.kind)
            .cmp(&rank(b.kind))
            .then(b.area.cmp(&a.area))
            .then(a.cy.total_cmp(&b.cy))
            .then(a.cx.total_cmp(&b.cx))
    });
    let mut number_of_comp = vec![0u32; n];
    for (pos, &i) in order.iter().enumerate() {
        number_of_comp[comp_of[i]] = pos as u32 + 1;
    }
    let mut objects: Vec<FrameObject> = order.iter().map(|&i| objects[i].clone()).collect();
    let main = objects.iter().position(|o| o.kind == ObjectKind::Drop);
    // (Objects are sorted, so the first drop is the largest.)
    if let Some(mi) = main {
        let main_area = objects[mi].area as f64;
        for (i, o) in objects.iter_mut().enumerate() {
            if o.kind != ObjectKind::Drop {
                continue;
            }
            // The largest drop is the main drop even when a ligament is attached to it.
            o.kind = if i == mi {
                ObjectKind::MainDrop
            } else if o.elongation > opts.ligament_elongation {
                ObjectKind::Ligament
            } else if (o.area as f64) < opts.satellite_fraction * main_area {
                ObjectKind::Satellite
            } else {
                ObjectKind::Drop
            };
        }
    }
    for (i, o) in objects.iter_mut().enumerate() {
        o.number = i + 1;
    }
    // Edge-object mask and the flight direction.
    let edge_labels: Vec<u32> = comps
        .iter()
        .enumerate()
        .filter(|(_, c)| c.touches_border && c.area >= opts.min_area_px.max(1))
        .map(|(k, _)| k as u32 + 1)
        .collect();
    let largest_edge = comps
        .iter()
        .enumerate()
        .filter(|(_, c)| c.touches_border)
        .max_by_key(|(_, c)| c.area)
        .map(|(k, _)| k as u32 + 1);
    let edge_mask = labels.mapv(|l| l > 0 && edge_labels.contains(&l));
    let numbered = labels.mapv(|l| {
        if l == 0 {
            0
        } else {
            number_of_comp[(l - 1) as usize]
        }
    });
    let (mut flight_deg, mut flight_from) = (None, "unknown".to_string());
    if let Some(m) = main.map(|i| &objects[i]) {
        if let Some(le) = largest_edge {
            let mut best = (f64::INFINITY, 0.0, 0.0);
            for ((r, c), &l) in labels.indexed_iter() {
                if l == le {
                    let d = (c as f64 - m.cx).powi(2) + (r as f64 - m.cy).powi(2);
                    if d < best.0 {
                        best = (d, c as f64, r as f64);
                    }
                }
            }
            if best.0.is_finite() {
                flight_deg = Some((m.cy - best.2).atan2(m.cx - best.1).to_degrees());
                flight_from = "from the nozzle's tip (the edge object nearest to the main drop) \
                               toward the main drop"
                    .into();
            }
        } else {
            let trail: Vec<&FrameObject> = objects
                .iter()
                .filter(|o| matches!(o.kind, ObjectKind::Satellite | ObjectKind::Ligament))
                .collect();
            if !trail.is_empty() {
                let (sx, sy) = trail
                    .iter()
                    .fold((0.0, 0.0), |(a, b), o| (a + o.cx, b + o.cy));
                let (tx, ty) = (sx / trail.len() as f64, sy / trail.len() as f64);
                flight_deg = Some((m.cy - ty).atan2(m.cx - tx).to_degrees());
                flight_from = "from the satellites and ligaments toward the main drop".into();
            }
        }
    }
    let mut analysis = FrameAnalysis {
        width: w,
        height: h,
        objects,
        main,
        flight_deg,
        flight_from,
        backlight_median: bmed,
        block,
        nozzle: None,
        edge_mask,
        labels: numbered,
    };
    analysis.nozzle = crate::nozzle::measure_nozzle(img, &analysis)?;
    Ok(analysis)
}

/// The window `[x0, y0, width, height]` of a fit around `object`: each side `2 ×` the
/// object's bounding box along it `+ 32`, rounded up to a multiple of 8, at least `min_side`
/// and at most `max_side` (and the frame); then placed as [`window_around`] places it,
/// unshifted. A frame no larger than the window in both directions is its own window.
pub fn fit_window(
    analysis: &FrameAnalysis,
    object: &FrameObject,
    min_side: usize,
    max_side: usize,
) -> [usize; 4] {
    let [_, _, bw, bh] = object.bbox;
    let side = |b: usize| ((2 * b + 32).div_ceil(8) * 8).clamp(min_side.min(max_side), max_side);
    window_around(analysis, object, side(bw), side(bh), (0, 0))
}

/// How far (px) a window keeps from the frame's edge objects when it can (the backlight is
/// dark next to a nozzle).
pub const EDGE_CLEARANCE_PX: usize = 48;

/// A `width × height` window `[x0, y0, w, h]` (each side at most the frame's) centred on
/// `object`'s bounding box moved by `shift` px, clamped inside the frame, wherever the frame's
/// edge objects fall: the rule by which `dgmn synth --camera` places its drops (the nozzle at
/// its measured distance), and so the default of the dataset test's photo crops. The frame
/// itself when it is no larger than the window.
pub fn window_centred(
    analysis: &FrameAnalysis,
    object: &FrameObject,
    width: usize,
    height: usize,
    shift: (isize, isize),
) -> [usize; 4] {
    let (w, h) = (analysis.width, analysis.height);
    let [bx, by, bw, bh] = object.bbox;
    let (sw, sh) = (width.min(w).max(1), height.min(h).max(1));
    let centre = |b: usize, bl: usize, s: usize, n: usize, d: isize| -> usize {
        let c = b as isize + bl as isize / 2 - s as isize / 2 + d;
        c.clamp(0, (n - s) as isize) as usize
    };
    [
        centre(bx, bw, sw, w, shift.0),
        centre(by, bh, sh, h, shift.1),
        sw,
        sh,
    ]
}

/// [`window_centred`], then moved (by the least shift, in 4-px steps, that keeps the object's
/// box at least 8 px inside where the window is large enough) to hold as few pixels of the
/// frame's edge objects as it can: the rule by which fits are placed (a nozzle in the window
/// would bias the fitted backlight), and photo crops when asked
/// (`dgmn_measure`'s `CropPlacement::ClearOfNozzle`).
pub fn window_around(
    analysis: &FrameAnalysis,
    object: &FrameObject,
    width: usize,
    height: usize,
    shift: (isize, isize),
) -> [usize; 4] {
    let (w, h) = (analysis.width, analysis.height);
    let [bx, by, bw, bh] = object.bbox;
    let [x0, y0, sw, sh] = window_centred(analysis, object, width, height, shift);
    if sw == w && sh == h {
        return [0, 0, w, h];
    }
    let (x0, y0) = (x0 as isize, y0 as isize);
    // Summed-area table of the edge mask.
    let em = &analysis.edge_mask;
    let mut sat = vec![0u32; (h + 1) * (w + 1)];
    if em.dim() == (h, w) {
        for r in 0..h {
            let mut row = 0u32;
            for c in 0..w {
                row += u32::from(em[[r, c]]);
                sat[(r + 1) * (w + 1) + c + 1] = sat[r * (w + 1) + c + 1] + row;
            }
        }
    }
    // Edge-object pixels within the window grown by `EDGE_CLEARANCE_PX` on every side: the
    // backlight falls steeply next to the nozzle, and a window that only grazes it is dark
    // along that side.
    let count = |x: usize, y: usize| -> u32 {
        let (x0, y0) = (
            x.saturating_sub(EDGE_CLEARANCE_PX),
            y.saturating_sub(EDGE_CLEARANCE_PX),
        );
        let (x1, y1) = (
            (x + sw + EDGE_CLEARANCE_PX).min(w),
            (y + sh + EDGE_CLEARANCE_PX).min(h),
        );
        sat[y1 * (w + 1) + x1] + sat[y0 * (w + 1) + x0]
            - sat[y0 * (w + 1) + x1]
            - sat[y1 * (w + 1) + x0]
    };
    if count(x0 as usize, y0 as usize) == 0 {
        return [x0 as usize, y0 as usize, sw, sh];
    }
    let margin = 8isize;
    let lo_x = (bx as isize + bw as isize + margin - sw as isize).max(0);
    let hi_x = (bx as isize - margin).min((w - sw) as isize);
    let lo_y = (by as isize + bh as isize + margin - sh as isize).max(0);
    let hi_y = (by as isize - margin).min((h - sh) as isize);
    let mut best = (u32::MAX, isize::MAX, x0, y0);
    let xs: Vec<isize> = if lo_x <= hi_x {
        (lo_x..=hi_x)
            .step_by(4)
            .chain([x0.clamp(lo_x, hi_x)])
            .collect()
    } else {
        vec![x0]
    };
    let ys: Vec<isize> = if lo_y <= hi_y {
        (lo_y..=hi_y)
            .step_by(4)
            .chain([y0.clamp(lo_y, hi_y)])
            .collect()
    } else {
        vec![y0]
    };
    for &x in &xs {
        for &y in &ys {
            let n = count(x as usize, y as usize);
            let moved = (x - x0).abs() + (y - y0).abs();
            if (n, moved) < (best.0, best.1) {
                best = (n, moved, x, y);
            }
        }
    }
    [best.2 as usize, best.3 as usize, sw, sh]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_filters_fill_a_dark_spot() {
        let mut img = Array2::from_elem((20, 20), 1.0f32);
        img[[10, 10]] = 0.0;
        let c = square_filter(&square_filter(&img, 2, true), 2, false);
        assert_eq!(c[[10, 10]], 1.0);
        let e = square_filter(&img, 1, false);
        assert_eq!(e[[9, 11]], 0.0);
        assert_eq!(e[[8, 10]], 1.0);
    }
}
