//! One fit of a photograph, as the product runs it (`dgmn fit`, the Python package, the
//! photo studies): measure the camera, derive the sharp scene, choose ranges and noise,
//! prepare the problem, run the optimizer. [`crate::report`] turns the result into the
//! output files. Pure: images come in as arrays, files go out as bytes.

use crate::calibrate::{NoiseCalibration, calibrate_noise};
use crate::camera::{NoiseChoice, camera_ranges, noise_model};
use crate::error::FitError;
use crate::settings::{FitSettings, NoiseSetting, RangesName, RangesSetting, TextureSetting};
use crate::texture::{JpegOrigin, TextureChoice, TextureDecision, choose_texture};
use crate::{FitProblem, FitResult};
use dgmn_degrade::{Model, NoiseModel, ParamRanges, RenderOptions};
use dgmn_droplet::{
    FrameAnalysis, IdealFromReal, ObjectKind, analyze_frame, fit_window, ideal_from_real,
};
use dgmn_measure::{
    BlurEllipse, EdgeOptions, EdgeStats, NoiseCorrelation, NoiseEstimate, NoiseOptions, edge_frame,
    edge_stats, estimate_correlation, estimate_noise,
};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{EvalMode, Observer};
use ndarray::Array2;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The images of a fit.
#[derive(Debug, Clone)]
pub struct FitInput {
    /// The photograph.
    pub real: Array2<f32>,
    /// A sharp ideal image of the same size, or `None` to derive it from the photograph.
    pub ideal: Option<Array2<f32>>,
    /// A name of the photograph for titles and reports (its path).
    pub real_name: String,
    /// A name of the ideal image, if given.
    pub ideal_name: Option<String>,
    /// The JPEG file the photograph's pixels come from (its quantisation table and block grid),
    /// if it is one: the noise texture is then the camera's own coding.
    pub jpeg: Option<JpegOrigin>,
}

/// What was measured of the camera in the photograph.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraReport {
    /// The noise level function.
    pub noise: Option<NoiseEstimate>,
    /// Why the noise could not be measured, if it could not.
    pub noise_error: Option<String>,
    /// Edge measurements of the photograph at its own outline.
    pub edges: Option<EdgeStats>,
    /// Why the edges could not be measured, if they could not.
    pub edges_error: Option<String>,
    /// The spatial correlation of the noise.
    #[serde(default)]
    pub noise_correlation: Option<NoiseCorrelation>,
    /// The noise texture chosen from it.
    #[serde(default)]
    pub texture: Option<TextureDecision>,
    /// The closed-loop calibration of the sensor noise after the fit ([`crate::calibrate`]).
    #[serde(default)]
    pub noise_calibration: Option<NoiseCalibration>,
}

impl CameraReport {
    /// The 10–90 % edge width (px), if measured.
    pub fn edge_width_px(&self) -> Option<f64> {
        self.edges
            .as_ref()
            .map(|e| e.width_px)
            .filter(|w| w.is_finite())
    }

    /// The blur ellipse, if measured.
    pub fn blur(&self) -> Option<&BlurEllipse> {
        self.edges.as_ref().and_then(|e| e.blur.as_ref())
    }
}

