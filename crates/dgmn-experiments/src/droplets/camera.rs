//! The camera study: does the plain `dgmn fit --real IMG` match a photograph of another camera
//! on statistics the fit does not optimise, and which defaults make it so?
//!
//! For every image of a folder it runs the product's fit (`dgmn_fit::prepare` + `run`) with
//! the default settings and with each ablation variant, and scores the synthetic image with the
//! realism report (`dgmn_measure::compare`, measured at the photograph's own outline and
//! background): background-noise ratio, edge-width ratio and low-pass structure error. The
//! baseline is the paper's naive guess, "manual BDDF": M1 at the centre of Table 3 on the
//! paper's ideal (flat backlight, spot filled dark) with the paper's fixed σ = 0.02. The
//! targets of the issue are a noise ratio and an edge-width ratio within [0.8, 1.25] and a
//! structure error at most 0.6 × the baseline's, on every image.

use crate::{ExpError, Result};
use dgmn_degrade::{Model, ParamRanges, RenderOptions, Renderer};
use dgmn_droplet::{Backlight, RimMode, SegmentOptions, SpotMode};
use dgmn_fit::{FitInput, FitSettings, NoiseChoice, NoiseSetting, RangesName, RangesSetting};
use dgmn_measure::{RealismOptions, compare};
use dgmn_optim::NoObserver;
use ndarray::Array2;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The targets.
pub const RATIO_RANGE: [f64; 2] = [0.8, 1.25];
/// Structure error at most this times the baseline's.
pub const LOWPASS_FACTOR: f64 = 0.6;

/// One variant of the fit settings.
#[derive(Debug, Clone)]
pub struct Variant {
    /// Short name.
    pub name: String,
    /// What differs from the defaults.
    pub what: String,
    /// The settings.
    pub settings: FitSettings,
}

/// The default settings and one variant per choice the defaults made.
pub fn variants() -> Vec<Variant> {
    let d = FitSettings::default();
    let v = |name: &str, what: &str, f: &dyn Fn(&mut FitSettings)| {
        let mut s = d.clone();
        f(&mut s);
        Variant {
            name: name.into(),
            what: what.into(),
            settings: s,
        }
    };
    vec![
        v("default", "the defaults of `dgmn fit`", &|_| {}),
        v(
            "noise-eq1",
            "noise: eq. 1 with measured σ_min/σ_max",
            &|s| s.noise = NoiseSetting::Named(NoiseChoice::MeasuredEq1),
        ),
        v("noise-paper", "noise: the paper's σ 0.009–0.031", &|s| {
            s.noise = NoiseSetting::Named(NoiseChoice::Paper)
        }),
        v("backlight-flat", "ideal: one background level", &|s| {
            s.ideal.backlight = Backlight::Flat
        }),
        v("backlight-poly3", "ideal: degree-3 backlight", &|s| {
            s.ideal.backlight = Backlight::Polynomial { degree: 3 }
        }),
        v("spot-none", "ideal: spot filled dark", &|s| {
            s.ideal.spot = SpotMode::None
        }),
        v("spot-level", "ideal: spot at its median level", &|s| {
            s.ideal.spot = SpotMode::Level
        }),
        v(
            "spot-copy",
            "ideal: the photograph's smoothed spot copied (the earlier default)",
            &|s| s.ideal.spot = SpotMode::Copy,
        ),
        v("texture-white", "noise: white (no texture)", &|s| {
            s.texture = dgmn_fit::TextureSetting::Named(dgmn_fit::TextureChoice::White)
        }),
        v("rim-none", "ideal: no rim ring", &|s| {
            s.ideal.rim = RimMode::None
        }),
        v("no-refine", "one pass, no deconvolved ideal", &|s| {
            s.refine_ideal = false
        }),
        v("ranges-paper", "ranges: Table 3", &|s| {
            s.ranges = RangesSetting::Named(RangesName::Paper)
        }),
        v(
            "paper",
            "the paper's protocol (Table 3, paper noise, paper ideal)",
            &|s| *s = FitSettings::paper(),
        ),
    ]
}

