//! Sharp scenes of a camera: drop bodies and ligaments in the camera's backlight, with the
//! camera's bright spot and rim ring — the ideal images a camera model draws (no photograph
//! pixels).
//!
//! A [`SharpScene`] is `I(x) = B(x) · τ(x)`:
//!
//! * `B` a smooth backlight ([`BacklightSpec`]: a level times a polynomial in pixel offsets
//!   from an origin, usually the main drop's centre);
//! * `τ` the transmission: inside a body `τ_d`, raised in each drop body by the camera's bright
//!   spot ([`crate::spot::SpotModel`]) and, near the outline, by the inner rim's excess at
//!   the distance inside it ([`SharpScene::inner_rim`]); outside, 1 plus the rim ring's
//!   excess at the distance to the outline ([`SharpScene::rim`]); blended over the outline by
//!   the coverage
//!   `clamp(0.5 − d, 0, 1)` of the signed distance `d` (as [`crate::render_ideal`] does).
//!
//! Bodies are ellipses (drops and satellites; their distance is the first-order
//! `(ρ − 1)/|∇ρ|`, accurate within a small fraction of a pixel near the outline) and chains of
//! round cones (ligaments and necks; exact distances). The image is walked in 8 × 8 tiles: a
//! tile that lies, by a conservative bound (`|d| ≥ min(a, b) · |ρ − 1|` for an ellipse, exact
//! for cones), wholly outside the bodies beyond the rim's reach is backlight only; no other
//! shortcut is taken.

use crate::backlight::{self, monomials};
use crate::linalg;
use crate::render::Prim;
use crate::spot::{Ellipse, SpotModel};
use crate::{DropletError, Result};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// A backlight `B(x, y) = level · Σ c_k u^p v^q` with `u = (x − ox)/100`, `v = (y − oy)/100`
/// (monomials of [`monomials`]; `c_0 = 1` for a field that is `level` at the origin).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BacklightSpec {
    /// The level at the origin.
    pub level: f32,
    /// The origin `(x, y)`, px.
    pub origin: (f64, f64),
    /// Total degree of the polynomial (0–4).
    pub degree: u8,
    /// Coefficients in the order of [`monomials`]`(degree)`.
    pub coefficients: Vec<f64>,
}

impl BacklightSpec {
    /// A flat backlight.
    pub fn flat(level: f32) -> Self {
        Self {
            level,
            origin: (0.0, 0.0),
            degree: 0,
            coefficients: vec![1.0],
        }
    }

    /// `B` at `(x, y)`.
    pub fn at(&self, x: f64, y: f64, mons: &[(u32, u32)]) -> f32 {
        let (u, v) = ((x - self.origin.0) / 100.0, (y - self.origin.1) / 100.0);
        let mut s = 0.0;
        for (&(p, q), &c) in mons.iter().zip(&self.coefficients) {
            s += c * u.powi(p as i32) * v.powi(q as i32);
        }
        (f64::from(self.level) * s) as f32
    }

    /// Check the degree and the coefficient count.
    ///
    /// # Errors
    /// A degree above 4, a coefficient count other than the degree's, non-finite values.
    pub fn validate(&self) -> Result<()> {
        let bad = |detail: String| {
            Err(DropletError::InvalidParameter {
                name: "backlight",
                detail,
            })
        };
        if self.degree > 4 {
            return bad(format!("degree {} (at most 4)", self.degree));
        }
        let n = monomials(self.degree).len();
        if self.coefficients.len() != n {
            return bad(format!(
                "{} coefficients for degree {} (needs {n})",
                self.coefficients.len(),
                self.degree
            ));
        }
        if !(self.level.is_finite() && self.level > 0.0 && self.level <= 1.0)
            || self.coefficients.iter().any(|c| !c.is_finite())
            || !(self.origin.0.is_finite() && self.origin.1.is_finite())
        {
            return bad(format!(
                "level {} must be in (0, 1] and every value finite",
                self.level
            ));
        }
        Ok(())
    }