/// A fit ready to run: the problem and everything that went into it.
pub struct PreparedFit {
    /// The optimisation problem.
    pub problem: FitProblem,
    /// The settings as given.
    pub settings: FitSettings,
    /// The settings with ranges and noise resolved to explicit values: rerunning these on the
    /// same images reproduces the fit.
    pub resolved: FitSettings,
    /// The optimizer.
    pub algo: AlgoSpec,
    /// The model.
    pub model: Model,
    /// The evaluation mode.
    pub mode: EvalMode,
    /// The ranges used.
    pub ranges: ParamRanges,
    /// The noise model every render of the fit uses.
    pub noise: NoiseModel,
    /// The photograph.
    pub real: Array2<f32>,
    /// The ideal image used (quantised to 16 bits, so that its PNG is exact).
    pub ideal: Array2<f32>,
    /// Whether the ideal was derived from the photograph.
    pub ideal_derived: bool,
    /// The photograph's sharp scene (for the measurements), when it could be segmented.
    pub scene: Option<IdealFromReal>,
    /// What was measured of the camera.
    pub camera: CameraReport,
    /// The names of the inputs.
    pub real_name: String,
    /// The ideal's name, if given.
    pub ideal_name: Option<String>,
    /// The render options of every render (the noise model among them).
    pub options: RenderOptions,
    /// The metric (weights loaded once), to prepare the refined problem.
    pub metric: Box<dyn dgmn_iqa::Metric>,
    /// The passes of the fit, once run: `(score, evaluations, whether the ideal was the
    /// refined one)`.
    pub passes: Vec<PassSummary>,
    /// The window of the photograph that is fitted, `[x0, y0, width, height]` (the whole
    /// photograph unless it is a frame or a window was asked for).
    pub roi: [usize; 4],
    /// The size of the photograph as given, `(width, height)`.
    pub frame_size: (usize, usize),
    /// The objects of the frame, when the window was chosen in a whole frame.
    pub frame: Option<FrameAnalysis>,
    /// Which of `frame`'s objects is fitted.
    pub fitted_object: Option<usize>,
}

/// One pass of a fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PassSummary {
    /// Best score of the pass.
    pub score: f64,
    /// Evaluations it spent.
    pub evaluations: u64,
    /// Whether its ideal was derived from the deconvolved photograph.
    pub refined: bool,
    /// Whether this pass's result was kept.
    pub kept: bool,
}

/// Richardson–Lucy iterations of the refinement.
pub const REFINE_ITERATIONS: usize = 30;

fn invalid(name: &'static str, reason: impl std::fmt::Display) -> FitError {
    FitError::Invalid {
        name,
        reason: reason.to_string(),
    }
}

/// Parse the evaluation mode.
///
/// # Errors
/// Anything but `parallel` or `faithful` (`sequential`).
pub fn parse_mode(s: &str) -> Result<EvalMode, FitError> {
    match s.trim().to_ascii_lowercase().as_str() {
        "parallel" => Ok(EvalMode::Parallel),
        "faithful" | "sequential" => Ok(EvalMode::Faithful),
        other => Err(invalid(
            "mode",
            format!("`{other}` (expected parallel or faithful)"),
        )),
    }
}

/// Round every value to the 16-bit grid (`k / 65535`), clamped to `[0, 1]`.
pub fn quantise16(img: &Array2<f32>) -> Array2<f32> {
    img.mapv(|v| ((v.clamp(0.0, 1.0) * 65535.0 + 0.5).floor()) / 65535.0)
}

fn check_image(img: &Array2<f32>, what: &'static str) -> Result<(), FitError> {
    let (h, w) = img.dim();
    if h == 0 || w == 0 {
        return Err(invalid(what, format!("is empty ({h}×{w})")));
    }
    if h < 16 || w < 16 {
        return Err(invalid(
            what,
            format!("is {h}×{w}; a fit needs at least 16×16 pixels"),
        ));
    }
    if let Some((i, v)) = img.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(invalid(
            what,
            format!("has a non-finite value {v} at [{}, {}]", i / w, i % w),
        ));
    }
    Ok(())
}

