//! `dgmn synth` on job arrays, WebDataset shards and sharp-image folders,
//! with the built binary: `--shard auto` from the Slurm and Kubernetes
//! variables for every index, then `--merge`, equals a one-machine run byte
//! for byte (PNG and WebDataset layouts); WebDataset resume and atomic
//! shards; `--sharp-dir` crops, resume and `--index`; clear errors.

mod common;

use std::fs;
use std::path::Path;
use std::process::Output;

use common::{dgmn, fail, files, ok, params_file};

fn synth(params: &Path, out: &Path, extra: &[&str], env: &[(&str, String)]) -> Output {
    let mut cmd = dgmn();
    cmd.args([
        "synth", "--quiet", "--seed", "3", "--size", "48", "--count", "7",
    ])
    .arg("--params")
    .arg(params)
    .arg("--out")
    .arg(out)
    .args(extra);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

fn merge(dir: &Path) {
    ok(&dgmn().args(["synth", "--merge"]).arg(dir).output().unwrap());
}

#[test]
fn job_arrays_merge_to_the_one_machine_dataset_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let params = params_file(tmp.path());
    for format in [
        &["--format", "png"][..],
        &["--format", "webdataset", "--shard-size", "2"],
    ] {
        let one = tmp.path().join(format!("one-{}", format[1]));
        ok(&synth(&params, &one, format, &[]));
        let reference = files(&one);
        assert!(reference.len() > 4, "{:?}", reference.keys());
        // Slurm: --array=1-3 (MIN 1), every task with its own variables.
        let slurm = tmp.path().join(format!("slurm-{}", format[1]));
        for id in 1..=3 {
            let env = [
                ("SLURM_ARRAY_TASK_ID", id.to_string()),
                ("SLURM_ARRAY_TASK_MIN", "1".into()),
                ("SLURM_ARRAY_TASK_MAX", "3".into()),
                ("SLURM_ARRAY_TASK_COUNT", "3".into()),
            ];
            let mut extra = format.to_vec();
            extra.extend(["--shard", "auto"]);
            ok(&synth(&params, &slurm, &extra, &env));
        }
        merge(&slurm);
        assert_eq!(files(&slurm), reference, "Slurm {}", format[1]);
        // Kubernetes Indexed Job with 3 completions.
        let k8s = tmp.path().join(format!("k8s-{}", format[1]));
        for index in 0..3 {
            let mut extra = format.to_vec();
            extra.extend(["--shard", "auto", "--shards", "3"]);
            ok(&synth(
                &params,
                &k8s,
                &extra,
                &[("JOB_COMPLETION_INDEX", index.to_string())],
            ));
        }
        merge(&k8s);
        assert_eq!(files(&k8s), reference, "Kubernetes {}", format[1]);
    }
}

#[test]
fn shard_auto_without_an_engine_says_what_to_do() {
    let tmp = tempfile::tempdir().unwrap();
    let params = params_file(tmp.path());
    let e = fail(&synth(
        &params,
        &tmp.path().join("d"),
        &["--shard", "auto"],
        &[],
    ));
    assert!(
        e.contains("SLURM_ARRAY_TASK_ID") && e.contains("JOB_COMPLETION_INDEX"),
        "{e}"
    );
    let e = fail(&synth(
        &params,
        &tmp.path().join("d"),
        &["--shard", "auto"],
        &[("JOB_COMPLETION_INDEX", "1".into())],
    ));
    assert!(e.contains("--shards M"), "{e}");
}

#[test]
fn webdataset_shards_resume_and_read_back() {
    let tmp = tempfile::tempdir().unwrap();
    let params = params_file(tmp.path());
    let out = tmp.path().join("wds");
    let args = ["--format", "webdataset", "--shard-size", "3"];
    ok(&synth(&params, &out, &args, &[]));
    let names: Vec<String> = (0..3).map(|t| format!("shard-{t:06}.tar")).collect();
    for n in &names {
        assert!(out.join(n).is_file(), "{n}");
    }
    assert!(!out.join("sharp").exists(), "no empty PNG folders");
    // Members, in order, with the manifest row as JSON.
    let mut ar = tar::Archive::new(fs::File::open(out.join(&names[2])).unwrap());
    let mut members = Vec::new();
    for e in ar.entries().unwrap() {
        let mut e = e.unwrap();
        let name = e.path().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".json") {
            let mut text = String::new();
            std::io::Read::read_to_string(&mut e, &mut text).unwrap();
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            assert_eq!(v["index"], 6);
            assert_eq!(v["degraded"], "degraded/000006.png");
        }
        members.push(name);
    }
    assert_eq!(
        members,
        ["000006.sharp.png", "000006.degraded.png", "000006.json"]
    );
    let before = files(&out);
    // A killed run: one shard truncated, a temporary left behind.
    let t1 = out.join(&names[1]);
    let bytes = fs::read(&t1).unwrap();
    fs::write(&t1, &bytes[..bytes.len() / 2]).unwrap();
    fs::write(out.join(format!(".{}.999-0.tmp", names[0])), b"junk").unwrap();
    let msg = synth(&params, &out, &args, &[]);
    ok(&msg);
    assert!(String::from_utf8_lossy(&msg.stderr).contains("1 tar shards written"));
    assert_eq!(files(&out), before);
    // Another layout is refused, in both directions.
    let e = fail(&synth(
        &params,
        &out,
        &["--format", "webdataset", "--shard-size", "4"],
        &[],
    ));
    assert!(e.contains("layout.toml"), "{e}");
    let e = fail(&synth(&params, &out, &[], &[]));
    assert!(e.contains("webdataset"), "{e}");
}

