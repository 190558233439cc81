//! `dgmn.fit`: fit DGMN's parameters to a real image (the library fit).
//!
//! This is the minimal fit on the `dgmn-fit` library API with the CLI's
//! defaults (L-SHADE, 15 agents × 50 iterations, MS-SSIM, the ideal derived
//! from the real image by `dgmn_droplet::ideal_from_real`). The fit
//! orchestration of `dgmn fit` (reading inputs, noise estimation, reports)
//! is being moved into a product crate; when it lands, [`fit`] calls it
//! instead of assembling the problem here (see `run_library_fit`).

use std::path::PathBuf;

use dgmn_degrade::Model;
use dgmn_fit::FitProblem;
use dgmn_optim::algorithms::AlgoSpec;
use dgmn_optim::{Control, EvalMode, IterationInfo};
use ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::gray_input;
use crate::errors::{detached, err};
use crate::metric::DEFAULT_FIT_METRIC;
use crate::params::{PyParams, ranges_arg};

/// The result of ``dgmn.fit``: ``params`` (``Params``), ``score`` (the metric's distance form,
/// lower is better), ``report`` (a dict: algorithm, metric, model, evaluations, iterations,
/// agents, seeds, wall time, convergence history, stop reason, the normalised point), and the
/// ``ideal`` and ``synthetic`` images (float32 arrays).
#[pyclass(frozen, module = "dgmn._dgmn", name = "FitResult")]
pub struct PyFitResult {
    params: PyParams,
    score: f64,
    report: Py<PyDict>,
    ideal: Py<PyArray2<f32>>,
    synthetic: Py<PyArray2<f32>>,
}

#[pymethods]
impl PyFitResult {
    /// The fitted parameters.
    #[getter]
    fn params(&self) -> PyParams {
        self.params.clone()
    }
    /// The best score (distance form).
    #[getter]
    fn score(&self) -> f64 {
        self.score
    }
    /// What the fit did (a fresh copy of the dict).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.report.bind(py).copy()
    }
    /// The ideal image the fit degraded.
    #[getter]
    fn ideal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        self.ideal.bind(py).clone()
    }
    /// The fitted parameters rendered with the fit's noise seed.
    #[getter]
    fn synthetic<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        self.synthetic.bind(py).clone()
    }
    fn __repr__(&self) -> String {
        format!(
            "FitResult(score={:.6}, params={})",
            self.score,
            self.params.repr_text()
        )
    }
}

struct Outcome {
    result: dgmn_fit::FitResult,
    ideal: Array2<f32>,
    synthetic: Array2<f32>,
    metric: String,
    ideal_derived: bool,
}

