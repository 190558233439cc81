//! `dgmn.fit`: fit DGMN's parameters to a photograph, as `dgmn fit` does:
//! the product's fit job of `dgmn-fit` (`prepare` measures the camera,
//! derives the sharp scene, chooses ranges and noise; `run` optimises;
//! `build_outputs` makes the parameter file, report, realism report and
//! figures), with the same settings ([`dgmn_fit::FitSettings`]).

use std::path::PathBuf;

use dgmn_degrade::{ParamRanges, ParamsFile};
use dgmn_fit::{FitInput, FitSettings};
use dgmn_optim::{Control, IterationInfo};
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::arrays::gray_input;
use crate::errors::{detached, err, io_err};
use crate::json;
use crate::params::{PyParams, read_text};

/// The result of ``dgmn.fit``: ``params`` (``Params`` recording the model, noise and noise seed,
/// so ``dgmn.degrade(res.ideal, res.params)`` reproduces ``res.synthetic``), ``score`` (a
/// distance, lower is better), ``report`` (``report.json`` of ``dgmn fit`` as a dict),
/// ``realism`` (the realism report of the synthetic image against the photograph, or None),
/// ``settings`` (the resolved settings: rerunning them reproduces the fit), ``ideal`` and
/// ``synthetic`` (float32 arrays).
#[pyclass(frozen, module = "dgmn._dgmn", name = "FitResult")]
pub struct PyFitResult {
    params: PyParams,
    score: f64,
    report: Py<PyDict>,
    realism: Py<PyAny>,
    settings: String,
    ideal: Py<PyArray2<f32>>,
    synthetic: Py<PyArray2<f32>>,
}

#[pymethods]
impl PyFitResult {
    /// The fitted parameters (with the model, noise and noise seed of the fit).
    #[getter]
    fn params(&self) -> PyParams {
        self.params.clone()
    }
    /// The best score (distance form).
    #[getter]
    fn score(&self) -> f64 {
        self.score
    }
    /// ``report.json`` as a dict (a fresh copy).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.report.bind(py).copy()
    }
    /// The realism report (dict) or None when the scene could not be measured.
    #[getter]
    fn realism<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        self.realism.bind(py).clone()
    }
    /// The resolved settings as TOML (``fit.toml``).
    #[getter]
    fn settings(&self) -> String {
        self.settings.clone()
    }
    /// The ideal image the fit degraded (16-bit quantised, as ``ideal.png``).
    #[getter]
    fn ideal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f32>> {
        self.ideal.bind(py).clone()
    }
    /// The fitted parameters rendered with the fit's noise and seed.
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

/// The settings: `settings` (None, a `fit.toml` path, or a dict) with the
/// keyword options on top, as JSON over the defaults; a `ranges` string
/// other than `camera`/`paper` is a ranges TOML path.
fn settings_arg(
    settings: Option<&Bound<'_, PyAny>>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<FitSettings> {
    let mut base = match settings.filter(|s| !s.is_none()) {
        None => FitSettings::default(),
        Some(s) if s.cast::<PyDict>().is_ok() => {
            let mut v = json::value(&FitSettings::default())?;
            overlay(&mut v, json::from_py(s)?)?;
            serde_json::from_value(v).map_err(|e| err(format!("fit settings: {e}")))?
        }
        Some(s) => {
            let path: PathBuf = s
                .extract()
                .map_err(|_| err("settings must be None, a fit.toml path or a dict"))?;
            FitSettings::from_toml_str(&read_text(&path)?)
                .map_err(|e| err(format!("{}: {e}", path.display())))?
        }
    };
    if let Some(o) = options.filter(|o| !o.is_empty()) {
        let mut extra = json::from_py(o)?;
        if let Some(r) = o.get_item("ranges")?
            && let Ok(r) = r.cast::<PyString>()
        {
            let r = r.to_string();
            if r != "camera" && r != "paper" {
                let ranges = ParamRanges::from_toml_str(&read_text(std::path::Path::new(&r))?)
                    .map_err(|e| err(format!("ranges file {r}: {e}")))?;
                extra["ranges"] = json::value(&ranges)?;
            }
        }
        let mut v = json::value(&base)?;
        overlay(&mut v, extra)?;
        base = serde_json::from_value(v).map_err(|e| err(format!("fit settings: {e}")))?;
    }
    Ok(base)
}

