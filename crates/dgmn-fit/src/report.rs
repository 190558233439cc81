//! What a fit writes: parameters that reproduce its synthetic image, the settings that rerun
//! it, a report, figures and the realism report — built in memory as named files.
//!
//! | file | content |
//! |---|---|
//! | `params.toml` | the fitted parameters with model, noise model, noise seed and ranges ([`dgmn_degrade::ParamsFile`]): `dgmn degrade --ideal ideal.png --params params.toml --out s.png` reproduces `synthetic.png` |
//! | `fit.toml` | the settings with ranges and noise resolved: `dgmn fit --config fit.toml --real …` reruns the fit |
//! | `synthetic.png`, `ideal.png`, `real.png` | 16-bit PNG |
//! | `convergence.csv/.svg/.png` | best score after every iteration |
//! | `panel.png` | ideal / synthetic / real with the score |
//! | `report.json` | everything above plus the camera measurements, the sharp scene, parameters at a range end |
//! | `realism.json`, `realism.png` | [`dgmn_measure::RealismReport`] and its panel |

use crate::FitResult;
use crate::error::FitError;
use crate::job::{CameraReport, PreparedFit};
use crate::settings::{FitSettings, score_label};
use dgmn_degrade::{DgmnParams, NoiseModel, ParamRanges, ParamsFile};
use dgmn_droplet::{Component, RimInfo, SegmentOptions, SpotInfo};
use dgmn_measure::{RealismOptions, RealismReport, compare};
use dgmn_plot::realism::{RealismPanel, Series};
use dgmn_plot::{ConvergencePanel, Curve, Tile};
use serde::{Deserialize, Serialize};

mod bounds;
pub use bounds::{BOUND_TOLERANCE, BoundHit, bound_hits};

/// The sharp scene of the photograph, in the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneReport {
    /// Whether the fit's ideal image is this scene (`false`: an ideal image was given).
    pub used_as_ideal: bool,
    /// The options that derived it.
    pub options: SegmentOptions,
    /// Threshold of the segmentation.
    pub threshold: f32,
    /// Median backlight.
    pub background: f32,
    /// Droplet level relative to the backlight.
    pub transmission: f32,
    /// Degree of the fitted backlight polynomial (0 = flat).
    pub backlight_degree: u8,
    /// `max B / min B − 1` of the backlight field.
    pub backlight_unevenness: f64,
    /// The photograph's dark drop interior (absent in older reports and for a drop too small).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub core: Option<dgmn_droplet::CoreLevel>,
    /// The profile across the photograph's main drop outline (absent in older reports).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub edge: Option<dgmn_droplet::EdgeProfile>,
    /// The photograph's background noise far from the drops (absent in older reports and
    /// where it cannot be measured): what `dgmn-camera`'s noise loop matches.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<dgmn_measure::BackgroundNoise>,
    /// The bright spot kept, if any.
    pub spot: Option<SpotInfo>,
    /// The rim ring kept, if any.
    pub rim: Option<RimInfo>,
    /// The droplets.
    pub components: Vec<Component>,
    /// Remarks (a droplet cut by the border, …).
    pub notes: Vec<String>,
}

/// The frame a fit's window was cut from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameReport {
    /// Frame width, px.
    pub width: usize,
    /// Frame height, px.
    pub height: usize,
    /// The number of the fitted object in `objects`.
    pub fitted: usize,
    /// Every object found (drops, satellites, ligaments, faint objects, objects at the edge).
    pub objects: Vec<dgmn_droplet::FrameObject>,
    /// The flight direction (degrees), if it could be inferred.
    pub flight_deg: Option<f64>,
    /// How it was inferred.
    pub flight_from: String,
    /// Median backlight of the lit frame.
    pub backlight_median: f32,
    /// The nozzle behind the main drop, if it was measured ([`dgmn_droplet::nozzle`]).
    #[serde(default)]
    pub nozzle: Option<dgmn_droplet::NozzleEdge>,
}