/// fit(real, ideal=None, *, model="dgmn", algo="lshade", agents=15, iters=50, metric="ms-ssim", seed=1, noise_seed=0, ranges=None, mode="parallel", dists_weights=None)
/// --
///
/// Fit DGMN's parameters so that a synthetic image matches ``real`` (an (H, W) array), with the
/// defaults of ``dgmn fit``. Without ``ideal`` the sharp image is derived from ``real`` by
/// segmentation (as ``dgmn fit`` does). ``ranges``: None (Table 3), a ranges TOML path or a dict
/// ``{name: (lo, hi)}``. Deterministic for the seeds, whatever the number of threads. The GIL is
/// released; Ctrl-C stops after the current iteration and raises ``KeyboardInterrupt``.
#[pyfunction]
#[pyo3(signature = (real, ideal=None, *, model="dgmn", algo="lshade", agents=15, iters=50, metric=DEFAULT_FIT_METRIC, seed=1, noise_seed=0, ranges=None, mode="parallel", dists_weights=None))]
#[allow(clippy::too_many_arguments)]
pub fn fit(
    py: Python<'_>,
    real: &Bound<'_, PyAny>,
    ideal: Option<&Bound<'_, PyAny>>,
    model: &str,
    algo: &str,
    agents: usize,
    iters: usize,
    metric: &str,
    seed: u64,
    noise_seed: u64,
    ranges: Option<&Bound<'_, PyAny>>,
    mode: &str,
    dists_weights: Option<PathBuf>,
) -> PyResult<PyFitResult> {
    let real = gray_input(real, "real")?.to_owned_array();
    let ideal = match ideal.filter(|o| !o.is_none()) {
        Some(i) => Some(gray_input(i, "ideal")?.to_owned_array()),
        None => None,
    };
    let model: Model = model.parse().map_err(err)?;
    let algo: AlgoSpec = algo.parse().map_err(|e| err(format!("algo: {e}")))?;
    let mode = match mode.to_ascii_lowercase().as_str() {
        "parallel" => EvalMode::Parallel,
        "faithful" | "sequential" => EvalMode::Faithful,
        other => {
            return Err(err(format!(
                "mode must be \"parallel\" or \"faithful\", got {other:?}"
            )));
        }
    };
    let ranges = ranges_arg(ranges)?;
    let metric = metric.to_string();
    let out = detached(py, || {
        run_library_fit(
            real,
            ideal,
            model,
            algo,
            agents,
            iters,
            &metric,
            seed,
            noise_seed,
            &ranges,
            mode,
            dists_weights,
        )
    })?;
    let r = &out.result;
    let report = PyDict::new(py);
    report.set_item("algorithm", algo.label())?;
    report.set_item("metric", &out.metric)?;
    report.set_item("model", model.to_string())?;
    report.set_item("score", r.score)?;
    report.set_item("evaluations", r.evaluations)?;
    report.set_item("iterations", r.iterations)?;
    report.set_item("agents", agents)?;
    report.set_item("seed", seed)?;
    report.set_item("noise_seed", noise_seed)?;
    report.set_item("mode", format!("{mode:?}").to_ascii_lowercase())?;
    report.set_item("wall_s", r.wall_s)?;
    report.set_item("render_share", r.time.render_share())?;
    report.set_item("history", r.history.clone())?;
    report.set_item("history_evals", r.history_evals.clone())?;
    report.set_item("stop_reason", format!("{:?}", r.stop_reason))?;
    report.set_item("failed_evaluations", r.failed_evaluations)?;
    report.set_item("x", r.x.clone())?;
    report.set_item("ideal_derived", out.ideal_derived)?;
    Ok(PyFitResult {
        params: PyParams { inner: r.params },
        score: r.score,
        report: report.unbind(),
        ideal: out.ideal.into_pyarray(py).unbind(),
        synthetic: out.synthetic.into_pyarray(py).unbind(),
    })
}

/// The fit on the `dgmn-fit` library API, as `dgmn fit` assembles it today
/// (`dgmn_experiments::droplets::fitio::{load_inputs, prepare}` then
/// `dgmn_fit::fit`). When the product fit orchestration lands, this is the
/// one function to replace by a call to it.
#[allow(clippy::too_many_arguments)]
fn run_library_fit(
    real: Array2<f32>,
    ideal: Option<Array2<f32>>,
    model: Model,
    algo: AlgoSpec,
    agents: usize,
    iters: usize,
    metric: &str,
    seed: u64,
    noise_seed: u64,
    ranges: &dgmn_degrade::ParamRanges,
    mode: EvalMode,
    dists_weights: Option<PathBuf>,
) -> PyResult<Outcome> {
    let ideal_derived = ideal.is_none();
    let ideal = match ideal {
        Some(i) => i,
        None => {
            dgmn_droplet::ideal_from_real(&real, &dgmn_droplet::SegmentOptions::default())
                .map_err(|e| err(format!("ideal from real (segmentation): {e}")))?
                .ideal
        }
    };
    if ideal.dim() != real.dim() {
        return Err(err(format!(
            "ideal is {}×{} but real is {}×{}: they must have the same size",
            ideal.nrows(),
            ideal.ncols(),
            real.nrows(),
            real.ncols()
        )));
    }
    let m = dgmn_iqa::metric_by_name(metric, dists_weights.as_deref()).map_err(err)?;
    let problem =
        FitProblem::new(&ideal, &real, model, ranges, m.as_ref(), noise_seed).map_err(err)?;
    // Ctrl-C: while the GIL is released Python's handler only sets a flag;
    // check it once per iteration and raise its KeyboardInterrupt after the run.
    let mut pending: Option<PyErr> = None;
    let mut observer = |_: &IterationInfo<'_>| match Python::attach(|py| py.check_signals()) {
        Ok(()) => Control::Continue,
        Err(e) => {
            pending = Some(e);
            Control::Stop
        }
    };
    let result =
        dgmn_fit::fit(&problem, algo, agents, iters, seed, mode, &mut observer).map_err(err)?;
    if let Some(e) = pending {
        return Err(e);
    }
    let synthetic = problem.render(&result.params).map_err(err)?;
    Ok(Outcome {
        result,
        ideal,
        synthetic,
        metric: m.name().to_string(),
        ideal_derived,
    })
}
