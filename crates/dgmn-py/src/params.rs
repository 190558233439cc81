//! `dgmn.Params`: the DGMN parameters (Table 3) in physical units.

use std::path::PathBuf;

use dgmn_degrade::{DgmnParams, PARAM_NAMES, ParamRanges, ParamsFile};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::errors::{err, io_err};

/// DGMN parameters in physical units, immutable (the TOML of `dgmn degrade --params`).
///
/// ``Params(na=0.1, kd=51, ks=0.5, gk=41, gs=2.5, kv=40.0, theta=90.0)``: ``na``, ``kd``, ``ks``,
/// ``gk`` and ``gs`` are required as in a ``params.toml``; ``kv`` defaults to 0 and ``theta`` to
/// 90 (vertical flight). ``kd`` and ``gk`` are odd integers (kernel sizes in pixels), ``ks`` is µm
/// per kernel pixel, ``gs`` and ``kv`` are pixels, ``theta`` degrees. Invalid values raise
/// ``dgmn.DgmnError`` naming the field.
#[pyclass(frozen, eq, module = "dgmn._dgmn", name = "Params")]
#[derive(Debug, Clone, PartialEq)]
pub struct PyParams {
    /// The parameters and what a parameter file records besides them (model,
    /// noise model, noise seed, fit ranges).
    pub file: ParamsFile,
}

impl PyParams {
    /// Only the seven parameters (nothing recorded besides them).
    pub fn bare(params: DgmnParams) -> Self {
        PyParams {
            file: ParamsFile::from_params(params),
        }
    }
}

fn set_field(p: &mut DgmnParams, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    let int_field = |name: &str| -> PyResult<usize> {
        if value.is_instance_of::<pyo3::types::PyFloat>() {
            return Err(err(format!(
                "parameter `{name}` must be an odd integer (a kernel size in pixels), got the \
                 float {value}"
            )));
        }
        value.extract::<usize>().map_err(|_| {
            err(format!(
                "parameter `{name}` must be an odd integer (a kernel size in pixels), got {value:?}"
            ))
        })
    };
    let float_field = |name: &str| -> PyResult<f64> {
        value.extract::<f64>().map_err(|_| {
            err(format!(
                "parameter `{name}` must be a number, got {value:?}"
            ))
        })
    };
    match key {
        "na" => p.na = float_field(key)?,
        "kd" => p.kd = int_field(key)?,
        "ks" => p.ks = float_field(key)?,
        "gk" => p.gk = int_field(key)?,
        "gs" => p.gs = float_field(key)?,
        "kv" => p.kv = float_field(key)?,
        "theta" => p.theta = float_field(key)?,
        other => {
            return Err(err(format!(
                "unknown parameter `{other}` (expected one of {})",
                PARAM_NAMES.join(", ")
            )));
        }
    }
    Ok(())
}

fn from_mapping(
    values: Option<&Bound<'_, PyDict>>,
    base: Option<DgmnParams>,
) -> PyResult<DgmnParams> {
    let required = ["na", "kd", "ks", "gk", "gs"];
    let mut p = base.unwrap_or(DgmnParams {
        kv: 0.0,
        theta: 90.0,
        ..DgmnParams::default()
    });
    let mut seen: Vec<String> = Vec::new();
    if let Some(d) = values {
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| err(format!("parameter names are strings, got {k:?}")))?;
            set_field(&mut p, &key, &v)?;
            seen.push(key);
        }
    }
    if base.is_none() {
        let missing: Vec<&str> = required
            .iter()
            .copied()
            .filter(|r| !seen.iter().any(|s| s == r))
            .collect();
        if !missing.is_empty() {
            return Err(err(format!(
                "missing parameter(s) {} (na, kd, ks, gk, gs are required as in params.toml; \
                 kv defaults to 0, theta to 90; Params.centre() is the centre of Table 3)",
                missing.join(", ")
            )));
        }
    }
    p.validate().map_err(err)?;
    Ok(p)
}