/// `report.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitReport {
    /// Toolkit version.
    pub version: String,
    /// The photograph.
    pub real: String,
    /// The ideal image, or `"derived from the real image"`.
    pub ideal: String,
    /// The window of the photograph that was fitted, `[x0, y0, width, height]` in the
    /// photograph's pixels (the whole photograph unless it is a frame or a window was given).
    pub roi: [usize; 4],
    /// The photograph's size `[width, height]`.
    pub photo_size: [usize; 2],
    /// The frame the window was chosen in, when it was (a whole camera frame).
    pub frame: Option<FrameReport>,
    /// The settings as given.
    pub settings: FitSettings,
    /// Optimizer label.
    pub algorithm: String,
    /// What the score is (`"1 − MS-SSIM"`); lower is better.
    pub score_name: String,
    /// The best score (a distance: lower is better, 0 = identical).
    pub score: f64,
    /// The fitted parameters.
    pub params: DgmnParams,
    /// The ranges of the fit.
    pub ranges: ParamRanges,
    /// The noise model of every render.
    pub noise: NoiseModel,
    /// Fitted parameters at an end of their range.
    pub at_bounds: Vec<BoundHit>,
    /// The camera measured in the photograph.
    pub camera: CameraReport,
    /// The photograph's sharp scene, if it could be derived.
    pub scene: Option<SceneReport>,
    /// The realism summary, if the scene could be measured: synthetic/real background noise
    /// σ, synthetic/real edge width, low-pass structure error (see `realism.json`).
    pub realism: Option<RealismSummary>,
    /// Evaluations spent by the kept pass.
    pub evaluations: u64,
    /// The passes (a second one fits the ideal refined by deconvolution; the better is kept).
    pub passes: Vec<crate::job::PassSummary>,
    /// Iterations completed.
    pub iterations: usize,
    /// Why the run stopped.
    pub stop_reason: String,
    /// Wall time of the optimisation, seconds.
    pub wall_s: f64,
    /// Seconds inside rendering (summed over threads).
    pub render_s: f64,
    /// Seconds inside scoring (summed over threads).
    pub score_s: f64,
    /// Rayon threads.
    pub threads: usize,
    /// Fitted point in the normalised box `(0, 100)^d`, over `ranges`.
    pub x_normalised: Vec<f64>,
    /// Names of the normalised coordinates.
    pub names: Vec<String>,
}

/// The headline numbers of a realism report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RealismSummary {
    /// Synthetic / real background noise σ.
    pub noise_ratio: f64,
    /// Synthetic / real 10–90 % edge width.
    pub edge_width_ratio: f64,
    /// Low-pass structure error over the droplet region, relative to the contrast.
    pub lowpass_error: f64,
    /// Real background noise σ.
    pub real_sigma: f64,
    /// Synthetic background noise σ.
    pub synthetic_sigma: f64,
    /// Real edge width (px).
    pub real_edge_px: f64,
    /// Synthetic edge width (px).
    pub synthetic_edge_px: f64,
}

impl From<&RealismReport> for RealismSummary {
    fn from(r: &RealismReport) -> Self {
        Self {
            noise_ratio: r.noise_ratio,
            edge_width_ratio: r.edge_width_ratio,
            lowpass_error: r.lowpass_error,
            real_sigma: r.real.background_sigma,
            synthetic_sigma: r.synthetic.background_sigma,
            real_edge_px: r.real.edge.width_px,
            synthetic_edge_px: r.synthetic.edge.width_px,
        }
    }
}

/// Every file a fit may write besides [`dgmn_io::FIT_SET_FILE`] (stale ones from an earlier
/// fit into the same directory are removed by [`FitOutputs::write_to`]).
pub const OUTPUT_FILES: [&str; 13] = [
    "params.toml",
    "fit.toml",
    "synthetic.png",
    "ideal.png",
    "real.png",
    "convergence.csv",
    "convergence.svg",
    "convergence.png",
    "panel.png",
    "report.json",
    "realism.json",
    "realism.png",
    "summary.txt",
];

