//! The model-independent fitting engine: a forward model (normalised vector
//! → image) and a prepared distance to a fixed reference make an
//! [`Objective`]; [`run_fit`] minimises it with any [`Optimizer`].

use crate::error::FitError;
use dgmn_optim::{Bounds, Budget, Objective, Observer, OptResult, Optimizer, StopReason};
use ndarray::Array2;
use serde::{Deserialize, Serialize};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Lower edge of every coordinate of the normalised search box.
pub const BOX_LO: f64 = 0.0;
/// Upper edge of every coordinate of the normalised search box.
pub const BOX_HI: f64 = 100.0;

/// A forward model: maps a point of the normalised box `(0, 100)^d` to a
/// synthetic image, using per-thread scratch so that nothing is allocated
/// or planned per evaluation.
pub trait Forward: Sync {
    /// Per-thread working memory (FFT buffers, kernels).
    type Scratch: Send;
    /// Decoded parameters (physical units).
    type Params: Clone;

    /// Dimension `d` of the normalised box.
    fn dim(&self) -> usize;
    /// Height and width of the rendered image.
    fn shape(&self) -> (usize, usize);
    /// A fresh scratch buffer (allocated once per worker thread).
    fn scratch(&self) -> Self::Scratch;
    /// Decode a normalised point into parameters.
    ///
    /// # Errors
    /// Wrong length or a point the model cannot decode.
    fn decode(&self, x: &[f64]) -> Result<Self::Params, FitError>;
    /// Render the synthetic image for `params` into `out` (of [`Forward::shape`]).
    ///
    /// # Errors
    /// Any failure of the renderer.
    fn render(
        &self,
        params: &Self::Params,
        scratch: &mut Self::Scratch,
        out: &mut Array2<f32>,
    ) -> Result<(), FitError>;
}

/// A distance to a fixed, already prepared reference image (0 = identical,
/// lower is better).
pub trait Distance: Send + Sync {
    /// The distance of `candidate` to the reference.
    ///
    /// # Errors
    /// A size mismatch or a metric failure.
    fn distance(&self, candidate: &Array2<f32>) -> Result<f64, FitError>;

    /// The distances of many candidates (one generation), each equal to
    /// [`Distance::distance`] of it. The default scores them in parallel;
    /// a metric with a batched path (DISTS) overrides it.
    fn distance_batch(&self, candidates: &[&Array2<f32>]) -> Vec<Result<f64, FitError>> {
        use rayon::prelude::*;
        candidates.par_iter().map(|c| self.distance(c)).collect()
    }
}

/// One worker's buffers: the forward model's scratch and an output image.
struct Slot<S> {
    scratch: S,
    out: Array2<f32>,
}

/// Time and count bookkeeping shared by all worker threads.
#[derive(Default)]
struct Counters {
    evals: AtomicU64,
    failures: AtomicU64,
    render_ns: AtomicU64,
    score_ns: AtomicU64,
}

/// Wall time spent inside the objective, split between the forward model
/// and the metric (summed over threads, so in parallel runs it can exceed
/// the run's wall time).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TimeSplit {
    /// Evaluations timed.
    pub evaluations: u64,
    /// Seconds spent rendering (decode + render).
    pub render_s: f64,
    /// Seconds spent scoring.
    pub score_s: f64,
}

impl TimeSplit {
    /// Share of rendering in `render + score` (0 when nothing was timed).
    pub fn render_share(&self) -> f64 {
        let t = self.render_s + self.score_s;
        if t > 0.0 { self.render_s / t } else { 0.0 }
    }
}

/// The fitting objective: render with the forward model, score against the
/// prepared reference. Implements [`Objective`] over `(0, 100)^d`.
///
/// Buffers come from a pool (checked out per evaluation, returned after),
/// so there are at most as many as threads evaluate at once; nothing in
/// [`Objective::evaluate`] allocates once the pool is warm.
pub struct FitObjective<F: Forward> {
    forward: F,
    distance: Box<dyn Distance>,
    pool: Mutex<Vec<Slot<F::Scratch>>>,
    /// Candidate images of [`Objective::evaluate_batch`] (one per candidate).
    images: Mutex<Vec<Array2<f32>>>,
    counters: Counters,
    first_error: Mutex<Option<FitError>>,
}

impl<F: Forward> FitObjective<F> {
    /// An objective from a forward model and a prepared distance.
    pub fn new(forward: F, distance: Box<dyn Distance>) -> Self {
        Self {
            forward,
            distance,
            pool: Mutex::new(Vec::new()),
            images: Mutex::new(Vec::new()),
            counters: Counters::default(),
            first_error: Mutex::new(None),
        }
    }

    /// The forward model.
    pub fn forward(&self) -> &F {
        &self.forward
    }