    /// The polynomial of total degree `degree` (0–4) about `origin` closest, in least squares
    /// over every 4th pixel, to `field` (a fitted backlight on its own grid), normalised to its
    /// value at the origin (`level`), evaluated as the field's own polynomial would be.
    ///
    /// # Errors
    /// An empty field, a degree above 4, a field that is not positive at the origin.
    pub fn from_field(field: &Array2<f32>, origin: (f64, f64), degree: u8) -> Result<Self> {
        let (h, w) = field.dim();
        if h == 0 || w == 0 {
            return Err(DropletError::EmptyImage { rows: h, cols: w });
        }
        if degree > 4 {
            return Err(DropletError::InvalidParameter {
                name: "backlight",
                detail: format!("degree {degree} (at most 4)"),
            });
        }
        let mons = monomials(degree);
        let n = mons.len();
        let mut ata = vec![vec![0.0; n]; n];
        let mut atb = vec![0.0; n];
        let mut phi = vec![0.0; n];
        for r in (0..h).step_by(4) {
            for c in (0..w).step_by(4) {
                let (u, v) = ((c as f64 - origin.0) / 100.0, (r as f64 - origin.1) / 100.0);
                for (k, &(p, q)) in mons.iter().enumerate() {
                    phi[k] = u.powi(p as i32) * v.powi(q as i32);
                }
                let y = f64::from(field[[r, c]]);
                for a in 0..n {
                    atb[a] += phi[a] * y;
                    for b in 0..n {
                        ata[a][b] += phi[a] * phi[b];
                    }
                }
            }
        }
        let coef = linalg::solve(ata, atb, backlight::SINGULAR).ok_or_else(|| {
            DropletError::InvalidParameter {
                name: "backlight",
                detail: "the field is too small for its degree".into(),
            }
        })?;
        let level = coef[0];
        if !(level.is_finite() && level > 0.0) {
            return Err(DropletError::InvalidParameter {
                name: "backlight",
                detail: format!("the field is {level} at its origin"),
            });
        }
        Ok(BacklightSpec {
            level: (level as f32).min(1.0),
            origin,
            degree,
            coefficients: coef.iter().map(|c| c / level).collect(),
        })
    }

    /// The polynomial of the same field about another origin (a change of variables, exact for
    /// a polynomial): fitted by least squares to the field on a grid around the new origin.
    pub fn moved_to(&self, origin: (f64, f64)) -> BacklightSpec {
        if self.degree == 0 {
            return BacklightSpec {
                origin,
                ..self.clone()
            };
        }
        let mons = monomials(self.degree);
        let n = mons.len();
        let mut ata = vec![vec![0.0; n]; n];
        let mut atb = vec![0.0; n];
        let level = f64::from(self.level);
        for i in -4..=4 {
            for j in -4..=4 {
                let (x, y) = (
                    origin.0 + 50.0 * f64::from(i),
                    origin.1 + 50.0 * f64::from(j),
                );
                let b = f64::from(self.at(x, y, &mons)) / level;
                let (u, v) = (f64::from(i) * 0.5, f64::from(j) * 0.5);
                let phi: Vec<f64> = mons
                    .iter()
                    .map(|&(p, q)| u.powi(p as i32) * v.powi(q as i32))
                    .collect();
                for a in 0..n {
                    atb[a] += phi[a] * b;
                    for c in 0..n {
                        ata[a][c] += phi[a] * phi[c];
                    }
                }
            }
        }
        let coefficients = linalg::solve(ata, atb, backlight::SINGULAR)
            .unwrap_or_else(|| self.coefficients.clone());
        BacklightSpec {
            level: self.level,
            origin,
            degree: self.degree,
            coefficients,
        }
    }
}

/// A body of a sharp scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Body {
    /// A drop or satellite.
    Ellipse {
        /// Its outline.
        ellipse: Ellipse,
        /// Whether the camera's spot is painted in it.
        spot: bool,
    },
    /// A ligament or neck: round cones between consecutive points `(x, y, radius)`.
    Chain {
        /// The points, px.
        points: Vec<(f64, f64, f64)>,
    },
}

