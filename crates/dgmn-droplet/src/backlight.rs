//! The backlight of a shadowgraph: a smooth field fitted to the background of a photograph.
//!
//! A backlit droplet photograph is `I(x) = B(x) · τ(x)`: the backlight `B` (an LED behind a
//! diffuser, seen through the optics, so it falls off toward the corners and is rarely
//! centred) times the scene's transmission `τ` (1 in the background, near 0 in the droplet).
//! [`fit_backlight`] estimates `B` from background pixels as a low-order 2-D polynomial by
//! least squares with iterative σ-clipping (pixels beyond 2.5 robust σ of the current fit are
//! dropped, 5 rounds): the clipping removes the dark tails of blurred edges and bright rings that
//! a distance margin alone leaves in. A polynomial is smooth by construction and extrapolates
//! under the droplet with bounded curvature, which a local smoother cannot do across a hole the
//! size of the droplet.

use crate::linalg::{self, Pivot};
use crate::{DropletError, Result};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// How the background of an ideal image derived from a photograph is painted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Backlight {
    /// One level everywhere: the median of the background (the paper's ideal).
    Flat,
    /// A 2-D polynomial of total degree `degree` (1–4) fitted to the background.
    Polynomial {
        /// Total degree (2 = six coefficients: a tilt and a vignette).
        degree: u8,
    },
}

impl Default for Backlight {
    fn default() -> Self {
        Backlight::Polynomial { degree: 2 }
    }
}

impl std::str::FromStr for Backlight {
    type Err = DropletError;
    /// `flat`, or `poly1` … `poly4` (`poly` = `poly2`).
    fn from_str(s: &str) -> Result<Self> {
        let t = s.trim().to_ascii_lowercase();
        let b = match t.as_str() {
            "flat" => Backlight::Flat,
            "poly" => Backlight::Polynomial { degree: 2 },
            _ => match t.strip_prefix("poly").and_then(|d| d.parse::<u8>().ok()) {
                Some(degree) => Backlight::Polynomial { degree },
                None => {
                    return Err(DropletError::InvalidParameter {
                        name: "backlight",
                        detail: format!("`{s}` (expected flat, poly1, poly2, poly3 or poly4)"),
                    });
                }
            },
        };
        b.validate()?;
        Ok(b)
    }
}

impl std::fmt::Display for Backlight {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Backlight::Flat => f.write_str("flat"),
            Backlight::Polynomial { degree } => write!(f, "poly{degree}"),
        }
    }
}

impl Backlight {
    /// Check the degree.
    ///
    /// # Errors
    /// A polynomial degree outside 1–4.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Backlight::Flat => Ok(()),
            Backlight::Polynomial { degree } if (1..=4).contains(&degree) => Ok(()),
            Backlight::Polynomial { degree } => Err(DropletError::InvalidParameter {
                name: "backlight.degree",
                detail: format!("{degree} (must be 1 to 4)"),
            }),
        }
    }
}

/// A fitted backlight field.
#[derive(Debug, Clone, PartialEq)]
pub struct BacklightField {
    /// `B(x)` on the image grid.
    pub field: Array2<f32>,
    /// Polynomial coefficients in the monomial order of [`monomials`] over the normalised
    /// coordinates `u = (col − cx)/(w/2)`, `v = (row − cy)/(h/2)` (empty for a flat field).
    pub coefficients: Vec<f64>,
    /// Robust σ of the background residual (noise plus what the polynomial does not follow).
    pub residual_sigma: f64,
    /// Background pixels used in the last round.
    pub samples: usize,
    /// The degree actually fitted (lower than asked when the background is too small).
    pub degree: u8,
}

impl BacklightField {
    /// `max B / min B − 1` over the frame: how uneven the backlight is.
    pub fn unevenness(&self) -> f64 {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in &self.field {
            lo = lo.min(f64::from(v));
            hi = hi.max(f64::from(v));
        }
        if lo > 0.0 {
            hi / lo - 1.0
        } else {
            f64::INFINITY
        }
    }
}

/// The exponents `(p, q)` of the monomials `u^p v^q` of total degree `<= degree`, in a fixed
/// order (constant first).
pub fn monomials(degree: u8) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for t in 0..=u32::from(degree) {
        for q in 0..=t {
            out.push((t - q, q));
        }
    }
    out
}