/// Everything a fit produces, before it is written.
pub struct FitOutputs {
    /// `(file name, bytes)` in writing order (`report.json` last).
    pub files: Vec<(String, Vec<u8>)>,
    /// The report.
    pub report: FitReport,
    /// The synthetic image.
    pub synthetic: ndarray::Array2<f32>,
    /// The realism report, if the scene could be measured.
    pub realism: Option<RealismReport>,
    /// Why there is no realism report, if there is none.
    pub realism_error: Option<String>,
}

impl FitOutputs {
    /// Write the files into `dir` (created if needed) as one set (`dgmn_io::check_fit_set`):
    /// the set file is marked as being written, stale files of an earlier fit are removed, each
    /// file is written atomically, and the set file then lists every file's CRC-32. A fit
    /// stopped at any point leaves a directory that readers refuse as mixed, never one that
    /// passes for a fit.
    ///
    /// # Errors
    /// The directory cannot be created, or a file cannot be written or removed.
    pub fn write_to(&self, dir: &std::path::Path) -> Result<(), dgmn_io::IoError> {
        std::fs::create_dir_all(dir).map_err(|e| dgmn_io::IoError::Io {
            path: dir.to_path_buf(),
            source: e,
        })?;
        dgmn_io::begin_fit_set(dir)?;
        for name in OUTPUT_FILES {
            if !self.files.iter().any(|(n, _)| n == name) {
                let p = dir.join(name);
                match std::fs::remove_file(&p) {
                    Ok(()) => {}
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                    Err(e) => return Err(dgmn_io::IoError::Io { path: p, source: e }),
                }
            }
        }
        for (name, bytes) in &self.files {
            dgmn_io::write_atomic(dir.join(name), bytes)?;
        }
        dgmn_io::finish_fit_set(dir, &self.files)
    }
}

fn out_err(what: &str, e: impl std::fmt::Display) -> FitError {
    FitError::Invalid {
        name: "output",
        reason: format!("{what}: {e}"),
    }
}

fn png16(img: &ndarray::Array2<f32>, what: &str) -> Result<Vec<u8>, FitError> {
    dgmn_io::encode_png(img, dgmn_io::BitDepth::Sixteen).map_err(|e| out_err(what, e))
}

fn rgb_png(rgb: &dgmn_plot::Rgb, what: &str) -> Result<Vec<u8>, FitError> {
    dgmn_io::encode_rgb_png(rgb.width, rgb.height, &rgb.data).map_err(|e| out_err(what, e))
}

/// The realism report of the fit's synthetic image (its own noise seed) against the photograph.
///
/// # Errors
/// Rendering failures; no scene to measure; measurement failures.
pub fn realism_of(
    prep: &PreparedFit,
    synthetic: &ndarray::Array2<f32>,
) -> Result<RealismReport, FitError> {
    let scene = prep
        .scene
        .as_ref()
        .ok_or_else(|| out_err("realism", "the photograph's droplet could not be segmented"))?;
    compare(&prep.real, synthetic, scene, &RealismOptions::default())
        .map_err(|e| out_err("realism", e))
}

