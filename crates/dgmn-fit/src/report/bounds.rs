//! Fitted parameters at an end of their range (`report.json`'s `at_bounds`).

use dgmn_degrade::{DgmnParams, Model, ParamRanges};
use serde::{Deserialize, Serialize};

/// Bounds closer than this fraction of the range's width count as hit.
pub const BOUND_TOLERANCE: f64 = 0.01;

/// A fitted parameter at (within 1 % of) an end of its range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundHit {
    /// The parameter.
    pub name: String,
    /// Its fitted value.
    pub value: f64,
    /// `"lower"` or `"upper"`.
    pub end: String,
    /// The range.
    pub range: [f64; 2],
    /// Whether the end is a physical limit that widening cannot move (no motion, no
    /// diffraction or defocus kernel).
    pub physical_limit: bool,
    /// What to do about it.
    pub hint: String,
}

fn fmt_end(v: f64, integer: bool) -> String {
    if integer {
        format!("{}", v.round() as i64)
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// The fitted parameters of `model` that lie within [`BOUND_TOLERANCE`] of an end of
/// `ranges`. θ is skipped when its range spans the whole half-circle (a line kernel at θ and θ
/// + 180° is the same: its ends are not bounds).
pub fn bound_hits(ranges: &ParamRanges, p: &DgmnParams, model: Model) -> Vec<BoundHit> {
    let mut items: Vec<(&str, f64, [f64; 2], bool)> = vec![
        ("na", p.na, ranges.na, false),
        (
            "kd",
            p.kd as f64,
            [ranges.kd[0] as f64, ranges.kd[1] as f64],
            true,
        ),
        ("ks", p.ks, ranges.ks, false),
        (
            "gk",
            p.gk as f64,
            [ranges.gk[0] as f64, ranges.gk[1] as f64],
            true,
        ),
        ("gs", p.gs, ranges.gs, false),
    ];
    if model.has_motion() {
        items.push(("kv", p.kv, ranges.kv, false));
        if ranges.theta[1] - ranges.theta[0] < 180.0 - 1e-9 {
            items.push(("theta", p.theta, ranges.theta, false));
        }
    }
    let mut out = Vec::new();
    for (name, v, [lo, hi], integer) in items {
        let tol = BOUND_TOLERANCE * (hi - lo);
        let end = if hi <= lo {
            continue;
        } else if v <= lo + tol {
            "lower"
        } else if v >= hi - tol {
            "upper"
        } else {
            continue;
        };
        let physical = matches!(
            (name, end),
            ("kv", "lower") | ("kd", "lower") | ("gk", "lower")
        ) && lo <= 1.0;
        let span = hi - lo;
        let (nlo, nhi) = if end == "lower" {
            (lo - span, hi)
        } else {
            (lo, hi + span)
        };
        let (nlo, nhi) = match name {
            "kd" | "gk" => {
                let odd = |x: f64| {
                    let n = x.round().max(1.0) as i64;
                    (if n % 2 == 0 { n + 1 } else { n }) as f64
                };
                (odd(nlo), odd(nhi))
            }
            "na" => (nlo.max(0.001), nhi.min(1.0)),
            "ks" | "gs" => (nlo.max(lo * 0.25).max(1e-3), nhi),
            "kv" => (nlo.max(0.0), nhi),
            _ => (nlo, nhi),
        };
        let hint = if physical {
            format!(
                "{name} = {} is \"none of this blur\": no range can go lower",
                fmt_end(v, integer)
            )
        } else {
            format!(
                "widen it with --set-range {name}={}:{}",
                fmt_end(nlo, integer),
                fmt_end(nhi, integer)
            )
        };
        out.push(BoundHit {
            name: name.to_string(),
            value: v,
            end: end.to_string(),
            range: [lo, hi],
            physical_limit: physical,
            hint,
        });
    }
    out
}
