//! `dgmn.metric`: image-quality scores as `dgmn metric` prints them.

use std::path::PathBuf;

use pyo3::prelude::*;

use crate::arrays::gray_input;
use crate::errors::{detached, err};

/// The fitting default metric (MS-SSIM), the default of `dgmn fit` and
/// `dgmn metric`: `dgmn_fit::DEFAULT_FIT_METRIC`.
pub const DEFAULT_FIT_METRIC: &str = dgmn_fit::DEFAULT_FIT_METRIC;

/// metric(a, b, name="ms-ssim", dists_weights=None, distance=False)
/// --
///
/// Score image ``b`` against the reference ``a`` (both (H, W), the same size) as
/// ``dgmn metric --metric NAME a b`` does: SSIM and MS-SSIM as similarities (1 = identical),
/// DISTS and the weight-free ``sdists`` as distances (0 = identical). ``distance=True`` gives the
/// distance form for every metric (what fitting minimises). ``dists`` needs ``dists_weights``,
/// the safetensors file of ``tools/export_dists_weights.py``. The GIL is released while scoring.
#[pyfunction]
#[pyo3(signature = (a, b, name=DEFAULT_FIT_METRIC, dists_weights=None, distance=false))]
pub fn metric(
    py: Python<'_>,
    a: &Bound<'_, PyAny>,
    b: &Bound<'_, PyAny>,
    name: &str,
    dists_weights: Option<PathBuf>,
    distance: bool,
) -> PyResult<f64> {
    let a = gray_input(a, "a")?.to_owned_array();
    let b = gray_input(b, "b")?.to_owned_array();
    let name = name.to_string();
    detached(py, || {
        let m = dgmn_iqa::metric_by_name(&name, dists_weights.as_deref()).map_err(err)?;
        let d = m.prepare(&a).map_err(err)?.distance(&b).map_err(err)?;
        let similarity = dgmn_iqa::is_similarity(m.name()) && !distance;
        Ok(if similarity { 1.0 - d } else { d })
    })
}