/// A sharp scene (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SharpScene {
    /// Rows.
    pub height: usize,
    /// Columns.
    pub width: usize,
    /// The backlight.
    pub backlight: BacklightSpec,
    /// The drops' transmission `τ_d`.
    pub transmission: f32,
    /// The bodies.
    pub bodies: Vec<Body>,
    /// The bright spot of the drop bodies, if the camera shows one.
    pub spot: Option<SpotModel>,
    /// The rim ring: `(distance outside the outline px, excess over the backlight)`, 0 beyond.
    pub rim: Vec<(f32, f32)>,
    /// The inner rim: `(distance inside the outline px, excess transmission over τ_d)`, 0
    /// beyond (the light a drop lets through just inside its outline; empty: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inner_rim: Vec<(f32, f32)>,
    /// The nozzle, if the scene reaches it ([`crate::nozzle`]): it multiplies the backlight and
    /// is not in [`SharpScene::mask`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nozzle: Option<crate::nozzle::Nozzle>,
}

/// An ellipse prepared for many evaluations: its rotation's cosine and sine computed once
/// (the same values, so the same bits, as [`Ellipse::local`] computes per call).
#[derive(Debug, Clone, Copy)]
struct Prepared {
    cx: f64,
    cy: f64,
    cos: f64,
    sin: f64,
    a: f64,
    b: f64,
}

impl Prepared {
    fn new(e: &Ellipse) -> Self {
        let t = e.angle_deg.to_radians();
        Self {
            cx: e.cx,
            cy: e.cy,
            cos: t.cos(),
            sin: t.sin(),
            a: e.a,
            b: e.b,
        }
    }

    /// [`Ellipse::local`].
    #[inline]
    fn local(&self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.cx, y - self.cy);
        (
            dx * self.cos + dy * self.sin,
            -dx * self.sin + dy * self.cos,
        )
    }

    /// [`Ellipse::rho`].
    #[inline]
    fn rho(&self, x: f64, y: f64) -> f64 {
        let (u, v) = self.local(x, y);
        ((u / self.a.max(1e-9)).powi(2) + (v / self.b.max(1e-9)).powi(2)).sqrt()
    }

    /// The conservative distance bound `min(a, b)·(ρ − 1)` (1-Lipschitz, and never above the
    /// first-order distance where ρ > 1) and the first-order distance `(ρ − 1)/|∇ρ|`.
    #[inline]
    fn distance(&self, x: f64, y: f64) -> (f64, f64) {
        let (u, v) = self.local(x, y);
        let (a, b) = (self.a.max(1e-6), self.b.max(1e-6));
        let rho = ((u / a).powi(2) + (v / b).powi(2)).sqrt();
        let bound = b.min(a) * (rho - 1.0);
        if rho < 1e-9 {
            return (bound, -b.min(a));
        }
        let g = ((u / (a * a)).powi(2) + (v / (b * b)).powi(2)).sqrt() / rho;
        (bound, (rho - 1.0) / g.max(1e-12))
    }
}

/// The backlight polynomial on the pixel grid: the powers of each column's and each row's
/// offset computed once (with `powi`, as [`BacklightSpec::at`] does, so every value keeps its
/// bits), the sum per pixel in the same order.
struct BacklightGrid {
    level: f64,
    width: usize,
    /// Per monomial k and column x: `c_k · u(x)^p_k`.
    cols: Vec<f64>,
    /// Per row y and monomial k: `v(y)^q_k`.
    rows: Vec<f64>,
    n: usize,
}

impl BacklightGrid {
    fn new(spec: &BacklightSpec, mons: &[(u32, u32)], h: usize, w: usize) -> Self {
        let n = mons.len().min(spec.coefficients.len());
        let mut cols = vec![0.0; n * w];
        let mut rows = vec![0.0; h * n];
        for x in 0..w {
            let u = (x as f64 - spec.origin.0) / 100.0;
            for (k, (&(p, _), &c)) in mons.iter().zip(&spec.coefficients).enumerate() {
                cols[x * n + k] = c * u.powi(p as i32);
            }
        }
        for y in 0..h {
            let v = (y as f64 - spec.origin.1) / 100.0;
            for (k, &(_, q)) in mons.iter().take(n).enumerate() {
                rows[y * n + k] = v.powi(q as i32);
            }
        }
        Self {
            level: f64::from(spec.level),
            width: w,
            cols,
            rows,
            n,
        }
    }