/// One image × variant.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CameraRow {
    /// Image name.
    pub image: String,
    /// Variant name.
    pub variant: String,
    /// Synthetic / real background noise σ.
    pub noise_ratio: f64,
    /// Synthetic / real edge width.
    pub edge_ratio: f64,
    /// Low-pass structure error.
    pub lowpass: f64,
    /// The baseline's low-pass structure error on the same image.
    pub baseline_lowpass: f64,
    /// The baseline's noise and edge ratios.
    pub baseline_noise_ratio: f64,
    /// The baseline's edge ratio.
    pub baseline_edge_ratio: f64,
    /// Score of the fit (its metric's distance).
    pub score: f64,
    /// Wall time of preparation + fit (s).
    pub wall_s: f64,
    /// Parameters at a range end.
    pub at_bounds: Vec<String>,
}

impl CameraRow {
    /// Whether the row meets the three targets.
    pub fn passes(&self) -> [bool; 3] {
        let inr = |v: f64| (RATIO_RANGE[0]..=RATIO_RANGE[1]).contains(&v);
        [
            inr(self.noise_ratio),
            inr(self.edge_ratio),
            self.lowpass <= LOWPASS_FACTOR * self.baseline_lowpass,
        ]
    }
}

fn inv(e: impl std::fmt::Display) -> ExpError {
    ExpError::Invalid {
        name: "camera study",
        reason: e.to_string(),
    }
}

/// The images of a folder: `x*.png` / `X*.png` in name order.
///
/// # Errors
/// A folder that cannot be read.
pub fn list_images(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ExpError::io(dir, e))?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            n.len() <= 8 && (n.starts_with('x') || n.starts_with('X')) && n.ends_with(".png")
        })
        .collect();
    v.sort_by_key(|p| {
        let n = p.file_stem().and_then(|n| n.to_str()).unwrap_or("");
        n[1..].parse::<u32>().unwrap_or(u32::MAX)
    });
    Ok(v)
}

/// The baseline render: M1 at the centre of Table 3 on the paper's ideal with σ = 0.02.
///
/// # Errors
/// Segmentation or rendering failures.
pub fn baseline_render(real: &Array2<f32>) -> Result<Array2<f32>> {
    let ideal = dgmn_droplet::ideal_from_real(real, &SegmentOptions::paper())
        .map_err(inv)?
        .ideal;
    let ranges = ParamRanges::table3();
    let params = crate::droplets::study::manual_params(Model::M1, &ranges)?;
    let r = Renderer::new(ideal.view(), &ranges, RenderOptions::default()).map_err(inv)?;
    let mut s = r.scratch();
    let mut out = Array2::zeros(r.dim());
    r.render(&params, Model::M1, Some(0), &mut s, &mut out)
        .map_err(inv)?;
    Ok(out)
}

/// Run the study on `images` for `variants`; `progress` gets a line per finished fit.
///
/// # Errors
/// Unreadable images or failed fits.
pub fn run(
    images: &[PathBuf],
    variants: &[Variant],
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<CameraRow>> {
    let mut rows = Vec::new();
    let ropts = RealismOptions::default();
    for path in images {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let real = dgmn_io::read_gray(path).map_err(inv)?;
        // The measuring frame: the photograph's scene with the default options.
        let scene =
            dgmn_droplet::ideal_from_real(&real, &SegmentOptions::default()).map_err(inv)?;
        let base_img = baseline_render(&real)?;
        let base = compare(&real, &base_img, &scene, &ropts).map_err(inv)?;
        for v in variants {
            let t = std::time::Instant::now();
            let input = FitInput {
                real: real.clone(),
                ideal: None,
                real_name: path.display().to_string(),
                ideal_name: None,
                jpeg: None,
            };
            let mut prep = dgmn_fit::prepare(&input, &v.settings, None).map_err(inv)?;
            let res = dgmn_fit::run(&mut prep, &mut NoObserver).map_err(inv)?;
            let wall_s = t.elapsed().as_secs_f64();
            let synth = prep.problem.render(&res.params).map_err(inv)?;
            let r = compare(&real, &synth, &scene, &ropts).map_err(inv)?;
            let at_bounds = dgmn_fit::bound_hits(&prep.ranges, &res.params, prep.model)
                .into_iter()
                .filter(|b| !b.physical_limit)
                .map(|b| format!("{} {}", b.name, b.end))
                .collect();
            let row = CameraRow {
                image: name.clone(),
                variant: v.name.clone(),
                noise_ratio: r.noise_ratio,
                edge_ratio: r.edge_width_ratio,
                lowpass: r.lowpass_error,
                baseline_lowpass: base.lowpass_error,
                baseline_noise_ratio: base.noise_ratio,
                baseline_edge_ratio: base.edge_width_ratio,
                score: res.score,
                wall_s,
                at_bounds,
            };
            progress(&format!(
                "{name} {}: noise {:.2} edge {:.2} lowpass {:.3} (baseline {:.3}) in {:.2} s",
                v.name, row.noise_ratio, row.edge_ratio, row.lowpass, row.baseline_lowpass, wall_s
            ));
            rows.push(row);
        }
    }
    Ok(rows)
}

/// The median of the finite values (NaN when there are none).
fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    dgmn_measure::median(&mut v).unwrap_or(f64::NAN)
}

