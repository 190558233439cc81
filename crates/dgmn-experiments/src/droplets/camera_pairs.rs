//! Are the camera's training pairs indistinguishable from its photographs? The leave-frames-out
//! study of `dgmn camera` + `dgmn synth --camera` (`cargo xtask camera-pairs`).
//!
//! For a set of photographs of one camera (whole frames, or crops with a source each):
//!
//! 1. every photograph is fitted once with the defaults of `dgmn fit` and turned into its
//!    camera record (cached in `OUT/fits/<stem>/record.json` with the photograph's CRC-32,
//!    the settings and `dgmn_camera::RECORD_REVISION`, as `dgmn camera` caches them: a record
//!    of another revision is refitted);
//! 2. for each split (seeded partitions of the sources into *train* and *test* halves), the
//!    camera model is made from the train records only, and three sets of 8-bit images are
//!    compared with the **test** photographs by `dgmn_measure::dataset::compare_datasets`
//!    (scene statistics, and classifiers with cross-validation grouped by source):
//!    * **camera**: samples of the train camera model (`dgmn synth --camera`);
//!    * **procedural**: the pipeline before camera models (`dgmn synth --fits --scene
//!      procedural` on the train fits: the paper's droplets and levels around the fitted blur,
//!      the measured noise, white);
//!    * **train photos**: crops of the train photographs themselves, grouped by source — the
//!      real-vs-real floor across sources: a perfect camera model is as hard to tell from the
//!      test photographs as the train photographs are;
//!    * **camera, grouped by state**: the same camera samples, each in the group of the camera
//!      state (the train photograph's record) it was drawn from. The floor's train crops come
//!      in groups (a frame's crops are near copies); grouping the samples by their camera
//!      state compares like with like: the same number of groups a side, the same
//!      cross-validation. (With the pooled AUC of the versions before, grouped sets of one
//!      distribution fell below 0.5 and samples each in their own group did not; the AUC
//!      within folds, `AucPooling::WithinFold`, removes that bias, and the grouping still
//!      matches the floor's variance.)
//!
//! The targets (issue 23): for every feature set, the camera samples' AUC is at most the
//! real-vs-real floor + 0.1; every statistic's sample median lies within the test photographs'
//! p5–p95. `compare_datasets` also reports its own floor (the test photographs split in halves
//! by source); with four test sources that floor rests on 2 × 2 sources and is noisy, so the
//! train-photos AUC is the floor the targets use.

use std::path::{Path, PathBuf};

use dgmn_camera::{CameraModel, PhotoRecord};
use dgmn_fit::{FitInput, FitSettings};
use dgmn_measure::dataset::{
    ClassifierKind, DatasetComparison, DatasetOptions, FeatureSet, LabelledImage, compare_datasets,
    prepare_photos,
};
use dgmn_optim::NoObserver;
use ndarray::Array2;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{ExpError, Result};

fn inv(e: impl std::fmt::Display) -> ExpError {
    ExpError::Invalid {
        name: "camera-pairs study",
        reason: e.to_string(),
    }
}

/// One photograph of the study.
#[derive(Debug, Clone)]
pub struct StudyPhoto {
    /// Its file.
    pub path: PathBuf,
    /// Its source (a frame; crops of one frame share it).
    pub group: String,
}

/// The settings of a study.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// A name for the report.
    pub name: String,
    /// Number of splits.
    pub splits: usize,
    /// Samples drawn per split and set.
    pub samples: usize,
    /// Image side of the samples and crops.
    pub size: usize,
    /// Seed of the splits, samples and crops.
    pub seed: u64,
    /// The comparison's options (crop count, folds, permutations, …).
    pub compare: DatasetOptions,
    /// Fit settings.
    pub fit: FitSettings,
}

/// What one split gave.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SplitResult {
    /// Train sources.
    pub train: Vec<String>,
    /// Test sources.
    pub test: Vec<String>,
    /// Camera samples against the test photographs.
    pub camera: DatasetComparison,
    /// Procedural samples against the test photographs.
    pub procedural: DatasetComparison,
    /// Train photographs against the test photographs.
    pub train_photos: DatasetComparison,
    /// The camera samples grouped by the camera state (train record) they were drawn from,
    /// against the test photographs (absent in results of older versions).
    #[serde(default)]
    pub camera_by_state: Option<DatasetComparison>,
}

