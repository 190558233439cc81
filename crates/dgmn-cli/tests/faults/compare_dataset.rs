//! `dgmn compare --dataset PHOTOS DATASET`: a small run that writes its three files, the usage
//! errors (exit 2) and the bad inputs (exit 1, or a run that goes on and lists what it left out).

use std::ffi::OsStr;
use std::fs;
use std::path::{Path, PathBuf};

use dgmn_io::BitDepth;
use ndarray::Array2;

use crate::common::*;

/// A noisy droplet image `h`×`w` with a drop of radius `r` at `(cx, cy)` (none when `r` is 0),
/// noise from a seeded LCG (σ ≈ 0.02).
fn noisy(h: usize, w: usize, cx: f32, cy: f32, r: f32, seed: u64) -> Array2<f32> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut uniform = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    Array2::from_shape_fn((h, w), |(i, j)| {
        let d = (i as f32 - cy).hypot(j as f32 - cx);
        let base = if r > 0.0 && d < r { 0.1 } else { 0.7 };
        // A sum of four uniforms: roughly normal, σ = 0.02.
        let n: f32 = (0..4).map(|_| uniform() - 0.5).sum::<f32>() * 0.02 / (4.0f32 / 12.0).sqrt();
        (base + n).clamp(0.0, 1.0)
    })
}

fn write(dir: &Path, name: &str, img: &Array2<f32>) -> PathBuf {
    fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    dgmn_io::write_gray(&p, img, BitDepth::Eight).unwrap();
    p
}

/// `n` crops of 64×64 in `dir`.
fn crops(dir: &Path, prefix: &str, n: usize, seed: u64) {
    for i in 0..n {
        let k = seed + i as u64;
        let img = noisy(
            64,
            64,
            30.0 + (k % 5) as f32,
            33.0 - (k % 3) as f32,
            14.0 + (k % 4) as f32,
            k,
        );
        write(dir, &format!("{prefix}{i:02}.png"), &img);
    }
}

fn run_dataset(extra: &[&OsStr], photos: &Path, dataset: &Path) -> Run {
    let mut args: Vec<&OsStr> = vec![OsStr::new("compare"), OsStr::new("--dataset")];
    args.extend_from_slice(extra);
    args.push(photos.as_os_str());
    args.push(dataset.as_os_str());
    run(args)
}