/// The realism panel of a report.
///
/// # Errors
/// Drawing failures.
pub fn realism_panel(
    real: &ndarray::Array2<f32>,
    synthetic: &ndarray::Array2<f32>,
    r: &RealismReport,
    title: &str,
) -> Result<dgmn_plot::Rgb, FitError> {
    let nlf_pts = |s: &dgmn_measure::ImageStats| -> Vec<(f64, f64)> {
        s.nlf.bins.iter().map(|b| (b.intensity, b.sigma)).collect()
    };
    let pg = |s: &dgmn_measure::ImageStats| -> Vec<(f64, f64)> {
        let (lo, hi) = s.nlf.intensity_range().unwrap_or((0.0, 1.0));
        (0..=40)
            .map(|k| {
                let i = lo + (hi - lo) * k as f64 / 40.0;
                (i, s.nlf.sigma_at(i))
            })
            .collect()
    };
    let prof = |s: &dgmn_measure::ImageStats| -> Vec<(f64, f64)> {
        s.edge
            .profile
            .offsets
            .iter()
            .zip(&s.edge.profile.values)
            .map(|(&a, &b)| (a, b))
            .filter(|p| p.0.abs() <= (4.0 * r.real.edge.width_px).clamp(8.0, 60.0))
            .collect()
    };
    let panel = RealismPanel {
        real,
        synthetic,
        contrast: r.contrast as f32,
        nlf: vec![
            Series {
                label: "real (bins)".into(),
                points: nlf_pts(&r.real),
                line: false,
                colour: 0,
            },
            Series {
                label: "real σ²=aI+b".into(),
                points: pg(&r.real),
                line: true,
                colour: 0,
            },
            Series {
                label: "synthetic (bins)".into(),
                points: nlf_pts(&r.synthetic),
                line: false,
                colour: 1,
            },
            Series {
                label: "synthetic σ²=aI+b".into(),
                points: pg(&r.synthetic),
                line: true,
                colour: 1,
            },
        ],
        edge: vec![
            Series {
                label: "real".into(),
                points: prof(&r.real),
                line: true,
                colour: 0,
            },
            Series {
                label: "synthetic".into(),
                points: prof(&r.synthetic),
                line: true,
                colour: 1,
            },
        ],
        caption: vec![
            title.to_string(),
            format!(
                "background noise σ: real {:.4}, synthetic {:.4} (ratio {:.2}); lag-1 noise correlation: real {:.2}, synthetic {:.2}",
                r.real.background_sigma,
                r.synthetic.background_sigma,
                r.noise_ratio,
                r.real.noise_correlation,
                r.synthetic.noise_correlation
            ),
            format!(
                "edge width 10–90 %: real {:.2} px, synthetic {:.2} px (ratio {:.2}); low-pass structure error {:.3} of the contrast (σ = {} px)",
                r.real.edge.width_px,
                r.synthetic.edge.width_px,
                r.edge_width_ratio,
                r.lowpass_error,
                r.lowpass_sigma
            ),
        ],
    };
    dgmn_plot::realism::realism_panel(&panel).map_err(|e| out_err("realism.png", e))
}

fn file_name(p: &str) -> String {
    std::path::Path::new(p)
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.to_string())
}