/// The whole study.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudyResult {
    /// Its name.
    pub name: String,
    /// The photographs (file names).
    pub photos: Vec<String>,
    /// Photographs whose fit failed, with the reason.
    pub failed: Vec<(String, String)>,
    /// The splits.
    pub splits: Vec<SplitResult>,
}

#[derive(Serialize, Deserialize)]
struct Cached {
    photo_crc32: u32,
    settings: String,
    /// `dgmn_camera::RECORD_REVISION` of the version that made it (0: before revisions).
    #[serde(default)]
    revision: u32,
    record: PhotoRecord,
}

/// The camera record of `photo`, fitted now or reused from `cache/<stem>/record.json`.
fn record_of(photo: &StudyPhoto, cache: &Path, settings: &FitSettings) -> Result<PhotoRecord> {
    let bytes = std::fs::read(&photo.path).map_err(|e| ExpError::io(&photo.path, e))?;
    let crc = crc32fast::hash(&bytes);
    let stem = photo
        .path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "photo".into());
    let name = photo
        .path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let settings_text = settings.to_toml_string();
    let path = cache.join(&stem).join("record.json");
    if let Ok(text) = std::fs::read_to_string(&path)
        && let Ok(c) = serde_json::from_str::<Cached>(&text)
        && c.photo_crc32 == crc
        && c.settings == settings_text
        && c.revision == dgmn_camera::RECORD_REVISION
    {
        return Ok(c.record);
    }
    let kind = dgmn_io::FileKind::from_path(&photo.path).map_err(inv)?;
    let real = dgmn_io::decode_gray(&photo.path, &bytes, kind).map_err(inv)?;
    let jpeg = matches!(kind, dgmn_io::FileKind::Jpeg)
        .then(|| dgmn_io::jpeg_luma_table(&bytes))
        .flatten()
        .map(|table| dgmn_fit::JpegOrigin {
            table,
            grid_offset: [0, 0],
        });
    let input = FitInput {
        real,
        ideal: None,
        real_name: name.clone(),
        ideal_name: None,
        jpeg,
    };
    let mut prep = dgmn_fit::prepare(&input, settings, None).map_err(inv)?;
    let result = dgmn_fit::run(&mut prep, &mut NoObserver).map_err(inv)?;
    let outputs = dgmn_fit::build_outputs(&prep, &result).map_err(inv)?;
    let file = |n: &str| -> String {
        outputs
            .files
            .iter()
            .find(|(f, _)| f == n)
            .map(|(_, b)| String::from_utf8_lossy(b).into_owned())
            .unwrap_or_default()
    };
    let record = PhotoRecord::from_fit(
        &name,
        &photo.group,
        &prep.ideal,
        &file("params.toml"),
        &file("report.json"),
    )
    .map_err(inv)?;
    let dir = cache.join(&stem);
    std::fs::create_dir_all(&dir).map_err(|e| ExpError::io(&dir, e))?;
    for (n, b) in &outputs.files {
        if matches!(
            n.as_str(),
            "real.png" | "synthetic.png" | "ideal.png" | "panel.png"
        ) {
            dgmn_io::write_atomic(dir.join(n), b).map_err(inv)?;
        }
    }
    let c = Cached {
        photo_crc32: crc,
        settings: settings_text,
        revision: dgmn_camera::RECORD_REVISION,
        record: record.clone(),
    };
    dgmn_io::write_atomic(&path, serde_json::to_string(&c).map_err(inv)?.as_bytes())
        .map_err(inv)?;
    Ok(record)
}

/// Quantise to 8 bits, as `dgmn synth --bit-depth 8` writes.
fn eight_bit(img: &Array2<f32>) -> Array2<f32> {
    img.mapv(|v| (v.clamp(0.0, 1.0) * 255.0).round() / 255.0)
}