#[pymethods]
impl PyParams {
    #[new]
    #[pyo3(signature = (**values))]
    fn new(values: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyParams::bare(from_mapping(values, None)?))
    }

    /// Load a parameter file (``params.toml`` written by ``dgmn fit``, or any file
    /// ``dgmn degrade --params`` accepts).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        let text = read_text(&path)?;
        // A fit's params.toml must be the one its directory's set lists (not another fit's).
        if path.file_name().is_some_and(|n| n == "params.toml")
            && let Some(dir) = path.parent()
        {
            let dir = if dir.as_os_str().is_empty() {
                std::path::Path::new(".")
            } else {
                dir
            };
            dgmn_io::check_fit_set(dir, &["params.toml"]).map_err(|e| err(e.to_string()))?;
        }
        let file = ParamsFile::from_toml_str(&text)
            .map_err(|e| err(format!("parameter file {}: {e}", path.display())))?;
        Ok(PyParams { file })
    }

    /// Parse the TOML text of a parameter file.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(PyParams {
            file: ParamsFile::from_toml_str(text).map_err(err)?,
        })
    }

    /// Build from a mapping with the keys of ``to_dict()``.
    #[staticmethod]
    fn from_dict(values: &Bound<'_, PyDict>) -> PyResult<Self> {
        Ok(PyParams::bare(from_mapping(Some(values), None)?))
    }

    /// The centre of the paper's Table 3 ranges (odd sizes rounded up), the starting point of
    /// ``dgmn degrade --set``.
    #[staticmethod]
    fn centre() -> Self {
        PyParams::bare(DgmnParams::default())
    }

    /// A copy with some fields replaced, e.g. ``p.replace(kv=0.0)``; validated.
    #[pyo3(signature = (**values))]
    fn replace(&self, values: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut file = self.file.clone();
        file.params = from_mapping(values, Some(self.file.params))?;
        Ok(PyParams { file })
    }

    /// The fields as a dict (``kd``, ``gk`` int; the others float).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let p = &self.file.params;
        d.set_item("na", p.na)?;
        d.set_item("kd", p.kd)?;
        d.set_item("ks", p.ks)?;
        d.set_item("gk", p.gk)?;
        d.set_item("gs", p.gs)?;
        d.set_item("kv", p.kv)?;
        d.set_item("theta", p.theta)?;
        Ok(d)
    }

    /// The TOML text of a parameter file (loadable by ``Params.from_toml`` and the CLI), with
    /// what it records besides the parameters (model, noise, noise seed, ranges).
    fn to_toml(&self) -> String {
        self.file.to_toml_string()
    }

    /// Write the parameter file atomically (``dgmn degrade --params PATH`` reads it).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        dgmn_io::write_atomic(&path, self.file.to_toml_string().as_bytes()).map_err(io_err)
    }

    /// Whether the parameters lie in the ranges (Table 3 when ``ranges`` is None; a path to a
    /// ranges TOML or a dict ``{"theta": (lo, hi), ...}`` otherwise); raises ``DgmnError`` naming
    /// the first field outside, for the model ``model``.
    #[pyo3(signature = (ranges=None, model="dgmn"))]
    fn check_ranges(&self, ranges: Option<&Bound<'_, PyAny>>, model: &str) -> PyResult<()> {
        let r = ranges_arg(ranges)?;
        let m = model.parse().map_err(err)?;
        r.check(&self.file.params, m).map_err(err)
    }

    /// The Airy first-dark-ring radius in pixels, ``0.61 λ / (NA · k_s)``.
    #[pyo3(signature = (wavelength_um=dgmn_optics::DEFAULT_WAVELENGTH_UM))]
    fn airy_radius_px(&self, wavelength_um: f64) -> f64 {
        self.file.params.airy_radius_px(wavelength_um)
    }

    /// Lens numerical aperture.
    #[getter]
    fn na(&self) -> f64 {
        self.file.params.na
    }
    /// Diffraction kernel size (odd, pixels).
    #[getter]
    fn kd(&self) -> usize {
        self.file.params.kd
    }
    /// Diffraction kernel scale (µm per kernel pixel).
    #[getter]
    fn ks(&self) -> f64 {
        self.file.params.ks
    }
    /// Gaussian-mixture kernel size (odd, pixels).
    #[getter]
    fn gk(&self) -> usize {
        self.file.params.gk
    }
    /// Gaussian-mixture central sigma (pixels).
    #[getter]
    fn gs(&self) -> f64 {
        self.file.params.gs
    }
    /// Motion blur length (pixels).
    #[getter]
    fn kv(&self) -> f64 {
        self.file.params.kv
    }
    /// Flight angle (degrees; 0 = +x, 90 = down).
    #[getter]
    fn theta(&self) -> f64 {
        self.file.params.theta
    }

    fn __repr__(&self) -> String {
        self.repr_text()
    }

    /// Pickling (DataLoader workers started by ``spawn`` receive their dataset pickled): the
    /// parameter file's TOML, which keeps every field exactly.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let py = slf.py();
        let ctor = slf.get_type().getattr("from_toml")?;
        Ok((ctor, PyTuple::new(py, [slf.get().file.to_toml_string()])?))
    }

    /// The model the parameters were fitted for, if the file records it (else None).
    #[getter]
    fn model(&self) -> Option<String> {
        self.file.model.map(|m| m.to_string())
    }

    /// The noise seed of the file's recorded render (a fit's ``synthetic.png``), or None.
    #[getter]
    fn noise_seed(&self) -> Option<u64> {
        self.file.noise_seed
    }

    /// The recorded noise model as a dict (``{"kind": "poisson_gaussian", "a": ..., "b": ...}``),
    /// or None for the model's paper noise.
    #[getter]
    fn noise<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.file.noise {
            None => Ok(py.None().into_bound(py)),
            Some(n) => crate::json::to_py(py, &crate::json::value(n)?),
        }
    }

    /// The recorded fit ranges as a dict ``{name: [lo, hi]}``, or None.
    #[getter]
    fn ranges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.file.ranges {
            None => Ok(py.None().into_bound(py)),
            Some(r) => crate::json::to_py(py, &crate::json::value(r)?),
        }
    }
}