#[test]
fn sharp_folder_crops_resume_and_index() {
    let tmp = tempfile::tempdir().unwrap();
    let params = params_file(tmp.path());
    let src = tmp.path().join("photos");
    fs::create_dir_all(src.join("sub")).unwrap();
    let img = image::RgbImage::from_fn(90, 70, |x, y| {
        image::Rgb([(x * 3) as u8, (y * 3) as u8, ((x + y) % 256) as u8])
    });
    img.save(src.join("b.jpg")).unwrap();
    let gray = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(64, 80, |x, y| {
        image::Luma([(x * 900 + y * 300) as u16])
    });
    gray.save(src.join("sub").join("a.png")).unwrap();
    let out = tmp.path().join("ds");
    let sd = src.display().to_string();
    ok(&synth(&params, &out, &["--sharp-dir", &sd], &[]));
    let manifest = fs::read_to_string(out.join("manifest.csv")).unwrap();
    let rows: Vec<&str> = manifest.lines().collect();
    assert!(
        rows[0].starts_with("index,seed,source,top,left,"),
        "{}",
        rows[0]
    );
    assert_eq!(rows.len(), 8);
    assert!(
        rows[1].contains(",b.jpg,") && rows[2].contains(",sub/a.png,"),
        "{manifest}"
    );
    // The sharp image is the crop the manifest names.
    let f: Vec<&str> = rows[2].split(',').collect();
    let (top, left): (usize, usize) = (f[3].parse().unwrap(), f[4].parse().unwrap());
    let full = dgmn_io_read(&src.join("sub").join("a.png"));
    let crop = dgmn_io_read(&out.join("sharp").join("000001.png"));
    for r in 0..48 {
        for c in 0..48 {
            assert!((crop[r][c] - full[top + r][left + c]).abs() < 1e-6);
        }
    }
    let before = files(&out);
    fs::remove_file(out.join("degraded").join("000004.png")).unwrap();
    ok(&synth(&params, &out, &["--sharp-dir", &sd], &[]));
    assert_eq!(files(&out), before);
    let row = ok(&synth(
        &params,
        &tmp.path().join("one"),
        &["--sharp-dir", &sd, "--index", "5"],
        &[],
    ));
    assert!(row.lines().nth(1).unwrap() == rows[6], "{row}");
    assert_eq!(
        fs::read(tmp.path().join("one").join("degraded").join("000005.png")).unwrap(),
        before["degraded/000005.png"]
    );
    // A changed folder (another image) is refused; a too-small image is named.
    fs::copy(src.join("b.jpg"), src.join("c.jpg")).unwrap();
    let e = fail(&synth(&params, &out, &["--sharp-dir", &sd], &[]));
    assert!(e.contains("layout.toml"), "{e}");
    let small = tmp.path().join("small");
    fs::create_dir_all(&small).unwrap();
    image::GrayImage::new(40, 60)
        .save(small.join("tiny.png"))
        .unwrap();
    let e = fail(&synth(
        &params,
        &tmp.path().join("big"),
        &["--sharp-dir", &small.display().to_string()],
        &[],
    ));
    assert!(e.contains("tiny.png") && e.contains("smaller"), "{e}");
}

/// A 16-bit gray PNG as rows of values in [0, 1].
fn dgmn_io_read(p: &Path) -> Vec<Vec<f32>> {
    let img = image::open(p).unwrap().into_luma16();
    (0..img.height())
        .map(|y| {
            (0..img.width())
                .map(|x| f32::from(img.get_pixel(x, y)[0]) / 65535.0)
                .collect()
        })
        .collect()
}
