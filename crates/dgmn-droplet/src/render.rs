//! Rendering of generated droplet silhouettes.
//!
//! Anti-aliasing: each pixel's dark coverage is `clamp(0.5 − d, 0, 1)`, where `d` is the signed
//! distance (px, negative inside) from the pixel centre to the silhouette's outline. This is the
//! exact area coverage of a pixel by a straight edge parallel to a pixel side and a close
//! approximation otherwise (error below 0.07 at 45°); the edge ramp spans exactly one pixel, so
//! the ideal is sharp but not jagged, and the summed coverage of a disc equals its geometric area
//! to within half a pixel (tested).

use ndarray::Array2;

use crate::spec::{DropletSpec, Shape, satellite_offset};
use crate::{DropletError, Result};

/// A primitive of the silhouette, in image coordinates.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Prim {
    Disc {
        x: f64,
        y: f64,
        r: f64,
    },
    /// Tapered capsule from `(x, y)` (radius `r1`) along unit `(ax, ay)` for length `h` (radius `r2`).
    RoundCone {
        x: f64,
        y: f64,
        ax: f64,
        ay: f64,
        r1: f64,
        r2: f64,
        h: f64,
        a: f64,
        b: f64,
    },
}

impl Prim {
    /// The round cone (tapered capsule) from `(x0, y0)` with radius `r0` to `(x1, y1)` with
    /// radius `r1`; a disc when one end's disc holds the other's.
    pub(crate) fn cone(x0: f64, y0: f64, r0: f64, x1: f64, y1: f64, r1: f64) -> Prim {
        let (dx, dy) = (x1 - x0, y1 - y0);
        let h = (dx * dx + dy * dy).sqrt();
        let b = if h > 0.0 { (r0 - r1) / h } else { 2.0 };
        if b.abs() >= 1.0 {
            return if r0 >= r1 {
                Prim::Disc {
                    x: x0,
                    y: y0,
                    r: r0,
                }
            } else {
                Prim::Disc {
                    x: x1,
                    y: y1,
                    r: r1,
                }
            };
        }
        Prim::RoundCone {
            x: x0,
            y: y0,
            ax: dx / h,
            ay: dy / h,
            r1: r0,
            r2: r1,
            h,
            a: (1.0 - b * b).sqrt(),
            b,
        }
    }

    #[inline]
    pub(crate) fn sdf(&self, px: f64, py: f64) -> f64 {
        match *self {
            Prim::Disc { x, y, r } => ((px - x).powi(2) + (py - y).powi(2)).sqrt() - r,
            Prim::RoundCone {
                x,
                y,
                ax,
                ay,
                r1,
                r2,
                h,
                a,
                b,
            } => {
                // Exact SDF of the 2-D "uneven capsule" (I. Quilez), in the cone's frame:
                // q.0 lateral distance (≥ 0), q.1 distance along the axis.
                let dx = px - x;
                let dy = py - y;
                let along = dx * ax + dy * ay;
                let lat = (-dx * ay + dy * ax).abs();
                let k = -b * lat + a * along;
                if k < 0.0 {
                    (lat * lat + along * along).sqrt() - r1
                } else if k > a * h {
                    (lat * lat + (along - h).powi(2)).sqrt() - r2
                } else {
                    lat * a + along * b - r1
                }
            }
        }
    }

    /// Bounding box (xmin, ymin, xmax, ymax).
    pub(crate) fn bbox(&self) -> (f64, f64, f64, f64) {
        match *self {
            Prim::Disc { x, y, r } => (x - r, y - r, x + r, y + r),
            Prim::RoundCone {
                x,
                y,
                ax,
                ay,
                r1,
                r2,
                h,
                ..
            } => {
                let (ex, ey) = (x + ax * h, y + ay * h);
                (
                    (x - r1).min(ex - r2),
                    (y - r1).min(ey - r2),
                    (x + r1).max(ex + r2),
                    (y + r1).max(ey + r2),
                )
            }
        }
    }
}

