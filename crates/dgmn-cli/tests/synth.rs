//! End-to-end tests of `dgmn synth` with the built binary: bit-identical
//! regeneration of single indices, shards equal one run, resume after a
//! kill (deleted, truncated and temporary files), the manifest matches the
//! files, bad arguments get clear errors.

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use common::{dgmn, fail, ok_stderr, params_file};

const COUNT: u64 = 12;
const SIZE: &str = "96";

fn synth(params: &Path, out: &Path, extra: &[&str]) -> Output {
    let count = COUNT.to_string();
    let mut cmd = dgmn();
    cmd.args(["synth", "--quiet", "--seed", "7", "--size", SIZE, "--count"])
        .arg(&count)
        .arg("--params")
        .arg(params)
        .arg("--out")
        .arg(out)
        .args(extra);
    cmd.output().unwrap()
}

fn png(dir: &Path, sub: &str, i: u64) -> PathBuf {
    dir.join(sub).join(format!("{i:06}.png"))
}

fn assert_same_samples(a: &Path, b: &Path, indices: impl IntoIterator<Item = u64>) {
    for i in indices {
        for sub in ["sharp", "degraded"] {
            let x = fs::read(png(a, sub, i)).unwrap();
            let y = fs::read(png(b, sub, i)).unwrap();
            assert!(x == y, "{sub}/{i:06}.png differs between runs");
        }
    }
}

/// One reference dataset generated with 2 threads.
fn reference(tmp: &Path) -> PathBuf {
    let params = params_file(tmp);
    let out = tmp.join("ref");
    ok_stderr(&synth(&params, &out, &["--threads", "2"]));
    out
}

#[test]
fn manifest_matches_the_files() {
    let tmp = tempfile::tempdir().unwrap();
    let out = reference(tmp.path());
    let manifest = fs::read_to_string(out.join("manifest.csv")).unwrap();
    let mut lines = manifest.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "index", "seed", "shape", "fit", "na", "kd", "ks", "gk", "gs", "kv", "theta",
    ] {
        assert!(header.contains(&col), "manifest lacks column {col}");
    }
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len() as u64, COUNT);
    let mut shapes = std::collections::HashSet::new();
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), header.len());
        assert_eq!(r[col("index")], i.to_string());
        assert_eq!(r[col("sharp")], format!("sharp/{i:06}.png"));
        assert_eq!(r[col("degraded")], format!("degraded/{i:06}.png"));
        shapes.insert(r[col("shape")].to_string());
        // Jitter 0.1 around kd = 31 in [11, 131]: within ±12 (+1 for odd rounding).
        let kd: f64 = r[col("kd")].parse().unwrap();
        assert!((kd - 31.0).abs() <= 13.0, "kd {kd}");
        let na: f64 = r[col("na")].parse().unwrap();
        assert!((na - 0.1).abs() <= 0.0124, "na {na}");
        for sub in ["sharp", "degraded"] {
            let img = dgmn_io::read_gray(png(&out, sub, i as u64)).unwrap();
            assert_eq!(img.dim(), (96, 96));
        }
        // The sharp image has a dark droplet on a bright background; the
        // degraded one is blurred: fewer extreme pixels.
        let sharp = dgmn_io::read_gray(png(&out, "sharp", i as u64)).unwrap();
        let degraded = dgmn_io::read_gray(png(&out, "degraded", i as u64)).unwrap();
        let min_s = sharp.iter().cloned().fold(f32::MAX, f32::min);
        let max_s = sharp.iter().cloned().fold(f32::MIN, f32::max);
        assert!(
            max_s - min_s > 0.3,
            "sample {i}: no droplet in the sharp image"
        );
        assert!(sharp != degraded);
    }
    assert!(
        shapes.len() >= 2,
        "all {COUNT} samples have one shape: {shapes:?}"
    );
    assert!(out.join("dataset.toml").exists());
    let mut files: Vec<_> = fs::read_dir(out.join("sharp")).unwrap().collect();
    files.retain(|e| {
        e.as_ref()
            .unwrap()
            .file_name()
            .to_str()
            .unwrap()
            .ends_with(".png")
    });
    assert_eq!(files.len() as u64, COUNT);
}

