//! `dgmn compare --dataset PHOTOS DATASET`: could the dataset's images be told apart from the
//! camera's photographs? The comparison is `dgmn_measure::dataset`'s; this module finds the
//! files, reads them on demand (`dgmn-io`), prints the tables and writes
//! `dataset_realism.json`, `dataset_realism.md` and `montage.png`.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use dgmn_measure::dataset::{
    AucPooling, CropPlacement, DatasetComparison, DatasetOptions, ImageSource,
    compare_datasets_with, crop, group_key, group_of, parse_groups,
};
use dgmn_plot::Tile;
use ndarray::Array2;

use super::Args;

/// A folder of images read on demand.
struct Folder {
    root: PathBuf,
    files: Vec<PathBuf>,
    groups: Option<BTreeMap<String, String>>,
}

impl Folder {
    /// The images under `root` (sub-folders included, sorted); an error for a missing folder,
    /// a file that is not a folder or a folder without images.
    fn list(root: &Path, what: &str) -> Result<Self> {
        if !root.is_dir() {
            bail!(
                "{what} {} is not a folder (with --dataset, PHOTOS and DATASET are folders of images)",
                root.display()
            );
        }
        let files = dgmn_io::list_images(root)
            .with_context(|| format!("cannot list the {what} folder {}", root.display()))?;
        if files.is_empty() {
            bail!(
                "the {what} folder {} holds no image (PNG, TIFF or JPEG)",
                root.display()
            );
        }
        Ok(Folder {
            root: root.to_path_buf(),
            files,
            groups: None,
        })
    }

    fn path(&self, i: usize) -> PathBuf {
        self.root.join(&self.files[i])
    }
}

impl ImageSource for Folder {
    fn len(&self) -> usize {
        self.files.len()
    }
    fn name(&self, i: usize) -> String {
        self.files[i].to_string_lossy().replace('\\', "/")
    }
    fn group(&self, i: usize) -> Option<String> {
        self.groups
            .as_ref()
            .and_then(|g| group_of(g, &self.name(i)))
    }
    fn size(&self, i: usize) -> Result<(usize, usize), String> {
        dgmn_io::image_size(self.path(i)).map_err(|e| e.to_string())
    }
    fn load(&self, i: usize) -> Result<Array2<f32>, String> {
        dgmn_io::read_gray(self.path(i)).map_err(|e| e.to_string())
    }
}

/// The images of DATASET: its `degraded/` folder when it is a `dgmn synth` output directory.
fn dataset_dir(dir: &Path) -> PathBuf {
    let degraded = dir.join("degraded");
    if degraded.is_dir() {
        degraded
    } else {
        dir.to_path_buf()
    }
}

/// Run `dgmn compare --dataset`.
pub fn run(args: &Args) -> Result<()> {
    let start = Instant::now();
    let mut photos = Folder::list(&args.real, "photos")?;
    let samples_dir = dataset_dir(&args.synthetic);
    let mut samples = Folder::list(&samples_dir, "dataset")?;
    if let Some(g) = &args.groups {
        let text = dgmn_io::read_text(g)
            .with_context(|| format!("cannot read the groups file {}", g.display()))?;
        let map = parse_groups(&text).with_context(|| format!("{}", g.display()))?;
        // A photo is covered when it is listed, or when it is a group itself (a frame named as
        // the `source_frame` of listed crops).
        let values: std::collections::BTreeSet<&str> = map.values().map(|v| group_key(v)).collect();
        let covered = |f: &Folder, i: usize| {
            let name = f.name(i);
            group_of(&map, &name).is_some() || values.contains(group_key(&name))
        };
        let photos_in = (0..photos.len()).filter(|&i| covered(&photos, i)).count();
        let samples_in = (0..samples.len()).filter(|&i| covered(&samples, i)).count();
        if photos_in + samples_in == 0 {
            bail!(
                "the groups file {} names none of the {} photo(s) in {} (e.g. {}) nor of the \
                 dataset's images",
                g.display(),
                photos.len(),
                photos.root.display(),
                photos.name(0)
            );
        }
        if photos_in < photos.len() {
            note!(
                "dgmn compare: {} of {} photo(s) are not in {}; each is its own group",
                photos.len() - photos_in,
                photos.len(),
                g.display()
            );
        }
        // The mapping names dataset images too: a real crop of one of the photos' frames (a
        // real-vs-real check) shares the frame's group; a synthetic sample is in no mapping and
        // stays its own group.
        samples.groups = Some(map.clone());
        photos.groups = Some(map);
    }
    let opts = DatasetOptions {
        crop_size: args.size.map(|s| s as usize),
        crops_per_frame: args.crops_per_frame as usize,
        crop_placement: [CropPlacement::Centred, CropPlacement::ClearOfNozzle]
            .into_iter()
            .find(|p| p.name().replace('_', "-") == args.crop_placement)
            .with_context(|| format!("--crop-placement {}: unknown", args.crop_placement))?,
        samples: args.samples.map(|s| s as usize),
        seed: args.seed,
        permutations: args.permutations,
        auc_pooling: [AucPooling::WithinFold, AucPooling::Pooled]
            .into_iter()
            .find(|p| p.name().replace('_', "-") == args.auc_pooling)
            .with_context(|| format!("--auc-pooling {}: unknown", args.auc_pooling))?,
        ..DatasetOptions::default()
    };
    // Stages on a terminal only: a script's stderr stays for errors.
    let progress = std::io::stderr().is_terminal();
    let report = compare_datasets_with(&photos, &samples, &opts, &|stage| {
        if progress {
            note!("dgmn compare: {stage}");
        }
    })
    .with_context(|| {
        format!(
            "cannot compare the dataset {} with the photos {}",
            samples_dir.display(),
            args.real.display()
        )
    })?;
    let seconds = start.elapsed().as_secs_f64();
    crate::outln!(
        "photos {}: {} image(s) → {} crop(s) of {}×{} px ({} usable, {} group(s)); dataset {}: \
         {} image(s), {} measured ({} usable)",
        args.real.display(),
        report.photos.inputs,
        report.photos.measured,
        report.crop_size[1],
        report.crop_size[0],
        report.photos.usable,
        report.photos.groups,
        samples_dir.display(),
        report.samples.inputs,
        report.samples.measured,
        report.samples.usable
    )?;
    crate::outln!("\n{}", report.text_tables())?;
    for t in &report.tests {
        for n in &t.notes {
            crate::outln!(
                "note: {} × {}: {n}",
                t.feature_set.name(),
                t.classifier.name()
            )?;
        }
    }
    for s in &report.skipped {
        crate::outln!("left out: {} {}: {}", s.side, s.name, s.reason)?;
    }
    crate::outln!("done in {seconds:.1} s")?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the output directory {}", dir.display()))?;
        let json = serde_json::to_string_pretty(&report)?;
        dgmn_io::write_atomic(dir.join("dataset_realism.json"), json.as_bytes())?;
        let title = format!(
            "Dataset realism: {} against {}",
            samples_dir.display(),
            args.real.display()
        );
        dgmn_io::write_atomic(
            dir.join("dataset_realism.md"),
            report.to_markdown(&title).as_bytes(),
        )?;
        let rgb = montage(&report, &photos, &samples)?;
        let png = dgmn_io::encode_rgb_png(rgb.width, rgb.height, &rgb.data)?;
        dgmn_io::write_atomic(dir.join("montage.png"), &png)?;
        for f in ["dataset_realism.json", "dataset_realism.md", "montage.png"] {
            crate::outln!("wrote {}", dir.join(f).display())?;
        }
    }
    Ok(())
}

