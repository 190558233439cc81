//! The statistics against SciPy goldens (fixtures/stats, made by
//! tools/stats_goldens.py).

use dgmn_experiments::stats::{friedman, gamma_q, rank_sum, signed_rank};
use serde_json::Value;

fn load(name: &str) -> Vec<Value> {
    let path = format!(
        "{}/../../fixtures/stats/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let v: Value = serde_json::from_str(&text).unwrap();
    v["cases"].as_array().unwrap().clone()
}

fn vec_f64(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn rank_sum_matches_scipy_mannwhitneyu_asymptotic() {
    let cases = load("ranksum");
    assert!(cases.len() >= 10);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let (x, y) = (vec_f64(&c["x"]), vec_f64(&c["y"]));
        let r = rank_sum(&x, &y).unwrap();
        let (u, p) = (c["u"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        assert!(close(r.u, u, 1e-12), "{name}: U {} vs scipy {u}", r.u);
        assert!(close(r.p, p, 1e-9), "{name}: p {} vs scipy {p}", r.p);
    }
}

#[test]
fn friedman_matches_scipy() {
    for c in load("friedman") {
        let name = c["name"].as_str().unwrap();
        let data: Vec<Vec<f64>> = c["data"].as_array().unwrap().iter().map(vec_f64).collect();
        let f = friedman(&data).unwrap();
        for (a, b) in f.mean_ranks.iter().zip(vec_f64(&c["mean_ranks"])) {
            assert!(close(*a, b, 1e-14), "{name}: mean rank {a} vs {b}");
        }
        let (s, p) = (c["statistic"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        assert!(
            close(f.statistic, s, 1e-12),
            "{name}: stat {} vs {s}",
            f.statistic
        );
        assert!(close(f.p, p, 1e-10), "{name}: p {} vs {p}", f.p);
    }
}

#[test]
fn incomplete_gamma_matches_scipy() {
    for c in load("gamma") {
        let (a, x, q) = (
            c["a"].as_f64().unwrap(),
            c["x"].as_f64().unwrap(),
            c["q"].as_f64().unwrap(),
        );
        let got = gamma_q(a, x);
        assert!(
            (got - q).abs() <= 1e-13 + 1e-11 * q,
            "Q({a}, {x}) = {got} vs scipy {q}"
        );
    }
}

#[test]
fn signed_rank_matches_scipy_wilcoxon_approx() {
    let cases = load("signedrank");
    assert!(cases.len() >= 6);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let (x, y) = (vec_f64(&c["x"]), vec_f64(&c["y"]));
        let r = signed_rank(&x, &y).unwrap();
        let (w, p) = (c["statistic"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        assert!(
            close(r.statistic, w, 1e-12),
            "{name}: W {} vs scipy {w}",
            r.statistic
        );
        assert!(close(r.p, p, 1e-9), "{name}: p {} vs scipy {p}", r.p);
    }
    // Unequal lengths and all-zero differences have no test.
    assert!(signed_rank(&[1.0, 2.0], &[1.0]).is_none());
    assert!(signed_rank(&[1.0, 2.0], &[1.0, 2.0]).is_none());
}
