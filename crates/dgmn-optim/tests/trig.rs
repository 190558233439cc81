//! `dgmn_optim::trig` against mpmath (`fixtures/optim/trig_goldens.json`,
//! made by `tools/trig_goldens.py`).

use dgmn_optim::trig::{cos_pi, sin_or_cos_pi, sin_pi};

fn ulp_of(v: f64) -> f64 {
    let a = v.abs().max(f64::MIN_POSITIVE);
    f64::EPSILON * 2f64.powi(a.log2().floor() as i32)
}

/// The rows of `fixtures/optim/<name>` (decimal strings), as numbers.
fn golden_rows(name: &str) -> Vec<Vec<f64>> {
    let path = format!("{}/../../fixtures/optim/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("read {path}: {e}"));
    let doc: serde_json::Value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("parse {path}: {e}"));
    doc["rows"]
        .as_array()
        .expect("rows")
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_str().unwrap().parse().unwrap())
                .collect()
        })
        .collect()
}

#[test]
fn within_two_ulp_of_mpmath() {
    let rows = golden_rows("trig_goldens.json");
    assert!(rows.len() > 2000, "only {} golden rows", rows.len());
    let (mut worst, mut at) = (0.0f64, 0.0f64);
    for v in rows {
        let (x, s, c) = (v[0], v[1], v[2]);
        // Relative: the reduction is exact, so even values next to a zero
        // crossing are accurate to a few ulp of themselves.
        for (got, want) in [(sin_pi(x), s), (cos_pi(x), c)] {
            let e = (got - want).abs() / ulp_of(want);
            if e > worst {
                (worst, at) = (e, x);
            }
        }
        assert_eq!(sin_or_cos_pi(x, false).to_bits(), sin_pi(x).to_bits());
        assert_eq!(sin_or_cos_pi(x, true).to_bits(), cos_pi(x).to_bits());
    }
    eprintln!("trig: worst error {worst:.3} ulp (at x = {at})");
    assert!(worst <= 2.0, "worst error {worst} ulp at x = {at}");
}

#[test]
fn cos_within_one_ulp_of_mpmath() {
    use dgmn_optim::trig::{COS_MEDIUM_MAX, cos, cos_medium};
    let rows = golden_rows("cos_goldens.json");
    assert!(rows.len() > 4000, "only {} golden rows", rows.len());
    let (mut worst, mut at) = (0.0f64, 0.0f64);
    for v in rows {
        let (x, want) = (v[0], v[1]);
        assert!(x.abs() <= COS_MEDIUM_MAX);
        let got = cos_medium(x);
        assert_eq!(cos(x).to_bits(), got.to_bits());
        // Relative to the value itself, also next to the zeros (the
        // reduction keeps about 150 bits of π/2 where it cancels).
        let e = (got - want).abs() / ulp_of(want);
        if e > worst {
            (worst, at) = (e, x);
        }
    }
    eprintln!("cos: worst error {worst:.3} ulp (at x = {at})");
    assert!(worst <= 1.0, "worst error {worst} ulp at x = {at}");
    // Beyond the medium range, and the special values, libm's.
    for x in [1e6, -3e7, 1e300, f64::MAX] {
        assert_eq!(cos(x).to_bits(), x.cos().to_bits());
    }
    assert!(cos(f64::NAN).is_nan() && cos(f64::INFINITY).is_nan() && cos_medium(f64::NAN).is_nan());
    assert_eq!(cos(0.0), 1.0);
    assert_eq!(cos(-0.0), 1.0);
}
