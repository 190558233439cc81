//! The DGMN fitting problem: the cached [`Renderer`] of `dgmn-degrade` as
//! the forward model, a prepared `dgmn-iqa` metric as the distance.

use crate::engine::{Distance, FitObjective, FitOutcome, Forward, run_fit};
use crate::error::FitError;
use dgmn_degrade::{
    DgmnParams, Model, ParamRanges, ParamSpace, RenderOptions, RenderScratch, Renderer,
};
use dgmn_iqa::{Metric, PreparedMetric};
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{Budget, EvalMode, Observer};
use ndarray::Array2;

/// The forward model of a DGMN fit: normalised point → [`DgmnParams`]
/// ([`ParamSpace::decode`]) → image rendered by the cached [`Renderer`] with
/// a fixed noise seed (common random numbers: every candidate sees the same
/// noise realisation, so the objective is a deterministic function of the
/// parameters).
pub struct DgmnForward {
    renderer: Renderer,
    space: ParamSpace,
    model: Model,
    noise_seed: u64,
}

impl DgmnForward {
    /// The parameter space.
    pub fn space(&self) -> &ParamSpace {
        &self.space
    }

    /// The renderer.
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// The model.
    pub fn model(&self) -> Model {
        self.model
    }

    /// The noise seed of every evaluation.
    pub fn noise_seed(&self) -> u64 {
        self.noise_seed
    }
}

impl Forward for DgmnForward {
    type Scratch = RenderScratch;
    type Params = DgmnParams;

    fn dim(&self) -> usize {
        self.space.dim()
    }

    fn shape(&self) -> (usize, usize) {
        self.renderer.dim()
    }

    fn scratch(&self) -> RenderScratch {
        self.renderer.scratch()
    }

    fn decode(&self, x: &[f64]) -> Result<DgmnParams, FitError> {
        self.space
            .decode(x)
            .map_err(|e| FitError::Decode(e.to_string()))
    }

    fn render(
        &self,
        params: &DgmnParams,
        scratch: &mut RenderScratch,
        out: &mut Array2<f32>,
    ) -> Result<(), FitError> {
        self.renderer
            .render(params, self.model, Some(self.noise_seed), scratch, out)
            .map_err(|e| FitError::Render(e.to_string()))
    }
}

/// A prepared `dgmn-iqa` metric as the engine's [`Distance`].
pub struct MetricDistance(Box<dyn PreparedMetric>);

impl Distance for MetricDistance {
    fn distance(&self, candidate: &Array2<f32>) -> Result<f64, FitError> {
        self.0
            .distance(candidate)
            .map_err(|e| FitError::Metric(e.to_string()))
    }

    fn distance_batch(&self, candidates: &[&Array2<f32>]) -> Vec<Result<f64, FitError>> {
        self.0
            .distance_batch(candidates)
            .into_iter()
            .map(|r| r.map_err(|e| FitError::Metric(e.to_string())))
            .collect()
    }
}

/// One DGMN fitting problem, prepared once from (ideal image, real image,
/// model, ranges, metric, noise seed): the renderer (FFT plans, the ideal's
/// spectrum), the metric prepared on the real image, and a pool of
/// per-thread render buffers. It is the [`dgmn_optim::Objective`] over the
/// normalised box `(0, 100)^d` (`d` = 7 for M2/DGMN, 5 for M1/M3).
pub struct FitProblem {
    objective: FitObjective<DgmnForward>,
    metric: String,
}

impl FitProblem {
    /// Prepare a problem with the default [`RenderOptions`].
    ///
    /// # Errors
    /// Images of different sizes, invalid ranges, renderer or metric failures.
    pub fn new(
        ideal: &Array2<f32>,
        real: &Array2<f32>,
        model: Model,
        ranges: &ParamRanges,
        metric: &dyn Metric,
        noise_seed: u64,
    ) -> Result<Self, FitError> {
        Self::with_options(
            ideal,
            real,
            model,
            ranges,
            metric,
            noise_seed,
            RenderOptions::default(),
        )
    }

    /// Prepare a problem with explicit render options.
    ///
    /// # Errors
    /// As [`FitProblem::new`].
    pub fn with_options(
        ideal: &Array2<f32>,
        real: &Array2<f32>,
        model: Model,
        ranges: &ParamRanges,
        metric: &dyn Metric,
        noise_seed: u64,
        options: RenderOptions,
    ) -> Result<Self, FitError> {
        if ideal.dim() != real.dim() {
            return Err(FitError::ShapeMismatch {
                ideal_h: ideal.nrows(),
                ideal_w: ideal.ncols(),
                real_h: real.nrows(),
                real_w: real.ncols(),
            });
        }
        let space = ParamSpace::new(model, *ranges).map_err(|e| FitError::Invalid {
            name: "ranges",
            reason: e.to_string(),
        })?;
        let renderer = Renderer::new(ideal.view(), ranges, options)
            .map_err(|e| FitError::Render(e.to_string()))?;
        let prepared = metric
            .prepare(real)
            .map_err(|e| FitError::Metric(e.to_string()))?;
        let forward = DgmnForward {
            renderer,
            space,
            model,
            noise_seed,
        };
        Ok(Self {
            objective: FitObjective::new(forward, Box::new(MetricDistance(prepared))),
            metric: metric.name().to_string(),
        })
    }