/// The singularity test of the backlight fits' normal equations ([`linalg::solve`]).
pub(crate) const SINGULAR: Pivot = Pivot::Absolute(1e-12);

fn median_abs_dev(mut r: Vec<f64>) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    r.iter_mut().for_each(|v| *v = v.abs());
    let mid = r.len() / 2;
    let (_, m, _) = r.select_nth_unstable_by(mid, f64::total_cmp);
    1.4826 * *m
}

/// Fit the backlight of `img` to the pixels where `background` is true.
///
/// A flat backlight is the median of those pixels. A polynomial needs at least 20 samples per
/// coefficient; with fewer the degree is lowered (down to flat) and [`BacklightField::degree`]
/// says so.
///
/// # Errors
/// [`DropletError::NoDroplet`] when no background pixel is given, shape mismatches.
pub fn fit_backlight(
    img: &Array2<f32>,
    background: &Array2<bool>,
    model: Backlight,
) -> Result<BacklightField> {
    model.validate()?;
    if img.dim() != background.dim() {
        return Err(DropletError::ShapeMismatch {
            got: background.dim(),
            expected: img.dim(),
        });
    }
    let (h, w) = img.dim();
    let pts: Vec<(usize, usize)> = ndarray::indices((h, w))
        .into_iter()
        .filter(|&(r, c)| background[[r, c]])
        .collect();
    if pts.is_empty() {
        return Err(DropletError::NoDroplet(
            "no background pixel is left around the droplet to measure the backlight".into(),
        ));
    }
    let flat = |pts: &[(usize, usize)]| -> BacklightField {
        let mut v: Vec<f32> = pts.iter().map(|&(r, c)| img[[r, c]]).collect();
        let level = crate::morph::median(v.clone()).unwrap_or(0.0);
        v.iter_mut().for_each(|x| *x -= level);
        let sigma = median_abs_dev(v.iter().map(|&x| f64::from(x)).collect());
        BacklightField {
            field: Array2::from_elem((h, w), level),
            coefficients: Vec::new(),
            residual_sigma: sigma,
            samples: pts.len(),
            degree: 0,
        }
    };
    let mut degree = match model {
        Backlight::Flat => return Ok(flat(&pts)),
        Backlight::Polynomial { degree } => degree,
    };
    while degree > 0 && pts.len() < 20 * monomials(degree).len() {
        degree -= 1;
    }
    if degree == 0 {
        return Ok(flat(&pts));
    }
    let mons = monomials(degree);
    let (cy, cx) = (0.5 * (h as f64 - 1.0), 0.5 * (w as f64 - 1.0));
    let (sy, sx) = ((0.5 * h as f64).max(1.0), (0.5 * w as f64).max(1.0));
    // The basis u^p·v^q of each monomial: the powers of each column's u and each row's v
    // computed once, each basis value their product (the same bits as computing it per point).
    let n = mons.len();
    let upow: Vec<f64> = (0..w)
        .flat_map(|c| {
            let u = (c as f64 - cx) / sx;
            mons.iter().map(move |&(p, _)| u.powi(p as i32))
        })
        .collect();
    let vpow: Vec<f64> = (0..h)
        .flat_map(|r| {
            let v = (r as f64 - cy) / sy;
            mons.iter().map(move |&(_, q)| v.powi(q as i32))
        })
        .collect();
    let basis = |r: usize, c: usize, out: &mut [f64]| {
        let (us, vs) = (&upow[c * n..(c + 1) * n], &vpow[r * n..(r + 1) * n]);
        for ((o, &u), &v) in out.iter_mut().zip(us).zip(vs) {
            *o = u * v;
        }
    };
    let mut phis = vec![0.0; pts.len() * n];
    for (&(r, c), phi) in pts.iter().zip(phis.chunks_exact_mut(n)) {
        basis(r, c, phi);
    }
    let ys: Vec<f64> = pts.iter().map(|&(r, c)| f64::from(img[[r, c]])).collect();
    let mut phi = vec![0.0; n];
    let mut keep = vec![true; pts.len()];
    let mut coef = vec![0.0; n];
    let mut sigma = 0.0;
    let mut used = pts.len();
    for _round in 0..6 {
        // The normal equations over the kept points, in point order; the upper triangle only
        // (a product is the same either way round, so the mirrored sums are the same bits).
        let mut ata = vec![vec![0.0; n]; n];
        let mut atb = vec![0.0; n];
        for ((ph, &y), &k) in phis.chunks_exact(n).zip(&ys).zip(&keep) {
            if !k {
                continue;
            }
            for i in 0..n {
                atb[i] += ph[i] * y;
                let row = &mut ata[i];
                for j in i..n {
                    row[j] += ph[i] * ph[j];
                }
            }
        }
        for i in 0..n {
            for j in 0..i {
                ata[i][j] = ata[j][i];
            }
        }
        let Some(x) = linalg::solve(ata, atb, SINGULAR) else {
            return Ok(flat(&pts));
        };
        coef = x;
        let resid: Vec<f64> = phis
            .chunks_exact(n)
            .zip(&ys)
            .map(|(ph, &y)| y - ph.iter().zip(&coef).map(|(a, b)| a * b).sum::<f64>())
            .collect();
        let kept_resid: Vec<f64> = resid
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(r, _)| *r)
            .collect();
        sigma = median_abs_dev(kept_resid);
        let limit = 2.5 * sigma.max(1e-6);
        let new_keep: Vec<bool> = resid.iter().map(|r| r.abs() <= limit).collect();
        let count = new_keep.iter().filter(|k| **k).count();
        if new_keep == keep || count < 20 * n {
            break;
        }
        keep = new_keep;
        used = count;
    }
    let mut field = Array2::<f32>::zeros((h, w));
    for ((r, c), v) in field.indexed_iter_mut() {
        basis(r, c, &mut phi);
        *v = phi.iter().zip(&coef).map(|(a, b)| a * b).sum::<f64>() as f32;
    }
    Ok(BacklightField {
        field,
        coefficients: coef,
        residual_sigma: sigma,
        samples: used,
        degree,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monomial_counts() {
        assert_eq!(monomials(1).len(), 3);
        assert_eq!(monomials(2).len(), 6);
        assert_eq!(monomials(3).len(), 10);
    }

    /// A tilted, vignetted field is recovered through a hole and despite outliers.
    #[test]
    fn recovers_a_quadratic_field_around_a_hole() {
        let (h, w) = (80, 100);
        let truth = Array2::from_shape_fn((h, w), |(r, c)| {
            let (u, v) = ((c as f64 - 49.5) / 50.0, (r as f64 - 39.5) / 40.0);
            (0.6 + 0.05 * u - 0.03 * v - 0.04 * (u * u + v * v)) as f32
        });
        let mut img = truth.clone();
        let mut bg = Array2::from_elem((h, w), true);
        for r in 20..60 {
            for c in 30..70 {
                img[[r, c]] = 0.05;
                bg[[r, c]] = false;
            }
        }
        // Dark outliers (a blurred tail) next to the hole, still marked background.
        for r in 18..20 {
            for c in 30..70 {
                img[[r, c]] -= 0.2;
            }
        }
        let f = fit_backlight(&img, &bg, Backlight::Polynomial { degree: 2 }).unwrap();
        assert_eq!(f.degree, 2);
        let err = (&f.field - &truth)
            .mapv(f32::abs)
            .fold(0f32, |a, &b| a.max(b));
        assert!(err < 1e-4, "max error {err}");
        let flat = fit_backlight(&img, &bg, Backlight::Flat).unwrap();
        assert!(flat.coefficients.is_empty());
        assert!(fit_backlight(&img, &bg, Backlight::Polynomial { degree: 9 }).is_err());
    }

    #[test]
    fn few_samples_lower_the_degree() {
        let img = Array2::from_elem((10, 10), 0.5f32);
        let mut bg = Array2::from_elem((10, 10), false);
        for c in 0..10 {
            bg[[0, c]] = true;
            bg[[9, c]] = true;
        }
        let f = fit_backlight(&img, &bg, Backlight::Polynomial { degree: 3 }).unwrap();
        assert!(f.degree < 3);
        assert!((f.field[[5, 5]] - 0.5).abs() < 1e-6);
        let none = Array2::from_elem((10, 10), false);
        assert!(fit_backlight(&img, &none, Backlight::Flat).is_err());
    }
}
