//! `dgmn camera`: a camera model from a folder of the camera's photographs.
//!
//! Every photograph (a whole frame or a crop) is fitted as `dgmn fit` fits it, in parallel;
//! each fit is written to `CAM/fits/<stem>/` with a `record.json` that marks it complete (the
//! photograph's size and CRC-32, the fit settings and `dgmn_camera::RECORD_REVISION` are in it:
//! a rerun reuses a fit whose photograph and settings did not change and whose record this
//! version would make the same way, and redoes the others). A photograph that cannot
//! be fitted is named and skipped. Then `CAM/camera.toml` (the camera model of
//! `dgmn_camera`), `CAM/report.md` (what was measured, photograph by photograph, and the
//! camera's distributions) and `CAM/samples.png` (each photograph's window beside samples
//! drawn from the model) are written.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use dgmn_camera::{CameraModel, PhotoRecord};
use dgmn_fit::{FitInput, FitSettings};
use dgmn_optim::Control;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use ndarray::Array2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::exit::{Interrupted, usage};

/// The format of a fit's `record.json`.
const RECORD_FORMAT: u32 = 1;

/// Arguments of `dgmn camera`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The camera's photographs: a folder of whole frames or crops (PNG, JPEG, TIFF; sorted by
    /// path, sub-folders included).
    #[arg(long, value_name = "DIR")]
    photos: PathBuf,
    /// The camera model's directory (created; a rerun resumes it).
    #[arg(long, value_name = "CAM")]
    out: PathBuf,
    /// Fit settings for every photograph (the TOML of `dgmn fit --config`).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Weights of the DISTS network, for a config with `metric = "dists"`.
    #[arg(long, value_name = "FILE")]
    dists_weights: Option<PathBuf>,
    /// Exit 0 even when some photographs could not be fitted (they are named and left out);
    /// also use the largest group of a folder that mixes photographs of several kinds.
    #[arg(long)]
    keep_going: bool,
    /// Samples drawn for `samples.png` (default 8).
    #[arg(allow_negative_numbers = true, long, default_value_t = 8)]
    samples: usize,
    /// Worker threads (default: all cores; at most 64 per core).
    #[arg(allow_negative_numbers = true, long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// `record.json`: a fit's camera record and what it was made from.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RecordFile {
    format: u32,
    photo: String,
    photo_bytes: u64,
    photo_crc32: u32,
    settings: String,
    /// [`dgmn_camera::RECORD_REVISION`] of the version that made it (0: before revisions).
    #[serde(default)]
    revision: u32,
    record: PhotoRecord,
}

/// What is known of a photograph before its fit.
struct Photo {
    path: PathBuf,
    stem: String,
    bytes: Vec<u8>,
    kind: String,
}

fn stem_of(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "photo".into())
}

