//! The shared machinery of the droplet studies: the protocol, the image
//! sets (the synthetic fixtures or the real photographs), the per-run
//! records in one raw store shared by every study (so Table 4, Figure 8,
//! Table 5 and Table 6 reuse each other's runs), and the manual baseline.

use crate::droplets::inputs::{self, FitInputs, fit_err};
use crate::runner::{Job, RunOptions, RunStats, run_study};
use crate::seed::{run_seed, stream_seed};
use crate::store::Keyed;
use crate::{ExpError, Result};
use dgmn_degrade::{DgmnParams, Model, NoiseModel, ParamRanges};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{EvalMode, NoObserver};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The citation required wherever results on the real photographs are shown.
pub const REAL_PHOTOS_CITATION: &str = "Real photographs x1–x9: crops of frames from the GitHub repository \
DropletDynamics/InkJetDroplet by Alireza Hashemi (commit bb8ee40, small_samples/), EUPL-1.2 with \
additional terms; cropped to 230×230 and converted to 8-bit gray (see ../shared/droplets/README.md).";

/// Settings of the droplet studies (`configs/droplets.toml`, table `[droplets]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DropletProtocol {
    /// Search agents (the paper: 15).
    pub agents: usize,
    /// Iterations (the paper: 50).
    pub iters: usize,
    /// Runs (seeds) per cell (the paper: 1; ours: 10).
    pub seeds: usize,
    /// Base seed of every run seed and noise seed.
    pub base_seed: u64,
    /// Metric of Tables 4–6 and Figures 8–9.
    pub metric: String,
    /// Algorithms of Table 4 / Figure 8 (names of `AlgoSpec`).
    pub algos: Vec<String>,
    /// `faithful` (the published sequential algorithms; runs in parallel) or `parallel`.
    pub mode: String,
    /// Images: at most this many (0 = all), in name order.
    pub max_images: usize,
    /// Images of Figure 9 (names; empty = the first three).
    pub fig9_images: Vec<String>,
    /// Metrics of the recovery study.
    pub recovery_metrics: Vec<String>,
    /// Algorithms of the recovery study.
    pub recovery_algos: Vec<String>,
    /// Runs per cell in the recovery study.
    pub recovery_seeds: usize,
}

impl Default for DropletProtocol {
    fn default() -> Self {
        Self {
            agents: 15,
            iters: 50,
            seeds: 10,
            base_seed: 2025,
            metric: dgmn_iqa::DEFAULT_METRIC.into(),
            algos: ["misabo", "sabo", "sca", "sfo", "cmaes", "lshade"]
                .map(String::from)
                .to_vec(),
            mode: "faithful".into(),
            max_images: 0,
            fig9_images: vec![],
            recovery_metrics: ["sdists", "ssim", "ms-ssim"].map(String::from).to_vec(),
            recovery_algos: ["misabo", "cmaes", "lshade", "sca"]
                .map(String::from)
                .to_vec(),
            recovery_seeds: 3,
        }
    }
}

#[derive(Deserialize)]
struct ProtocolFile {
    droplets: DropletProtocol,
}