fn primitives(spec: &DropletSpec) -> Vec<Prim> {
    let r = 0.5 * spec.diameter;
    let (ux, uy) = spec.direction();
    let mut prims = vec![Prim::Disc {
        x: spec.cx,
        y: spec.cy,
        r,
    }];
    if spec.shape == Shape::Tail {
        let r1 = 0.5 * spec.tail_width * spec.diameter;
        let r2 = r1 * spec.tail_tip_ratio;
        let h = r + spec.tail_length * spec.diameter;
        let b = (r1 - r2) / h;
        if b.abs() < 1.0 {
            prims.push(Prim::RoundCone {
                x: spec.cx,
                y: spec.cy,
                ax: -ux,
                ay: -uy,
                r1,
                r2,
                h,
                a: (1.0 - b * b).sqrt(),
                b,
            });
        }
    }
    for s in &spec.satellites {
        let (dx, dy) = satellite_offset(ux, uy, s);
        prims.push(Prim::Disc {
            x: spec.cx + dx,
            y: spec.cy + dy,
            r: 0.5 * s.diameter,
        });
    }
    prims
}

/// The per-pixel loop over the whole bounding box that `render_ideal_into`'s tiles stand in
/// for (tests compare the two bit for bit).
#[cfg(test)]
fn render_ideal_reference(spec: &DropletSpec) -> Array2<f32> {
    let mut out = Array2::from_elem((spec.height, spec.width), spec.background);
    let prims = primitives(spec);
    let (bg, dk) = (spec.background, spec.droplet);
    for row in 0..spec.height {
        for col in 0..spec.width {
            let (x, y) = (col as f64, row as f64);
            let d = prims.iter().fold(f64::INFINITY, |d, p| d.min(p.sdf(x, y)));
            let cov = coverage(d);
            if cov <= 0.0 {
                continue;
            }
            let mut v = bg + (dk - bg) * cov;
            if let Some(s) = spec.spot {
                let sp = Prim::Disc {
                    x: spec.cx,
                    y: spec.cy,
                    r: 0.5 * s.diameter_ratio * spec.diameter,
                };
                v += (s.level - dk) * coverage(sp.sdf(x, y));
            }
            out[[row, col]] = v;
        }
    }
    out
}

#[inline]
fn coverage(d: f64) -> f32 {
    (0.5 - d).clamp(0.0, 1.0) as f32
}

/// Render the ideal image of `spec` (validated first).
///
/// # Errors
/// [`DropletError::InvalidParameter`] for an invalid specification (size 0, NaN, non-positive
/// diameter, levels outside `[0, 1]`, …).
pub fn render_ideal(spec: &DropletSpec) -> Result<Array2<f32>> {
    spec.validate()?;
    let mut out = Array2::<f32>::zeros((spec.height, spec.width));
    render_ideal_into(spec, &mut out)?;
    Ok(out)
}