/// `n` indices spread evenly over `0..len`.
fn spread(len: usize, n: usize) -> Vec<usize> {
    let n = n.min(len);
    (0..n).map(|k| k * len / n.max(1)).collect()
}

/// A short tile title.
fn short(name: &str) -> String {
    let base = name.rsplit('/').next().unwrap_or(name);
    let chars: Vec<char> = base.chars().collect();
    if chars.len() <= 15 {
        base.to_string()
    } else {
        let tail: String = chars[chars.len() - 8..].iter().collect();
        format!("{}…{tail}", chars[..6].iter().collect::<String>())
    }
}

/// Photos on the left, samples on the right: up to 4 rows of 3 + 3 tiles, re-read from disk.
fn montage(
    report: &DatasetComparison,
    photos: &Folder,
    samples: &Folder,
) -> Result<dgmn_plot::Rgb> {
    const ROWS: usize = 4;
    const PER_SIDE: usize = 3;
    let index: BTreeMap<String, usize> = (0..photos.len()).map(|i| (photos.name(i), i)).collect();
    let mut photo_imgs = Vec::new();
    for k in spread(report.photo_crops.len(), ROWS * PER_SIDE) {
        let c = &report.photo_crops[k];
        let Some(&i) = index.get(&c.source) else {
            continue;
        };
        let img = photos
            .load(i)
            .map_err(anyhow::Error::msg)
            .with_context(|| format!("montage: cannot re-read {}", c.source))?;
        let img = match c.window {
            Some(w) => crop(&img, w)?,
            None => img,
        };
        photo_imgs.push((short(&c.name), img));
    }
    let sample_index: BTreeMap<String, usize> =
        (0..samples.len()).map(|i| (samples.name(i), i)).collect();
    let mut sample_imgs = Vec::new();
    for k in spread(report.samples_used.len(), ROWS * PER_SIDE) {
        let name = &report.samples_used[k];
        if let Some(&i) = sample_index.get(name) {
            let img = samples
                .load(i)
                .map_err(anyhow::Error::msg)
                .with_context(|| format!("montage: cannot re-read {name}"))?;
            sample_imgs.push((short(name), img));
        }
    }
    let rows_n = photo_imgs
        .len()
        .div_ceil(PER_SIDE)
        .max(sample_imgs.len().div_ceil(PER_SIDE))
        .max(1);
    let blank = Array2::from_elem((report.crop_size[0], report.crop_size[1]), 1.0f32);
    let mut rows: Vec<Vec<Tile<'_>>> = Vec::new();
    for r in 0..rows_n {
        let mut row = Vec::new();
        for (side, imgs) in [("photo", &photo_imgs), ("sample", &sample_imgs)] {
            for c in 0..PER_SIDE {
                match imgs.get(r * PER_SIDE + c) {
                    Some((name, img)) => row.push(Tile {
                        image: img,
                        title: format!("{side}: {name}"),
                        badge: None,
                    }),
                    None => row.push(Tile {
                        image: &blank,
                        title: String::new(),
                        badge: None,
                    }),
                }
            }
        }
        rows.push(row);
    }
    let side = report.crop_size[0].max(report.crop_size[1]).max(1);
    let scale = (200 / side).clamp(1, 8) as u32;
    let best = report
        .tests
        .iter()
        .filter_map(|t| t.auc.map(|a| (a, t)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let caption = match best {
        Some((a, t)) => format!(
            "photos (left) vs samples (right) — highest AUC {a:.2} ({} × {}, floor {})",
            t.feature_set.name(),
            t.classifier.name(),
            t.floor
                .as_ref()
                .map_or("–".into(), |f| format!("{:.2} ± {:.2}", f.mean, f.sd))
        ),
        None => "photos (left) vs samples (right)".into(),
    };
    Ok(dgmn_plot::tile_grid(&rows, &[], Some(&caption), scale)?)
}