    /// `B` at pixel `(y, x)`, equal to `spec.at(x, y, mons)`.
    #[inline]
    fn at(&self, y: usize, x: usize) -> f32 {
        debug_assert!(x < self.width);
        let (c, r) = (
            &self.cols[x * self.n..(x + 1) * self.n],
            &self.rows[y * self.n..(y + 1) * self.n],
        );
        let mut s = 0.0;
        for (a, b) in c.iter().zip(r) {
            s += a * b;
        }
        (self.level * s) as f32
    }
}

/// A rim table's value at distance `d` (px): linear between its points, 0 outside them (the
/// reading of [`SharpScene::rim`] and [`SharpScene::inner_rim`]).
pub fn rim_at(rim: &[(f32, f32)], d: f32) -> f32 {
    if rim.is_empty() || d < rim[0].0 || d > rim[rim.len() - 1].0 {
        return 0.0;
    }
    let i = rim
        .partition_point(|&(x, _)| x <= d)
        .clamp(1, rim.len() - 1);
    let ((x0, y0), (x1, y1)) = (rim[i - 1], rim[i]);
    if x1 <= x0 {
        y0
    } else {
        y0 + (y1 - y0) * (d - x0) / (x1 - x0)
    }
}

impl SharpScene {
    /// Check every part.
    ///
    /// # Errors
    /// An empty or too large size, an invalid backlight or spot, a transmission outside
    /// `[0, 1]`, bodies with non-finite or non-positive sizes.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, detail: String| {
            Err(DropletError::InvalidParameter { name, detail })
        };
        if self.height == 0
            || self.width == 0
            || self.height > crate::spec::MAX_SIDE
            || self.width > crate::spec::MAX_SIDE
        {
            return bad(
                "scene size",
                format!(
                    "{}×{} (1 to {} per side)",
                    self.height,
                    self.width,
                    crate::spec::MAX_SIDE
                ),
            );
        }
        self.backlight.validate()?;
        if let Some(s) = &self.spot {
            s.validate()?;
        }
        if !(self.transmission.is_finite() && (0.0..=1.0).contains(&self.transmission)) {
            return bad(
                "transmission",
                format!("{} (must be in [0, 1])", self.transmission),
            );
        }
        for (i, b) in self.bodies.iter().enumerate() {
            let ok = match b {
                Body::Ellipse { ellipse: e, .. } => {
                    [e.cx, e.cy, e.a, e.b, e.angle_deg]
                        .iter()
                        .all(|v| v.is_finite())
                        && e.a > 0.0
                        && e.b > 0.0
                }
                Body::Chain { points } => {
                    !points.is_empty()
                        && points.iter().all(|p| {
                            p.0.is_finite() && p.1.is_finite() && p.2.is_finite() && p.2 > 0.0
                        })
                }
            };
            if !ok {
                return bad(
                    "body",
                    format!("body {i} has a non-finite or non-positive size"),
                );
            }
        }
        if let Some(n) = &self.nozzle {
            n.validate()?;
        }
        for (name, rim) in [("rim", &self.rim), ("inner rim", &self.inner_rim)] {
            if rim.iter().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
                return bad(name, "a non-finite value".into());
            }
            if rim.windows(2).any(|w| w[1].0 <= w[0].0) {
                return bad(name, "its distances must increase".into());
            }
        }
        Ok(())
    }

    /// Render into `out` (`height × width`), values clamped to `[0, 1]`.
    ///
    /// # Errors
    /// As [`SharpScene::validate`]; a buffer of another shape.
    pub fn render_into(&self, out: &mut Array2<f32>) -> Result<()> {
        self.render_impl(out, true, 1.0)
    }

    /// Render the light that reaches the sensor into `out`: the scene of
    /// [`SharpScene::render_into`] without its clip at 1 (values `≥ 0`). A saturated spot is
    /// brighter than the sensor can record, and a camera blurs that light before its sensor
    /// clips it: degrading this image, then clipping, gives the photograph's wide clipped core,
    /// where degrading the clipped image lowers the core's edges below the clip. Equal to
    /// `render_into` wherever that is below 1.
    ///
    /// # Errors
    /// As [`SharpScene::render_into`].
    pub fn render_radiance_into(&self, out: &mut Array2<f32>) -> Result<()> {
        self.render_impl(out, true, f32::INFINITY)
    }

    fn render_impl(&self, out: &mut Array2<f32>, tiles: bool, max: f32) -> Result<()> {
        self.validate()?;
        if out.dim() != (self.height, self.width) {
            return Err(DropletError::ShapeMismatch {
                got: out.dim(),
                expected: (self.height, self.width),
            });
        }
        let mons = monomials(self.backlight.degree);
        let ellipses: Vec<(Prepared, Option<Prepared>)> = self
            .bodies
            .iter()
            .filter_map(|b| match b {
                Body::Ellipse { ellipse, spot } => Some((
                    Prepared::new(ellipse),
                    match (&self.spot, spot) {
                        (Some(m), true) => Some(Prepared::new(&m.ellipse_in(ellipse))),
                        _ => None,
                    },
                )),
                Body::Chain { .. } => None,
            })
            .collect();
        let cones: Vec<Prim> = self
            .bodies
            .iter()
            .flat_map(|b| match b {
                Body::Chain { points } if points.len() == 1 => {
                    let p = points[0];
                    vec![Prim::Disc {
                        x: p.0,
                        y: p.1,
                        r: p.2,
                    }]
                }
                Body::Chain { points } => points
                    .windows(2)
                    .map(|w| Prim::cone(w[0].0, w[0].1, w[0].2, w[1].0, w[1].1, w[1].2))
                    .collect(),
                Body::Ellipse { .. } => Vec::new(),
            })
            .collect();
        let reach = self.rim.last().map_or(0.0, |p| f64::from(p.0)) + 1.0;
        let tau_d = self.transmission;
        let (h, w) = (self.height, self.width);
        let backlight = BacklightGrid::new(&self.backlight, &mons, h, w);
        let nozzle = self.nozzle.as_ref().map(crate::nozzle::Nozzle::prepared);
        const T: usize = 8;
        let tile_r = (T as f64) * std::f64::consts::FRAC_1_SQRT_2;
        // A body farther than this from a tile's centre (by its 1-Lipschitz lower bound) is
        // farther than the rim's reach from every pixel of the tile, where it changes nothing:
        // coverage 0, rim 0, no spot (so leaving it out keeps every bit).
        let cut = tile_r + reach + 0.5;
        let mut near_e: Vec<usize> = Vec::with_capacity(ellipses.len());
        let mut near_c: Vec<usize> = Vec::with_capacity(cones.len());
        for ty in (0..h).step_by(T) {
            for tx in (0..w).step_by(T) {
                let (cy, cx) = (
                    (ty as f64 + (T.min(h - ty) as f64 - 1.0) / 2.0),
                    (tx as f64 + (T.min(w - tx) as f64 - 1.0) / 2.0),
                );
                near_e.clear();
                near_c.clear();
                for (i, (e, _)) in ellipses.iter().enumerate() {
                    if !tiles || e.distance(cx, cy).0 <= cut {
                        near_e.push(i);
                    }
                }
                for (i, c) in cones.iter().enumerate() {
                    if !tiles || c.sdf(cx, cy) <= cut {
                        near_c.push(i);
                    }
                }
                let outside = near_e.is_empty() && near_c.is_empty();
                for y in ty..(ty + T).min(h) {
                    for x in tx..(tx + T).min(w) {
                        let (fx, fy) = (x as f64, y as f64);
                        let b = match &nozzle {
                            Some(n) => backlight.at(y, x) * n.at(fx, fy),
                            None => backlight.at(y, x),
                        };
                        if outside {
                            out[[y, x]] = b.clamp(0.0, max);
                            continue;
                        }
                        let mut d = f64::INFINITY;
                        let mut inside_tau = tau_d;
                        for &i in &near_e {
                            let (e, spot) = &ellipses[i];
                            let (_, de) = e.distance(fx, fy);
                            d = d.min(de);
                            if de < 0.5
                                && let (Some(m), Some(se)) = (&self.spot, spot)
                                && se.rho(fx, fy) < 3.0
                            {
                                inside_tau = inside_tau.max(m.transmission_by(
                                    se.b,
                                    |x, y| se.rho(x, y),
                                    tau_d,
                                    fx,
                                    fy,
                                ));
                            }
                        }
                        for &i in &near_c {
                            d = d.min(cones[i].sdf(fx, fy));
                        }
                        let cov = (0.5 - d).clamp(0.0, 1.0) as f32;
                        let inside_tau = inside_tau + rim_at(&self.inner_rim, (-d) as f32);
                        let outside_tau = 1.0 + rim_at(&self.rim, d as f32);
                        let tau = outside_tau * (1.0 - cov) + inside_tau * cov;
                        out[[y, x]] = (b * tau).clamp(0.0, max);
                    }
                }
            }
        }
        Ok(())
    }

    /// Render a new image.
    ///
    /// # Errors
    /// As [`SharpScene::render_into`].
    pub fn render(&self) -> Result<Array2<f32>> {
        let mut out = Array2::zeros((self.height, self.width));
        self.render_into(&mut out)?;
        Ok(out)
    }

    /// The nozzle's side of its boundary (where its light is below half the open field's):
    /// pixels whose segmentation label is undefined, as a real frame's truth leaves the
    /// nozzle out (an object touching the frame's edge is "don't care"). All false without a
    /// nozzle.
    pub fn nozzle_mask(&self) -> Array2<bool> {
        match &self.nozzle {
            None => Array2::from_elem((self.height, self.width), false),
            Some(n) => {
                let (s, c) = n.normal_deg.to_radians().sin_cos();
                Array2::from_shape_fn((self.height, self.width), |(y, x)| {
                    (x as f64 - n.x) * c + (y as f64 - n.y) * s <= 0.0
                })
            }
        }
    }

    /// The drop mask (coverage ≥ ½) of the scene.
    pub fn mask(&self) -> Array2<bool> {
        let ellipses: Vec<Prepared> = self
            .bodies
            .iter()
            .filter_map(|b| match b {
                Body::Ellipse { ellipse, .. } => Some(Prepared::new(ellipse)),
                Body::Chain { .. } => None,
            })
            .collect();
        let cones: Vec<Prim> =
            self.bodies
                .iter()
                .flat_map(|b| match b {
                    Body::Chain { points } => {
                        points
                            .windows(2)
                            .map(|w| Prim::cone(w[0].0, w[0].1, w[0].2, w[1].0, w[1].1, w[1].2))
                            .chain(points.first().filter(|_| points.len() == 1).map(|p| {
                                Prim::Disc {
                                    x: p.0,
                                    y: p.1,
                                    r: p.2,
                                }
                            }))
                            .collect()
                    }
                    Body::Ellipse { .. } => Vec::new(),
                })
                .collect();
        Array2::from_shape_fn((self.height, self.width), |(y, x)| {
            let (fx, fy) = (x as f64, y as f64);
            ellipses.iter().any(|e| e.distance(fx, fy).1 <= 0.0)
                || cones.iter().any(|c| c.sdf(fx, fy) <= 0.0)
        })
    }
}