#[test]
fn compare_dataset_writes_its_report_and_lists_what_it_left_out() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let photos = d.join("photos");
    // Two whole frames (a nozzle at the left edge, a drop), a frame without a drop, a broken file.
    for (k, name) in ["f1.png", "f2.png"].iter().enumerate() {
        let mut f = noisy(
            240,
            320,
            150.0 + 20.0 * k as f32,
            120.0,
            15.0,
            50 + k as u64,
        );
        for y in 100..140 {
            for x in 0..40 {
                f[[y, x]] = 0.05;
            }
        }
        write(&photos, name, &f);
    }
    write(&photos, "nodrop.png", &noisy(240, 320, 0.0, 0.0, 0.0, 9));
    fs::write(photos.join("broken.png"), b"not a png").unwrap();
    // A `dgmn synth`-like directory: its images are in degraded/ (sharp/ is not the dataset).
    let ds = d.join("ds");
    crops(&ds.join("degraded"), "s", 12, 100);
    for i in 0..12 {
        write(&ds.join("sharp"), &format!("s{i:02}.png"), &droplet(64));
    }
    fs::write(ds.join("manifest.csv"), "index\n").unwrap();
    let out = d.join("out");
    let r = run_dataset(
        &[
            OsStr::new("--permutations"),
            OsStr::new("5"),
            OsStr::new("--crops-per-frame"),
            OsStr::new("5"),
            OsStr::new("--crop-placement"),
            OsStr::new("clear-of-nozzle"),
            OsStr::new("--auc-pooling"),
            OsStr::new("pooled"),
            OsStr::new("--out"),
            out.as_os_str(),
        ],
        &photos,
        &ds,
    );
    success(&r);
    for needle in [
        "KS D",
        "in range?",
        "AUC − floor",
        "blocks × logistic",
        "scene × forest",
    ] {
        assert!(
            r.stdout.contains(needle),
            "stdout lacks {needle:?}:\n{}",
            r.stdout
        );
    }
    assert!(
        r.stdout.contains("left out: photos broken.png"),
        "{}",
        r.stdout
    );
    assert!(
        r.stdout.contains("left out: photos nodrop.png"),
        "{}",
        r.stdout
    );
    let json: serde_json::Value =
        serde_json::from_slice(&fs::read(out.join("dataset_realism.json")).unwrap()).unwrap();
    assert_eq!(json["crop_size"], serde_json::json!([64, 64]));
    assert_eq!(json["options"]["crop_placement"], "clear_of_nozzle");
    assert_eq!(json["options"]["auc_pooling"], "pooled");
    assert_eq!(json["photos"]["measured"], 10);
    assert_eq!(json["photos"]["groups"], 2);
    assert_eq!(json["samples"]["measured"], 10);
    assert_eq!(json["samples"]["inputs"], 12);
    let used = json["samples_used"].as_array().unwrap();
    assert!(
        used.iter().all(|n| n.as_str().unwrap().starts_with('s')),
        "{used:?}"
    );
    assert_eq!(json["statistics"].as_array().unwrap().len(), 11);
    assert_eq!(json["tests"].as_array().unwrap().len(), 10);
    let windows: Vec<&serde_json::Value> = json["photo_crops"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| &c["window"])
        .collect();
    assert!(
        windows
            .iter()
            .all(|w| w.as_array().is_some_and(|a| a.len() == 4))
    );
    let skipped: Vec<String> = json["skipped"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap().to_string())
        .collect();
    assert!(skipped.contains(&"broken.png".to_string()), "{skipped:?}");
    // 64-px crops leave too little background for the noise texture: named per image.
    let unmeasured = json["unmeasured"].as_array().unwrap();
    assert!(
        unmeasured
            .iter()
            .any(|u| u["statistic"] == "noise_lag1" && u["reason"].as_str().is_some()),
        "{unmeasured:?}"
    );
    let md = fs::read_to_string(out.join("dataset_realism.md")).unwrap();
    assert!(
        md.contains("## Scene statistics") && md.contains("## Classifiers"),
        "{md}"
    );
    let png = fs::read(out.join("montage.png")).unwrap();
    assert!(dgmn_io::check_png("montage.png", &png).is_ok());

    // The same run with a closed or full stdout.
    output_faults(&[
        OsStr::new("compare"),
        OsStr::new("--dataset"),
        OsStr::new("--permutations=0"),
        photos.as_os_str(),
        ds.as_os_str(),
    ]);
}

#[test]
fn compare_dataset_usage_errors_exit_2() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    crops(&d.join("p"), "p", 2, 0);
    let (p, s) = (d.join("p"), d.join("p"));
    let r = run([
        OsStr::new("compare"),
        OsStr::new("--dataset"),
        p.as_os_str(),
    ]);
    fault_code(&r, "required", Some(2));
    for (args, needle) in [
        (vec!["compare", "--size", "64"], "--dataset"),
        (vec!["compare", "--groups", "g.tsv"], "--dataset"),
        (
            vec!["compare", "--dataset", "--crops-per-frame", "0"],
            "crops-per-frame",
        ),
        (vec!["compare", "--dataset", "--samples", "0"], "samples"),
        (vec!["compare", "--dataset", "--size", "abc"], "size"),
        (
            vec!["compare", "--dataset", "--lowpass-sigma", "3"],
            "lowpass-sigma",
        ),
        (vec!["compare", "--dataset", "--seed", "x"], "seed"),
        (
            vec!["compare", "--dataset", "--crop-placement", "off"],
            "clear-of-nozzle",
        ),
        (vec!["compare", "--crop-placement", "centred"], "--dataset"),
        (
            vec!["compare", "--dataset", "--auc-pooling", "mean"],
            "within-fold",
        ),
    ] {
        let mut a: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
        a.push(p.as_os_str());
        a.push(s.as_os_str());
        let r = run(a);
        fault_code(&r, needle, Some(2));
    }
}

