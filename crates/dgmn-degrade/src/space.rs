//! The normalised search box `(0, 100)^d` and its mapping to
//! [`DgmnParams`].

use crate::error::{DegradeError, Result};
use crate::model::Model;
use crate::params::{DgmnParams, PARAM_NAMES, ParamRanges};
use dgmn_optim::Bounds;

/// Lower end of every normalised coordinate.
pub const BOX_LO: f64 = 0.0;
/// Upper end of every normalised coordinate.
pub const BOX_HI: f64 = 100.0;

/// The one type owning the mapping between the optimizer's box
/// `[0, 100]^d` and physical parameters, for one model and ranges.
///
/// * Dimensions: `na, kd, ks, gk, gs` (5, M1 and M3), plus `kv, theta`
///   (7, M2 and DGMN), in Table 3 order.
/// * Continuous parameters map linearly: `v = lo + (hi − lo) · x / 100`.
/// * Odd kernel sizes (`kd`, `gk`): the box is cut into `n = (hi − lo)/2 + 1`
///   **equal bins**, bin `b = min(⌊x · n / 100⌋, n − 1)` ↦ `lo + 2b`. So
///   `x = 0` gives `lo`, `x = 100` gives `hi`, and every odd size gets the
///   same share of the box (plain rounding would give the two end sizes
///   half a share each).
/// * [`ParamSpace::encode`] maps sizes to their bin centres, so
///   `decode(encode(p)) == p` exactly for `p` inside the ranges.
/// * For models without motion, decoded `kv` is 0 and `theta` the centre
///   of its range (both unused).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSpace {
    model: Model,
    ranges: ParamRanges,
}

impl ParamSpace {
    /// The space of `model` over `ranges`.
    ///
    /// # Errors
    /// Invalid ranges.
    pub fn new(model: Model, ranges: ParamRanges) -> Result<Self> {
        ranges.validate()?;
        Ok(Self { model, ranges })
    }

    /// The space of `model` over Table 3.
    pub fn table3(model: Model) -> Self {
        Self {
            model,
            ranges: ParamRanges::table3(),
        }
    }

    /// The model.
    pub fn model(&self) -> Model {
        self.model
    }

    /// The ranges.
    pub fn ranges(&self) -> &ParamRanges {
        &self.ranges
    }

    /// Number of normalised coordinates (5 or 7).
    pub fn dim(&self) -> usize {
        if self.model.has_motion() { 7 } else { 5 }
    }

    /// Names of the coordinates, in order.
    pub fn names(&self) -> &'static [&'static str] {
        &PARAM_NAMES[..self.dim()]
    }

    /// The optimizer's box `[0, 100]^dim`.
    pub fn bounds(&self) -> Bounds {
        Bounds::uniform(self.dim(), BOX_LO, BOX_HI).expect("a non-empty box with lo < hi")
    }

    /// The box as `(lo, hi)` pairs.
    pub fn bounds_vec(&self) -> Vec<(f64, f64)> {
        vec![(BOX_LO, BOX_HI); self.dim()]
    }

    /// Normalised coordinates → parameters.
    ///
    /// Coordinates outside `[0, 100]` by at most `1e-9` are clamped.
    ///
    /// # Errors
    /// Wrong length, NaN or a coordinate outside the box.
    pub fn decode(&self, x: &[f64]) -> Result<DgmnParams> {
        if x.len() != self.dim() {
            return Err(DegradeError::Dimension {
                expected: self.dim(),
                got: x.len(),
                model: self.model.to_string(),
            });
        }
        let mut u = [0.0f64; 7];
        for (i, &v) in x.iter().enumerate() {
            if !(BOX_LO - 1e-9..=BOX_HI + 1e-9).contains(&v) {
                return Err(DegradeError::OutsideBox {
                    index: i,
                    name: PARAM_NAMES[i],
                    value: v,
                });
            }
            u[i] = (v.clamp(BOX_LO, BOX_HI) - BOX_LO) / (BOX_HI - BOX_LO);
        }
        let r = &self.ranges;
        let (kv, theta) = if self.model.has_motion() {
            (lin(r.kv, u[5]), lin(r.theta, u[6]))
        } else {
            (0.0, 0.5 * (r.theta[0] + r.theta[1]))
        };
        Ok(DgmnParams {
            na: lin(r.na, u[0]),
            kd: odd_bin(r.kd, u[1]),
            ks: lin(r.ks, u[2]),
            gk: odd_bin(r.gk, u[3]),
            gs: lin(r.gs, u[4]),
            kv,
            theta,
        })
    }

    /// Parameters → normalised coordinates, clamped into the box (values
    /// outside the ranges go to the nearest face; sizes to their bin
    /// centre).
    pub fn encode(&self, p: &DgmnParams) -> Vec<f64> {
        let r = &self.ranges;
        let mut x = vec![
            unlin(r.na, p.na),
            odd_unbin(r.kd, p.kd),
            unlin(r.ks, p.ks),
            odd_unbin(r.gk, p.gk),
            unlin(r.gs, p.gs),
        ];
        if self.model.has_motion() {
            x.push(unlin(r.kv, p.kv));
            x.push(unlin(r.theta, p.theta));
        }
        x.iter_mut()
            .for_each(|v| *v = BOX_LO + (BOX_HI - BOX_LO) * *v);
        x
    }

    /// [`ParamSpace::encode`] that refuses parameters outside the ranges
    /// or invalid ones instead of clamping.
    ///
    /// # Errors
    /// Invalid parameters; parameters outside the ranges.
    pub fn try_encode(&self, p: &DgmnParams) -> Result<Vec<f64>> {
        p.validate()?;
        self.ranges.check(p, self.model)?;
        Ok(self.encode(p))
    }
}

fn lin([lo, hi]: [f64; 2], u: f64) -> f64 {
    lo + (hi - lo) * u
}

fn unlin([lo, hi]: [f64; 2], v: f64) -> f64 {
    if hi > lo {
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.5
    }
}

fn odd_bin([lo, hi]: [usize; 2], u: f64) -> usize {
    let n = (hi - lo) / 2 + 1;
    let b = ((u * n as f64).floor() as usize).min(n - 1);
    lo + 2 * b
}

fn odd_unbin([lo, hi]: [usize; 2], v: usize) -> f64 {
    let n = (hi - lo) / 2 + 1;
    let b = if v <= lo {
        0
    } else {
        (((v - lo) as f64 / 2.0).round() as usize).min(n - 1)
    };
    (b as f64 + 0.5) / n as f64
}
