//! The camera measurements of `dgmn-measure`: the noise level function of a
//! photograph and the realism report of a synthetic image against it.

use dgmn_measure::{NoiseOptions, RealismOptions};
use numpy::{PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::arrays::gray_input;
use crate::errors::{detached, err};
use crate::json;

/// Options: the defaults of `T` with the keyword arguments on top (unknown names are errors).
pub(crate) fn options<T: Default + Serialize + DeserializeOwned>(
    what: &str,
    kw: Option<&Bound<'_, PyDict>>,
) -> PyResult<T> {
    let Some(kw) = kw.filter(|k| !k.is_empty()) else {
        return Ok(T::default());
    };
    let mut v = json::value(&T::default())?;
    let extra = json::from_py(kw)?;
    if let (Some(b), serde_json::Value::Object(e)) = (v.as_object_mut(), extra) {
        for (k, x) in e {
            if !b.contains_key(&k) {
                let known: Vec<&String> = b.keys().collect();
                return Err(err(format!(
                    "unknown {what} option `{k}` (known: {known:?})"
                )));
            }
            b.insert(k, x);
        }
    }
    serde_json::from_value(v).map_err(|e| err(format!("{what} options: {e}")))
}

/// estimate_noise(image, mask=None, **options)
/// --
///
/// The noise level function of a photograph from the photograph alone (``dgmn-measure``): lagged
/// second differences over flat regions, binned by intensity, with a Poisson–Gaussian
/// ``σ²(I) = a·I + b`` fitted to the bins. Returns a dict: ``sigma`` (pooled), ``a``, ``b``,
/// ``bins`` (intensity, sigma, count), ``lag1_correlation``, ``flat_fraction``, ``samples``,
/// ``method``, ``lag``. ``mask`` (bool (H, W)) limits the measurement to a region; ``options``
/// are the fields of ``NoiseOptions``. Raises ``DgmnError`` when too few flat pixels are found.
#[pyfunction]
#[pyo3(signature = (image, mask=None, **options_kw))]
pub fn estimate_noise<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    mask: Option<&Bound<'py, PyAny>>,
    options_kw: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let img = gray_input(image, "image")?.to_owned_array();
    let region = match mask.filter(|m| !m.is_none()) {
        None => None,
        Some(m) => {
            let a = m
                .cast::<PyArray2<bool>>()
                .map_err(|_| err("mask must be a 2-D numpy bool array of the image's shape"))?;
            Some(a.readonly().as_array().to_owned())
        }
    };
    let opts: NoiseOptions = options("noise", options_kw)?;
    let est = detached(py, || {
        dgmn_measure::estimate_noise(&img, region.as_ref(), &opts).map_err(err)
    })?;
    json::to_py(py, &json::value(&est)?)
}

/// realism(real, synthetic, **options)
/// --
///
/// The realism report of ``synthetic`` against the photograph ``real`` (``dgmn-measure``, the
/// report ``dgmn fit`` writes): background noise σ, noise level functions, noise correlation,
/// edge widths and profiles of both images, their ratios (``noise_ratio``,
/// ``edge_width_ratio``) and the low-pass structure error relative to the droplet's contrast.
/// The photograph's sharp scene is segmented with the default options. Returns a dict.
#[pyfunction]
#[pyo3(signature = (real, synthetic, **options_kw))]
pub fn realism<'py>(
    py: Python<'py>,
    real: &Bound<'py, PyAny>,
    synthetic: &Bound<'py, PyAny>,
    options_kw: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let real = gray_input(real, "real")?.to_owned_array();
    let synthetic = gray_input(synthetic, "synthetic")?.to_owned_array();
    let opts: RealismOptions = options("realism", options_kw)?;
    let report = detached(py, || {
        dgmn_measure::compare_images(
            &real,
            &synthetic,
            &dgmn_droplet::SegmentOptions::default(),
            &opts,
        )
        .map(|(r, _)| r)
        .map_err(err)
    })?;
    json::to_py(py, &json::value(&report)?)
}
