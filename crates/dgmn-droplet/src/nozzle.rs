//! The nozzle: the edge object a frame's drops fly from, measured in the frame and drawn in
//! scenes.
//!
//! A droplet camera's frame shows the print head's nozzle at one edge. In the InkJetDroplet
//! frames it is a band 200–310 px wide at the left edge: a dark outer part, the grey face of
//! the nozzle plate, and a soft (out-of-focus) boundary toward the open field, next to which the
//! backlight is dimmer. A network that never saw one during training takes that boundary for a
//! drop. A scene that may reach the nozzle draws it.
//!
//! **Model.** Near the main drop the nozzle's boundary is a straight line across the flight
//! axis (over the few hundred pixels a training window spans). The image there is the
//! backlight times a profile `t(d)` of the signed distance `d` from that line (`d > 0` toward
//! the open field): `t` is the first value of the profile deeper inside, linear between its
//! points, and exactly 1 beyond its last point. The nozzle's own structure along the line (the
//! meniscus, the plate's edges) is not modelled. The profile is measured from the photograph,
//! so it holds the nozzle's defocus and the camera's blur; a scene degraded by the camera blurs
//! it once more (by the in-focus PSF, a few pixels against a boundary tens of pixels wide).
//!
//! **Measurement** ([`measure_nozzle`]). From the main drop's centroid, rays are cast backward
//! along the flight direction at offsets `t` across it (every 2 px within ±[`NOZZLE_SPAN_PX`])
//! until they meet the largest edge object; a line is fitted to the hits (two rounds, keeping
//! those within 6 px of the median and then within 3 px of the first line). The profile is
//! the median over the kept offsets of the image along the line's normal, each offset's samples
//! divided by their own median over the last 32 px (the open field's backlight), from
//! [`NOZZLE_DEPTH_PX`] inside to [`NOZZLE_REACH_PX`] outside; samples on other objects (a
//! satellite near the nozzle) are left out.
//!
//! The nozzle is scenery, not a drop: it is not in [`crate::SharpScene::mask`].

use crate::frame::{FrameAnalysis, ObjectKind};
use crate::morph::{bilinear, median};
use crate::sharp::rim_at;
use crate::{DropletError, Result};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// Half the span across the flight axis (px) over which the nozzle's boundary is measured.
pub const NOZZLE_SPAN_PX: usize = 256;
/// How far inside the nozzle its profile is measured, px.
pub const NOZZLE_DEPTH_PX: usize = 128;
/// How far into the open field its profile is measured, px (the last 32 px are its
/// reference: the backlight).
pub const NOZZLE_REACH_PX: usize = 96;

/// A frame's nozzle relative to its main drop (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NozzleEdge {
    /// The direction of the boundary's normal, degrees (0° along +x, 90° along +y), pointing
    /// from the nozzle into the open field (about the flight direction).
    pub normal_deg: f64,
    /// The distance from the main drop's centroid back to the boundary line, along the normal,
    /// px.
    pub distance_px: f64,
    /// `(d px, transmission)`: `d` from the boundary, positive toward the open field; the
    /// transmission relative to the backlight; increasing `d`, the last value 1.
    pub profile: Vec<(f32, f32)>,
    /// How many offsets across the flight axis the boundary and profile were measured at.
    pub support: usize,
}

/// A nozzle placed in a scene: a point of its boundary line, the normal and the profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Nozzle {
    /// A point of the boundary line, column.
    pub x: f64,
    /// A point of the boundary line, row.
    pub y: f64,
    /// The normal's direction, degrees, pointing into the open field.
    pub normal_deg: f64,
    /// As [`NozzleEdge::profile`].
    pub profile: Vec<(f32, f32)>,
}

fn check_profile(profile: &[(f32, f32)]) -> Result<()> {
    let bad = |detail: String| {
        Err(DropletError::InvalidParameter {
            name: "nozzle profile",
            detail,
        })
    };
    if profile.len() < 2 {
        return bad(format!("{} points (at least 2)", profile.len()));
    }
    if profile
        .iter()
        .any(|p| !(p.0.is_finite() && p.1.is_finite() && (0.0..=2.0).contains(&p.1)))
    {
        return bad("a non-finite distance or a transmission outside [0, 2]".into());
    }
    if profile.windows(2).any(|w| w[1].0 <= w[0].0) {
        return bad("its distances must increase".into());
    }
    Ok(())
}

impl NozzleEdge {
    /// Check every field.
    ///
    /// # Errors
    /// Non-finite values, a negative distance, an invalid profile.
    pub fn validate(&self) -> Result<()> {
        if !(self.normal_deg.is_finite() && self.distance_px.is_finite() && self.distance_px >= 0.0)
        {
            return Err(DropletError::InvalidParameter {
                name: "nozzle",
                detail: format!(
                    "normal {}°, distance {} px (finite, distance ≥ 0)",
                    self.normal_deg, self.distance_px
                ),
            });
        }
        check_profile(&self.profile)
    }