/// Run `dgmn camera`.
pub fn run(args: Args) -> Result<()> {
    crate::limits::check_threads("--threads", args.threads)?;
    let settings = match &args.config {
        Some(p) => {
            let text = dgmn_io::read_text(p)
                .with_context(|| format!("cannot read the fit settings {}", p.display()))?;
            FitSettings::from_toml_str(&text)
                .with_context(|| format!("fit settings {}", p.display()))?
        }
        None => FitSettings::default(),
    };
    let settings_text = settings.to_toml_string();
    if args.samples > 64 {
        return Err(usage(format!("--samples {}: at most 64", args.samples)));
    }
    let paths: Vec<PathBuf> = dgmn_io::list_images(&args.photos)
        .with_context(|| format!("cannot list the photographs in {}", args.photos.display()))?
        .into_iter()
        .map(|rel| args.photos.join(rel))
        .collect();
    if paths.is_empty() {
        bail!(
            "{} holds no photograph (PNG, JPEG or TIFF files)",
            args.photos.display()
        );
    }
    // Read every photograph once: its kind (size and format) and bytes.
    let mut photos = Vec::new();
    let mut unreadable: Vec<(String, String)> = Vec::new();
    for p in &paths {
        match std::fs::read(p)
            .map_err(anyhow::Error::from)
            .and_then(|bytes| {
                let kind = dgmn_io::FileKind::from_path(p)?;
                let img = dgmn_io::decode_gray(p, &bytes, kind)?;
                let jpeg = matches!(kind, dgmn_io::FileKind::Jpeg)
                    .then(|| dgmn_io::jpeg_luma_table(&bytes))
                    .flatten();
                let fmt = match (kind, &jpeg) {
                    (dgmn_io::FileKind::Jpeg, Some(t)) => format!(
                        "JPEG (luminance table ≈ quality {})",
                        dgmn_degrade::texture::jpeg_quality_estimate(t).unwrap_or(0)
                    ),
                    (k, _) => format!("{k:?}").to_uppercase(),
                };
                Ok((bytes, format!("{}×{} {fmt}", img.ncols(), img.nrows())))
            }) {
            Ok((bytes, kind)) => photos.push(Photo {
                path: p.clone(),
                stem: stem_of(p),
                bytes,
                kind,
            }),
            Err(e) => unreadable.push((p.display().to_string(), format!("{e:#}"))),
        }
    }
    // One camera: one kind of photograph.
    let mut kinds: Vec<(String, usize)> = Vec::new();
    for p in &photos {
        match kinds.iter_mut().find(|k| k.0 == p.kind) {
            Some(k) => k.1 += 1,
            None => kinds.push((p.kind.clone(), 1)),
        }
    }
    kinds.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    if kinds.len() > 1 {
        let list: Vec<String> = kinds
            .iter()
            .map(|(k, n)| {
                let names: Vec<String> = photos
                    .iter()
                    .filter(|p| &p.kind == k)
                    .map(|p| {
                        p.path
                            .file_name()
                            .map(|s| s.to_string_lossy().into_owned())
                            .unwrap_or_default()
                    })
                    .collect();
                format!("{n} × {k} ({})", names.join(", "))
            })
            .collect();
        if !args.keep_going {
            bail!(
                "{} mixes {} kinds of photographs: {}. A camera model is one camera's: give a \
                 folder of one kind, or --keep-going to use the largest group",
                args.photos.display(),
                kinds.len(),
                list.join("; ")
            );
        }
        crate::note!(
            "{} mixes kinds of photographs ({}); using the {} of kind {}",
            args.photos.display(),
            list.join("; "),
            kinds[0].1,
            kinds[0].0
        );
        let keep = kinds[0].0.clone();
        photos.retain(|p| p.kind == keep);
    }
    // Stems must be distinct (one fit directory each).
    let mut stems: Vec<&str> = photos.iter().map(|p| p.stem.as_str()).collect();
    stems.sort_unstable();
    if let Some(w) = stems.windows(2).find(|w| w[0] == w[1]) {
        bail!(
            "two photographs in {} are named {} (in different folders or with different \
             extensions); rename one",
            args.photos.display(),
            w[0]
        );
    }
    let fits_dir = args.out.join("fits");
    std::fs::create_dir_all(&fits_dir)
        .with_context(|| format!("cannot create {}", fits_dir.display()))?;
    crate::fit::check_out_dir(&args.out)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("starting the worker threads")?;
    let stop = crate::signals::stop_flag();
    let bar = ProgressBar::with_draw_target(
        Some(photos.len() as u64),
        if args.quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} photographs  elapsed {elapsed}  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let reused = Mutex::new(0usize);
    let results: Vec<(usize, Result<PhotoRecord>)> = pool.install(|| {
        photos
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let r = fit_one(
                    p,
                    &fits_dir.join(&p.stem),
                    &settings,
                    &settings_text,
                    args.dists_weights.as_deref(),
                    &stop,
                    &reused,
                );
                bar.inc(1);
                bar.set_message(p.stem.clone());
                (i, r)
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut records = Vec::new();
    let total = photos.len() + unreadable.len();
    let mut failed: Vec<(String, String)> = unreadable;
    for (i, r) in results {
        match r {
            Ok(rec) => records.push(rec),
            Err(e) => failed.push((photos[i].path.display().to_string(), format!("{e:#}"))),
        }
    }
    let reused = reused.into_inner().unwrap_or(0);
    if stop.load(Ordering::SeqCst) {
        return Err(Interrupted::new(format!(
            "{} of {} photographs fitted ({} kept from earlier runs); rerun the same command to \
             go on (finished fits are kept)",
            records.len(),
            photos.len(),
            reused
        ))
        .into());
    }
    for (name, why) in &failed {
        crate::note!("skipped {name}: {why}");
    }
    if records.is_empty() {
        bail!(
            "none of the {total} photographs could be fitted, so there is no camera model (see \
             the reasons above)"
        );
    }
    let model = CameraModel::from_records(records)?;
    dgmn_io::write_atomic(args.out.join("camera.toml"), model.to_toml()?.as_bytes())?;
    let report = report_md(&model, &failed);
    dgmn_io::write_atomic(args.out.join("report.md"), report.as_bytes())?;
    match samples_panel(&model, &fits_dir, args.samples) {
        Ok(png) => dgmn_io::write_atomic(args.out.join("samples.png"), &png)?,
        Err(e) => crate::note!("samples.png not written: {e:#}"),
    }
    for line in summary_lines(&model) {
        crate::outln!("{line}")?;
    }
    crate::outln!(
        "camera model of {} photographs ({} fitted now, {} reused) in {}: camera.toml, report.md, \
         samples.png",
        model.records.len(),
        model.records.len() - reused,
        reused,
        args.out.display()
    )?;
    crate::outln!(
        "draw training pairs: dgmn synth --camera {} --count N --out DATASET",
        args.out.display()
    )?;
    if !failed.is_empty() && !args.keep_going {
        bail!(
            "{} of {} photographs could not be fitted and were left out (named above); \
             --keep-going exits 0 in that case",
            failed.len(),
            total
        );
    }
    Ok(())
}

/// Fit one photograph into `dir` (or reuse a complete earlier fit) and return its record.
fn fit_one(
    p: &Photo,
    dir: &Path,
    settings: &FitSettings,
    settings_text: &str,
    dists: Option<&Path>,
    stop: &AtomicBool,
    reused: &Mutex<usize>,
) -> Result<PhotoRecord> {
    let crc = crc32fast::hash(&p.bytes);
    let name = p
        .path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let rec_path = dir.join("record.json");
    if let Ok(text) = std::fs::read_to_string(&rec_path)
        && let Ok(old) = serde_json::from_str::<RecordFile>(&text)
        && old.format == RECORD_FORMAT
        && old.photo_crc32 == crc
        && old.photo_bytes == p.bytes.len() as u64
        && old.settings == settings_text
        && old.revision == dgmn_camera::RECORD_REVISION
        && old.record.validate().is_ok()
    {
        if let Ok(mut n) = reused.lock() {
            *n += 1;
        }
        return Ok(old.record);
    }
    if stop.load(Ordering::SeqCst) {
        bail!("interrupted before its fit");
    }
    let kind = dgmn_io::FileKind::from_path(&p.path)?;
    let real = dgmn_io::decode_gray(&p.path, &p.bytes, kind)?;
    let jpeg = matches!(kind, dgmn_io::FileKind::Jpeg)
        .then(|| dgmn_io::jpeg_luma_table(&p.bytes))
        .flatten()
        .map(|table| dgmn_fit::JpegOrigin {
            table,
            grid_offset: [0, 0],
        });
    let input = FitInput {
        real,
        ideal: None,
        real_name: p.path.display().to_string(),
        ideal_name: None,
        jpeg,
    };
    let mut prep = dgmn_fit::prepare(&input, settings, dists)?;
    let mut observer = |_: &dgmn_optim::IterationInfo<'_>| {
        if stop.load(Ordering::SeqCst) {
            Control::Stop
        } else {
            Control::Continue
        }
    };
    let result = dgmn_fit::run(&mut prep, &mut observer)?;
    if stop.load(Ordering::SeqCst) {
        bail!("interrupted during its fit");
    }
    let outputs = dgmn_fit::build_outputs(&prep, &result)?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    // A partial earlier record must not survive a failed write of this fit.
    if rec_path.exists() {
        std::fs::remove_file(&rec_path)
            .with_context(|| format!("cannot remove the stale {}", rec_path.display()))?;
    }
    crate::fit::write_outputs(dir, &outputs)?;
    let file = |n: &str| -> Result<String> {
        let bytes = outputs
            .files
            .iter()
            .find(|(f, _)| f == n)
            .map(|(_, b)| b.clone())
            .with_context(|| format!("the fit wrote no {n}"))?;
        Ok(String::from_utf8_lossy(&bytes).into_owned())
    };
    let record = PhotoRecord::from_fit(
        &name,
        &p.stem,
        &prep.ideal,
        &file("params.toml")?,
        &file("report.json")?,
    )?;
    let rf = RecordFile {
        format: RECORD_FORMAT,
        photo: p.path.display().to_string(),
        photo_bytes: p.bytes.len() as u64,
        photo_crc32: crc,
        revision: dgmn_camera::RECORD_REVISION,
        settings: settings_text.to_string(),
        record: record.clone(),
    };
    dgmn_io::write_atomic(&rec_path, serde_json::to_string_pretty(&rf)?.as_bytes())?;
    Ok(record)
}

fn spread(s: &Option<dgmn_camera::Spread>, digits: usize) -> String {
    match s {
        Some(s) => format!(
            "{:.d$} / {:.d$} / {:.d$}",
            s.p5,
            s.median,
            s.p95,
            d = digits
        ),
        None => "–".into(),
    }
}

fn summary_lines(m: &CameraModel) -> Vec<String> {
    let s = &m.summary;
    vec![
        format!(
            "blur (p5 / median / p95): motion kv {} px, defocus gs {} px, Airy kernel kd {} px",
            spread(&s.kv, 2),
            spread(&s.gs, 2),
            spread(&s.kd, 0)
        ),
        format!(
            "noise: sensor σ at the backlight {}; texture: {}",
            spread(&s.noise_sigma, 4),
            m.texture.describe()
        ),
        format!(
            "backlight level {}, drop transmission {}",
            spread(&s.backlight_level, 3),
            spread(&s.transmission, 3)
        ),
        format!(
            "drops: diameter {} px, axis ratio {}; spot on {} of {} (semi-axis ratio {}, level {}); rim on {}",
            spread(&s.drop_diameter, 0),
            spread(&s.aspect, 2),
            s.with_spot,
            s.photos,
            spread(&s.spot_ratio, 2),
            spread(&s.spot_level, 2),
            s.with_rim
        ),
        format!(
            "satellites per photograph {}, ligaments {}; nozzle on {} of {} ({} px behind the main drop)",
            spread(&s.satellites, 1),
            spread(&s.ligaments, 1),
            s.with_nozzle,
            s.photos,
            spread(&s.nozzle_distance, 0)
        ),
    ]
}

fn report_md(m: &CameraModel, failed: &[(String, String)]) -> String {
    let mut t = String::from("# Camera model\n\n");
    t.push_str(&format!(
        "{} photographs, made by `dgmn camera` (dgmn {}). Distributions as p5 / median / p95 \
         over the photographs.\n\n",
        m.records.len(),
        m.version
    ));
    for l in summary_lines(m) {
        t.push_str(&format!("* {l}\n"));
    }
    t.push_str(
        "\n| photograph | window | kv | gs | kd | θ | sensor noise | backlight | τ_d | drop px | ratio | spot (ratio, level) | rim peak | satellites | ligaments |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in &m.records {
        let noise = match r.noise {
            dgmn_degrade::NoiseModel::PoissonGaussian { a, b } => {
                format!("σ² = {a:.2e}·I + {b:.1e}")
            }
            other => other.describe(),
        };
        t.push_str(&format!(
            "| {} | {:?} | {:.2} | {:.2} | {} | {:.0} | {} | {:.3} | {:.3} | {:.0} | {:.2} | {} | {} | {} | {} |\n",
            r.name,
            r.roi,
            r.params.kv,
            r.params.gs,
            r.params.kd,
            r.params.theta,
            noise,
            r.backlight.level,
            r.transmission,
            r.drop_diameter(),
            r.aspect(),
            r.spot.map_or("–".into(), |s| format!(
                "{:.2}, {:.2}",
                0.5 * (s.ratio_major + s.ratio_minor),
                s.level
            )),
            r.rim
                .iter()
                .map(|p| p.1)
                .reduce(f32::max)
                .map_or("–".into(), |v| format!("{v:.3}")),
            r.satellites(),
            r.ligaments()
        ));
    }
    if !failed.is_empty() {
        t.push_str("\n## Left out\n\n");
        for (n, why) in failed {
            t.push_str(&format!("* {n}: {why}\n"));
        }
    }
    t
}

/// The centre `side × side` of `img` (or all of it, padded with its mean, when smaller).
fn centre_crop(img: &Array2<f32>, side: usize) -> Array2<f32> {
    let (h, w) = img.dim();
    let mean = img.mean().unwrap_or(0.5);
    let (y0, x0) = (h.saturating_sub(side) / 2, w.saturating_sub(side) / 2);
    Array2::from_shape_fn((side, side), |(r, c)| {
        let (y, x) = (y0 + r, x0 + c);
        if y < h && x < w { img[[y, x]] } else { mean }
    })
}

/// Each photograph's window (its fit's `real.png`, centre 230 × 230) beside samples drawn
/// from the model (degraded, and the sharp image of the first).
fn samples_panel(m: &CameraModel, fits: &Path, n: usize) -> Result<Vec<u8>> {
    const SIDE: usize = 230;
    let mut config = dgmn_synth::SynthConfig::for_camera(m.clone());
    config.count = (n.max(1) * 2) as u64;
    config.size = SIDE;
    config.seed = 0;
    let planner = dgmn_synth::Planner::new(config)?;
    let mut generator = dgmn_synth::Generator::new(&planner)?;
    let mut samples = Vec::new();
    for i in 0..planner.config().count {
        let plan = planner.plan(i)?;
        let (sharp, degraded) = generator.generate(&plan)?;
        samples.push((sharp.clone(), degraded.clone()));
    }
    let photos: Vec<(String, Array2<f32>)> = m
        .records
        .iter()
        .take(n)
        .filter_map(|r| {
            let stem = Path::new(&r.name)
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())?;
            let img = dgmn_io::read_gray(fits.join(&stem).join("real.png")).ok()?;
            Some((stem, centre_crop(&img, SIDE)))
        })
        .collect();
    let rows_n = photos.len().max(n.div_ceil(2)).max(1);
    let mut rows: Vec<Vec<dgmn_plot::Tile<'_>>> = Vec::new();
    for r in 0..rows_n {
        let mut row = Vec::new();
        if let Some((name, img)) = photos.get(r) {
            row.push(dgmn_plot::Tile {
                image: img,
                title: format!("photo {}", short_name(name, 16)),
                badge: None,
            });
        }
        for k in 0..2 {
            if let Some((_, d)) = samples.get(2 * r + k) {
                row.push(dgmn_plot::Tile {
                    image: d,
                    title: format!("sample {} (degraded)", 2 * r + k),
                    badge: None,
                });
            }
        }
        if let Some((s, _)) = samples.get(2 * r) {
            row.push(dgmn_plot::Tile {
                image: s,
                title: format!("sample {} (sharp)", 2 * r),
                badge: None,
            });
        }
        if !row.is_empty() {
            rows.push(row);
        }
    }
    let rgb = dgmn_plot::tile_grid(
        &rows,
        &[],
        Some(
            "photographs (centre 230 × 230 of each fitted window) | samples drawn from the camera model",
        ),
        1,
    )?;
    Ok(dgmn_io::encode_rgb_png(rgb.width, rgb.height, &rgb.data)?)
}

/// `name` cut to at most `max` characters, keeping both ends (an ellipsis marks the cut), so
/// that a tile's title stays within its tile.
fn short_name(name: &str, max: usize) -> String {
    let n = name.chars().count();
    if n <= max {
        name.to_string()
    } else {
        // Names of one camera's frames share their start: keep both ends.
        let keep = max.saturating_sub(1);
        let head: String = name.chars().take(keep / 2).collect();
        let tail: String = name.chars().skip(n - (keep - keep / 2)).collect();
        format!("{head}…{tail}")
    }
}

#[cfg(test)]
mod tests {
    use super::short_name;

    #[test]
    fn short_names_keep_both_ends_within_the_limit() {
        assert_eq!(short_name("X1.png", 19), "X1.png");
        let n = "images_V1--86_V2-12_V3--30_w1-26_w2-10_w3-31_d1-7_d2-5.jpg";
        let s = short_name(n, 19);
        assert_eq!(s.chars().count(), 19);
        assert_eq!(s, "images_V1…_d2-5.jpg");
    }
}