impl DropletProtocol {
    /// Load `[droplets]` from a TOML file.
    ///
    /// # Errors
    /// I/O or parse errors naming the file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ExpError::io(path, e))?;
        let p: ProtocolFile = toml::from_str(&text).map_err(|e| ExpError::Config {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        p.droplets.validate()?;
        Ok(p.droplets)
    }

    /// The `--quick` grid: 3 images, 2 seeds, 6 agents × 4 iterations,
    /// three algorithms, one recovery seed (the test suite runs it).
    pub fn quick(mut self) -> Self {
        self.agents = 6;
        self.iters = 4;
        self.seeds = 2;
        self.max_images = 3;
        self.algos = ["misabo", "sabo", "cmaes"].map(String::from).to_vec();
        self.recovery_metrics = ["sdists", "ssim"].map(String::from).to_vec();
        self.recovery_algos = ["misabo", "cmaes"].map(String::from).to_vec();
        self.recovery_seeds = 1;
        self
    }

    /// Check the settings.
    ///
    /// # Errors
    /// [`ExpError::Invalid`] or [`ExpError::UnknownName`].
    pub fn validate(&self) -> Result<()> {
        if self.agents < 2 || self.iters == 0 || self.seeds == 0 || self.recovery_seeds == 0 {
            return Err(ExpError::Invalid {
                name: "droplets",
                reason: "agents >= 2, iters >= 1, seeds >= 1, recovery_seeds >= 1".into(),
            });
        }
        for a in self.algos.iter().chain(&self.recovery_algos) {
            parse_algo(a)?;
        }
        self.eval_mode()?;
        Ok(())
    }

    /// The evaluation mode.
    ///
    /// # Errors
    /// An unknown mode name.
    pub fn eval_mode(&self) -> Result<EvalMode> {
        match self.mode.as_str() {
            "faithful" => Ok(EvalMode::Faithful),
            "parallel" => Ok(EvalMode::Parallel),
            m => Err(ExpError::Invalid {
                name: "mode",
                reason: format!("{m:?}: expected faithful or parallel"),
            }),
        }
    }

    /// The Table 4 algorithms.
    ///
    /// # Errors
    /// Unknown names.
    pub fn algo_specs(&self) -> Result<Vec<AlgoSpec>> {
        self.algos.iter().map(|a| parse_algo(a)).collect()
    }
}

/// Parse an algorithm name.
///
/// # Errors
/// [`ExpError::UnknownName`].
pub fn parse_algo(a: &str) -> Result<AlgoSpec> {
    a.parse().map_err(
        |e: dgmn_optim::algorithms::registry::UnknownAlgo| ExpError::UnknownName {
            kind: "algorithm",
            name: a.into(),
            reason: e.to_string(),
        },
    )
}

/// One image of a set.
#[derive(Debug, Clone)]
pub struct ImageCase {
    /// Name (`X1`, `x1`, …).
    pub name: String,
    /// The images.
    pub inputs: FitInputs,
    /// The parameter ranges of its fits.
    pub ranges: ParamRanges,
    /// Its noise (`None`: the model's paper noise).
    pub noise: Option<NoiseModel>,
}

/// A set of droplet images and the ranges to fit them in.
#[derive(Debug, Clone)]
pub struct ImageSet {
    /// Short label of the source (`fixtures` or `real-photos`), part of every run key.
    pub label: String,
    /// Folder.
    pub dir: PathBuf,
    /// Citation to print with results (real photos).
    pub citation: Option<String>,
    /// Whether these are the synthetic fixtures with hidden parameters.
    pub is_fixture: bool,
    /// The images.
    pub images: Vec<ImageCase>,
    /// Where the ranges (and the noise and ideal) came from.
    pub ranges_source: String,
    /// Whether the images are set up as `dgmn fit` does by default ([`ImageSet::load_camera`]).
    pub camera: bool,
}

impl ImageSet {
    /// Load a folder: the fixtures (`hidden_params.toml` present: images
    /// `X*.png` with `ideal/X*.png`, Table 3 ranges) or photographs
    /// (`x*.png`, ideals derived by segmentation, ranges from `ranges` —
    /// `configs/ranges_real_photos.toml` for the real photos).
    ///
    /// # Errors
    /// A missing folder, no images, unreadable images or ranges.
    pub fn load(dir: &Path, ranges: Option<&Path>, max_images: usize) -> Result<Self> {
        if !dir.is_dir() {
            return Err(ExpError::Invalid {
                name: "images",
                reason: format!("{} is not a folder", dir.display()),
            });
        }
        let is_fixture = dir.join("hidden_params.toml").is_file();
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .map_err(|e| ExpError::io(dir, e))?
            .filter_map(|e| e.ok())
            .filter_map(|e| e.file_name().into_string().ok())
            .filter(|n| {
                n.len() <= 8
                    && (n.starts_with('x') || n.starts_with('X'))
                    && n.to_ascii_lowercase().ends_with(".png")
            })
            .collect();
        names.sort_by_key(|n| {
            let stem = &n[1..n.len() - 4];
            stem.parse::<u32>().unwrap_or(u32::MAX)
        });
        if max_images > 0 {
            names.truncate(max_images);
        }
        if names.is_empty() {
            return Err(ExpError::Invalid {
                name: "images",
                reason: format!("no x*.png / X*.png images in {}", dir.display()),
            });
        }
        let (ranges, ranges_source) = match ranges {
            Some(p) => (inputs::load_ranges(p)?, p.display().to_string()),
            None => (ParamRanges::default(), "Table 3 (paper)".to_string()),
        };
        let mut images = Vec::new();
        for n in &names {
            let real = dir.join(n);
            let ideal = dir.join("ideal").join(n);
            let ideal = if ideal.is_file() { Some(ideal) } else { None };
            let inputs = inputs::load_inputs(
                &real,
                ideal.as_deref(),
                &dgmn_droplet::SegmentOptions::paper(),
            )?;
            images.push(ImageCase {
                name: n[..n.len() - 4].to_string(),
                inputs,
                ranges,
                noise: None,
            });
        }
        let readme = std::fs::read_to_string(dir.join("README.md")).unwrap_or_default();
        let citation = if readme.contains("InkJetDroplet") {
            Some(REAL_PHOTOS_CITATION.to_string())
        } else {
            None
        };
        Ok(Self {
            label: if is_fixture {
                "fixtures".into()
            } else {
                "photos".into()
            },
            dir: dir.to_path_buf(),
            citation,
            is_fixture,
            images,
            ranges_source,
            camera: false,
        })
    }