#[test]
fn single_index_regenerates_bit_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let out = reference(tmp.path());
    let params = tmp.path().join("params.toml");
    let single = tmp.path().join("single");
    let o = synth(&params, &single, &["--index", "5", "--threads", "1"]);
    ok_stderr(&o);
    assert_same_samples(&out, &single, [5]);
    assert!(!png(&single, "sharp", 4).exists());
    // The printed row is the manifest's row 5.
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    let manifest = fs::read_to_string(out.join("manifest.csv")).unwrap();
    let row5 = manifest.lines().nth(6).unwrap();
    assert!(stdout.lines().any(|l| l == row5), "{stdout}\n vs \n{row5}");
    // Another seed gives other samples.
    let other = tmp.path().join("other");
    let count = COUNT.to_string();
    let o = dgmn()
        .args([
            "synth", "--quiet", "--seed", "8", "--size", SIZE, "--count", &count,
        ])
        .args(["--index", "5", "--params"])
        .arg(&params)
        .arg("--out")
        .arg(&other)
        .output()
        .unwrap();
    ok_stderr(&o);
    assert_ne!(
        fs::read(png(&out, "degraded", 5)).unwrap(),
        fs::read(png(&other, "degraded", 5)).unwrap()
    );
}

#[test]
fn shards_give_the_same_samples_as_one_run() {
    let tmp = tempfile::tempdir().unwrap();
    let out = reference(tmp.path());
    let params = tmp.path().join("params.toml");
    let sharded = tmp.path().join("sharded");
    for (k, threads) in [("1/3", "1"), ("2/3", "2"), ("3/3", "1")] {
        ok_stderr(&synth(
            &params,
            &sharded,
            &["--shard", k, "--threads", threads],
        ));
    }
    assert!(sharded.join("manifest.part-2-of-3.csv").exists());
    assert!(!sharded.join("manifest.csv").exists());
    let o = dgmn()
        .arg("synth")
        .arg("--merge")
        .arg(&sharded)
        .output()
        .unwrap();
    ok_stderr(&o);
    assert_same_samples(&out, &sharded, 0..COUNT);
    assert_eq!(
        fs::read_to_string(out.join("manifest.csv")).unwrap(),
        fs::read_to_string(sharded.join("manifest.csv")).unwrap()
    );
    // Merging with a part missing is an error naming the shard.
    fs::remove_file(sharded.join("manifest.part-2-of-3.csv")).unwrap();
    let e = fail(
        &dgmn()
            .arg("synth")
            .arg("--merge")
            .arg(&sharded)
            .output()
            .unwrap(),
    );
    assert!(e.contains("2/3"), "{e}");
}

#[test]
fn resume_after_a_kill() {
    let tmp = tempfile::tempdir().unwrap();
    let out = reference(tmp.path());
    let params = tmp.path().join("params.toml");
    let resumed = tmp.path().join("resumed");
    // A "killed" run: a copy of the reference with damage.
    fs::create_dir_all(resumed.join("sharp")).unwrap();
    fs::create_dir_all(resumed.join("degraded")).unwrap();
    fs::copy(out.join("dataset.toml"), resumed.join("dataset.toml")).unwrap();
    for i in 0..COUNT {
        for sub in ["sharp", "degraded"] {
            fs::copy(png(&out, sub, i), png(&resumed, sub, i)).unwrap();
        }
    }
    fs::remove_file(png(&resumed, "sharp", 3)).unwrap();
    fs::remove_file(png(&resumed, "degraded", 4)).unwrap();
    let full = fs::read(png(&out, "degraded", 7)).unwrap();
    fs::write(png(&resumed, "degraded", 7), &full[..full.len() / 2]).unwrap();
    fs::write(png(&resumed, "sharp", 9), b"not a png").unwrap();
    let stray = resumed.join("sharp").join(".000010.png.4242-0.tmp");
    fs::write(&stray, &full[..100]).unwrap();
    fs::remove_file(png(&resumed, "sharp", 10)).unwrap();
    let untouched = fs::metadata(png(&resumed, "sharp", 0))
        .unwrap()
        .modified()
        .unwrap();

    let e = ok_stderr(&synth(&params, &resumed, &[]));
    assert!(
        e.contains("7 of 12"),
        "expected 7 complete samples skipped: {e}"
    );
    assert!(!stray.exists(), "stray temporary file left behind");
    assert_same_samples(&out, &resumed, 0..COUNT);
    assert_eq!(
        fs::read_to_string(out.join("manifest.csv")).unwrap(),
        fs::read_to_string(resumed.join("manifest.csv")).unwrap()
    );
    let after = fs::metadata(png(&resumed, "sharp", 0))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(untouched, after, "a complete sample was rewritten");
    // Other settings into the same directory are refused.
    let e = fail(&synth(&params, &resumed, &["--jitter", "0.2"]));
    assert!(e.contains("other settings"), "{e}");
}

