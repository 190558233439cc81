//! End-to-end tests of `dgmn camera` and `dgmn synth --camera` with the built binary: a model
//! from a folder (resumed on a rerun), samples regenerated one by one, the dataset's identity
//! holding the camera, and the bad inputs of a camera folder with their exact exit codes.

mod common;

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use common::{code, dgmn, fixture};
use ndarray::Array2;

/// A folder with the fixtures X1 and X3 and a small fit configuration.
fn setup(dir: &Path) -> (PathBuf, PathBuf) {
    let photos = dir.join("photos");
    fs::create_dir_all(&photos).unwrap();
    for n in ["X1", "X3"] {
        fs::copy(
            fixture(&format!("{n}.png")),
            photos.join(format!("{n}.png")),
        )
        .unwrap();
    }
    let cfg = dir.join("fit.toml");
    fs::write(&cfg, "[fit]\nagents = 6\niters = 2\nrefine_ideal = false\n").unwrap();
    (photos, cfg)
}

fn camera(photos: &Path, out: &Path, cfg: &Path, extra: &[&str]) -> Output {
    dgmn()
        .args(["camera", "--quiet", "--samples", "2", "--photos"])
        .arg(photos)
        .arg("--out")
        .arg(out)
        .arg("--config")
        .arg(cfg)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_camera_model_resumes_and_its_dataset_regenerates_and_knows_its_camera() {
    let tmp = tempfile::tempdir().unwrap();
    let (photos, cfg) = setup(tmp.path());
    let cam = tmp.path().join("cam");
    let t = code(&camera(&photos, &cam, &cfg, &[]), 0);
    assert!(t.contains("2 fitted now, 0 reused"), "{t}");
    for f in [
        "camera.toml",
        "report.md",
        "samples.png",
        "fits/X1/record.json",
        "fits/X3/params.toml",
    ] {
        assert!(cam.join(f).is_file(), "{f} missing");
    }
    // A rerun reuses both fits; a changed photograph is fitted again.
    let t = code(&camera(&photos, &cam, &cfg, &[]), 0);
    assert!(t.contains("0 fitted now, 2 reused"), "{t}");
    fs::copy(fixture("X5.png"), photos.join("X3.png")).unwrap();
    let t = code(&camera(&photos, &cam, &cfg, &[]), 0);
    assert!(t.contains("1 fitted now, 1 reused"), "{t}");
    // A record made by a version whose records differ (another revision) is refitted.
    let rec = cam.join("fits/X1/record.json");
    let text = fs::read_to_string(&rec).unwrap();
    let rev = format!("\"revision\": {}", dgmn_camera::RECORD_REVISION);
    assert!(text.contains(&rev), "{text}");
    fs::write(&rec, text.replace(&rev, "\"revision\": 0")).unwrap();
    let t = code(&camera(&photos, &cam, &cfg, &[]), 0);
    assert!(t.contains("1 fitted now, 1 reused"), "{t}");
    // A dataset of the camera; --index i regenerates sample i bit for bit.
    let ds = tmp.path().join("ds");
    let synth = |out: &Path, cam: &Path, extra: &[&str]| {
        dgmn()
            .args([
                "synth", "--quiet", "--seed", "3", "--count", "6", "--size", "96", "--camera",
            ])
            .arg(cam)
            .arg("--out")
            .arg(out)
            .args(extra)
            .output()
            .unwrap()
    };
    code(&synth(&ds, &cam, &[]), 0);
    let toml = fs::read_to_string(ds.join("dataset.toml")).unwrap();
    assert!(
        toml.contains("[config.camera]") && toml.contains("X1.png"),
        "{toml}"
    );
    let one = tmp.path().join("one");
    code(&synth(&one, &cam, &["--index", "4"]), 0);
    for sub in ["sharp", "degraded"] {
        assert_eq!(
            fs::read(ds.join(sub).join("000004.png")).unwrap(),
            fs::read(one.join(sub).join("000004.png")).unwrap(),
            "{sub}"
        );
    }
    let manifest = fs::read_to_string(ds.join("manifest.csv")).unwrap();
    assert!(
        manifest
            .lines()
            .skip(1)
            .all(|l| l.split(',').nth(2) == Some("camera")),
        "{manifest}"
    );
    // Crops have no nozzle: the column says so on every row.
    let col = manifest
        .lines()
        .next()
        .and_then(|h| h.split(',').position(|c| c == "nozzle"))
        .expect("a nozzle column");
    assert!(
        manifest
            .lines()
            .skip(1)
            .all(|l| l.split(',').nth(col) == Some("0")),
        "{manifest}"
    );
    // Another camera on the same --out is refused, naming the camera.
    let photos2 = tmp.path().join("photos2");
    fs::create_dir_all(&photos2).unwrap();
    fs::copy(fixture("X1.png"), photos2.join("X1.png")).unwrap();
    let cam2 = tmp.path().join("cam2");
    code(&camera(&photos2, &cam2, &cfg, &[]), 0);
    let t = code(&synth(&ds, &cam2, &[]), 1);
    assert!(
        t.contains("config.camera") || t.contains("config.centres"),
        "{t}"
    );
    // An old camera directory says how to rebuild it.
    let old = tmp.path().join("old");
    fs::create_dir_all(&old).unwrap();
    let text_old = fs::read_to_string(cam.join("camera.toml"))
        .unwrap()
        .replace("format = 1", "format = 0");
    fs::write(old.join("camera.toml"), text_old).unwrap();
    let t = code(&synth(&tmp.path().join("ds3"), &old, &[]), 1);
    assert!(
        t.contains("format 0") && t.contains("dgmn camera --photos"),
        "{t}"
    );
    let t = code(&synth(&tmp.path().join("ds4"), &photos, &[]), 1);
    assert!(
        t.contains("camera.toml") && t.contains("dgmn camera"),
        "{t}"
    );
    // --shapes belongs to procedural scenes: with a camera it is a usage error, not ignored.
    let t = code(
        &synth(&tmp.path().join("ds5"), &cam, &["--shapes", "round"]),
        2,
    );
    assert!(t.contains("--shapes chooses procedural"), "{t}");
    assert!(!tmp.path().join("ds5").exists());
}

fn write_png(path: &Path, img: &Array2<f32>) {
    dgmn_io::write_gray(path, img, dgmn_io::BitDepth::Eight).unwrap();
}

#[test]
fn bad_camera_folders_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let (photos, cfg) = setup(tmp.path());
    let cam = tmp.path().join("cam");
    // An empty folder.
    let empty = tmp.path().join("empty");
    fs::create_dir_all(&empty).unwrap();
    let t = code(&camera(&empty, &cam, &cfg, &[]), 1);
    assert!(t.contains("holds no photograph"), "{t}");
    // An unreadable photograph: named, skipped, exit 1 at the end (the model is still made
    // from the others); --keep-going exits 0.
    fs::write(photos.join("broken.png"), b"\x89PNG\r\n\x1a\nnot a png").unwrap();
    let t = code(&camera(&photos, &cam, &cfg, &[]), 1);
    assert!(
        t.contains("broken.png") && t.contains("1 of 3 photographs"),
        "{t}"
    );
    assert!(cam.join("camera.toml").is_file());
    code(&camera(&photos, &cam, &cfg, &["--keep-going"]), 0);
    fs::remove_file(photos.join("broken.png")).unwrap();
    // A folder mixing sizes: refused, each kind named with its photographs.
    write_png(
        &photos.join("small.png"),
        &Array2::from_elem((80, 100), 0.6),
    );
    let t = code(&camera(&photos, &cam, &cfg, &[]), 1);
    assert!(
        t.contains("mixes 2 kinds") && t.contains("small.png") && t.contains("100×80"),
        "{t}"
    );
    fs::remove_file(photos.join("small.png")).unwrap();
    // A frame with only a nozzle: the fit says no drop was found, the camera has no model.
    let frame = Array2::from_shape_fn((768, 1024), |(r, c)| {
        if c < 120 && (200..568).contains(&r) {
            0.02
        } else {
            0.6
        }
    });
    let frames = tmp.path().join("frames");
    fs::create_dir_all(&frames).unwrap();
    write_png(&frames.join("nozzle.png"), &frame);
    let o = dgmn()
        .args(["fit", "--quiet", "--real"])
        .arg(frames.join("nozzle.png"))
        .arg("--out")
        .arg(tmp.path().join("fit"))
        .output()
        .unwrap();
    let t = code(&o, 1);
    assert!(
        t.contains("no drop found") && t.contains("touch the frame's edge"),
        "{t}"
    );
    let t = code(&camera(&frames, &tmp.path().join("cam3"), &cfg, &[]), 1);
    assert!(
        t.contains("nozzle.png") && t.contains("none of the 1 photographs"),
        "{t}"
    );
    // Usage errors are 2.
    let o = dgmn()
        .args(["camera", "--photos"])
        .arg(&photos)
        .output()
        .unwrap();
    code(&o, 2);
}