/// Build every output of a fit (see the module docs).
///
/// # Errors
/// Rendering, measuring or drawing failures.
pub fn build_outputs(prep: &PreparedFit, result: &FitResult) -> Result<FitOutputs, FitError> {
    let label = score_label(&prep.settings.metric);
    let synthetic = prep.problem.render(&result.params)?;
    let at_bounds = bound_hits(&prep.ranges, &result.params, prep.model);
    let (realism, realism_error) = match realism_of(prep, &synthetic) {
        Ok(r) => (Some(r), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    // params.toml
    let pf = ParamsFile {
        params: result.params,
        model: Some(prep.model),
        noise: Some(prep.noise),
        noise_seed: Some(prep.settings.noise_seed),
        ranges: Some(prep.ranges),
        texture: Some(prep.options.texture.clone()).filter(|t| !t.is_white()),
    };
    let mut text = format!(
        "# DGMN parameters fitted by `dgmn fit` ({} on {}, {label} = {:.6}).\n\
         # `dgmn degrade --ideal ideal.png --params params.toml --out s.png` reproduces synthetic.png;\n\
         # `dgmn synth --fits DIR` generates training pairs with them.\n",
        prep.algo.label(),
        prep.real_name,
        result.score,
    );
    for b in &at_bounds {
        text.push_str(&format!(
            "# {} = {} is at the {} end of its range [{}, {}]: {}\n",
            b.name, b.value, b.end, b.range[0], b.range[1], b.hint
        ));
    }
    text.push_str(&pf.to_toml_string());
    files.push(("params.toml".into(), text.into_bytes()));
    // fit.toml
    let fit_text = format!(
        "# The settings of this fit with ranges and noise resolved. Rerun it with\n\
         # `dgmn fit --config fit.toml --real {} --out DIR`.\n{}",
        prep.real_name,
        prep.resolved.to_toml_string()
    );
    files.push(("fit.toml".into(), fit_text.into_bytes()));
    // images
    files.push(("synthetic.png".into(), png16(&synthetic, "synthetic.png")?));
    files.push(("ideal.png".into(), png16(&prep.ideal, "ideal.png")?));
    files.push(("real.png".into(), png16(&prep.real, "real.png")?));
    // convergence
    let mut csv = String::from("iteration,evaluations,best_score\n");
    for (i, (f, e)) in result.history.iter().zip(&result.history_evals).enumerate() {
        csv.push_str(&format!("{},{},{:.8}\n", i + 1, e, f));
    }
    files.push(("convergence.csv".into(), csv.into_bytes()));
    let panel = ConvergencePanel {
        title: format!(
            "{} on {}: best {label} so far",
            prep.algo.label(),
            file_name(&prep.real_name)
        ),
        curves: vec![Curve {
            label: String::new(),
            points: result
                .history
                .iter()
                .enumerate()
                .map(|(i, &f)| ((i + 1) as f64, f))
                .collect(),
        }],
    };
    let y_label = format!("best {label} (lower is better)");
    let svg = dgmn_plot::convergence_svg(
        std::slice::from_ref(&panel),
        1,
        (720, 440),
        "iteration",
        &y_label,
    )
    .map_err(|e| out_err("convergence.svg", e))?;
    files.push(("convergence.svg".into(), svg.into_bytes()));
    let rgb = dgmn_plot::convergence_rgb(
        std::slice::from_ref(&panel),
        1,
        (720, 440),
        "iteration",
        &y_label,
    )
    .map_err(|e| out_err("convergence.png", e))?;
    files.push(("convergence.png".into(), rgb_png(&rgb, "convergence.png")?));
    // panel.png
    let tiles = vec![vec![
        Tile {
            image: &prep.ideal,
            title: if prep.ideal_derived {
                "ideal (from real)".into()
            } else {
                "ideal".into()
            },
            badge: None,
        },
        Tile {
            image: &synthetic,
            title: format!(
                "synthetic ({}-{})",
                prep.model.to_string().to_uppercase(),
                prep.algo.label()
            ),
            badge: Some(format!("{label} {:.4}", result.score)),
        },
        Tile {
            image: &prep.real,
            title: format!("real: {}", file_name(&prep.real_name)),
            badge: None,
        },
    ]];
    let caption = format!(
        "{} evaluations, {:.1} s; score {label}: 0 = identical, lower is better",
        result.evaluations, result.wall_s
    );
    let rgb = dgmn_plot::tile_grid(&tiles, &[], Some(&caption), 2)
        .map_err(|e| out_err("panel.png", e))?;
    files.push(("panel.png".into(), rgb_png(&rgb, "panel.png")?));
    // realism
    if let Some(r) = &realism {
        let json = serde_json::to_string_pretty(r).map_err(|e| out_err("realism.json", e))?;
        files.push(("realism.json".into(), json.into_bytes()));
        let title = format!(
            "{}: {} fit with {label} {:.4}",
            file_name(&prep.real_name),
            prep.algo.label(),
            result.score
        );
        let rgb = realism_panel(&prep.real, &synthetic, r, &title)?;
        files.push(("realism.png".into(), rgb_png(&rgb, "realism.png")?));
    }
    // report.json
    let noise = match prep.scene {
        Some(_) => dgmn_measure::background_noise(&prep.real)
            .map_err(|e| FitError::Metric(format!("the photograph's background noise: {e}")))?,
        None => None,
    };
    let scene = prep.scene.as_ref().map(|s| SceneReport {
        used_as_ideal: prep.ideal_derived,
        options: prep.settings.ideal.clone(),
        threshold: s.threshold,
        background: s.background,
        transmission: s.transmission,
        backlight_degree: s.backlight.degree,
        backlight_unevenness: s.backlight.unevenness(),
        core: s.core,
        edge: s.edge.clone(),
        noise,
        spot: s.spot.clone(),
        rim: s.rim.clone(),
        components: s.components.clone(),
        notes: s.notes.clone(),
    });
    let report = FitReport {
        version: env!("CARGO_PKG_VERSION").into(),
        real: prep.real_name.clone(),
        ideal: prep
            .ideal_name
            .clone()
            .unwrap_or_else(|| "derived from the real image".into()),
        roi: prep.roi,
        photo_size: [prep.frame_size.0, prep.frame_size.1],
        frame: prep.frame.as_ref().map(|a| FrameReport {
            width: a.width,
            height: a.height,
            fitted: prep.fitted_object.map_or(0, |i| a.objects[i].number),
            objects: a.objects.clone(),
            flight_deg: a.flight_deg,
            flight_from: a.flight_from.clone(),
            backlight_median: a.backlight_median,
            nozzle: a.nozzle.clone(),
        }),
        settings: prep.settings.clone(),
        algorithm: prep.algo.label().into(),
        score_name: label.clone(),
        score: result.score,
        params: result.params,
        ranges: prep.ranges,
        noise: prep.noise,
        at_bounds,
        camera: prep.camera.clone(),
        scene,
        realism: realism.as_ref().map(RealismSummary::from),
        evaluations: result.evaluations,
        passes: prep.passes.clone(),
        iterations: result.iterations,
        stop_reason: format!("{:?}", result.stop_reason),
        wall_s: result.wall_s,
        render_s: result.time.render_s,
        score_s: result.time.score_s,
        threads: rayon::current_num_threads(),
        x_normalised: result.x.clone(),
        names: prep.problem.names(),
    };
    let json = serde_json::to_string_pretty(&report).map_err(|e| out_err("report.json", e))?;
    files.push(("report.json".into(), json.into_bytes()));
    Ok(FitOutputs {
        files,
        report,
        synthetic,
        realism,
        realism_error,
    })
}

/// The lines a fit prints: score, measured camera, parameters at bounds, realism.
pub fn summary_lines(prep: &PreparedFit, out: &FitOutputs) -> Vec<String> {
    let r = &out.report;
    let mut lines = vec![format!(
        "{} {} = {:.5} after {} evaluations in {:.2} s (lower is better)",
        r.algorithm, r.score_name, r.score, r.evaluations, r.wall_s
    )];
    if let Some(f) = &r.frame {
        let [x0, y0, w, h] = r.roi;
        let fitted = f.objects.iter().find(|o| o.number == f.fitted);
        lines.push(format!(
            "frame {}×{}: fitted object {}{} in the window x {x0}–{}, y {y0}–{} (roi [{x0}, {y0}, {w}, {h}]){}",
            f.width,
            f.height,
            f.fitted,
            fitted
                .map(|o| format!(" ({}, {:.0} px across)", o.kind.name(), o.equivalent_diameter))
                .unwrap_or_default(),
            x0 + w,
            y0 + h,
            f.flight_deg
                .map(|d| format!("; flight along {d:.0}°"))
                .unwrap_or_default()
        ));
        let others: Vec<String> = f
            .objects
            .iter()
            .filter(|o| o.number != f.fitted)
            .map(|o| {
                format!(
                    "{}: {} at ({:.0}, {:.0}), {:.0} px",
                    o.number,
                    o.kind.name(),
                    o.cx,
                    o.cy,
                    o.equivalent_diameter
                )
            })
            .collect();
        if !others.is_empty() {
            lines.push(format!(
                "other objects (fit one with --drop N): {}",
                others.join("; ")
            ));
        }
    } else if r.roi != [0, 0, r.photo_size[0], r.photo_size[1]] {
        lines.push(format!("window of the photograph: roi {:?}", r.roi));
    }
    if r.passes.len() > 1 {
        let p: Vec<String> = r
            .passes
            .iter()
            .map(|p| {
                format!(
                    "{} {:.5}{}",
                    if p.refined {
                        "refined ideal"
                    } else {
                        "first ideal"
                    },
                    p.score,
                    if p.kept { " (kept)" } else { "" }
                )
            })
            .collect();
        lines.push(format!("passes: {}", p.join(", ")));
    }
    let corr = prep
        .camera
        .noise_correlation
        .as_ref()
        .map(|c| format!("lag-1 ρ {:.2}, lag-2 ρ {:.2}", c.lag1, c.lag2))
        .unwrap_or_else(|| "correlation not measured".into());
    match &prep.camera.noise {
        Some(n) => lines.push(format!(
            "noise measured: σ {:.4} (σ² = {:.3e}·I + {:.3e}; {corr}); rendered as {}",
            n.sigma,
            n.a,
            n.b,
            prep.noise.describe()
        )),
        None => lines.push(format!("noise: {}", prep.noise.describe())),
    }
    lines.push(format!(
        "noise texture: {}{}",
        prep.options.texture.describe(),
        prep.camera
            .texture
            .as_ref()
            .map(|t| format!(" ({})", t.reason))
            .unwrap_or_default()
    ));
    if let Some(w) = prep.camera.edge_width_px() {
        let dir = prep
            .camera
            .blur()
            .map(|b| {
                format!(
                    ", largest blur along {:.0}°{}",
                    b.direction_deg,
                    if b.significant { "" } else { " (weak)" }
                )
            })
            .unwrap_or_default();
        lines.push(format!("edge width measured: {w:.2} px (10–90 %){dir}"));
    }
    for b in &r.at_bounds {
        lines.push(format!(
            "at a range end: {} = {} ({} end of [{}, {}]); {}",
            b.name, b.value, b.end, b.range[0], b.range[1], b.hint
        ));
    }
    match (&r.realism, &out.realism_error) {
        (Some(s), _) => {
            lines.push(format!(
                "realism: noise σ ratio {:.2}, edge width ratio {:.2}, low-pass structure error {:.3} (synthetic/real; see realism.png)",
                s.noise_ratio, s.edge_width_ratio, s.lowpass_error
            ));
            if let Some(r) = &out.realism {
                let l2 = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
                lines.push(format!(
                    "noise correlation: lag 1 real {:.2}, synthetic {:.2}; lag 2 real {}, synthetic {}",
                    r.real.noise_correlation,
                    r.synthetic.noise_correlation,
                    l2(r.real.noise_lag2),
                    l2(r.synthetic.noise_lag2)
                ));
            }
        }
        (None, Some(e)) => lines.push(format!("realism: not measured ({e})")),
        (None, None) => {}
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use dgmn_degrade::Model;

    fn ranges() -> ParamRanges {
        ParamRanges {
            na: [0.02, 0.3],
            kd: [1, 17],
            ks: [0.05, 5.0],
            gk: [1, 35],
            gs: [0.2, 3.3],
            kv: [0.0, 13.7],
            theta: [20.0, 200.0],
        }
    }

    #[test]
    fn bounds_within_one_percent_are_named_with_the_flag() {
        let p = DgmnParams {
            na: 0.2999,
            kd: 17,
            ks: 1.0,
            gk: 9,
            gs: 0.2,
            kv: 0.05,
            theta: 20.1,
        };
        let hits = bound_hits(&ranges(), &p, Model::Dgmn);
        let names: Vec<&str> = hits.iter().map(|h| h.name.as_str()).collect();
        assert_eq!(names, ["na", "kd", "gs", "kv"], "{hits:?}");
        let kd = &hits[1];
        assert_eq!(kd.end, "upper");
        assert!(kd.hint.contains("--set-range kd=1:33"), "{}", kd.hint);
        assert!(!kd.physical_limit);
        // kv = 0 is "no motion": a physical limit, no flag to widen it.
        let kv = &hits[3];
        assert!(
            kv.physical_limit && !kv.hint.contains("--set-range"),
            "{kv:?}"
        );
        // θ over the half-circle is periodic: never a bound.
        assert!(!names.contains(&"theta"));
        // The same θ in a narrow range is.
        let narrow = ParamRanges {
            theta: [20.0, 40.0],
            ..ranges()
        };
        assert!(
            bound_hits(&narrow, &p, Model::Dgmn)
                .iter()
                .any(|h| h.name == "theta")
        );
        // Models without motion ignore kv and θ.
        assert!(
            bound_hits(&ranges(), &p, Model::M1)
                .iter()
                .all(|h| h.name != "kv")
        );
        // Inside: nothing.
        let mid = DgmnParams {
            na: 0.1,
            kd: 9,
            ks: 1.0,
            gk: 9,
            gs: 1.0,
            kv: 5.0,
            theta: 90.0,
        };
        assert!(bound_hits(&ranges(), &mid, Model::Dgmn).is_empty());
    }
}
