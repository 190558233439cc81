//! The DGMN parameter vector (Table 3) in physical units, and its ranges.

use crate::error::{DegradeError, Result};
use crate::model::Model;
use serde::{Deserialize, Serialize};

/// Parameter names in Table 3 order (`kv`, `theta` only for models with
/// motion blur).
pub const PARAM_NAMES: [&str; 7] = ["na", "kd", "ks", "gk", "gs", "kv", "theta"];

/// The largest motion length `kv` and Gaussian sigma `gs` (pixels): 4096,
/// the largest image side `dgmn synth` makes; a blur longer or wider than
/// the image only averages it.
pub const MAX_BLUR_PX: f64 = 4096.0;

/// Longest value text quoted in an error message.
const QUOTE_MAX: usize = 40;

/// `text` for an error message, shortened when it is long.
pub(crate) fn quote(text: &str) -> String {
    if text.chars().count() <= QUOTE_MAX {
        text.to_string()
    } else {
        let head: String = text.chars().take(QUOTE_MAX).collect();
        format!("{head}… ({} characters)", text.chars().count())
    }
}

/// One set of DGMN parameters in physical units (Table 3).
///
/// * `na`: lens numerical aperture.
/// * `kd`: diffraction kernel size (odd, pixels).
/// * `ks`: diffraction kernel scale, **µm per kernel pixel** in the object
///   plane (see `dgmn_optics::airy`).
/// * `gk`: Gaussian-mixture kernel size (odd, pixels).
/// * `gs`: Gaussian-mixture central sigma (pixels).
/// * `kv`: motion blur length (pixels, real; 0 = none). Optional in TOML
///   (default 0), ignored by M1 and M3.
/// * `theta`: flight angle (degrees; 0 = +x, 90 = +y/down). Optional in
///   TOML (default 90, the paper's vertical flight), ignored by M1 and M3.
///
/// In TOML: `na = 0.1`, `kd = 51`, … (integers for `kd`, `gk`). Unknown
/// keys are rejected.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DgmnParams {
    /// Lens numerical aperture.
    pub na: f64,
    /// Diffraction kernel size (odd).
    pub kd: usize,
    /// Diffraction kernel scale (µm per kernel pixel).
    pub ks: f64,
    /// Gaussian-mixture kernel size (odd).
    pub gk: usize,
    /// Gaussian-mixture sigma (pixels).
    pub gs: f64,
    /// Motion blur length (pixels).
    #[serde(default)]
    pub kv: f64,
    /// Flight angle (degrees).
    #[serde(default = "default_theta")]
    pub theta: f64,
}

fn default_theta() -> f64 {
    90.0
}

impl Default for DgmnParams {
    /// The centre of Table 3's ranges (odd sizes rounded up).
    fn default() -> Self {
        Self {
            na: 0.0895,
            kd: 71,
            ks: 0.54,
            gk: 71,
            gs: 5.5,
            kv: 42.5,
            theta: 90.0,
        }
    }
}

fn finite(name: &'static str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(DegradeError::InvalidParam {
            name,
            value: v,
            reason: "must be finite".into(),
        })
    }
}

fn positive(name: &'static str, v: f64) -> Result<()> {
    finite(name, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(DegradeError::InvalidParam {
            name,
            value: v,
            reason: "must be > 0".into(),
        })
    }
}

fn odd(name: &'static str, v: usize) -> Result<()> {
    if v % 2 == 1 {
        dgmn_optics::check_kernel_size(name, v)?;
        Ok(())
    } else {
        Err(DegradeError::EvenKernelSize { name, value: v })
    }
}

fn at_most(name: &'static str, v: f64, max: f64, what: &str) -> Result<()> {
    if v > max {
        return Err(DegradeError::InvalidParam {
            name,
            value: v,
            reason: format!("must be <= {max} {what}"),
        });
    }
    Ok(())
}

impl DgmnParams {
    /// Check physical validity (not the ranges): finite values,
    /// `0 < na <= 1` (a dry lens), `ks > 0`, `0 < gs <= 4096`,
    /// `0 <= kv <= 4096` ([`MAX_BLUR_PX`]), odd `kd`, `gk` no larger than
    /// [`dgmn_optics::MAX_KERNEL_SIZE`]. What depends on the wavelength
    /// (the Airy pattern must be resolvable, see
    /// [`dgmn_optics::check_airy_resolved`]) and on the image (kernels at
    /// most about 4 image widths, memory) is checked where those are known,
    /// by the kernels and the [`crate::Renderer`].
    ///
    /// # Errors
    /// The first offending field, by name.
    pub fn validate(&self) -> Result<()> {
        positive("na", self.na)?;
        if self.na > 1.0 {
            return Err(DegradeError::InvalidParam {
                name: "na",
                value: self.na,
                reason: "a lens in air has NA <= 1".into(),
            });
        }
        odd("kd", self.kd)?;
        positive("ks", self.ks)?;
        odd("gk", self.gk)?;
        positive("gs", self.gs)?;
        at_most(
            "gs",
            self.gs,
            MAX_BLUR_PX,
            "pixels (a blur wider than the image)",
        )?;
        finite("kv", self.kv)?;
        if self.kv < 0.0 || self.kv > MAX_BLUR_PX {
            return Err(DegradeError::InvalidParam {
                name: "kv",
                value: self.kv,
                reason: "must be in [0, 4096] pixels".into(),
            });
        }
        finite("theta", self.theta)?;
        Ok(())
    }