impl PyParams {
    /// The `repr` text, `Params(na=0.1, kd=51, ...)` (also used by other classes' `repr`).
    pub fn repr_text(&self) -> String {
        let p = &self.file.params;
        format!(
            "Params(na={:?}, kd={}, ks={:?}, gk={}, gs={:?}, kv={:?}, theta={:?})",
            p.na, p.kd, p.ks, p.gk, p.gs, p.kv, p.theta
        )
    }
}

/// A `params` argument: a `Params` (with what its file records) or a mapping of its fields.
pub fn params_arg(obj: &Bound<'_, PyAny>) -> PyResult<ParamsFile> {
    if let Ok(p) = obj.cast::<PyParams>() {
        return Ok(p.get().file.clone());
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return Ok(ParamsFile::from_params(from_mapping(Some(d), None)?));
    }
    Err(err(format!(
        "params must be a dgmn.Params or a dict of its fields, got {}",
        obj.get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into())
    )))
}

/// A `ranges` argument: None (Table 3), a path to a ranges TOML, or a dict
/// `{name: (lo, hi)}` overriding Table 3's ranges.
pub fn ranges_arg(obj: Option<&Bound<'_, PyAny>>) -> PyResult<ParamRanges> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(ParamRanges::table3());
    };
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut r = ParamRanges::table3();
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| err(format!("range names are strings, got {k:?}")))?;
            let bad = || {
                err(format!(
                    "range `{key}` must be a pair (lo, hi) of numbers (odd integers for kd, gk), \
                     got {v:?}"
                ))
            };
            match key.as_str() {
                "kd" | "gk" => {
                    let pair: (usize, usize) = v.extract().map_err(|_| bad())?;
                    let slot = if key == "kd" { &mut r.kd } else { &mut r.gk };
                    *slot = [pair.0, pair.1];
                }
                "na" | "ks" | "gs" | "kv" | "theta" => {
                    let pair: (f64, f64) = v.extract().map_err(|_| bad())?;
                    let slot = match key.as_str() {
                        "na" => &mut r.na,
                        "ks" => &mut r.ks,
                        "gs" => &mut r.gs,
                        "kv" => &mut r.kv,
                        _ => &mut r.theta,
                    };
                    *slot = [pair.0, pair.1];
                }
                other => {
                    return Err(err(format!(
                        "unknown range `{other}` (expected one of {})",
                        PARAM_NAMES.join(", ")
                    )));
                }
            }
        }
        r.validate().map_err(err)?;
        return Ok(r);
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        err("ranges must be None (Table 3), a path to a ranges TOML or a dict {name: (lo, hi)}")
    })?;
    let text = read_text(&path)?;
    ParamRanges::from_toml_str(&text)
        .map_err(|e| err(format!("ranges file {}: {e}", path.display())))
}

/// Read a text file with `dgmn-io`'s error rules.
pub fn read_text(path: &std::path::Path) -> PyResult<String> {
    dgmn_io::read_text(path).map_err(io_err)
}