    /// Load a folder as [`ImageSet::load`] does, but set every image up as `dgmn fit` does by
    /// default (`dgmn_fit::prepare` with [`dgmn_fit::FitSettings::default`]): camera ranges
    /// from the image's own blur, measured noise, and for photographs the photo ideal
    /// (backlight field, spot, rim). Given ideals (the fixtures') are kept. The label gets a
    /// `-camera` suffix, so these runs never mix with the paper-protocol runs.
    ///
    /// # Errors
    /// As [`ImageSet::load`], and images `dgmn fit` cannot set up.
    pub fn load_camera(dir: &Path, max_images: usize) -> Result<Self> {
        let mut set = Self::load(dir, None, max_images)?;
        for case in &mut set.images {
            let input = dgmn_fit::FitInput {
                real: case.inputs.real.clone(),
                ideal: case
                    .inputs
                    .ideal_path
                    .as_ref()
                    .map(|_| case.inputs.ideal.clone()),
                real_name: case.inputs.real_path.display().to_string(),
                ideal_name: case
                    .inputs
                    .ideal_path
                    .as_ref()
                    .map(|p| p.display().to_string()),
                jpeg: None,
            };
            let prep = dgmn_fit::prepare(&input, &dgmn_fit::FitSettings::default(), None)
                .map_err(fit_err)?;
            case.inputs.ideal = prep.ideal.clone();
            case.ranges = prep.ranges;
            case.noise = Some(prep.noise);
        }
        set.label.push_str("-camera");
        set.camera = true;
        set.ranges_source =
            "camera-adaptive defaults of `dgmn fit` (ranges from each image's edge width, measured noise, photo ideal)".into();
        Ok(set)
    }

    /// The ranges a renderer for `method` on `case` is planned for: the case's own, and for a
    /// camera set's manual baseline (Table 3's centre, usually outside the image's own
    /// ranges) their hull with Table 3.
    pub fn planned_ranges(&self, case: &ImageCase, method: &Method) -> ParamRanges {
        if self.camera && matches!(method, Method::Manual) {
            case.ranges.hull(&ParamRanges::table3())
        } else {
            case.ranges
        }
    }