/// A leftover piece of a mask is a ligament when it reaches this far (px) from the drop
/// bodies; closer pieces are the crescents between a drop's outline and its fitted ellipse.
pub const LIGAMENT_REACH_PX: f32 = 6.0;

/// A body found in a mask, and whether it touches the mask's border (cut by the frame).
#[derive(Debug, Clone, PartialEq)]
pub struct FoundBody {
    /// The body.
    pub body: Body,
    /// Pixels of the mask it stands for.
    pub area: usize,
    /// Whether those pixels touch the border.
    pub touches_border: bool,
}

/// Describe a drop mask by bodies: the drop bodies of [`crate::drop_bodies`] as ellipses
/// (largest first), then what is left of the mask (ligaments, necks) as chains of round cones
/// along each leftover piece's principal axis, one point every 2 px with the piece's half
/// width there; leftover pieces that stay within [`LIGAMENT_REACH_PX`] of the bodies are part
/// of a drop's outline, not ligaments, and are dropped. Pieces under `min_area` pixels are
/// dropped. `spot` marks the ellipses whose
/// pieces hold at least two pixels of `spot_pixels`, if given.
pub fn describe_mask(
    mask: &Array2<bool>,
    min_area: usize,
    spot_pixels: Option<&Array2<bool>>,
) -> Vec<FoundBody> {
    let (h, w) = mask.dim();
    let touches = |m: &Array2<bool>| -> bool {
        (0..w).any(|c| m[[0, c]] || m[[h - 1, c]]) || (0..h).any(|r| m[[r, 0]] || m[[r, w - 1]])
    };
    let mut out = Vec::new();
    let mut covered = Array2::from_elem((h, w), false);
    for (e, piece) in crate::spot::drop_bodies(mask, min_area) {
        let area = piece.iter().filter(|v| **v).count();
        let spot = spot_pixels.is_some_and(|sp| {
            ndarray::Zip::from(&piece)
                .and(sp)
                .fold(0usize, |n, &a, &b| n + usize::from(a && b))
                >= 2
        });
        ndarray::Zip::from(&mut covered)
            .and(&piece)
            .for_each(|c, &p| *c |= p);
        out.push(FoundBody {
            body: Body::Ellipse { ellipse: e, spot },
            area,
            touches_border: touches(&piece),
        });
    }
    let grown = crate::morph::dilate(&covered, 1);
    let rest = ndarray::Zip::from(mask)
        .and(&grown)
        .map_collect(|&m, &g| m && !g);
    let (labels, comps) = crate::morph::components(&rest);
    // How far each leftover pixel is from the bodies: a ligament reaches away from them, the
    // crescent between a drop's outline and its fitted ellipse does not.
    let from_bodies = crate::morph::distance_to(&covered);
    for (k, comp) in comps.iter().enumerate() {
        if comp.area < min_area.max(10) / 2 {
            continue;
        }
        let lab = k as u32 + 1;
        let piece = labels.mapv(|l| l == lab);
        let reach = piece
            .iter()
            .zip(from_bodies.iter())
            .filter(|(p, _)| **p)
            .map(|(_, d)| *d)
            .fold(0f32, f32::max);
        if !covered.iter().any(|c| *c) || reach >= LIGAMENT_REACH_PX {
            // a ligament (or a mask with no drop body at all)
        } else {
            continue;
        }
        let Some(e) = Ellipse::of_mask(&piece) else {
            continue;
        };
        let t = e.angle_deg.to_radians();
        let (ux, uy) = (t.cos(), t.sin());
        // Cross-sections in 1-px bins of the coordinate along the axis.
        let mut sec: std::collections::BTreeMap<i64, (f64, f64)> =
            std::collections::BTreeMap::new();
        for ((r, c), &m) in piece.indexed_iter() {
            if !m {
                continue;
            }
            let (dx, dy) = (c as f64 - e.cx, r as f64 - e.cy);
            let along = dx * ux + dy * uy;
            let across = -dx * uy + dy * ux;
            let bin = along.round() as i64;
            let ent = sec.entry(bin).or_insert((f64::INFINITY, f64::NEG_INFINITY));
            ent.0 = ent.0.min(across);
            ent.1 = ent.1.max(across);
        }
        let bins: Vec<(i64, (f64, f64))> = sec.into_iter().collect();
        let mut points = Vec::new();
        let n = bins.len();
        for (i, &(bin, (lo, hi))) in bins.iter().enumerate() {
            if i % 2 != 0 && i + 1 != n {
                continue;
            }
            // Reach one pixel beyond the ends, into the bodies the piece joins.
            let along = bin as f64
                + if i == 0 {
                    -1.0
                } else if i + 1 == n {
                    1.0
                } else {
                    0.0
                };
            let mid = 0.5 * (lo + hi);
            let radius = (0.5 * (hi - lo + 1.0)).max(0.5);
            points.push((
                e.cx + along * ux - mid * uy,
                e.cy + along * uy + mid * ux,
                radius,
            ));
        }
        if points.is_empty() {
            continue;
        }
        out.push(FoundBody {
            body: Body::Chain { points },
            area: comp.area,
            touches_border: comp.touches_border,
        });
    }
    out
}

#[cfg(test)]
mod tests;