fn overlay(base: &mut serde_json::Value, extra: serde_json::Value) -> PyResult<()> {
    let (Some(b), serde_json::Value::Object(e)) = (base.as_object_mut(), extra) else {
        return Err(err(
            "fit settings must be a mapping of setting names to values",
        ));
    };
    for (k, v) in e {
        b.insert(k, v);
    }
    Ok(())
}

/// fit(real, ideal=None, *, settings=None, dists_weights=None, out=None, **options)
/// --
///
/// Fit DGMN's parameters to the photograph ``real`` (an (H, W) array) exactly as ``dgmn fit``
/// does (the same fit job of the Rust library): the camera is measured in the photograph, the
/// sharp scene derived from it unless ``ideal`` is given, the ranges sized by the camera and the
/// noise measured (the defaults), then L-SHADE on MS-SSIM. ``options`` are the settings of
/// ``dgmn fit`` (the keys of its ``fit.toml``): ``algo``, ``agents``, ``iters``, ``metric``,
/// ``model``, ``seed``, ``noise_seed``, ``mode``, ``ranges`` (``"camera"``, ``"paper"``, a ranges
/// TOML path or a dict ``{name: [lo, hi]}``), ``noise`` (``"measured"``, ``"measured-eq1"``,
/// ``"paper"`` or a dict), ``ideal`` (segmentation options); ``settings`` is a ``fit.toml`` path
/// or a dict of the same. ``out`` writes the files ``dgmn fit --out`` writes. Deterministic for
/// the seeds, whatever the number of threads. The GIL is released; Ctrl-C stops after the
/// current iteration and raises ``KeyboardInterrupt``.
#[pyfunction]
#[pyo3(signature = (real, ideal=None, *, settings=None, dists_weights=None, out=None, **options))]
pub fn fit(
    py: Python<'_>,
    real: &Bound<'_, PyAny>,
    ideal: Option<&Bound<'_, PyAny>>,
    settings: Option<&Bound<'_, PyAny>>,
    dists_weights: Option<PathBuf>,
    out: Option<PathBuf>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyFitResult> {
    let settings = settings_arg(settings, options)?;
    let input = FitInput {
        real: gray_input(real, "real")?.to_owned_array(),
        ideal: match ideal.filter(|o| !o.is_none()) {
            Some(i) => Some(gray_input(i, "ideal")?.to_owned_array()),
            None => None,
        },
        real_name: "<array>".into(),
        ideal_name: ideal.filter(|o| !o.is_none()).map(|_| "<array>".into()),
        jpeg: None,
    };
    let (prep, result, outputs) = detached(py, || {
        let mut prep =
            dgmn_fit::prepare(&input, &settings, dists_weights.as_deref()).map_err(err)?;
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
        let result = dgmn_fit::run(&mut prep, &mut observer).map_err(err)?;
        if let Some(e) = pending {
            return Err(e);
        }
        let outputs = dgmn_fit::build_outputs(&prep, &result).map_err(err)?;
        if let Some(dir) = &out {
            outputs.write_to(dir).map_err(io_err)?;
        }
        Ok((prep, result, outputs))
    })?;
    let file = ParamsFile {
        params: result.params,
        model: Some(prep.model),
        noise: Some(prep.noise),
        noise_seed: Some(prep.settings.noise_seed),
        ranges: Some(prep.ranges),
        texture: Some(prep.options.texture.clone()).filter(|t| !t.is_white()),
    };
    let report = json::to_py(py, &json::value(&outputs.report)?)?
        .cast_into::<PyDict>()
        .map_err(|_| err("report is not a mapping"))?;
    let realism = match &outputs.realism {
        Some(r) => json::to_py(py, &json::value(r)?)?,
        None => py.None().into_bound(py),
    };
    Ok(PyFitResult {
        params: PyParams { file },
        score: result.score,
        report: report.unbind(),
        realism: realism.unbind(),
        settings: prep.resolved.to_toml_string(),
        ideal: prep.ideal.clone().into_pyarray(py).unbind(),
        synthetic: outputs.synthetic.clone().into_pyarray(py).unbind(),
    })
}
