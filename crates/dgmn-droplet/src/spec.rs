//! Droplet specifications.

use serde::{Deserialize, Serialize};

use crate::{DropletError, Result};

/// Largest image side accepted (guards against absurd allocations).
pub(crate) const MAX_SIDE: usize = 16_384;

/// The silhouette family of a generated droplet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A round main drop only.
    Round,
    /// A round main drop with a tapered tail pointing opposite the flight direction.
    Tail,
    /// A round main drop followed by one or more small satellite drops.
    Satellites,
}

impl Shape {
    /// All shapes, in declaration order.
    pub const ALL: [Shape; 3] = [Shape::Round, Shape::Tail, Shape::Satellites];

    /// The lowercase name (`round`, `tail`, `satellites`), as parsed by `FromStr`.
    pub fn name(self) -> &'static str {
        match self {
            Shape::Round => "round",
            Shape::Tail => "tail",
            Shape::Satellites => "satellites",
        }
    }
}

impl std::fmt::Display for Shape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Shape {
    type Err = DropletError;
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "round" => Ok(Shape::Round),
            "tail" => Ok(Shape::Tail),
            "satellites" | "satellite" => Ok(Shape::Satellites),
            other => Err(DropletError::InvalidParameter {
                name: "shape",
                detail: format!("unknown shape {other:?} (expected round, tail or satellites)"),
            }),
        }
    }
}

/// A satellite drop, placed in the droplet's flight frame so that it follows the main drop when
/// the centre or the angle change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Satellite {
    /// Distance (px) from the main drop's centre to the satellite's centre, measured backwards
    /// (opposite the flight direction).
    pub behind: f64,
    /// Sideways offset (px) perpendicular to the flight direction (positive = to the left of the
    /// flight direction in image coordinates, i.e. along `(−sin θ, cos θ)`).
    pub lateral: f64,
    /// Diameter (px).
    pub diameter: f64,
}

/// The bright central spot of a backlit transparent drop (light focused through the drop).
/// Real photographs have one; the DGMN ideal has none by default (the paper's ideal image is a
/// flat silhouette).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BrightSpot {
    /// Spot diameter as a fraction of the main drop's diameter (0 < ratio < 1).
    pub diameter_ratio: f64,
    /// Gray level of the spot, in `[0, 1]`.
    pub level: f32,
}

/// Everything that defines a generated ideal droplet image.
///
/// Geometry in pixels; the centre `(cx, cy)` is in pixel coordinates (`x` = column, `y` = row,
/// pixel centres at integers). The main drop is a disc; [`Shape::Tail`] adds a tapered tail (a
/// "round cone": a disc of radius `tail_width·D/2` at the drop's centre swept to a disc of radius
/// `tail_tip_ratio` times that at the tail tip, `tail_length·D` behind the drop's rear edge);
/// satellites are discs. The silhouette is the union of these parts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DropletSpec {
    /// Image height (rows).
    pub height: usize,
    /// Image width (columns).
    pub width: usize,
    /// Silhouette family (decides whether the tail is drawn).
    pub shape: Shape,
    /// Diameter `D` of the main drop (px).
    pub diameter: f64,
    /// Centre column `x` of the main drop (px).
    pub cx: f64,
    /// Centre row `y` of the main drop (px).
    pub cy: f64,
    /// Flight direction θ in degrees (0° = +x, 90° = +y, downward). The tail and satellites lie
    /// behind the drop, at θ + 180°.
    pub angle_deg: f64,
    /// Tail length beyond the main drop's rear edge, as a multiple of `D` ([`Shape::Tail`] only).
    pub tail_length: f64,
    /// Tail width at its root, as a fraction of `D` (0 < w ≤ 1; [`Shape::Tail`] only).
    pub tail_width: f64,
    /// Tail tip radius as a fraction of the root radius (0 ≤ r ≤ 1; [`Shape::Tail`] only).
    pub tail_tip_ratio: f64,
    /// Satellite drops (drawn for any shape; [`DropletSpec::new`] adds some for
    /// [`Shape::Satellites`]).
    pub satellites: Vec<Satellite>,
    /// Background gray level (bright; e.g. 0.85–0.95).
    pub background: f32,
    /// Droplet gray level (dark; e.g. 0.05–0.2).
    pub droplet: f32,
    /// Optional bright central spot inside the main drop (default none).
    pub spot: Option<BrightSpot>,
}

impl DropletSpec {
    /// A droplet of the given shape and main diameter in a `height × width` image, flying
    /// downward (θ = 90°, the paper's orientation), background 0.9, droplet 0.1, no spot, with
    /// the default tail (length 1.0·D, width 0.3·D, tip 0.25) and, for [`Shape::Satellites`],
    /// two satellites (0.35·D and 0.25·D) on the axis behind; the whole silhouette centred in
    /// the image (see [`DropletSpec::centered`]).
    pub fn new(shape: Shape, height: usize, width: usize, diameter: f64) -> DropletSpec {
        let satellites = if shape == Shape::Satellites {
            let (d1, d2) = (0.35 * diameter, 0.25 * diameter);
            let b1 = 0.5 * diameter + 0.35 * diameter + 0.5 * d1;
            let b2 = b1 + 0.5 * d1 + 0.3 * diameter + 0.5 * d2;
            vec![
                Satellite {
                    behind: b1,
                    lateral: 0.0,
                    diameter: d1,
                },
                Satellite {
                    behind: b2,
                    lateral: 0.0,
                    diameter: d2,
                },
            ]
        } else {
            vec![]
        };
        DropletSpec {
            height,
            width,
            shape,
            diameter,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
            angle_deg: 90.0,
            tail_length: 1.0,
            tail_width: 0.3,
            tail_tip_ratio: 0.25,
            satellites,
            background: 0.9,
            droplet: 0.1,
            spot: None,
        }
        .centered()
    }