    /// Parse TOML and validate.
    ///
    /// # Errors
    /// TOML syntax or type errors (naming the key), unknown keys, and
    /// everything [`DgmnParams::validate`] rejects.
    pub fn from_toml_str(s: &str) -> Result<Self> {
        let p: Self = toml::from_str(s).map_err(|e| DegradeError::Toml(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// TOML text (loadable by [`DgmnParams::from_toml_str`]).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Set one field from text (`"na"`, `"0.1"`): the `--set` overrides.
    ///
    /// # Errors
    /// [`DegradeError::UnknownParam`]; [`DegradeError::BadValue`] for text
    /// that is not a number (an integer for `kd`, `gk`).
    pub fn set(&mut self, name: &str, value: &str) -> Result<()> {
        let v = value.trim();
        let bad = |n: &'static str, expected: &'static str| DegradeError::BadValue {
            name: n,
            text: quote(v),
            expected,
        };
        let float = |n: &'static str| v.parse::<f64>().map_err(|_| bad(n, "a number"));
        let int = |n: &'static str| {
            v.parse::<usize>()
                .map_err(|_| bad(n, "a kernel size (an odd integer, at most 8191)"))
        };
        match name.trim() {
            "na" => self.na = float("na")?,
            "kd" => self.kd = int("kd")?,
            "ks" => self.ks = float("ks")?,
            "gk" => self.gk = int("gk")?,
            "gs" => self.gs = float("gs")?,
            "kv" => self.kv = float("kv")?,
            "theta" => self.theta = float("theta")?,
            other => {
                return Err(DegradeError::UnknownParam { name: quote(other) });
            }
        }
        Ok(())
    }

    /// Apply comma-separated `name=value` overrides, then validate.
    ///
    /// # Errors
    /// What [`parse_overrides`] rejects (malformed items, a parameter given
    /// twice) and everything [`DgmnParams::set`] and
    /// [`DgmnParams::validate`] reject.
    pub fn apply_overrides(&mut self, list: &str) -> Result<()> {
        for (k, v) in parse_overrides(&[list])? {
            self.set(&k, &v)?;
        }
        self.validate()
    }

    /// The value of a field as `f64` by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "na" => self.na,
            "kd" => self.kd as f64,
            "ks" => self.ks,
            "gk" => self.gk as f64,
            "gs" => self.gs,
            "kv" => self.kv,
            "theta" => self.theta,
            _ => return None,
        })
    }

    /// The Airy first-dark-ring radius in pixels, `0.61 λ / (NA · k_s)`:
    /// the identifiable combination of `na` and `ks`.
    pub fn airy_radius_px(&self, wavelength_um: f64) -> f64 {
        dgmn_optics::airy_first_zero_um(self.na, wavelength_um) / self.ks
    }
}

/// Split `name=value` overrides, comma separated, possibly over several
/// lists (several `--set` options), into pairs. Names are trimmed; empty
/// items are skipped.
///
/// # Errors
/// [`DegradeError::BadOverride`] for an item without `=` or with an empty
/// name; [`DegradeError::Duplicate`] when a parameter appears twice.
pub fn parse_overrides<S: AsRef<str>>(lists: &[S]) -> Result<Vec<(String, String)>> {
    let mut out: Vec<(String, String)> = Vec::new();
    for list in lists {
        for item in list.as_ref().split(',').filter(|s| !s.trim().is_empty()) {
            let Some((k, v)) = item.split_once('=') else {
                return Err(DegradeError::BadOverride { item: quote(item) });
            };
            let k = k.trim();
            if k.is_empty() {
                return Err(DegradeError::BadOverride { item: quote(item) });
            }
            if let Some((_, first)) = out.iter().find(|(n, _)| n == k) {
                return Err(DegradeError::Duplicate {
                    name: quote(k),
                    first: quote(first),
                    second: quote(v.trim()),
                });
            }
            out.push((k.to_string(), v.trim().to_string()));
        }
    }
    Ok(out)
}