/// `--png-compression` changes the files, never the pixels, and is not part of the dataset's
/// identity (a rerun with another setting keeps the finished samples).
#[test]
fn png_compression_changes_bytes_not_pixels() {
    let tmp = tempfile::tempdir().unwrap();
    let params = params_file(tmp.path());
    let (auto, stored) = (tmp.path().join("auto"), tmp.path().join("stored"));
    ok_stderr(&synth(&params, &auto, &[]));
    ok_stderr(&synth(&params, &stored, &["--png-compression", "stored"]));
    let size = |d: &Path| -> u64 {
        (0..COUNT)
            .map(|i| fs::metadata(png(d, "sharp", i)).unwrap().len())
            .sum()
    };
    assert!(
        size(&stored) > size(&auto),
        "stored sharp images should be larger than deflated ones"
    );
    for i in 0..COUNT {
        for sub in ["sharp", "degraded"] {
            let a = dgmn_io::read_gray(png(&auto, sub, i)).unwrap();
            let b = dgmn_io::read_gray(png(&stored, sub, i)).unwrap();
            assert_eq!(a, b, "{sub}/{i:06}.png: other pixels");
        }
    }
    let before = fs::read(png(&auto, "sharp", 3)).unwrap();
    let e = ok_stderr(&synth(&params, &auto, &["--png-compression", "best"]));
    assert!(!e.contains("other settings"), "{e}");
    assert_eq!(
        fs::read(png(&auto, "sharp", 3)).unwrap(),
        before,
        "a finished sample was rewritten"
    );
}

#[test]
fn bad_arguments_get_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let params = params_file(tmp.path());
    let out = tmp.path().join("bad");
    let run = |extra: &[&str]| {
        let mut c = dgmn();
        c.args(["synth", "--quiet", "--size", SIZE])
            .arg("--out")
            .arg(&out)
            .args(extra);
        fail(&c.output().unwrap())
    };
    let p = params.to_str().unwrap();
    let e = run(&["--params", p, "--count", "0"]);
    assert!(e.contains("count"), "{e}");
    let e = run(&["--params", p, "--shapes", "round,blob"]);
    assert!(e.contains("blob"), "{e}");
    let e = run(&["--params", p, "--shard", "3/2"]);
    assert!(e.contains("3/2"), "{e}");
    let e = run(&["--params", p, "--shard", "0/2"]);
    assert!(e.contains("0/2"), "{e}");
    let e = run(&["--params", p, "--jitter=-0.5"]);
    assert!(e.contains("jitter"), "{e}");
    let e = run(&["--params", p, "--bit-depth", "12"]);
    assert!(e.contains("bit"), "{e}");
    let e = run(&["--params", p, "--png-compression", "zip"]);
    assert!(
        e.contains("--png-compression") && e.contains("stored"),
        "{e}"
    );
    let e = run(&["--params", p, "--count", "5", "--index", "5"]);
    assert!(e.contains("--index 5"), "{e}");
    let missing = tmp.path().join("no-such-fit");
    let e = run(&["--fits", missing.to_str().unwrap()]);
    assert!(e.contains("no-such-fit"), "{e}");
    let empty_fit = tmp.path().join("empty-fit");
    fs::create_dir_all(&empty_fit).unwrap();
    let e = run(&["--fits", empty_fit.to_str().unwrap()]);
    assert!(e.contains("params.toml"), "{e}");
    let broken = tmp.path().join("broken.toml");
    fs::write(&broken, "na = \"wide\"\n").unwrap();
    let e = run(&["--params", broken.to_str().unwrap()]);
    assert!(e.contains("malformed"), "{e}");
    let e = run(&[]);
    assert!(e.contains("--fits") || e.contains("--params"), "{e}");
    let e = fail(
        &dgmn()
            .arg("synth")
            .arg("--merge")
            .arg(tmp.path())
            .output()
            .unwrap(),
    );
    assert!(e.contains("dataset.toml"), "{e}");
}