    /// The same droplet moved so that the bounding box of its whole silhouette (main drop,
    /// tail, satellites) is centred in the image.
    pub fn centered(mut self) -> DropletSpec {
        let (x0, y0, x1, y1) = self.relative_bbox();
        self.cx = (self.width as f64 - 1.0) / 2.0 - 0.5 * (x0 + x1);
        self.cy = (self.height as f64 - 1.0) / 2.0 - 0.5 * (y0 + y1);
        self
    }

    /// Unit flight direction `(ux, uy)`.
    pub fn direction(&self) -> (f64, f64) {
        let t = self.angle_deg.to_radians();
        (t.cos(), t.sin())
    }

    /// Bounding box `(xmin, ymin, xmax, ymax)` of the silhouette relative to the main centre.
    pub fn relative_bbox(&self) -> (f64, f64, f64, f64) {
        let r = 0.5 * self.diameter;
        let mut bb = (-r, -r, r, r);
        let mut add = |x: f64, y: f64, rad: f64| {
            bb.0 = bb.0.min(x - rad);
            bb.1 = bb.1.min(y - rad);
            bb.2 = bb.2.max(x + rad);
            bb.3 = bb.3.max(y + rad);
        };
        let (ux, uy) = self.direction();
        if self.shape == Shape::Tail {
            let tip = r + self.tail_length * self.diameter;
            let rt = 0.5 * self.tail_width * self.diameter * self.tail_tip_ratio;
            add(-ux * tip, -uy * tip, rt);
        }
        for s in &self.satellites {
            let (x, y) = satellite_offset(ux, uy, s);
            add(x, y, 0.5 * s.diameter);
        }
        bb
    }

    /// Check every field; [`render_ideal`](crate::render_ideal) calls this.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, detail: String| {
            Err(DropletError::InvalidParameter { name, detail })
        };
        if self.height == 0 || self.width == 0 {
            return bad(
                "image size",
                format!("{}×{} (must be at least 1×1)", self.height, self.width),
            );
        }
        if self.height > MAX_SIDE || self.width > MAX_SIDE {
            return bad(
                "image size",
                format!(
                    "{}×{} (largest side allowed {MAX_SIDE})",
                    self.height, self.width
                ),
            );
        }
        let finite_pos = |name: &'static str, v: f64| -> Result<()> {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("{v} (must be a positive finite number)"));
            }
            Ok(())
        };
        let finite = |name: &'static str, v: f64| -> Result<()> {
            if !v.is_finite() {
                return bad(name, format!("{v} (must be finite)"));
            }
            Ok(())
        };
        finite_pos("diameter", self.diameter)?;
        finite("centre x", self.cx)?;
        finite("centre y", self.cy)?;
        finite("angle", self.angle_deg)?;
        if self.shape == Shape::Tail {
            if !(self.tail_length.is_finite() && self.tail_length >= 0.0) {
                return bad("tail length", format!("{} (must be ≥ 0)", self.tail_length));
            }
            if !(self.tail_width.is_finite() && self.tail_width > 0.0 && self.tail_width <= 1.0) {
                return bad(
                    "tail width",
                    format!("{} (must be in (0, 1])", self.tail_width),
                );
            }
            if !(self.tail_tip_ratio.is_finite() && (0.0..=1.0).contains(&self.tail_tip_ratio)) {
                return bad(
                    "tail tip ratio",
                    format!("{} (must be in [0, 1])", self.tail_tip_ratio),
                );
            }
        }
        for (i, s) in self.satellites.iter().enumerate() {
            if !(s.diameter.is_finite() && s.diameter > 0.0) {
                return bad(
                    "satellite diameter",
                    format!("satellite {i}: {} (must be positive)", s.diameter),
                );
            }
            if !(s.behind.is_finite() && s.lateral.is_finite()) {
                return bad(
                    "satellite position",
                    format!(
                        "satellite {i}: ({}, {}) (must be finite)",
                        s.behind, s.lateral
                    ),
                );
            }
        }
        for (name, v) in [
            ("background level", self.background),
            ("droplet level", self.droplet),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(name, format!("{v} (must be in [0, 1])"));
            }
        }
        if let Some(sp) = &self.spot {
            if !(sp.diameter_ratio.is_finite()
                && sp.diameter_ratio > 0.0
                && sp.diameter_ratio < 1.0)
            {
                return bad(
                    "spot diameter ratio",
                    format!("{} (must be in (0, 1))", sp.diameter_ratio),
                );
            }
            if !(sp.level.is_finite() && (0.0..=1.0).contains(&sp.level)) {
                return bad("spot level", format!("{} (must be in [0, 1])", sp.level));
            }
        }
        Ok(())
    }

    /// The equivalent-area diameter (px) of the main drop alone (`D`), and the silhouette's
    /// total dark area in px² computed analytically for [`Shape::Round`] with non-overlapping
    /// satellites (used by tests): `π/4 (D² + Σ dᵢ²)`.
    pub fn disc_area(&self) -> f64 {
        std::f64::consts::FRAC_PI_4
            * (self.diameter.powi(2)
                + self
                    .satellites
                    .iter()
                    .map(|s| s.diameter.powi(2))
                    .sum::<f64>())
    }
}

/// Offset `(x, y)` of a satellite's centre from the main centre for flight direction `(ux, uy)`.
pub(crate) fn satellite_offset(ux: f64, uy: f64, s: &Satellite) -> (f64, f64) {
    // behind along −u, lateral along the left normal n = (−uy, ux).
    (
        -ux * s.behind - uy * s.lateral,
        -uy * s.behind + ux * s.lateral,
    )
}
