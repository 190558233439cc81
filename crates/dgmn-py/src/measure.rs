//! The camera measurements of `dgmn-measure`: the noise level function of a
//! photograph and the realism report of a synthetic image against it.

use dgmn_measure::{NoiseOptions, RealismOptions};
use numpy::{IntoPyArray, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::arrays::gray_input;
use crate::errors::{detached, err};
use crate::json;

/// Options: the defaults of `T` with the keyword arguments on top (unknown names are errors, and
/// a bad value names its option).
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
            b.insert(k.clone(), x);
            // Checked one by one, so that a bad value is named by its option.
            if let Err(e) = serde_json::from_value::<T>(serde_json::Value::Object(b.clone())) {
                return Err(err(format!("{what} option `{k}`: {e}")));
            }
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

/// analyze_frame(image, **options)
/// --
///
/// The objects of a whole camera frame (``dgmn-droplet``'s frame analysis, as ``dgmn fit``
/// finds the drops): the backlight by a grey-level closing, objects darker than
/// ``object_level`` (default 0.6) of it with their holes (the bright spot) filled, classified as
/// ``main_drop``, ``drop``, ``ligament``, ``satellite``, ``faint`` (never as dark as a drop:
/// dust) or ``edge`` (touching the frame's edge: the nozzle). Returns a dict: ``objects``
/// (list of dicts: ``number``, ``kind``, ``area``, ``bbox`` [x0, y0, w, h], ``cx``, ``cy``,
/// ``equivalent_diameter``, ``elongation``, ``orientation_deg``, ``min_level``,
/// ``touches_edge``), ``main`` (index into ``objects`` or ``None``), ``flight_deg``,
/// ``flight_from``, ``backlight_median``, ``block``, ``nozzle`` (``None``, or a dict:
/// ``normal_deg``, ``distance_px`` from the main drop back to the nozzle's boundary,
/// ``profile`` [(d px, transmission)], ``support``) and ``labels`` (uint32 (H, W): each pixel's
/// object ``number``, 0 for none). ``options`` are the fields of ``FrameOptions``.
#[pyfunction]
#[pyo3(signature = (image, **options_kw))]
pub fn analyze_frame<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    options_kw: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let img = gray_input(image, "image")?.to_owned_array();
    let opts: dgmn_droplet::FrameOptions = options("frame", options_kw)?;
    let a = detached(py, || dgmn_droplet::analyze_frame(&img, &opts).map_err(err))?;
    let out = json::to_py(py, &json::value(&a)?)?;
    let labels = a.labels.into_pyarray(py);
    out.cast::<PyDict>()?.set_item("labels", labels)?;
    Ok(out)
}

/// label_mask(mask)
/// --
///
/// The 8-connected components of a 2-D bool mask: ``(labels, areas)`` with ``labels`` uint32
/// (H, W) (0 = not in the mask, ``k`` = the ``k``-th component in raster order) and
/// ``areas[k - 1]`` its pixel count.
#[pyfunction]
pub fn label_mask<'py>(
    py: Python<'py>,
    mask: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyArray2<u32>>, Vec<usize>)> {
    let m = mask
        .cast::<PyArray2<bool>>()
        .map_err(|_| err("mask must be a 2-D numpy bool array"))?
        .readonly()
        .as_array()
        .to_owned();
    let (labels, areas) = detached(py, || Ok(dgmn_droplet::label_components(&m)))?;
    Ok((labels.into_pyarray(py), areas))
}