/// The Markdown report: the default's table per image and the variants' summary.
pub fn markdown(rows: &[CameraRow], variants: &[Variant], sources: &str) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Camera study: `dgmn fit --real IMG` against the paper's naive guess\n\n{sources}\n\n\
         Realism statistics (none is the fitting metric): background-noise ratio and edge-width ratio \
         (synthetic / real; target [{:.2}, {:.2}]) and the low-pass structure error (σ = 2 px, relative to \
         the droplet contrast; target at most {LOWPASS_FACTOR} × the baseline's). Baseline: M1 at the centre \
         of Table 3 on the paper's ideal with σ = 0.02 (\"manual BDDF\").\n",
        RATIO_RANGE[0], RATIO_RANGE[1]
    );
    let _ = writeln!(
        md,
        "## The defaults, per image\n\n| image | noise ratio | edge ratio | low-pass error | baseline | error / baseline | at a range end | fit s | targets met |\n|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows.iter().filter(|r| r.variant == "default") {
        let p = r.passes();
        let _ = writeln!(
            md,
            "| {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.2} | {} | {:.2} | {} |",
            r.image,
            r.noise_ratio,
            r.edge_ratio,
            r.lowpass,
            r.baseline_lowpass,
            r.lowpass / r.baseline_lowpass,
            if r.at_bounds.is_empty() {
                "–".to_string()
            } else {
                r.at_bounds.join(", ")
            },
            r.wall_s,
            p.iter().filter(|b| **b).count().to_string() + "/3"
        );
    }
    let _ = writeln!(
        md,
        "\n## The variants (medians over the images; passes = images meeting the target)\n\n| variant | what | noise ratio | edge ratio | error / baseline | noise passes | edge passes | structure passes | all three |\n|---|---|---|---|---|---|---|---|---|"
    );
    for v in variants {
        let vr: Vec<&CameraRow> = rows.iter().filter(|r| r.variant == v.name).collect();
        if vr.is_empty() {
            continue;
        }
        let n = vr.len();
        let count = |k: usize| vr.iter().filter(|r| r.passes()[k]).count();
        let all = vr.iter().filter(|r| r.passes().iter().all(|b| *b)).count();
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {}/{n} | {}/{n} | {}/{n} | {all}/{n} |",
            v.name,
            v.what,
            median(vr.iter().map(|r| r.noise_ratio).collect()),
            median(vr.iter().map(|r| r.edge_ratio).collect()),
            median(vr.iter().map(|r| r.lowpass / r.baseline_lowpass).collect()),
            count(0),
            count(1),
            count(2),
        );
    }
    let base: Vec<&CameraRow> = rows.iter().filter(|r| r.variant == "default").collect();
    if !base.is_empty() {
        let _ = writeln!(
            md,
            "\nThe baseline itself: median noise ratio {:.2}, edge ratio {:.2}.",
            median(base.iter().map(|r| r.baseline_noise_ratio).collect()),
            median(base.iter().map(|r| r.baseline_edge_ratio).collect())
        );
    }
    md
}

/// CSV of every row.
pub fn csv(rows: &[CameraRow]) -> String {
    let mut s = String::from(
        "image,variant,noise_ratio,edge_ratio,lowpass,baseline_lowpass,baseline_noise_ratio,baseline_edge_ratio,score,wall_s,at_bounds\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5},{:.6},{:.3},{}",
            r.image,
            r.variant,
            r.noise_ratio,
            r.edge_ratio,
            r.lowpass,
            r.baseline_lowpass,
            r.baseline_noise_ratio,
            r.baseline_edge_ratio,
            r.score,
            r.wall_s,
            r.at_bounds.join(";")
        );
    }
    s
}