/// The search ranges of the parameters (Table 3 by default), in physical
/// units. In TOML: `na = [0.028, 0.151]`, `kd = [11, 131]`, …; missing keys
/// keep Table 3's values (so a file may override only `theta`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParamRanges {
    /// Lens NA.
    pub na: [f64; 2],
    /// Diffraction kernel size (odd ends).
    pub kd: [usize; 2],
    /// Diffraction kernel scale (µm per kernel pixel).
    pub ks: [f64; 2],
    /// Gaussian kernel size (odd ends).
    pub gk: [usize; 2],
    /// Gaussian sigma (pixels).
    pub gs: [f64; 2],
    /// Motion length (pixels).
    pub kv: [f64; 2],
    /// Flight angle (degrees).
    pub theta: [f64; 2],
}

impl Default for ParamRanges {
    fn default() -> Self {
        Self::table3()
    }
}

impl ParamRanges {
    /// The paper's Table 3.
    pub fn table3() -> Self {
        Self {
            na: [0.028, 0.151],
            kd: [11, 131],
            ks: [0.08, 1.0],
            gk: [21, 121],
            gs: [1.0, 10.0],
            kv: [35.0, 50.0],
            theta: [80.0, 100.0],
        }
    }

    /// Table 3 with another θ range (the real photos fly horizontally).
    pub fn with_theta(mut self, lo: f64, hi: f64) -> Self {
        self.theta = [lo, hi];
        self
    }