    /// The nozzle of a scene whose main drop is at `(cx, cy)`, the scene turned by `turn_deg`
    /// about it.
    pub fn placed(&self, cx: f64, cy: f64, turn_deg: f64) -> Nozzle {
        let n = self.normal_deg + turn_deg;
        let (s, c) = n.to_radians().sin_cos();
        Nozzle {
            x: cx - self.distance_px * c,
            y: cy - self.distance_px * s,
            normal_deg: n,
            profile: self.profile.clone(),
        }
    }
}

impl Nozzle {
    /// Check every field.
    ///
    /// # Errors
    /// Non-finite values, an invalid profile.
    pub fn validate(&self) -> Result<()> {
        if ![self.x, self.y, self.normal_deg]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(DropletError::InvalidParameter {
                name: "nozzle",
                detail: format!(
                    "point ({}, {}), normal {}° (finite)",
                    self.x, self.y, self.normal_deg
                ),
            });
        }
        check_profile(&self.profile)
    }

    /// The normal's cosine and sine and the line's offset, prepared once per render.
    pub(crate) fn prepared(&self) -> PreparedNozzle<'_> {
        let (s, c) = self.normal_deg.to_radians().sin_cos();
        PreparedNozzle {
            c,
            s,
            off: -(self.x * c + self.y * s),
            profile: &self.profile,
        }
    }

    /// The transmission at pixel centre `(x, y)`.
    pub fn transmission_at(&self, x: f64, y: f64) -> f32 {
        self.prepared().at(x, y)
    }
}

/// A nozzle ready for per-pixel evaluation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PreparedNozzle<'a> {
    c: f64,
    s: f64,
    off: f64,
    profile: &'a [(f32, f32)],
}

impl PreparedNozzle<'_> {
    pub(crate) fn at(&self, x: f64, y: f64) -> f32 {
        let d = (x * self.c + y * self.s + self.off) as f32;
        let p = self.profile;
        let last = p[p.len() - 1];
        if d >= last.0 {
            return 1.0;
        }
        if d <= p[0].0 {
            return p[0].1;
        }
        rim_at(p, d)
    }
}

/// Points `(t, s)`: an offset across the flight axis and the distance back along it.
type Hits = Vec<(f64, f64)>;

/// The points within 3 px of `s = a + b·t` and the line through them, if at least 16 are.
fn refit(pts: &[(f64, f64)], (a, b): (f64, f64)) -> Option<((f64, f64), Hits)> {
    let near: Hits = pts
        .iter()
        .copied()
        .filter(|p| (p.1 - a - b * p.0).abs() <= 3.0)
        .collect();
    (near.len() >= 16).then(|| (line(&near), near))
}

/// Least squares `s = a + b·t`.
fn line(pts: &[(f64, f64)]) -> (f64, f64) {
    let n = pts.len() as f64;
    let (mt, ms) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let (mut stt, mut sts) = (0.0, 0.0);
    for p in pts {
        stt += (p.0 - mt).powi(2);
        sts += (p.0 - mt) * (p.1 - ms);
    }
    let b = if stt > 0.0 { sts / stt } else { 0.0 };
    (ms - b * mt, b)
}