    /// Markdown lines describing the source (with the citation).
    pub fn describe(&self) -> String {
        let mut s = format!(
            "Images: `{}` ({} images, {}). Ranges: {}.\n",
            self.dir.display(),
            self.images.len(),
            if self.is_fixture {
                "synthetic fixtures with hidden DGMN parameters and unmodelled effects; ideals given"
            } else {
                "photographs; ideals derived by segmentation"
            },
            self.ranges_source
        );
        if let Some(c) = &self.citation {
            s.push_str(&format!("\n{c}\n"));
        }
        s
    }
}

/// What a run is: an optimiser fit, or the manual baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// A fit by an optimizer.
    Fit(AlgoSpec),
    /// The hand-picked parameter set ([`manual_params`]).
    Manual,
}

impl Method {
    /// Label for tables.
    pub fn label(&self) -> String {
        match self {
            Method::Fit(a) => a.label().to_string(),
            Method::Manual => "manual".to_string(),
        }
    }
    fn key(&self) -> String {
        match self {
            Method::Fit(a) => a.run_key(),
            Method::Manual => "manual".to_string(),
        }
    }
}

/// One run to do.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Index into the image set.
    pub image: usize,
    /// Model.
    pub model: Model,
    /// Method.
    pub method: Method,
    /// Metric.
    pub metric: String,
    /// Run index (0-based).
    pub run: usize,
}

/// One finished run (one JSON line of the raw store).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FitRecord {
    /// Run key.
    pub key: String,
    /// Image name.
    pub image: String,
    /// Model.
    pub model: Model,
    /// Method label (`MISABO`, …, `manual`).
    pub method: String,
    /// Metric.
    pub metric: String,
    /// Run index.
    pub run: usize,
    /// Optimizer seed.
    pub seed: u64,
    /// Noise seed (common random numbers; the same for every method in a run).
    pub noise_seed: u64,
    /// Best score.
    pub score: f64,
    /// Evaluations spent.
    pub evaluations: u64,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Rendering time, seconds.
    pub render_s: f64,
    /// Scoring time, seconds.
    pub score_s: f64,
    /// Best-so-far after each iteration.
    pub history: Vec<f64>,
    /// Best point, normalised.
    pub x: Vec<f64>,
    /// Best parameters, physical.
    pub params: DgmnParams,
}

impl Keyed for FitRecord {
    fn key(&self) -> &str {
        &self.key
    }
}

/// The run key: every setting that changes the result, and the render revision
/// ([`dgmn_degrade::RENDER_REVISION`]: runs of other render arithmetic are rerun).
pub fn run_key(set: &ImageSet, proto: &DropletProtocol, spec: &RunSpec) -> String {
    format!(
        "g{}|{}|{}|{}|{}|{}|{}x{}|{}|b{}|r{}",
        dgmn_degrade::RENDER_REVISION,
        set.label,
        set.images[spec.image].name,
        spec.model,
        spec.method.key(),
        spec.metric,
        proto.agents,
        proto.iters,
        proto.mode,
        proto.base_seed,
        spec.run
    )
}

/// The manual baseline ("manually configured parameters"): the paper's
/// values are not published, so this is a documented hand-picked set — the
/// centre of every range of Table 3 (normalised 50), rendered with the same
/// noise seed as the fits. It is what a user would choose knowing only the
/// paper. (Paper-protocol sets with another ranges file use that file's centre; camera sets,
/// whose ranges differ per image, use Table 3's.)
pub const MANUAL_X: f64 = 50.0;

/// The manual parameters for a model and ranges.
///
/// # Errors
/// Ranges that cannot decode the centre.
pub fn manual_params(model: Model, ranges: &ParamRanges) -> Result<DgmnParams> {
    let space = dgmn_degrade::ParamSpace::new(model, *ranges).map_err(inv)?;
    space.decode(&vec![MANUAL_X; space.dim()]).map_err(inv)
}