    /// Check the ranges: finite, `lo <= hi`, odd ends for kernel sizes,
    /// physically valid ends (the limits of [`DgmnParams::validate`]).
    ///
    /// # Errors
    /// The first offending field, by name.
    pub fn validate(&self) -> Result<()> {
        let cont: [(&'static str, [f64; 2], bool); 5] = [
            ("na", self.na, true),
            ("ks", self.ks, true),
            ("gs", self.gs, true),
            ("kv", self.kv, false),
            ("theta", self.theta, false),
        ];
        for (name, [lo, hi], pos) in cont {
            if !lo.is_finite() || !hi.is_finite() {
                return Err(DegradeError::InvalidRange {
                    name,
                    lo,
                    hi,
                    reason: "ends must be finite",
                });
            }
            if lo > hi {
                return Err(DegradeError::InvalidRange {
                    name,
                    lo,
                    hi,
                    reason: "lower end above upper end",
                });
            }
            if pos && lo <= 0.0 {
                return Err(DegradeError::InvalidRange {
                    name,
                    lo,
                    hi,
                    reason: "must be > 0",
                });
            }
        }
        if self.gs[1] > MAX_BLUR_PX {
            return Err(DegradeError::InvalidRange {
                name: "gs",
                lo: self.gs[0],
                hi: self.gs[1],
                reason: "must lie in (0, 4096] pixels",
            });
        }
        if self.kv[0] < 0.0 || self.kv[1] > MAX_BLUR_PX {
            return Err(DegradeError::InvalidRange {
                name: "kv",
                lo: self.kv[0],
                hi: self.kv[1],
                reason: "must lie in [0, 4096]",
            });
        }
        if self.na[1] > 1.0 {
            return Err(DegradeError::InvalidRange {
                name: "na",
                lo: self.na[0],
                hi: self.na[1],
                reason: "NA <= 1 for a lens in air",
            });
        }
        for (name, [lo, hi]) in [("kd", self.kd), ("gk", self.gk)] {
            if lo % 2 == 0 || hi % 2 == 0 {
                return Err(DegradeError::InvalidRange {
                    name,
                    lo: lo as f64,
                    hi: hi as f64,
                    reason: "kernel-size ends must be odd",
                });
            }
            if lo > hi {
                return Err(DegradeError::InvalidRange {
                    name,
                    lo: lo as f64,
                    hi: hi as f64,
                    reason: "lower end above upper end",
                });
            }
            if hi > dgmn_optics::MAX_KERNEL_SIZE {
                return Err(DegradeError::InvalidRange {
                    name,
                    lo: lo as f64,
                    hi: hi as f64,
                    reason: "kernel sizes are at most 8191 pixels",
                });
            }
        }
        Ok(())
    }

    /// Parse TOML and validate.
    ///
    /// # Errors
    /// TOML errors, unknown keys, and what [`ParamRanges::validate`]
    /// rejects.
    pub fn from_toml_str(s: &str) -> Result<Self> {
        let r: Self = toml::from_str(s).map_err(|e| DegradeError::Toml(e.to_string()))?;
        r.validate()?;
        Ok(r)
    }

    /// TOML text.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Apply one `NAME=LO:HI` override (e.g. `theta=-10:10`), then validate.
    ///
    /// # Errors
    /// [`DegradeError::InvalidOverride`] for a malformed override, an unknown name, an end
    /// that is not a number or a kernel-size end that is not an odd integer; what
    /// [`ParamRanges::validate`] rejects.
    pub fn apply_set_range(&mut self, spec: &str) -> Result<()> {
        let bad = |reason: String| DegradeError::InvalidOverride {
            spec: spec.to_string(),
            reason,
        };
        let usage = "expected NAME=LO:HI, e.g. theta=-10:10";
        let (name, rest) = spec.split_once('=').ok_or_else(|| bad(usage.into()))?;
        let (lo, hi) = rest.split_once(':').ok_or_else(|| bad(usage.into()))?;
        let num = |t: &str, which: &str| -> Result<f64> {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(format!(
                        "the {which} end `{}` is not a finite number",
                        t.trim()
                    ))
                })
        };
        let (lo, hi) = (num(lo, "lower")?, num(hi, "upper")?);
        let odd = |v: f64, which: &str| -> Result<usize> {
            let r = v.round();
            if (r - v).abs() > 1e-9 || !(1.0..=1e9).contains(&r) || (r as usize) % 2 == 0 {
                return Err(bad(format!(
                    "the {which} end of a kernel size must be an odd integer >= 1, got {v}"
                )));
            }
            Ok(r as usize)
        };
        let mut next = *self;
        match name.trim().to_ascii_lowercase().as_str() {
            "na" => next.na = [lo, hi],
            "kd" => next.kd = [odd(lo, "lower")?, odd(hi, "upper")?],
            "ks" => next.ks = [lo, hi],
            "gk" => next.gk = [odd(lo, "lower")?, odd(hi, "upper")?],
            "gs" => next.gs = [lo, hi],
            "kv" => next.kv = [lo, hi],
            "theta" => next.theta = [lo, hi],
            other => {
                return Err(bad(format!(
                    "unknown parameter `{other}` (expected one of {})",
                    PARAM_NAMES.join(", ")
                )));
            }
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Check that `p` lies in the ranges (motion fields only when the
    /// model has motion blur).
    ///
    /// # Errors
    /// [`DegradeError::OutOfRange`] naming the first field outside.
    pub fn check(&self, p: &DgmnParams, model: Model) -> Result<()> {
        let mut items: Vec<(&'static str, f64, f64, f64)> = vec![
            ("na", p.na, self.na[0], self.na[1]),
            ("kd", p.kd as f64, self.kd[0] as f64, self.kd[1] as f64),
            ("ks", p.ks, self.ks[0], self.ks[1]),
            ("gk", p.gk as f64, self.gk[0] as f64, self.gk[1] as f64),
            ("gs", p.gs, self.gs[0], self.gs[1]),
        ];
        if model.has_motion() {
            items.push(("kv", p.kv, self.kv[0], self.kv[1]));
            items.push(("theta", p.theta, self.theta[0], self.theta[1]));
        }
        for (name, value, lo, hi) in items {
            if !(lo..=hi).contains(&value) {
                return Err(DegradeError::OutOfRange {
                    name,
                    value,
                    lo,
                    hi,
                });
            }
        }
        Ok(())
    }

    /// The smallest ranges containing both `self` and `other`.
    pub fn hull(&self, other: &Self) -> Self {
        let f = |a: [f64; 2], b: [f64; 2]| [a[0].min(b[0]), a[1].max(b[1])];
        let u = |a: [usize; 2], b: [usize; 2]| [a[0].min(b[0]), a[1].max(b[1])];
        Self {
            na: f(self.na, other.na),
            kd: u(self.kd, other.kd),
            ks: f(self.ks, other.ks),
            gk: u(self.gk, other.gk),
            gs: f(self.gs, other.gs),
            kv: f(self.kv, other.kv),
            theta: f(self.theta, other.theta),
        }
    }

    /// The smallest widening of these ranges that contains `p` (kernel
    /// sizes stay odd): for a renderer that must accept parameters from a
    /// file outside Table 3.
    pub fn including(&self, p: &DgmnParams) -> Self {
        let mut r = *self;
        let widen = |a: &mut [f64; 2], v: f64| {
            if v.is_finite() {
                a[0] = a[0].min(v);
                a[1] = a[1].max(v);
            }
        };
        let widen_odd = |a: &mut [usize; 2], v: usize| {
            if v % 2 == 1 {
                a[0] = a[0].min(v);
                a[1] = a[1].max(v);
            }
        };
        widen(&mut r.na, p.na);
        widen_odd(&mut r.kd, p.kd);
        widen(&mut r.ks, p.ks);
        widen_odd(&mut r.gk, p.gk);
        widen(&mut r.gs, p.gs);
        widen(&mut r.kv, p.kv);
        widen(&mut r.theta, p.theta);
        r
    }
}