#[test]
fn compare_dataset_bad_input_exits_1_and_names_it() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let photos = d.join("photos");
    crops(&photos, "p", 8, 0);
    let samples = d.join("samples");
    crops(&samples, "s", 8, 50);
    let quick = [OsStr::new("--permutations"), OsStr::new("0")];

    // Not folders, missing, empty.
    let file = photos.join("p00.png");
    fault_code(&run_dataset(&quick, &file, &samples), "p00.png", Some(1));
    fault_code(
        &run_dataset(&quick, &d.join("nowhere"), &samples),
        "nowhere",
        Some(1),
    );
    let empty = d.join("empty");
    fs::create_dir_all(&empty).unwrap();
    fs::write(empty.join("notes.txt"), "no image here").unwrap();
    fault_code(
        &run_dataset(&quick, &empty, &samples),
        "holds no image",
        Some(1),
    );
    fault_code(&run_dataset(&quick, &photos, &empty), "empty", Some(1));

    // Mixed sizes in the dataset: the odd one and both sizes named.
    let mixed = d.join("mixed");
    crops(&mixed, "m", 3, 7);
    write(&mixed, "odd.png", &noisy(48, 56, 25.0, 24.0, 10.0, 3));
    let r = run_dataset(&quick, &photos, &mixed);
    fault_code(&r, "odd.png", Some(1));
    assert!(
        r.stderr.contains("56×48") && r.stderr.contains("64×64"),
        "{}",
        r.stderr
    );

    // A photo smaller than the crop.
    let small = d.join("small");
    write(&small, "tiny.png", &noisy(32, 32, 16.0, 16.0, 6.0, 1));
    fault_code(&run_dataset(&quick, &small, &samples), "tiny.png", Some(1));

    // --size that is not the dataset's.
    let r = run_dataset(
        &[OsStr::new("--size"), OsStr::new("80"), quick[0], quick[1]],
        &photos,
        &samples,
    );
    fault_code(&r, "crop_size", Some(1));

    // Every photo unreadable: nothing remains (named).
    let broken = d.join("broken");
    fs::create_dir_all(&broken).unwrap();
    fs::write(broken.join("a.png"), b"not a png").unwrap();
    fs::write(broken.join("b.png"), b"").unwrap();
    fault_code(&run_dataset(&quick, &broken, &samples), "a.png", Some(1));

    // Non-droplet images: nothing can be measured.
    let flat = d.join("flat");
    for i in 0..3 {
        write(
            &flat,
            &format!("flat{i}.png"),
            &Array2::from_elem((64, 64), 0.2 + 0.2 * i as f32),
        );
    }
    let r = run_dataset(&quick, &photos, &flat);
    fault_code(&r, "no samples image holds a drop", Some(1));
    assert!(r.stderr.contains("flat0.png"), "{}", r.stderr);
    let r = run_dataset(&quick, &flat, &samples);
    fault_code(&r, "no photos image holds a drop", Some(1));

    // Groups files: missing, malformed (file and line named), naming nothing.
    let groups = |text: Option<&str>, name: &str| -> Run {
        let g = d.join(name);
        if let Some(t) = text {
            fs::write(&g, t).unwrap();
        }
        run_dataset(
            &[OsStr::new("--groups"), g.as_os_str(), quick[0], quick[1]],
            &photos,
            &samples,
        )
    };
    fault_code(&groups(None, "missing.tsv"), "missing.tsv", Some(1));
    let r = groups(Some("p00.png\tA\np01.png\n"), "short.tsv");
    fault_code(&r, "short.tsv", Some(1));
    assert!(r.stderr.contains("line 2"), "{}", r.stderr);
    fault_code(
        &groups(Some("zz.png\tA\n"), "none.tsv"),
        "names none",
        Some(1),
    );
    // A MANIFEST-style groups file is accepted; photos share groups two by two.
    let manifest: String = std::iter::once("file\tsource_frame\tblob\n".to_string())
        .chain((0..8).map(|i| format!("p{i:02}.png\tframes/f{}.jpg\t0\n", i / 2)))
        .collect();
    let r = groups(Some(&manifest), "MANIFEST.tsv");
    success(&r);
    assert!(r.stdout.contains("(8 usable, 4 group(s))"), "{}", r.stdout);
}