fn inv(e: impl std::fmt::Display) -> ExpError {
    ExpError::Invalid {
        name: "droplet study",
        reason: e.to_string(),
    }
}

/// The noise seed of run `run` on `image` (the same for every method).
pub fn noise_seed(proto: &DropletProtocol, image: &str, run: usize) -> u64 {
    stream_seed(proto.base_seed, "noise", image, run)
}

/// Run (or reuse) every run of `specs`, in parallel over runs, recording
/// each in `raw` as it finishes.
///
/// # Errors
/// Store errors or the first failed run.
pub fn run_fits(
    set: &ImageSet,
    proto: &DropletProtocol,
    specs: Vec<RunSpec>,
    raw: &Path,
    opts: RunOptions<'_>,
) -> Result<(Vec<FitRecord>, RunStats)> {
    let mode = proto.eval_mode()?;
    let jobs: Vec<Job<RunSpec>> = specs
        .into_iter()
        .map(|s| Job {
            key: run_key(set, proto, &s),
            spec: s,
        })
        .collect();
    run_study(raw, &jobs, opts, |job| {
        let s = &job.spec;
        let case = &set.images[s.image];
        let ns = noise_seed(proto, &case.name, s.run);
        let planned = set.planned_ranges(case, &s.method);
        let problem = inputs::prepare(
            &case.inputs,
            s.model,
            &planned,
            &s.metric,
            None,
            ns,
            case.noise,
        )?;
        match s.method {
            Method::Fit(algo) => {
                let seed = run_seed(
                    proto.base_seed,
                    algo.cli_name(),
                    &format!("{}|{}", case.name, s.model),
                    s.run,
                );
                let r = dgmn_fit::fit(
                    &problem,
                    algo,
                    proto.agents,
                    proto.iters,
                    seed,
                    mode,
                    &mut NoObserver,
                )
                .map_err(fit_err)?;
                Ok(FitRecord {
                    key: job.key.clone(),
                    image: case.name.clone(),
                    model: s.model,
                    method: s.method.label(),
                    metric: s.metric.clone(),
                    run: s.run,
                    seed,
                    noise_seed: ns,
                    score: r.score,
                    evaluations: r.evaluations,
                    wall_s: r.wall_s,
                    render_s: r.time.render_s,
                    score_s: r.time.score_s,
                    history: r.history,
                    x: r.x,
                    params: r.params,
                })
            }
            Method::Manual => {
                let base = if set.camera {
                    ParamRanges::table3()
                } else {
                    case.ranges
                };
                let params = manual_params(s.model, &base)?;
                let t = std::time::Instant::now();
                let score = problem.score(&params).map_err(fit_err)?;
                Ok(FitRecord {
                    key: job.key.clone(),
                    image: case.name.clone(),
                    model: s.model,
                    method: s.method.label(),
                    metric: s.metric.clone(),
                    run: s.run,
                    seed: 0,
                    noise_seed: ns,
                    score,
                    evaluations: 1,
                    wall_s: t.elapsed().as_secs_f64(),
                    render_s: 0.0,
                    score_s: 0.0,
                    history: vec![score],
                    x: vec![MANUAL_X; problem.names().len()],
                    params,
                })
            }
        }
    })
}

/// The raw store of a set: `results/droplets/<label>_raw.jsonl`.
pub fn raw_path(results: &Path, set: &ImageSet) -> PathBuf {
    results
        .join("droplets")
        .join(format!("{}_raw.jsonl", set.label))
}

/// Scores of `records` matching `(image, model, method)`, in run order.
pub fn scores<'a>(
    records: &'a [FitRecord],
    image: &'a str,
    model: Model,
    method: &'a str,
) -> impl Iterator<Item = &'a FitRecord> + 'a {
    records
        .iter()
        .filter(move |r| r.image == image && r.model == model && r.method == method)
}
