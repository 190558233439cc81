//! Quick end-to-end runs of the droplet studies on the committed fixtures
//! (`fixtures/droplets`, 3 images, 2 seeds, 6 agents × 4 iterations): every
//! study writes its files, tables are complete, a rerun reuses every
//! recorded run, a torn last line is redone, and the recovery study refuses
//! a folder without hidden parameters.

use dgmn_degrade::{Model, ParamRanges};
use dgmn_experiments::droplets::recovery::recovery;
use dgmn_experiments::droplets::study::{DropletProtocol, ImageSet, manual_params, raw_path};
use dgmn_experiments::droplets::tables::{fig9, table4, table5, table6};
use dgmn_experiments::runner::RunOptions;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/droplets")
}

fn quick() -> (DropletProtocol, ImageSet) {
    let proto = DropletProtocol::default().quick();
    let set = ImageSet::load(&fixtures(), None, proto.max_images).unwrap();
    assert_eq!(set.images.len(), 3);
    (proto, set)
}

fn exists_nonempty(p: &Path) {
    let len = std::fs::metadata(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .len();
    assert!(len > 0, "{} is empty", p.display());
}

#[test]
fn quick_table4_writes_a_complete_table_and_resumes() {
    let (proto, set) = quick();
    let dir = tempfile::tempdir().unwrap();
    let out = table4(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    // 3 images × (3 algorithms + manual + manual M1) × 2 seeds.
    assert_eq!(out.stats.total, 3 * 5 * 2, "{:?}", out.stats);
    assert_eq!(out.stats.executed, out.stats.total);
    for f in &out.files {
        exists_nonempty(f);
    }
    assert!(
        out.files
            .iter()
            .any(|f| f.extension().is_some_and(|e| e == "png"))
    );
    for name in [
        "X1",
        "X2",
        "X3",
        "MISABO",
        "SABO",
        "CMA-ES",
        "manual",
        "Improvement",
    ] {
        assert!(out.markdown.contains(name), "table 4 lacks {name}");
    }
    assert!(!out.markdown.contains("NaN"));

    // A rerun reuses everything and writes the same table.
    let again = table4(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    assert_eq!(again.stats.reused, again.stats.total);
    assert_eq!(again.stats.executed, 0);
    assert_eq!(again.markdown, out.markdown);

    // A half-written last line is cut off and its run redone, same table.
    let raw = raw_path(dir.path(), &set);
    let text = std::fs::read_to_string(&raw).unwrap();
    std::fs::write(&raw, &text[..text.len() - 40]).unwrap();
    let repaired = table4(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    assert!(repaired.stats.repaired_tail, "{:?}", repaired.stats);
    assert_eq!(repaired.stats.executed, 1);
    assert_eq!(repaired.markdown, out.markdown);
}

/// A sharp backlit droplet photograph (edge ≈ 2 px, mild deterministic texture), as the
/// real photographs are: its camera ranges stop far below Table 3's blur.
fn sharp_photo(shift: f64) -> ndarray::Array2<f32> {
    ndarray::Array2::from_shape_fn((160, 160), |(r, c)| {
        let d = ((r as f64 - 80.0).powi(2) + (c as f64 - 80.0 - shift).powi(2)).sqrt();
        let hash = ((r * 7919 + c * 104_729) % 97) as f64 / 97.0 - 0.5;
        (0.2 + 0.6 * 0.5 * (1.0 + ((d - 30.0) / 1.0).tanh()) + 0.02 * hash) as f32
    })
}

/// A camera set (`--camera`: each image's own ranges and noise, as `dgmn fit` sets it up) of
/// sharp photographs runs Table 4 and Figure 9 with the manual baseline at Table 3's centre,
/// outside the images' ranges (its renderer is planned for both).
#[test]
fn quick_camera_set_runs_table4_and_figure9() {
    let proto = DropletProtocol::default().quick();
    let photos = tempfile::tempdir().unwrap();
    for k in 0..2 {
        let p = photos.path().join(format!("x{}.png", k + 1));
        dgmn_io::write_gray(&p, &sharp_photo(k as f64 * 3.0), dgmn_io::BitDepth::Eight).unwrap();
    }
    let set = ImageSet::load_camera(photos.path(), proto.max_images).unwrap();
    assert!(
        set.camera && set.label.ends_with("-camera"),
        "{}",
        set.label
    );
    assert!(set.images.iter().all(|c| c.noise.is_some()));
    let manual = manual_params(Model::Dgmn, &ParamRanges::table3()).unwrap();
    for c in &set.images {
        assert!(
            c.ranges.kd[1] < manual.kd,
            "{}: kd range {:?} should stop below Table 3's centre {}",
            c.name,
            c.ranges.kd,
            manual.kd
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let out = table4(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    assert_eq!(out.stats.executed, out.stats.total);
    assert!(out.markdown.contains("manual M1") && !out.markdown.contains("NaN"));
    let f9 = fig9(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    for f in out.files.iter().chain(&f9.files) {
        exists_nonempty(f);
    }
}

#[test]
fn quick_ablations_and_figure9() {
    let (proto, set) = quick();
    let dir = tempfile::tempdir().unwrap();
    let t5 = table5(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    for m in ["M1", "M2", "M3", "DGMN"] {
        assert!(t5.markdown.contains(m), "table 5 lacks {m}");
    }
    let t6 = table6(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    for v in ["V1", "V2", "V3", "V4"] {
        assert!(t6.markdown.contains(v), "table 6 lacks {v}");
    }
    // Table 6's V1 (SABO) and V4 (MISABO) on DGMN are Table 5's or each
    // other's runs: the shared raw store reuses what is recorded.
    let f9 = fig9(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    assert!(f9.stats.reused > 0, "{:?}", f9.stats);
    for f in t5.files.iter().chain(&t6.files).chain(&f9.files) {
        exists_nonempty(f);
    }
}

#[test]
fn quick_recovery_reports_a_verdict_and_refuses_photos_without_truth() {
    let (proto, set) = quick();
    let dir = tempfile::tempdir().unwrap();
    let out = recovery(&set, &proto, dir.path(), RunOptions::default()).unwrap();
    // 3 images × 2 metrics × 2 algorithms × 1 seed.
    assert_eq!(out.stats.total, 3 * 2 * 2);
    assert!(proto.recovery_metrics.contains(&out.best_metric));
    assert!(out.markdown.contains("Verdict"));
    assert!(out.markdown.contains("NA·k_s"));
    assert!(out.markdown.contains("Paired check"));
    for f in &out.files {
        exists_nonempty(f);
    }

    // A folder of images without hidden_params.toml is not a fixture set.
    let photos = tempfile::tempdir().unwrap();
    std::fs::copy(fixtures().join("X1.png"), photos.path().join("x1.png")).unwrap();
    let set = ImageSet::load(photos.path(), None, 0).unwrap();
    let err = recovery(&set, &proto, dir.path(), RunOptions::default()).unwrap_err();
    assert!(err.to_string().contains("hidden_params.toml"), "{err}");
}
