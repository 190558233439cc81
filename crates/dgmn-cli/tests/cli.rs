//! End-to-end tests of `dgmn fit`, `degrade`, `kernel`, `metric`, `ideal`
//! and `optimize` with the built binary: outputs exist and are usable by
//! the other commands, and bad input gets a clear error and a non-zero
//! exit, never a panic.

mod common;

use std::fs;
use std::path::Path;
use std::process::Output;

use common::{dgmn, fixture, ok};

/// A failure with a message containing `needle`, and no panic.
fn fails_with(o: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "unexpected success: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        err.to_lowercase().contains(&needle.to_lowercase()),
        "error lacks {needle:?}: {err}"
    );
}

#[test]
fn fit_writes_every_output_and_its_params_drive_degrade() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fit");
    let o = dgmn()
        .args([
            "fit", "--quiet", "--agents", "4", "--iters", "3", "--seed", "5",
        ])
        .arg("--real")
        .arg(fixture("X1.png"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stdout = ok(&o);
    assert!(stdout.contains("panel.png"), "{stdout}");
    assert!(stdout.contains("1 − MS-SSIM"), "{stdout}");
    assert!(stdout.contains("noise measured"), "{stdout}");
    for f in [
        "params.toml",
        "fit.toml",
        "synthetic.png",
        "ideal.png",
        "real.png",
        "convergence.csv",
        "convergence.svg",
        "convergence.png",
        "report.json",
        "panel.png",
        "realism.json",
        "realism.png",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    // convergence.csv: header, then one non-increasing row per iteration.
    let csv = fs::read_to_string(out.join("convergence.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "iteration,evaluations,best_score");
    let best: Vec<f64> = lines
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert!(!best.is_empty());
    assert!(best.windows(2).all(|w| w[1] <= w[0]), "{best:?}");
    // report.json names the default metric and the score's meaning; its score is the last
    // row's (CSV rounds); it records ranges, noise and the measured camera.
    let report: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["settings"]["metric"], "ms-ssim");
    assert_eq!(report["settings"]["seed"], 5);
    assert_eq!(report["score_name"], "1 − MS-SSIM");
    let score = report["score"].as_f64().unwrap();
    let last = *best.last().unwrap();
    assert!(
        (score - last).abs() <= 1e-6 * score.abs(),
        "{score} vs {last}"
    );
    assert!(report["evaluations"].as_u64().unwrap() > 4);
    assert!(report["ranges"]["kd"].is_array(), "{}", report["ranges"]);
    assert_eq!(report["noise"]["kind"], "poisson_gaussian");
    assert!(report["camera"]["noise"]["sigma"].as_f64().unwrap() > 0.0);
    assert!(report["realism"]["noise_ratio"].as_f64().unwrap() > 0.0);

    // The fitted parameters reproduce synthetic.png through `dgmn degrade`, byte for byte.
    let degraded = dir.path().join("degraded.png");
    ok(&dgmn()
        .arg("degrade")
        .arg("--ideal")
        .arg(out.join("ideal.png"))
        .arg("--params")
        .arg(out.join("params.toml"))
        .arg("--out")
        .arg(&degraded)
        .output()
        .unwrap());
    let same = |a: &Path, b: &Path| fs::read(a).unwrap() == fs::read(b).unwrap();
    assert!(
        same(&degraded, &out.join("synthetic.png")),
        "dgmn degrade --params params.toml does not reproduce synthetic.png"
    );

    // The measured noise was calibrated after the fit; fit.toml records the noise the fit ran
    // with and that a rerun calibrates too.
    assert!(report["camera"]["noise_calibration"]["error_after"].is_number());
    let fit_toml = fs::read_to_string(out.join("fit.toml")).unwrap();
    assert!(fit_toml.contains("calibrate_noise = true"), "{fit_toml}");
    // Same seed, same result; and a rerun from the fit's own fit.toml gives the same fit.
    let out2 = dir.path().join("fit2");
    ok(&dgmn()
        .args(["fit", "--quiet", "--config"])
        .arg(out.join("fit.toml"))
        .arg("--real")
        .arg(fixture("X1.png"))
        .arg("--out")
        .arg(&out2)
        .output()
        .unwrap());
    let report2: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out2.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["x_normalised"], report2["x_normalised"]);
    assert_eq!(report["score"], report2["score"]);
    assert!(same(
        &out.join("synthetic.png"),
        &out2.join("synthetic.png")
    ));

    // An earlier fit's extra files do not survive a new fit into the same directory.
    fs::write(out2.join("realism.json"), "stale").unwrap();
    ok(&dgmn()
        .args(["fit", "--quiet", "--agents", "4", "--iters", "2", "--ideal"])
        .arg(fixture("ideal/X1.png"))
        .arg("--real")
        .arg(fixture("X1.png"))
        .arg("--out")
        .arg(&out2)
        .output()
        .unwrap());
    assert_ne!(
        fs::read_to_string(out2.join("realism.json")).unwrap(),
        "stale"
    );
}

#[test]
fn fit_bad_inputs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let run = |extra: &[&str], real: &Path| {
        dgmn()
            .args(["fit", "--quiet", "--agents", "4", "--iters", "2"])
            .arg("--real")
            .arg(real)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    fails_with(&run(&[], &dir.path().join("missing.png")), "missing.png");
    let corrupt = dir.path().join("corrupt.png");
    fs::write(&corrupt, b"\x89PNG\r\n\x1a\nnot really a png").unwrap();
    fails_with(&run(&[], &corrupt), "corrupt.png");
    let x1 = fixture("X1.png");
    // Unknown names on the command line are usage errors (exit 2).
    for (extra, needle) in [
        (["--metric", "psnr"], "psnr"),
        (["--algo", "pso"], "pso"),
        (["--model", "m9"], "m9"),
    ] {
        let o = run(&extra, &x1);
        fails_with(&o, needle);
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
    }
    fails_with(&run(&["--metric", "dists"], &x1), "dists");
    fails_with(&run(&["--set-range", "theta=10:-10"], &x1), "theta");
    fails_with(
        &run(&["--ranges", "paper", "--set-range", "kd=12:40"], &x1),
        "odd",
    );
    fails_with(
        &run(&["--set-range", "kv=0:9", "--set-range", "kv=0:8"], &x1),
        "twice",
    );
    fails_with(&run(&["--agents", "0"], &x1), "agents");
    fails_with(&run(&["--noise", "loud"], &x1), "loud");
    fails_with(&run(&["--ranges", "wide"], &x1), "wide");
    // A uniform image: no droplet.
    let flat = dir.path().join("flat.png");
    ok(&dgmn()
        .args([
            "ideal",
            "--shape",
            "round",
            "--size",
            "64",
            "--diameter",
            "1",
            "--out",
        ])
        .arg(&flat)
        .output()
        .unwrap());
    fails_with(&run(&[], &flat), "droplet");
    // An unwritable --out is found before the optimisation.
    let file = dir.path().join("a-file");
    fs::write(&file, "x").unwrap();
    let o = dgmn()
        .args(["fit", "--quiet", "--real"])
        .arg(&x1)
        .arg("--out")
        .arg(file.join("sub"))
        .output()
        .unwrap();
    fails_with(&o, "output directory");
}

#[test]
fn degrade_kernel_metric_ideal_and_optimize() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ideal = d.join("ideal.png");
    ok(&dgmn()
        .args(["ideal", "--shape", "tail", "--size", "96", "--out"])
        .arg(&ideal)
        .output()
        .unwrap());
    let set = "na=0.1,kd=31,ks=0.5,gk=21,gs=2,kv=10,theta=90";
    let deg = d.join("deg.npy");
    ok(&dgmn()
        .arg("degrade")
        .arg("--ideal")
        .arg(&ideal)
        .args(["--set", set, "--noise", "none", "--out"])
        .arg(&deg)
        .output()
        .unwrap());
    assert!(deg.is_file());
    let k = d.join("k.npy");
    ok(&dgmn()
        .args(["kernel", "--kind", "composite", "--set", set, "--out"])
        .arg(&k)
        .output()
        .unwrap());
    assert!(k.is_file());
    // An image against itself: SSIM 1, sdists 0.
    let s = ok(&dgmn()
        .args(["metric", "--metric", "ssim"])
        .arg(&ideal)
        .arg(&ideal)
        .output()
        .unwrap());
    assert!((s.trim().parse::<f64>().unwrap() - 1.0).abs() < 1e-9, "{s}");
    let s = ok(&dgmn()
        .args(["metric", "--metric", "sdists"])
        .arg(&ideal)
        .arg(&ideal)
        .output()
        .unwrap());
    assert!(s.trim().parse::<f64>().unwrap().abs() < 1e-9, "{s}");
    // Different sizes: an error, not a crop.
    fails_with(
        &dgmn()
            .args(["metric", "--metric", "ssim"])
            .arg(&ideal)
            .arg(fixture("X1.png"))
            .output()
            .unwrap(),
        "size",
    );
    // An even kernel size is refused by name.
    fails_with(
        &dgmn()
            .arg("degrade")
            .arg("--ideal")
            .arg(&ideal)
            .args([
                "--set",
                "na=0.1,kd=30,ks=0.5,gk=21,gs=2,kv=10,theta=90",
                "--out",
            ])
            .arg(d.join("x.png"))
            .output()
            .unwrap(),
        "kd",
    );
    let j = ok(&dgmn()
        .args([
            "optimize", "--fn", "F1", "--algo", "sabo", "--dim", "5", "--pop", "10",
        ])
        .args(["--iters", "20", "--seed", "3"])
        .output()
        .unwrap());
    let v: serde_json::Value = serde_json::from_str(&j).unwrap();
    assert_eq!(v["evaluations"], 10 + 20 * 10);
    assert_eq!(v["history"].as_array().unwrap().len(), 20);
    fails_with(
        &dgmn()
            .args(["optimize", "--fn", "F9", "--algo", "sabo"])
            .output()
            .unwrap(),
        "F9",
    );
}