/// `n` degraded samples of `config`, 8-bit; each its own group, or with `states`, in the group
/// `state:NAME` of the centre (camera state) it was drawn around.
fn samples_of(
    config: dgmn_synth::SynthConfig,
    tag: &str,
    states: Option<&[String]>,
) -> Result<Vec<LabelledImage>> {
    let planner = dgmn_synth::Planner::new(config).map_err(inv)?;
    let n = planner.config().count;
    let chunks: Vec<Vec<u64>> = (0..n)
        .collect::<Vec<_>>()
        .chunks(8)
        .map(<[u64]>::to_vec)
        .collect();
    let out: Result<Vec<Vec<LabelledImage>>> = chunks
        .par_iter()
        .map(|idx| {
            let mut g = dgmn_synth::Generator::new(&planner).map_err(inv)?;
            idx.iter()
                .map(|&i| {
                    let plan = planner.plan(i).map_err(inv)?;
                    let (_, d) = g.generate(&plan).map_err(inv)?;
                    let mut img = LabelledImage::new(format!("{tag}-{i:04}"), eight_bit(d));
                    img.group = states
                        .and_then(|s| s.get(plan.fit))
                        .map(|n| format!("state:{n}"));
                    Ok(img)
                })
                .collect()
        })
        .collect();
    Ok(out?.into_iter().flatten().collect())
}

/// Run the study on `photos` (see the module docs); records are cached in `cache`; `progress`
/// gets a line per step.
///
/// # Errors
/// Unreadable photographs, fewer than two sources that could be fitted, comparison failures.
pub fn run(
    photos: &[StudyPhoto],
    opts: &StudyOptions,
    cache: &Path,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<StudyResult> {
    let fitted: Vec<(usize, std::result::Result<PhotoRecord, String>)> = photos
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let r = record_of(p, cache, &opts.fit).map_err(|e| e.to_string());
            progress(&format!(
                "{}: {}",
                p.path.display(),
                if r.is_ok() { "fitted" } else { "failed" }
            ));
            (i, r)
        })
        .collect();
    let mut records: Vec<(usize, PhotoRecord)> = Vec::new();
    let mut failed = Vec::new();
    for (i, r) in fitted {
        match r {
            Ok(rec) => records.push((i, rec)),
            Err(e) => failed.push((photos[i].path.display().to_string(), e)),
        }
    }
    let mut groups: Vec<String> = records
        .iter()
        .map(|(i, _)| photos[*i].group.clone())
        .collect();
    groups.sort();
    groups.dedup();
    if groups.len() < 2 {
        return Err(inv(format!(
            "{} sources could be fitted; a leave-sources-out study needs at least 2",
            groups.len()
        )));
    }
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(opts.seed);
    let mut splits = Vec::new();
    for s in 0..opts.splits {
        let mut g = groups.clone();
        g.shuffle(&mut rng);
        let half = g.len() / 2;
        let (mut train, mut test) = (g[..half].to_vec(), g[half..].to_vec());
        if s % 2 == 1 {
            std::mem::swap(&mut train, &mut test);
        }
        train.sort();
        test.sort();
        progress(&format!(
            "split {}: train {:?}, test {:?}",
            s + 1,
            train,
            test
        ));
        let in_set = |set: &[String]| -> Vec<usize> {
            records
                .iter()
                .enumerate()
                .filter(|(_, (i, _))| set.contains(&photos[*i].group))
                .map(|(k, _)| k)
                .collect()
        };
        let (tr, te) = (in_set(&train), in_set(&test));
        let train_records: Vec<PhotoRecord> = tr.iter().map(|&k| records[k].1.clone()).collect();
        let read = |k: usize| -> Result<LabelledImage> {
            let p = &photos[records[k].0];
            let img = dgmn_io::read_gray(&p.path).map_err(inv)?;
            Ok(LabelledImage {
                name: p
                    .path
                    .file_name()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                image: img,
                group: Some(p.group.clone()),
            })
        };
        let test_photos: Vec<LabelledImage> = te.iter().map(|&k| read(k)).collect::<Result<_>>()?;
        let train_photos: Vec<LabelledImage> =
            tr.iter().map(|&k| read(k)).collect::<Result<_>>()?;
        // The train photographs as crops of the size (frames are cut as the test ones are).
        let prepared = prepare_photos(
            &train_photos[..],
            (opts.size, opts.size),
            opts.compare.crops_per_frame,
            opts.compare.crop_placement,
            opts.seed ^ 0x7EA1,
        )
        .map_err(inv)?;
        let train_crops: Vec<LabelledImage> = prepared
            .crops
            .into_iter()
            .map(|c| LabelledImage {
                name: c.info.name,
                image: eight_bit(&c.image),
                group: Some(c.info.group),
            })
            .collect();
        let camera = CameraModel::from_records(train_records.clone()).map_err(inv)?;
        let mut cam_cfg = dgmn_synth::SynthConfig::for_camera(camera);
        cam_cfg.count = opts.samples as u64;
        cam_cfg.size = opts.size;
        cam_cfg.seed = opts.seed + s as u64;
        let state_names: Vec<String> = train_records.iter().map(|r| r.name.clone()).collect();
        let cam_by_state = samples_of(cam_cfg, "camera", Some(&state_names))?;
        let cam_samples: Vec<LabelledImage> = cam_by_state
            .iter()
            .cloned()
            .map(|mut x| {
                x.group = None;
                x
            })
            .collect();
        // The pipeline before camera models: `dgmn synth --fits --scene procedural`.
        let centres = train_records
            .iter()
            .map(|r| dgmn_synth::Centre {
                name: r.name.clone(),
                params: r.params,
                noise: Some(r.noise),
            })
            .collect();
        let mut proc_cfg = dgmn_synth::SynthConfig::new(centres);
        proc_cfg.ranges = train_records
            .iter()
            .map(|r| r.ranges)
            .reduce(|a, b| a.hull(&b))
            .unwrap_or_else(dgmn_degrade::ParamRanges::table3);
        proc_cfg.count = opts.samples as u64;
        proc_cfg.size = opts.size;
        proc_cfg.seed = opts.seed + s as u64;
        let proc_samples = samples_of(proc_cfg, "procedural", None)?;
        let compare = |samples: &[LabelledImage], what: &str| -> Result<DatasetComparison> {
            progress(&format!("split {}: comparing {what}", s + 1));
            compare_datasets(&test_photos, samples, &opts.compare).map_err(inv)
        };
        splits.push(SplitResult {
            camera: compare(&cam_samples, "camera samples")?,
            procedural: compare(&proc_samples, "procedural samples")?,
            train_photos: compare(&train_crops, "train photographs")?,
            camera_by_state: Some(compare(
                &cam_by_state,
                "camera samples grouped by camera state",
            )?),
            train,
            test,
        });
    }
    Ok(StudyResult {
        name: opts.name.clone(),
        photos: photos
            .iter()
            .map(|p| p.path.display().to_string())
            .collect(),
        failed,
        splits,
    })
}