/// Prepare the fit of `input` with `settings` (see the module docs).
///
/// # Errors
/// Invalid settings; images that are empty, tiny, non-finite or of different sizes; a
/// photograph in which no droplet can be segmented when the ideal must be derived from it or
/// its blur must be measured (camera ranges); noise that cannot be measured when it must be;
/// an unknown metric or missing DISTS weights.
pub fn prepare(
    input: &FitInput,
    settings: &FitSettings,
    dists_weights: Option<&Path>,
) -> Result<PreparedFit, FitError> {
    settings.validate()?;
    let algo: AlgoSpec = settings.algo.parse().map_err(|e| invalid("algorithm", e))?;
    let model: Model = settings.model.parse().map_err(|e| invalid("model", e))?;
    let mode = parse_mode(&settings.mode)?;
    check_image(&input.real, "real image")?;
    if let Some(ideal) = &input.ideal {
        check_image(ideal, "ideal image")?;
        if ideal.dim() != input.real.dim() {
            return Err(FitError::ShapeMismatch {
                ideal_h: ideal.nrows(),
                ideal_w: ideal.ncols(),
                real_h: input.real.nrows(),
                real_w: input.real.ncols(),
            });
        }
    }
    // A whole frame: find the drops and fit in a window around one.
    let window = choose_window(&input.real, settings, &input.real_name)?;
    let crop = |img: &Array2<f32>| -> Array2<f32> {
        let [x0, y0, w, h] = window.roi;
        Array2::from_shape_fn((h, w), |(r, c)| img[[y0 + r, x0 + c]])
    };
    let cropped = window.roi != [0, 0, input.real.ncols(), input.real.nrows()];
    let real_owned;
    let real = if cropped {
        real_owned = crop(&input.real);
        &real_owned
    } else {
        &input.real
    };
    let given_ideal = input
        .ideal
        .as_ref()
        .map(|i| if cropped { crop(i) } else { i.clone() });
    let jpeg = input.jpeg.as_ref().map(|j| JpegOrigin {
        table: j.table.clone(),
        grid_offset: [
            (j.grid_offset[0] + window.roi[0]) % 8,
            (j.grid_offset[1] + window.roi[1]) % 8,
        ],
    });
    let scene = ideal_from_real(real, &settings.ideal);
    let (scene, scene_error) = match scene {
        Ok(s) => (Some(s), None),
        Err(e) => (None, Some(e.to_string())),
    };
    if given_ideal.is_none()
        && let Some(e) = &scene_error
    {
        return Err(invalid(
            "real image",
            format!("{}: cannot derive the ideal image: {e}", input.real_name),
        ));
    }
    // Camera measurements.
    let (noise, noise_error) = match estimate_noise(real, None, &NoiseOptions::default()) {
        Ok(n) => (Some(n), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let (edges, edges_error) = match &scene {
        Some(s) => {
            match edge_frame(s, &EdgeOptions::default()).and_then(|f| edge_stats(real, &f)) {
                Ok(e) => (Some(e), None),
                Err(e) => (None, Some(e.to_string())),
            }
        }
        None => (None, scene_error.clone()),
    };
    let noise_correlation = noise
        .as_ref()
        .and_then(|n| estimate_correlation(real, None, n, &NoiseOptions::default()).ok());
    let mut camera = CameraReport {
        noise,
        noise_error,
        edges,
        edges_error,
        noise_correlation,
        texture: None,
        noise_calibration: None,
    };
    // Ranges.
    let ranges = match &settings.ranges {
        RangesSetting::Named(RangesName::Paper) => ParamRanges::table3(),
        RangesSetting::Explicit(r) => *r,
        RangesSetting::Named(RangesName::Camera) => {
            let Some(w) = camera.edge_width_px() else {
                return Err(invalid(
                    "ranges",
                    format!(
                        "camera ranges need the photograph's edge width, which could not be \
                         measured ({}); give `--ranges paper` or a ranges file",
                        camera
                            .edges_error
                            .as_deref()
                            .unwrap_or("no crossing of both levels")
                    ),
                ));
            };
            camera_ranges(w, camera.blur(), real.dim())
        }
    };
    let mut ranges = ranges;
    for spec in &settings.set_range {
        ranges
            .apply_set_range(spec)
            .map_err(|e| invalid("set_range", e))?;
    }
    ranges.validate().map_err(|e| invalid("ranges", e))?;
    // The ideal.
    let (ideal, ideal_derived) = match (&given_ideal, &scene) {
        (Some(i), _) => (quantise16(i), false),
        (None, Some(s)) => (quantise16(&s.ideal), true),
        (None, None) => unreachable!("checked above"),
    };
    // Noise.
    let (imin, imax) = ideal
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let noise_override = match &settings.noise {
        NoiseSetting::Explicit(n) => Some(*n),
        NoiseSetting::Named(NoiseChoice::Paper) => None,
        NoiseSetting::Named(choice) => {
            let Some(est) = &camera.noise else {
                return Err(invalid(
                    "noise",
                    format!(
                        "the photograph's noise could not be measured ({}); give `--noise paper` \
                         or an explicit noise model",
                        camera.noise_error.as_deref().unwrap_or("unknown reason")
                    ),
                ));
            };
            noise_model(*choice, est, imin, imax)
        }
    };
    // The texture, and with a JPEG texture the sensor noise before the coding.
    let paper_noise = matches!(settings.noise, NoiseSetting::Named(NoiseChoice::Paper));
    let (texture, noise_override) = match &settings.texture {
        TextureSetting::Explicit(t) => (t.clone(), noise_override),
        TextureSetting::Named(TextureChoice::Auto) if paper_noise => {
            (dgmn_degrade::NoiseTexture::White, noise_override)
        }
        TextureSetting::Named(choice) => {
            let base = noise_override.unwrap_or_else(|| RenderOptions::default().noise_for(model));
            let (decision, sensor) = choose_texture(
                *choice,
                base,
                camera.noise.as_ref(),
                camera.noise_correlation.as_ref(),
                jpeg.as_ref(),
            )?;
            let t = decision.texture.clone();
            // Only a measured noise level is of the coded photograph and moves to the
            // sensor's; an explicit noise model is the sensor's already.
            let measured =
                matches!(settings.noise, NoiseSetting::Named(c) if c != NoiseChoice::Paper);
            camera.texture = Some(decision);
            (
                t,
                if measured && sensor != base {
                    Some(sensor)
                } else {
                    noise_override
                },
            )
        }
    };
    let options = RenderOptions {
        noise: noise_override,
        texture,
        ..RenderOptions::default()
    };
    let noise = options.noise_for(model);
    noise.validate().map_err(|e| invalid("noise", e))?;
    let metric = dgmn_iqa::metric_by_name(&settings.metric, dists_weights)
        .map_err(|e| invalid("metric", e))?;
    let problem = FitProblem::with_options(
        &ideal,
        real,
        model,
        &ranges,
        metric.as_ref(),
        settings.noise_seed,
        options.clone(),
    )?;
    let resolved = FitSettings {
        ranges: RangesSetting::Explicit(ranges),
        set_range: Vec::new(),
        noise: NoiseSetting::Explicit(noise),
        texture: TextureSetting::Explicit(options.texture.clone()),
        roi: Some(window.roi),
        drop: None,
        ..settings.clone()
    };
    Ok(PreparedFit {
        problem,
        settings: settings.clone(),
        resolved,
        algo,
        model,
        mode,
        ranges,
        noise,
        real: real.clone(),
        ideal,
        ideal_derived,
        scene,
        camera,
        real_name: input.real_name.clone(),
        ideal_name: input.ideal_name.clone(),
        options,
        metric,
        passes: Vec::new(),
        roi: window.roi,
        frame_size: (input.real.ncols(), input.real.nrows()),
        frame: window.analysis,
        fitted_object: window.object,
    })
}

/// The window of a fit in its photograph (see [`FitSettings::roi`]).
struct Window {
    roi: [usize; 4],
    analysis: Option<FrameAnalysis>,
    object: Option<usize>,
}

fn choose_window(
    img: &Array2<f32>,
    settings: &FitSettings,
    name: &str,
) -> Result<Window, FitError> {
    let (h, w) = img.dim();
    if let Some([x0, y0, rw, rh]) = settings.roi {
        if x0.checked_add(rw).is_none_or(|e| e > w) || y0.checked_add(rh).is_none_or(|e| e > h) {
            return Err(invalid(
                "roi",
                format!("[{x0}, {y0}, {rw}, {rh}] reaches beyond the {w}×{h} photograph {name}"),
            ));
        }
        return Ok(Window {
            roi: [x0, y0, rw, rh],
            analysis: None,
            object: None,
        });
    }
    let whole = h.max(w) <= settings.window_max;
    if whole && settings.drop.is_none() {
        return Ok(Window {
            roi: [0, 0, w, h],
            analysis: None,
            object: None,
        });
    }
    let analysis = analyze_frame(img, &settings.frame)
        .map_err(|e| invalid("real image", format!("{name}: {e}")))?;
    let index = match settings.drop {
        Some(n) => {
            let Some(i) = analysis.objects.iter().position(|o| o.number == n) else {
                return Err(invalid(
                    "drop",
                    format!(
                        "{n}: the frame {name} has {} objects ({})",
                        analysis.objects.len(),
                        analysis.describe().join("; ")
                    ),
                ));
            };
            if analysis.objects[i].kind == ObjectKind::Edge {
                return Err(invalid(
                    "drop",
                    format!(
                        "{n} touches the frame's edge (the nozzle, or an object cut by the frame) \
                         and cannot be fitted; the objects are: {}",
                        analysis.describe().join("; ")
                    ),
                ));
            }
            i
        }
        None => match analysis.main {
            Some(i) => i,
            None => {
                let count = |k: ObjectKind| analysis.objects.iter().filter(|o| o.kind == k).count();
                return Err(invalid(
                    "real image",
                    format!(
                        "{name}: no drop found in the {w}×{h} frame: {} dark object(s) touch the \
                         frame's edge (the nozzle, or objects cut by the frame) and are left out, \
                         {} are too faint for a drop (their darkest pixel is above {} of the \
                         backlight); give a window with --roi x,y,w,h if there is a drop",
                        count(ObjectKind::Edge),
                        count(ObjectKind::Faint),
                        settings.frame.drop_level
                    ),
                ));
            }
        },
    };
    let roi = fit_window(
        &analysis,
        &analysis.objects[index],
        settings.window_min,
        settings.window_max,
    );
    Ok(Window {
        roi,
        analysis: Some(analysis),
        object: Some(index),
    })
}

/// Run a prepared fit, reporting every iteration to `observer` (which may stop it; the best
/// point so far is still returned). With [`FitSettings::refine_ideal`] and a derived ideal, a
/// second pass fits the ideal derived from the photograph deconvolved with the first pass's
/// PSF, and the better-scoring pass is kept (its ideal and problem replace `prep`'s);
/// [`PreparedFit::passes`] records both.
///
/// # Errors
/// Invalid algorithm parameters or a run without a finite score.
pub fn run(prep: &mut PreparedFit, observer: &mut dyn Observer) -> Result<FitResult, FitError> {
    let first = run_once(prep, &prep.problem, observer)?;
    prep.passes = vec![PassSummary {
        score: first.score,
        evaluations: first.evaluations,
        refined: false,
        kept: true,
    }];
    let stopped = matches!(first.stop_reason, dgmn_optim::StopReason::Observer);
    if stopped {
        return Ok(first);
    }
    if !prep.ideal_derived || !prep.settings.refine_ideal {
        return finish(prep, first);
    }
    let Some((ideal, problem)) = refined_problem(prep, &first.params)? else {
        return finish(prep, first);
    };
    let second = run_once(prep, &problem, observer)?;
    let better = second.score < first.score;
    prep.passes[0].kept = !better;
    prep.passes.push(PassSummary {
        score: second.score,
        evaluations: second.evaluations,
        refined: true,
        kept: better,
    });
    if better {
        prep.ideal = ideal;
        prep.problem = problem;
        finish(prep, second)
    } else {
        finish(prep, first)
    }
}

/// After the kept pass: calibrate a measured Poisson–Gaussian noise in closed loop
/// ([`crate::calibrate`]; [`FitSettings::calibrate_noise`]) and, when that improved the match
/// of the noise level functions,
/// render with the calibrated noise from here on (`params.toml`, `synthetic.png`, the camera
/// model). The fitted parameters and the optimizer's score are left as they are; the score with
/// the calibrated noise is in the calibration record.
fn finish(prep: &mut PreparedFit, result: FitResult) -> Result<FitResult, FitError> {
    let measured = matches!(prep.settings.noise, NoiseSetting::Named(c) if c != NoiseChoice::Paper);
    let wanted = prep.settings.calibrate_noise.unwrap_or(measured);
    if !wanted {
        return Ok(result);
    }
    // A rerun from the resolved settings (the noise before the calibration) calibrates too.
    prep.resolved.calibrate_noise = Some(true);
    let Some((noise, cal)) = calibrate_noise(prep, &result.params)? else {
        return Ok(result);
    };
    if cal.after != cal.before {
        prep.noise = noise;
        prep.options.noise = Some(noise);
        prep.problem = problem_for(prep, &prep.ideal)?;
        if let Some(t) = prep.camera.texture.as_mut()
            && t.sensor_nlf.is_some()
        {
            t.sensor_nlf = Some(cal.after);
        }
    }
    prep.camera.noise_calibration = Some(cal);
    Ok(result)
}

/// How many passes [`run`] makes with these settings (for progress bars).
pub fn passes(prep: &PreparedFit) -> usize {
    if prep.ideal_derived && prep.settings.refine_ideal {
        2
    } else {
        1
    }
}

fn run_once(
    prep: &PreparedFit,
    problem: &FitProblem,
    observer: &mut dyn Observer,
) -> Result<FitResult, FitError> {
    crate::fit(
        problem,
        prep.algo,
        prep.settings.agents,
        prep.settings.iters,
        prep.settings.seed,
        prep.mode,
        observer,
    )
}

/// The ideal derived from the photograph deconvolved with the PSF of `params`, and its
/// problem; `None` when the sharpened photograph cannot be segmented (the first pass stands).
fn refined_problem(
    prep: &PreparedFit,
    params: &dgmn_degrade::DgmnParams,
) -> Result<Option<(Array2<f32>, FitProblem)>, FitError> {
    let Some(scene) = &prep.scene else {
        return Ok(None);
    };
    let psf = prep.problem.psf(params)?;
    let b = &scene.backlight.field;
    let ratio = ndarray::Zip::from(&prep.real)
        .and(b)
        .map_collect(|&v, &bb| v / bb.max(1e-6));
    let sharp = dgmn_optics::richardson_lucy(ratio.view(), &psf, REFINE_ITERATIONS)
        .map_err(|e| FitError::Render(e.to_string()))?;
    let photo = ndarray::Zip::from(&sharp)
        .and(b)
        .map_collect(|&t, &bb| (t * bb).clamp(0.0, 1.0));
    // The deconvolved core is back at the droplet's level (the blur no longer lightens it) but
    // carries the amplified noise: its median is the level, a low quantile would be too dark.
    let opts = dgmn_droplet::SegmentOptions {
        droplet_quantile: 0.5,
        ..prep.settings.ideal.clone()
    };
    let Ok(scene2) = ideal_from_real(&photo, &opts) else {
        return Ok(None);
    };
    let ideal = quantise16(&scene2.ideal);
    let problem = problem_for(prep, &ideal)?;
    Ok(Some((ideal, problem)))
}

/// The fit's problem on `ideal` with the fit's photograph, model, ranges, metric, noise seed
/// and render options as they are now.
fn problem_for(prep: &PreparedFit, ideal: &Array2<f32>) -> Result<FitProblem, FitError> {
    FitProblem::with_options(
        ideal,
        &prep.real,
        prep.model,
        &prep.ranges,
        prep.metric.as_ref(),
        prep.settings.noise_seed,
        prep.options.clone(),
    )
}