    /// The prepared distance.
    pub fn distance(&self) -> &dyn Distance {
        self.distance.as_ref()
    }

    /// The normalised search box `(0, 100)^d`.
    ///
    /// # Errors
    /// A model of dimension 0.
    pub fn bounds(&self) -> Result<Bounds, FitError> {
        Ok(Bounds::uniform(self.forward.dim(), BOX_LO, BOX_HI)?)
    }

    fn checkout(&self) -> Slot<F::Scratch> {
        let popped = self.pool.lock().map(|mut p| p.pop()).unwrap_or(None);
        popped.unwrap_or_else(|| {
            let (h, w) = self.forward.shape();
            Slot {
                scratch: self.forward.scratch(),
                out: Array2::zeros((h, w)),
            }
        })
    }

    fn give_back(&self, slot: Slot<F::Scratch>) {
        if let Ok(mut p) = self.pool.lock() {
            p.push(slot);
        }
    }

    /// Render `x` (normalised) into a new image.
    ///
    /// # Errors
    /// Decoding or rendering failures.
    pub fn render_x(&self, x: &[f64]) -> Result<Array2<f32>, FitError> {
        let params = self.forward.decode(x)?;
        self.render_params(&params)
    }

    /// Render decoded parameters into a new image.
    ///
    /// # Errors
    /// Rendering failures.
    pub fn render_params(&self, params: &F::Params) -> Result<Array2<f32>, FitError> {
        let mut slot = self.checkout();
        let r = self
            .forward
            .render(params, &mut slot.scratch, &mut slot.out);
        let img = slot.out.clone();
        self.give_back(slot);
        r.map(|()| img)
    }

    /// Score of `x`, with errors (the [`Objective`] turns them into NaN).
    ///
    /// # Errors
    /// Decoding, rendering or scoring failures.
    pub fn try_evaluate(&self, x: &[f64]) -> Result<f64, FitError> {
        let t0 = Instant::now();
        let params = self.forward.decode(x)?;
        let mut slot = self.checkout();
        let rendered = self
            .forward
            .render(&params, &mut slot.scratch, &mut slot.out);
        let t1 = Instant::now();
        let scored = rendered.and_then(|()| self.distance.distance(&slot.out));
        let t2 = Instant::now();
        self.give_back(slot);
        self.counters
            .render_ns
            .fetch_add(nanos(t1 - t0), Ordering::Relaxed);
        self.counters
            .score_ns
            .fetch_add(nanos(t2 - t1), Ordering::Relaxed);
        self.counters.evals.fetch_add(1, Ordering::Relaxed);
        scored
    }

    /// The timing of the evaluations made so far.
    pub fn time_split(&self) -> TimeSplit {
        TimeSplit {
            evaluations: self.counters.evals.load(Ordering::Relaxed),
            render_s: self.counters.render_ns.load(Ordering::Relaxed) as f64 * 1e-9,
            score_s: self.counters.score_ns.load(Ordering::Relaxed) as f64 * 1e-9,
        }
    }

    /// Reset the timing and failure counters (between runs on one problem).
    pub fn reset_counters(&self) {
        self.counters.evals.store(0, Ordering::Relaxed);
        self.counters.failures.store(0, Ordering::Relaxed);
        self.counters.render_ns.store(0, Ordering::Relaxed);
        self.counters.score_ns.store(0, Ordering::Relaxed);
        if let Ok(mut e) = self.first_error.lock() {
            *e = None;
        }
    }

    /// Evaluations that failed (and counted as NaN → `+inf`).
    pub fn failures(&self) -> u64 {
        self.counters.failures.load(Ordering::Relaxed)
    }

    /// The first failure seen, if any (taken out of the objective).
    pub fn take_first_error(&self) -> Option<FitError> {
        self.first_error.lock().ok().and_then(|mut e| e.take())
    }
}

fn nanos(d: Duration) -> u64 {
    u64::try_from(d.as_nanos()).unwrap_or(u64::MAX)
}

impl<F: Forward> FitObjective<F> {
    fn failed(&self, e: FitError) -> f64 {
        self.counters.failures.fetch_add(1, Ordering::Relaxed);
        if let Ok(mut slot) = self.first_error.lock()
            && slot.is_none()
        {
            *slot = Some(e);
        }
        f64::NAN
    }
}