    /// The objective (what the optimizer minimises).
    pub fn objective(&self) -> &FitObjective<DgmnForward> {
        &self.objective
    }

    /// The forward model.
    pub fn forward(&self) -> &DgmnForward {
        self.objective.forward()
    }

    /// Name of the metric.
    pub fn metric_name(&self) -> &str {
        &self.metric
    }

    /// The model.
    pub fn model(&self) -> Model {
        self.forward().model
    }

    /// Names of the normalised coordinates.
    pub fn names(&self) -> Vec<String> {
        self.forward()
            .space
            .names()
            .iter()
            .map(|s| (*s).to_string())
            .collect()
    }

    /// Render `params` with the problem's noise seed.
    ///
    /// # Errors
    /// Rendering failures.
    pub fn render(&self, params: &DgmnParams) -> Result<Array2<f32>, FitError> {
        self.objective.render_params(params)
    }

    /// Render `params` with another noise seed (`None` = noise-free).
    ///
    /// # Errors
    /// Rendering failures.
    pub fn render_seeded(
        &self,
        params: &DgmnParams,
        noise_seed: Option<u64>,
    ) -> Result<Array2<f32>, FitError> {
        let f = self.forward();
        let mut s = f.renderer.scratch();
        let mut out = Array2::zeros(f.renderer.dim());
        f.renderer
            .render(params, f.model, noise_seed, &mut s, &mut out)
            .map_err(|e| FitError::Render(e.to_string()))?;
        Ok(out)
    }

    /// The score of `params` (render with the problem's noise seed, then
    /// the distance to the real image).
    ///
    /// # Errors
    /// Rendering or metric failures.
    pub fn score(&self, params: &DgmnParams) -> Result<f64, FitError> {
        let img = self.render(params)?;
        self.objective.distance().distance(&img)
    }

    /// The distance of any image to the real one.
    ///
    /// # Errors
    /// Metric failures.
    pub fn distance(&self, img: &Array2<f32>) -> Result<f64, FitError> {
        self.objective.distance().distance(img)
    }

    /// The composite PSF of `params` under the problem's model.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn psf(&self, params: &DgmnParams) -> Result<dgmn_optics::Kernel, FitError> {
        let f = self.forward();
        f.renderer
            .psf(params, f.model)
            .map_err(|e| FitError::Render(e.to_string()))
    }
}

/// The result of a DGMN fit.
pub type FitResult = FitOutcome<DgmnParams>;

/// Fit `problem` with the algorithm `algo` (population `agents`, `iters`
/// iterations, optimizer `seed`, evaluation `mode`), reporting every
/// iteration to `observer` (which may stop the run; the best point so far
/// is still returned).
///
/// Evaluation modes: [`EvalMode::Parallel`] evaluates each generation's
/// candidates with rayon (SABO family: every phase — SABO move, LensOBL,
/// DLH — generated from one snapshot of the population; SCA, SFO, CMA-ES,
/// L-SHADE: their populations). [`EvalMode::Faithful`] is the published
/// sequential behaviour (SABO family: agents updated in place one after
/// another). Both are deterministic for a seed, whatever the thread count.
///
/// # Errors
/// Invalid algorithm parameters or a run without a finite score.
pub fn fit(
    problem: &FitProblem,
    algo: AlgoSpec,
    agents: usize,
    iters: usize,
    seed: u64,
    mode: EvalMode,
    observer: &mut dyn Observer,
) -> Result<FitResult, FitError> {
    if iters == 0 {
        return Err(FitError::Invalid {
            name: "iterations",
            reason: "must be at least 1".into(),
        });
    }
    let opt = algo.build(agents, mode)?;
    run_fit(
        &problem.objective,
        opt.as_ref(),
        Budget::iterations(iters),
        seed,
        observer,
    )
}

/// Render `params` once on `ideal` (planning a renderer for `ranges`, which
/// are widened to contain `params`); `noise_seed = None` for noise-free.
///
/// # Errors
/// Invalid parameters or renderer failures.
pub fn render_once(
    ideal: &Array2<f32>,
    params: &DgmnParams,
    model: Model,
    ranges: &ParamRanges,
    noise_seed: Option<u64>,
) -> Result<Array2<f32>, FitError> {
    let ranges = ranges.including(params);
    let r = Renderer::new(ideal.view(), &ranges, RenderOptions::default())
        .map_err(|e| FitError::Render(e.to_string()))?;
    let mut s = r.scratch();
    let mut out = Array2::zeros(r.dim());
    r.render(params, model, noise_seed, &mut s, &mut out)
        .map_err(|e| FitError::Render(e.to_string()))?;
    Ok(out)
}