fn auc_of(c: &DatasetComparison, f: FeatureSet, k: ClassifierKind) -> Option<f64> {
    c.tests
        .iter()
        .find(|t| t.feature_set == f && t.classifier == k)
        .and_then(|t| t.auc)
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn f2(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{x:.2}"))
}

/// The study's Markdown report.
pub fn markdown(r: &StudyResult) -> String {
    let mut t = format!("## {}\n\n", r.name);
    t.push_str(&format!(
        "{} photographs, {} splits of the sources into train and test halves; each split's camera \
         model is made from its train photographs only and judged on its test photographs.\n\n",
        r.photos.len(),
        r.splits.len()
    ));
    for (i, s) in r.splits.iter().enumerate() {
        t.push_str(&format!(
            "* split {}: train {}; test {}\n",
            i + 1,
            s.train.join(", "),
            s.test.join(", ")
        ));
    }
    if !r.failed.is_empty() {
        t.push_str("\nNot fitted:\n");
        for (n, e) in &r.failed {
            t.push_str(&format!("* {n}: {e}\n"));
        }
    }
    t.push_str(
        "\n### Classifiers: AUC against the test photographs (median over splits [min–max])\n\n\
         AUC over the pairs (photo, sample) that share a test fold (both scored by one model; \
         pooling every fold's scores pulls AUCs below 0.5 with few frames). \
         0.5 = cannot tell apart; the floor is the train photographs' own AUC against the test \
         photographs (sources differ from each other); target: camera ≤ floor + 0.1. *Grouped \
         by state*: the same samples, grouped by the camera state (train photograph) each was \
         drawn from, as the floor's crops are grouped by frame (like with like).\n\n\
         | features × classifier | camera samples | procedural (before) | floor: train photos | camera − floor | target met in splits | camera, grouped by state | grouped − floor | target met (grouped) | compare's own floor (test 2 × 2) | ≤ own floor + 0.1: samples / grouped |\n\
         |---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let range = |v: &[f64]| -> String {
        let m = median(v.to_vec());
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        if v.is_empty() {
            "–".into()
        } else {
            format!("{} [{lo:.2}–{hi:.2}]", f2(m))
        }
    };
    for f in FeatureSet::ALL {
        for k in [ClassifierKind::Logistic, ClassifierKind::Forest] {
            let cam: Vec<f64> = r
                .splits
                .iter()
                .filter_map(|s| auc_of(&s.camera, f, k))
                .collect();
            let pro: Vec<f64> = r
                .splits
                .iter()
                .filter_map(|s| auc_of(&s.procedural, f, k))
                .collect();
            let flo: Vec<f64> = r
                .splits
                .iter()
                .filter_map(|s| auc_of(&s.train_photos, f, k))
                .collect();
            let diffs: Vec<f64> = r
                .splits
                .iter()
                .filter_map(|s| Some(auc_of(&s.camera, f, k)? - auc_of(&s.train_photos, f, k)?))
                .collect();
            let met = diffs.iter().filter(|d| **d <= 0.1).count();
            let grouped: Vec<f64> = r
                .splits
                .iter()
                .filter_map(|s| auc_of(s.camera_by_state.as_ref()?, f, k))
                .collect();
            let gdiffs: Vec<f64> = r
                .splits
                .iter()
                .filter_map(|s| {
                    Some(
                        auc_of(s.camera_by_state.as_ref()?, f, k)? - auc_of(&s.train_photos, f, k)?,
                    )
                })
                .collect();
            let gmet = gdiffs.iter().filter(|d| **d <= 0.1).count();
            let own: Vec<f64> = r
                .splits
                .iter()
                .filter_map(|s| {
                    s.camera
                        .tests
                        .iter()
                        .find(|t| t.feature_set == f && t.classifier == k)
                        .and_then(|t| t.floor.as_ref().map(|fl| fl.mean))
                })
                .collect();
            // Against compare's own floor (the test photographs split 2 + 2 in the same run).
            let own_met = |pick: &dyn Fn(&SplitResult) -> Option<&DatasetComparison>| {
                let ex: Vec<f64> = r
                    .splits
                    .iter()
                    .filter_map(|s| {
                        pick(s)?
                            .tests
                            .iter()
                            .find(|t| t.feature_set == f && t.classifier == k)?
                            .excess
                    })
                    .collect();
                format!("{}/{}", ex.iter().filter(|e| **e <= 0.1).count(), ex.len())
            };
            let om = own_met(&|s| Some(&s.camera));
            let gom = own_met(&|s| s.camera_by_state.as_ref());
            t.push_str(&format!(
                "| {} × {} | {} | {} | {} | {} | {met}/{} | {} | {} | {gmet}/{} | {} | {om} / {gom} |\n",
                f.name(),
                k.name(),
                range(&cam),
                range(&pro),
                range(&flo),
                range(&diffs),
                diffs.len(),
                range(&grouped),
                range(&gdiffs),
                gdiffs.len(),
                range(&own),
            ));
        }
    }
    t.push_str(
        "\n### Scene statistics: medians (over splits) of the test photographs' p5 / median / p95, \
         and of the samples' medians; in range = the samples' median within the photographs' \
         p5–p95, counted over splits\n\n\
         | statistic | test photographs | camera samples | in range | procedural (before) | in range | train photographs |\n\
         |---|---|---|---|---|---|---|\n",
    );
    let names: Vec<String> = r
        .splits
        .first()
        .map(|s| {
            s.camera
                .statistics
                .iter()
                .map(|x| x.statistic.clone())
                .collect()
        })
        .unwrap_or_default();
    for name in names {
        let get =
            |c: &DatasetComparison| c.statistics.iter().find(|x| x.statistic == name).cloned();
        let pick = |f: &dyn Fn(&DatasetComparison) -> Option<f64>| -> Option<f64> {
            median(r.splits.iter().filter_map(|s| f(&s.camera)).collect())
        };
        let p5 = pick(&|c| get(c)?.photos.p5);
        let pm = pick(&|c| get(c)?.photos.median);
        let p95 = pick(&|c| get(c)?.photos.p95);
        let side =
            |which: &dyn Fn(&SplitResult) -> &DatasetComparison| -> (Option<f64>, usize, usize) {
                let meds: Vec<f64> = r
                    .splits
                    .iter()
                    .filter_map(|s| get(which(s))?.samples.median)
                    .collect();
                let inr = r
                    .splits
                    .iter()
                    .filter(|s| get(which(s)).and_then(|x| x.median_in_range) == Some(true))
                    .count();
                (median(meds), inr, r.splits.len())
            };
        let (cm, ci, n) = side(&|s| &s.camera);
        let (pm2, pi, _) = side(&|s| &s.procedural);
        let (tm, _, _) = side(&|s| &s.train_photos);
        let g = |v: Option<f64>| v.map_or("–".into(), |x| format!("{x:.4}"));
        t.push_str(&format!(
            "| {name} | {} / {} / {} | {} | {ci}/{n} | {} | {pi}/{n} | {} |\n",
            g(p5),
            g(pm),
            g(p95),
            g(cm),
            g(pm2),
            g(tm)
        ));
    }
    t
}

/// The settings of [`run_sets`] (`cargo xtask camera-pairs`).
#[derive(Debug, Clone)]
pub struct SetsOptions {
    /// Whole frames of one camera; each frame is a source.
    pub frames: PathBuf,
    /// Crops of another camera (`X*.png`), each its own source.
    pub crops: PathBuf,
    /// Splits of the sources.
    pub splits: usize,
    /// Samples per split and set.
    pub samples: usize,
    /// Permutations of the p-values.
    pub permutations: usize,
    /// Seed.
    pub seed: u64,
    /// Results folder (`OUT/camera_pairs/`).
    pub out: PathBuf,
}

/// Run the study on the frames and on the crops, write `OUT/camera_pairs/camera_pairs.md` and
/// `.json`, and return the Markdown.
///
/// # Errors
/// As [`run`]; unwritable results.
pub fn run_sets(o: &SetsOptions, progress: &(dyn Fn(&str) + Sync)) -> Result<String> {
    let out = o.out.join("camera_pairs");
    std::fs::create_dir_all(&out).map_err(|e| ExpError::io(&out, e))?;
    let mut md = String::from(
        "# Camera pairs: `dgmn synth --camera` samples against photographs the model never saw\n\n",
    );
    let mut results = Vec::new();
    for (name, dir, frames_mode) in [
        (
            "InkJetDroplet frames (DropletDynamics/InkJetDroplet by Alireza Hashemi, EUPL-1.2)",
            &o.frames,
            true,
        ),
        (
            "Fixtures X1–X9 (the paper's camera, synthetic)",
            &o.crops,
            false,
        ),
    ] {
        if !dir.is_dir() {
            progress(&format!("skipping {}: not a folder", dir.display()));
            continue;
        }
        let mut paths: Vec<PathBuf> = dgmn_io::list_images(dir)
            .map_err(inv)?
            .into_iter()
            .map(|p| dir.join(p))
            .filter(|p| {
                frames_mode
                    || p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with('X') && n.len() <= 7)
            })
            .collect();
        paths.sort();
        let photos: Vec<StudyPhoto> = paths
            .into_iter()
            .map(|p| StudyPhoto {
                group: p
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                path: p,
            })
            .collect();
        let opts = StudyOptions {
            name: name.into(),
            splits: o.splits,
            samples: o.samples,
            size: 230,
            seed: o.seed,
            compare: DatasetOptions {
                permutations: o.permutations,
                seed: o.seed,
                ..Default::default()
            },
            fit: FitSettings::default(),
        };
        let cache = out.join(if frames_mode {
            "fits-frames"
        } else {
            "fits-crops"
        });
        let t = std::time::Instant::now();
        let r = run(&photos, &opts, &cache, progress)?;
        md.push_str(&markdown(&r));
        md.push_str(&format!(
            "\n({:.0} s on this machine.)\n\n",
            t.elapsed().as_secs_f64()
        ));
        results.push(r);
    }
    let w = |name: &str, bytes: &[u8]| -> Result<()> {
        dgmn_io::write_atomic(out.join(name), bytes).map_err(inv)
    };
    w("camera_pairs.md", md.as_bytes())?;
    w(
        "camera_pairs.json",
        serde_json::to_string(&results).map_err(inv)?.as_bytes(),
    )?;
    Ok(md)
}