impl<F: Forward> Objective for FitObjective<F> {
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.try_evaluate(x).unwrap_or_else(|e| self.failed(e))
    }

    /// A generation at once: every candidate is rendered (in parallel when
    /// asked), then all are scored with one [`Distance::distance_batch`]
    /// call (DISTS: batched forward passes). Values equal those of
    /// [`Objective::evaluate`].
    fn evaluate_batch(&self, xs: &[f64], out: &mut [f64], parallel: bool) {
        use rayon::prelude::*;
        let n = out.len();
        let Some(d) = xs.len().checked_div(n) else {
            return;
        };
        // One image per candidate (pooled across generations), scratch per
        // worker as in `evaluate`.
        let (h, w) = self.forward.shape();
        let mut images: Vec<Array2<f32>> = {
            let mut pool = self
                .images
                .lock()
                .map(|mut p| std::mem::take(&mut *p))
                .unwrap_or_default();
            pool.resize_with(n.max(pool.len()), || Array2::zeros((h, w)));
            pool
        };
        let render = |(x, img): (&[f64], &mut Array2<f32>)| {
            let t0 = Instant::now();
            let mut slot = self.checkout();
            let r = self
                .forward
                .decode(x)
                .and_then(|p| self.forward.render(&p, &mut slot.scratch, img));
            self.give_back(slot);
            (r, nanos(t0.elapsed()))
        };
        let rendered: Vec<(Result<(), FitError>, u64)> = if parallel {
            xs.par_chunks_exact(d)
                .zip(images[..n].par_iter_mut())
                .map(render)
                .collect()
        } else {
            xs.chunks_exact(d)
                .zip(images[..n].iter_mut())
                .map(render)
                .collect()
        };
        let ok: Vec<usize> = (0..n).filter(|&i| rendered[i].0.is_ok()).collect();
        let imgs: Vec<&Array2<f32>> = ok.iter().map(|&i| &images[i]).collect();
        let t1 = Instant::now();
        let scores = self.distance.distance_batch(&imgs);
        let score_ns = nanos(t1.elapsed());
        let mut scores = scores.into_iter();
        let mut render_ns = 0;
        for (i, (r, ns)) in rendered.into_iter().enumerate() {
            render_ns += ns;
            out[i] = match r {
                Ok(()) => match scores.next() {
                    Some(Ok(v)) => v,
                    Some(Err(e)) => self.failed(e),
                    None => self.failed(FitError::NoFiniteScore),
                },
                Err(e) => self.failed(e),
            };
        }
        drop(imgs);
        if let Ok(mut pool) = self.images.lock() {
            *pool = images;
        }
        self.counters
            .render_ns
            .fetch_add(render_ns, Ordering::Relaxed);
        self.counters
            .score_ns
            .fetch_add(score_ns, Ordering::Relaxed);
        self.counters.evals.fetch_add(n as u64, Ordering::Relaxed);
    }

    fn dim(&self) -> Option<usize> {
        Some(self.forward.dim())
    }
}

/// The outcome of one fit.
#[derive(Debug, Clone)]
pub struct FitOutcome<P> {
    /// Best point in the normalised box.
    pub x: Vec<f64>,
    /// The best point decoded.
    pub params: P,
    /// Distance of the best synthetic image to the reference.
    pub score: f64,
    /// Objective evaluations spent.
    pub evaluations: u64,
    /// Iterations completed.
    pub iterations: usize,
    /// Best-so-far score after each iteration.
    pub history: Vec<f64>,
    /// Evaluations spent at the end of each iteration.
    pub history_evals: Vec<u64>,
    /// Why the run ended.
    pub stop_reason: StopReason,
    /// Wall time of the whole run, in seconds.
    pub wall_s: f64,
    /// Time inside the objective, split between rendering and scoring.
    pub time: TimeSplit,
    /// Evaluations that failed (scored `+inf`).
    pub failed_evaluations: u64,
}

/// Minimise `objective` with `optimizer` for `budget` from `seed`.
///
/// # Errors
/// Invalid optimizer parameters or budget, or a run in which every
/// evaluation failed (the first failure is returned).
pub fn run_fit<F: Forward>(
    objective: &FitObjective<F>,
    optimizer: &dyn Optimizer,
    budget: Budget,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<FitOutcome<F::Params>, FitError> {
    let bounds = objective.bounds()?;
    objective.reset_counters();
    let t0 = Instant::now();
    let res: OptResult = optimizer.run(objective, &bounds, budget, seed, observer)?;
    let wall_s = t0.elapsed().as_secs_f64();
    if !res.best_f.is_finite() {
        return Err(objective
            .take_first_error()
            .unwrap_or(FitError::NoFiniteScore));
    }
    let params = objective.forward.decode(&res.best_x)?;
    Ok(FitOutcome {
        x: res.best_x,
        params,
        score: res.best_f,
        evaluations: res.evaluations,
        iterations: res.iterations,
        history: res.history,
        history_evals: res.history_evals,
        stop_reason: res.stop_reason,
        wall_s,
        time: objective.time_split(),
        failed_evaluations: objective.failures(),
    })
}