/// Measure the nozzle of a frame (see the module docs): `img` is the frame `analysis` was made
/// of. `None` when the frame has no main drop, no flight direction from an edge object, or no
/// straight boundary over at least 32 px across the flight axis.
///
/// # Errors
/// An image of another size than the analysis.
pub fn measure_nozzle(img: &Array2<f32>, analysis: &FrameAnalysis) -> Result<Option<NozzleEdge>> {
    if img.dim() != (analysis.height, analysis.width) || analysis.labels.dim() != img.dim() {
        return Err(DropletError::ShapeMismatch {
            got: img.dim(),
            expected: (analysis.height, analysis.width),
        });
    }
    let (Some(m), Some(f)) = (analysis.main_drop(), analysis.flight_deg) else {
        return Ok(None);
    };
    let Some(edge) = analysis
        .objects
        .iter()
        .filter(|o| o.kind == ObjectKind::Edge)
        .max_by_key(|o| o.area)
        .map(|o| o.number as u32)
    else {
        return Ok(None);
    };
    let (h, w) = (analysis.height as f64, analysis.width as f64);
    let labels = &analysis.labels;
    let label_at = |x: f64, y: f64| -> Option<u32> {
        let (c, r) = (x.round(), y.round());
        (c >= 0.0 && r >= 0.0 && c < w && r < h).then(|| labels[[r as usize, c as usize]])
    };
    let (us, uc) = f.to_radians().sin_cos();
    let (u, v) = ((uc, us), (-us, uc));
    let max_s = h.hypot(w);
    let mut hits: Vec<(f64, f64)> = Vec::new();
    let span = NOZZLE_SPAN_PX as i64;
    for k in (-span..=span).step_by(2) {
        let t = k as f64;
        let (px, py) = (m.cx + t * v.0, m.cy + t * v.1);
        let mut s = 0.0;
        while s < max_s {
            match label_at(px - s * u.0, py - s * u.1) {
                None => break,
                Some(l) if l == edge => {
                    hits.push((t, s));
                    break;
                }
                Some(_) => {}
            }
            s += 1.0;
        }
    }
    if hits.len() < 16 {
        return Ok(None);
    }
    let s_med = f64::from(median(hits.iter().map(|p| p.1 as f32).collect()).unwrap_or(0.0));
    let near: Vec<(f64, f64)> = hits
        .iter()
        .copied()
        .filter(|p| (p.1 - s_med).abs() <= 6.0)
        .collect();
    if near.len() < 16 {
        return Ok(None);
    }
    let Some(((a, b), kept)) = refit(&hits, line(&near)) else {
        return Ok(None);
    };
    let (din, dout) = (NOZZLE_DEPTH_PX as i64, NOZZLE_REACH_PX as i64);
    let len = (din + dout + 1) as usize;
    // The normalised samples along the normal of the line `s = a + b·t` at each kept offset.
    let rows = |a: f64, b: f64| -> Vec<(f64, Vec<Option<f64>>)> {
        let norm = b.hypot(1.0);
        let n = ((u.0 + b * v.0) / norm, (u.1 + b * v.1) / norm);
        let mut out = Vec::new();
        for &(t, _) in &kept {
            let s = a + b * t;
            let (lx, ly) = (m.cx + t * v.0 - s * u.0, m.cy + t * v.1 - s * u.1);
            let mut row: Vec<Option<f64>> = Vec::with_capacity(len);
            for d in -din..=dout {
                let (x, y) = (lx + d as f64 * n.0, ly + d as f64 * n.1);
                let ok = x >= 0.0
                    && y >= 0.0
                    && x <= w - 1.0
                    && y <= h - 1.0
                    && label_at(x, y).is_some_and(|l| l == 0 || l == edge);
                row.push(ok.then(|| f64::from(bilinear(img, y, x))));
            }
            let reference: Vec<f32> = row[len - 32..]
                .iter()
                .flatten()
                .map(|&v| v as f32)
                .collect();
            if reference.len() < 16 {
                continue;
            }
            let r = f64::from(median(reference).unwrap_or(0.0));
            if r > 1e-6 {
                out.push((t, row.iter().map(|v| v.map(|v| v / r)).collect()));
            }
        }
        out
    };
    // The boundary where the light reaches half the open field's: the frame analysis's object
    // boundary follows its backlight estimate, which a wide nozzle biases. Per offset, the
    // outermost crossing of ½ moves the line; refitted (two rounds, within 3 px).
    let mut line_ab = (a, b);
    for _ in 0..2 {
        let (a0, b0) = line_ab;
        let norm = b0.hypot(1.0);
        let moved: Vec<(f64, f64)> = rows(a0, b0)
            .iter()
            .filter_map(|(t, row)| {
                let i = (0..len - 1)
                    .rev()
                    .find(|&i| row[i].is_some_and(|v| v < 0.5))?;
                let (v0, v1) = (row[i]?, row[i + 1]?);
                let d = (i as i64 - din) as f64 + (0.5 - v0) / (v1 - v0).max(1e-9);
                // The line's point at `t` moved `d` along the normal, in (t, s) coordinates.
                Some((t + d * b0 / norm, a0 + b0 * t - d / norm))
            })
            .collect();
        if moved.len() < 16 {
            return Ok(None);
        }
        let Some((ab, _)) = refit(&moved, line(&moved)) else {
            return Ok(None);
        };
        line_ab = ab;
    }
    let (a, b) = line_ab;
    let norm = b.hypot(1.0);
    // The normal, into the open field: (u + b·v)/‖·‖ (the line runs along v − b·u).
    let n = ((u.0 + b * v.0) / norm, (u.1 + b * v.1) / norm);
    let distance = a / norm;
    let measured = rows(a, b);
    let mut columns: Vec<Vec<f32>> = vec![Vec::new(); len];
    for (_, row) in &measured {
        for (i, v) in row.iter().enumerate() {
            if let Some(v) = v {
                columns[i].push(*v as f32);
            }
        }
    }
    let need = (measured.len() / 2).max(8);
    let mut profile: Vec<(f32, f32)> = Vec::new();
    for (i, c) in columns.into_iter().enumerate() {
        if c.len() < need {
            // Deeper inside the frame's border cuts the profile: keep its open-field part.
            if i < din as usize {
                profile.clear();
                continue;
            }
            break;
        }
        let d = i as i64 - din;
        let t = median(c).unwrap_or(1.0).clamp(0.0, 2.0);
        profile.push((d as f32, t));
    }
    if profile.len() < 48 || profile.last().is_none_or(|p| p.0 < (dout - 1) as f32) {
        return Ok(None);
    }
    if let Some(p) = profile.last_mut() {
        p.1 = 1.0;
    }
    let edge = NozzleEdge {
        normal_deg: n.1.atan2(n.0).to_degrees(),
        distance_px: distance.max(0.0),
        profile,
        support: measured.len(),
    };
    edge.validate()?;
    Ok(Some(edge))
}