/// Render into an existing buffer of shape `(height, width)` (no allocation of the image).
pub fn render_ideal_into(spec: &DropletSpec, out: &mut Array2<f32>) -> Result<()> {
    spec.validate()?;
    if out.dim() != (spec.height, spec.width) {
        return Err(DropletError::ShapeMismatch {
            got: out.dim(),
            expected: (spec.height, spec.width),
        });
    }
    out.fill(spec.background);
    let prims = primitives(spec);
    let spot = spec.spot.map(|s| {
        (
            Prim::Disc {
                x: spec.cx,
                y: spec.cy,
                r: 0.5 * s.diameter_ratio * spec.diameter,
            },
            s.level,
        )
    });
    // Only pixels within one pixel of the silhouette's bounding box can be covered.
    let mut bb = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for p in &prims {
        let b = p.bbox();
        bb = (bb.0.min(b.0), bb.1.min(b.1), bb.2.max(b.2), bb.3.max(b.3));
    }
    let clampi = |v: f64, n: usize| -> usize { v.max(0.0).min(n as f64) as usize };
    let c0 = clampi((bb.0 - 1.0).floor(), spec.width);
    let c1 = clampi((bb.2 + 2.0).ceil(), spec.width);
    let r0 = clampi((bb.1 - 1.0).floor(), spec.height);
    let r1 = clampi((bb.3 + 2.0).ceil(), spec.height);
    let (bg, dk) = (spec.background, spec.droplet);
    let pixel = |out: &mut Array2<f32>, row: usize, col: usize| {
        let (x, y) = (col as f64, row as f64);
        let mut d = f64::INFINITY;
        for p in &prims {
            d = d.min(p.sdf(x, y));
        }
        let cov = coverage(d);
        if cov <= 0.0 {
            return;
        }
        let mut v = bg + (dk - bg) * cov;
        if let Some((sp, level)) = &spot {
            let cs = coverage(sp.sdf(x, y));
            v += (level - dk) * cs;
        }
        out[[row, col]] = v;
    };
    // Tiles of TILE × TILE pixels. Every SDF here is exact, so it changes by at most the
    // distance moved: where the silhouette's (and the spot's) distance at a tile's centre
    // exceeds half a pixel plus the distance to the tile's farthest pixel centre, every pixel
    // of the tile has coverage exactly 0 or exactly 1, and the tile is skipped or filled with
    // the value the per-pixel loop computes for that coverage (tested bit for bit against it).
    const TILE: usize = 8;
    const EPS: f64 = 1e-6;
    let inside = bg + (dk - bg) * 1.0f32;
    for tr in (r0..r1).step_by(TILE) {
        let re = (tr + TILE).min(r1);
        for tc in (c0..c1).step_by(TILE) {
            let ce = (tc + TILE).min(c1);
            let (yc, xc) = (0.5 * (tr + re - 1) as f64, 0.5 * (tc + ce - 1) as f64);
            let reach = 0.5 * (((re - tr - 1).pow(2) + (ce - tc - 1).pow(2)) as f64).sqrt();
            let margin = 0.5 + reach + EPS;
            let mut d = f64::INFINITY;
            for p in &prims {
                d = d.min(p.sdf(xc, yc));
            }
            if d >= margin {
                continue;
            }
            let fill = if d <= -margin {
                match &spot {
                    None => Some(inside),
                    Some((sp, level)) => {
                        let ds = sp.sdf(xc, yc);
                        if ds >= margin {
                            // The per-pixel loop adds `(level − dk)·0 = ±0`: the same value.
                            Some(inside)
                        } else if ds <= -margin {
                            Some(inside + (level - dk) * 1.0f32)
                        } else {
                            None
                        }
                    }
                }
            } else {
                None
            };
            match fill {
                Some(v) => {
                    for row in tr..re {
                        for col in tc..ce {
                            out[[row, col]] = v;
                        }
                    }
                }
                None => {
                    for row in tr..re {
                        for col in tc..ce {
                            pixel(out, row, col);
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::RandomDropletConfig;

    /// The tiled loop against the per-pixel one: bit for bit, over every shape, with and
    /// without the bright spot, droplets from a few pixels to most of the frame, odd sizes
    /// (partial tiles at the bounding box's edges) and droplets cut by the frame.
    #[test]
    fn tiles_give_the_per_pixel_values_bit_for_bit() {
        let mut checked = 0;
        for (h, w, px_per_um, spot, margin) in [
            (230, 230, 4.0, 0.0, 8.0),
            (230, 230, 4.0, 1.0, 8.0),
            (97, 131, 2.5, 0.5, 2.0),
            (64, 64, 1.0, 1.0, 0.0),
            (301, 199, 7.5, 0.5, 0.0),
        ] {
            let cfg = RandomDropletConfig {
                height: h,
                width: w,
                px_per_um,
                spot_probability: spot,
                margin_px: margin,
                ..RandomDropletConfig::default()
            };
            cfg.validate().unwrap();
            for seed in 0..40u64 {
                let mut spec = DropletSpec::random(seed, seed * 7 + 1, &cfg).unwrap();
                if seed % 4 == 3 {
                    // Cut by the frame: the centre moved near (or past) an edge.
                    spec.cx = [2.5, w as f64 - 1.5, -3.0][(seed / 4) as usize % 3];
                    spec.cy = [h as f64 * 0.5, 0.7, h as f64 + 2.0][(seed / 4) as usize % 3];
                }
                let mut got = Array2::zeros((h, w));
                if render_ideal_into(&spec, &mut got).is_err() {
                    continue;
                }
                let want = render_ideal_reference(&spec);
                for ((ij, g), wv) in got.indexed_iter().zip(want.iter()) {
                    assert_eq!(
                        g.to_bits(),
                        wv.to_bits(),
                        "{h}×{w}, seed {seed}, {:?}, pixel {ij:?}",
                        spec.shape
                    );
                }
                checked += 1;
            }
        }
        assert!(checked >= 190, "only {checked} droplets checked");
    }
}
