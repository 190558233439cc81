//! The tracking library: criterion files, reference ratios, the robust
//! comparison and the record format.

use bench_suite::track::{self, BenchEntry, Interval, Record, Verdict};
use std::collections::BTreeMap;
use std::path::Path;

/// Write a criterion-like result directory `<dir>/<group>/<func>/<baseline>/`.
fn write_bench(dir: &Path, id: &str, baseline: &str, median: f64, half: f64) {
    let d = dir.join(id.replace('/', "_")).join(baseline);
    std::fs::create_dir_all(&d).unwrap();
    let (g, f) = id.split_once('/').unwrap();
    std::fs::write(
        d.join("benchmark.json"),
        format!(r#"{{"group_id":"{g}","function_id":"{f}","value_str":null,"throughput":null,"full_id":"{id}","directory_name":"x","title":"{id}"}}"#),
    )
    .unwrap();
    let stat = |p: f64| {
        format!(
            r#"{{"confidence_interval":{{"confidence_level":0.95,"lower_bound":{},"upper_bound":{}}},"point_estimate":{p},"standard_error":1.0}}"#,
            p * (1.0 - half),
            p * (1.0 + half)
        )
    };
    std::fs::write(
        d.join("estimates.json"),
        format!(
            r#"{{"mean":{},"median":{},"median_abs_dev":{},"slope":null,"std_dev":{}}}"#,
            stat(median * 1.01),
            stat(median),
            stat(1.0),
            stat(1.0)
        ),
    )
    .unwrap();
}

fn owners() -> BTreeMap<String, String> {
    [
        ("reference/optim", "optim"),
        ("optim/sabo", "optim"),
        ("optim/sca", "optim"),
    ]
    .into_iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect()
}

#[test]
fn collect_reads_medians_intervals_and_ratios() {
    let t = tempfile::tempdir().unwrap();
    write_bench(t.path(), "reference/optim", "base", 200_000.0, 0.01);
    write_bench(t.path(), "optim/sabo", "base", 50_000.0, 0.02);
    write_bench(t.path(), "optim/sca", "new", 70_000.0, 0.02);
    let got = track::collect(t.path(), "base", &owners(), None).unwrap();
    assert_eq!(got.len(), 2, "only the 'base' results: {got:?}");
    let s = &got["optim/sabo"];
    assert_eq!(s.median.point, 50_000.0);
    assert!((s.median.lower - 49_000.0).abs() < 1e-6);
    assert!((s.mean.point - 50_500.0).abs() < 1e-6);
    assert_eq!(s.target.as_deref(), Some("optim"));
    assert!((s.ratio.unwrap() - 0.25).abs() < 1e-12);
    assert!(got["reference/optim"].ratio.is_none());
    assert!(matches!(
        track::collect(t.path(), "missing", &owners(), None),
        Err(track::TrackError::NoResults { .. })
    ));
}

#[test]
fn a_malformed_estimates_file_is_an_error_naming_it() {
    let t = tempfile::tempdir().unwrap();
    write_bench(t.path(), "optim/sabo", "base", 1.0, 0.1);
    let p = t.path().join("optim_sabo/base/estimates.json");
    std::fs::write(&p, "{\"mean\": 3}").unwrap();
    let e = track::collect(t.path(), "base", &owners(), None).unwrap_err();
    assert!(e.to_string().contains("estimates.json"), "{e}");
}

fn entry(id: &str, median: f64, half: f64, reference: Option<f64>) -> BTreeMap<String, BenchEntry> {
    let iv = Interval {
        point: median,
        lower: median * (1.0 - half),
        upper: median * (1.0 + half),
    };
    let mut m = BTreeMap::new();
    m.insert(
        id.to_string(),
        BenchEntry {
            id: id.to_string(),
            target: Some("optim".into()),
            median: iv,
            mean: iv,
            ratio: None,
            ratio_log_half_width: None,
        },
    );
    if let Some(r) = reference {
        let riv = Interval {
            point: r,
            lower: r * (1.0 - half),
            upper: r * (1.0 + half),
        };
        m.insert(
            "reference/optim".into(),
            BenchEntry {
                id: "reference/optim".into(),
                target: Some("optim".into()),
                median: riv,
                mean: riv,
                ratio: None,
                ratio_log_half_width: None,
            },
        );
    }
    track::attach_ratios(&mut m);
    m
}

#[test]
fn a_uniformly_slower_machine_is_not_a_regression() {
    // Everything, the reference included, 1.6x slower (a busy machine).
    let base = entry("optim/sabo", 100.0, 0.02, Some(400.0));
    let new = entry("optim/sabo", 160.0, 0.02, Some(640.0));
    let c = track::compare(&base, &new, 0.05);
    assert_eq!(c.len(), 1, "the reference itself is not compared");
    assert!((c[0].time_change - 0.6).abs() < 1e-12);
    assert!(c[0].ratio_change.unwrap().abs() < 1e-12);
    assert_eq!(c[0].verdict, Verdict::Unchanged);
    // Without a reference the same numbers are a slowdown.
    let c = track::compare(
        &entry("optim/sabo", 100.0, 0.02, None),
        &entry("optim/sabo", 160.0, 0.02, None),
        0.05,
    );
    assert_eq!(c[0].verdict, Verdict::Slower);
}

#[test]
fn real_changes_are_flagged_and_noise_is_not() {
    let base = entry("optim/sabo", 100.0, 0.02, Some(400.0));
    // 2x faster at the same reference speed.
    let c = track::compare(&base, &entry("optim/sabo", 50.0, 0.02, Some(400.0)), 0.05);
    assert_eq!(c[0].verdict, Verdict::Faster);
    // 8 % slower but with ±20 % intervals: within the noise.
    let noisy_base = entry("optim/sabo", 100.0, 0.2, Some(400.0));
    let c = track::compare(
        &noisy_base,
        &entry("optim/sabo", 108.0, 0.2, Some(400.0)),
        0.05,
    );
    assert_eq!(c[0].verdict, Verdict::Unchanged);
    assert!(c[0].threshold > 0.2, "threshold {}", c[0].threshold);
    // 8 % slower with tight intervals: beyond the 5 % floor.
    let c = track::compare(&base, &entry("optim/sabo", 108.0, 0.001, Some(400.0)), 0.05);
    assert_eq!(c[0].verdict, Verdict::Slower);
    // 3 % slower with tight intervals: under the floor.
    let c = track::compare(&base, &entry("optim/sabo", 103.0, 0.001, Some(400.0)), 0.05);
    assert_eq!(c[0].verdict, Verdict::Unchanged);
}

#[test]
fn reference_drift_during_a_binary_widens_the_noise() {
    let mut m = entry("optim/sabo", 100.0, 0.001, Some(400.0));
    let end = Interval {
        point: 440.0,
        lower: 439.0,
        upper: 441.0,
    };
    m.insert(
        "reference/optim.end".into(),
        BenchEntry {
            id: "reference/optim.end".into(),
            target: Some("optim".into()),
            median: end,
            mean: end,
            ratio: None,
            ratio_log_half_width: None,
        },
    );
    track::attach_ratios(&mut m);
    let e = &m["optim/sabo"];
    assert!((e.ratio.unwrap() - 100.0 / (400.0f64 * 440.0).sqrt()).abs() < 1e-12);
    assert!(e.ratio_log_half_width.unwrap() > 0.5 * (1.1f64).ln() - 1e-9);
    // A 6 % change is then within the noise (the reference drifted 10 %).
    let base = entry("optim/sabo", 100.0, 0.001, Some(400.0));
    let c = track::compare(&base, &m, 0.05);
    assert_eq!(c[0].verdict, Verdict::Unchanged, "{c:?}");
}

#[test]
fn records_round_trip_and_list_output_parses() {
    let r = Record {
        version: track::RECORD_VERSION,
        date: track::utc_datetime(0),
        commit: "abc".into(),
        dirty: false,
        quick: true,
        baseline: "base".into(),
        machine: Default::default(),
        toolchain: Default::default(),
        benches: entry("optim/sabo", 10.0, 0.1, Some(20.0))
            .into_values()
            .collect(),
    };
    let t = tempfile::tempdir().unwrap();
    let p = t.path().join("r.json");
    std::fs::write(&p, r.to_json()).unwrap();
    assert_eq!(Record::load(&p).unwrap(), r);
    assert_eq!(r.date, "1970-01-01T00:00:00Z");
    assert_eq!(track::utc_datetime(1_787_000_000), "2026-08-17T20:53:20Z");
    assert_eq!(
        track::parse_list("reference/optim: benchmark\nwarning: x\noptim/a/b: benchmark\n"),
        vec!["reference/optim".to_string(), "optim/a/b".to_string()]
    );
}
