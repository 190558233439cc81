//! # dgmn-py
//!
//! The Rust half of the `dgmn` Python package (`pip install ./python`):
//! the extension module `dgmn._dgmn`, built by maturin as an abi3 wheel
//! (CPython ≥ 3.9). The Python layer (`python/dgmn`) is thin: every number
//! comes from the workspace's crates through this module.
//!
//! Rules every binding here follows:
//!
//! * **numpy in and out without needless copies**: `float32` inputs are
//!   borrowed (any strides), other dtypes converted once by the CLI's rule
//!   ([`arrays`]); outputs are Rust arrays handed to numpy without a copy.
//! * **The GIL is released** while rendering, scoring and fitting
//!   ([`errors::detached`]), so Python threads and DataLoader workers run in
//!   parallel.
//! * **Errors, never panics, cross the boundary**: library errors become
//!   `dgmn.DgmnError` (a `ValueError`), `FileNotFoundError` or `OSError`
//!   with the Rust message; a panic (a bug) is caught and raised as a
//!   `RuntimeError` instead of aborting the interpreter.
//! * **No global state**: every object owns its plans and buffers (pools
//!   behind a mutex); nothing here starts threads for the dataset classes, so
//!   `fork` and `spawn` DataLoader workers are safe (the Python layer
//!   rebuilds its core after a fork).

pub mod arrays;
pub mod dataset;
pub mod errors;
pub mod fit;
pub mod json;
pub mod measure;
pub mod metric;
pub mod params;
pub mod render;
pub mod synth;

use pyo3::prelude::*;

/// The extension module `dgmn._dgmn`.
#[pymodule]
fn _dgmn(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("DgmnError", py.get_type::<errors::DgmnError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<params::PyParams>()?;
    m.add_class::<render::PyRenderer>()?;
    m.add_class::<fit::PyFitResult>()?;
    m.add_class::<synth::SynthCore>()?;
    m.add_class::<synth::FolderCore>()?;
    m.add_function(wrap_pyfunction!(render::degrade, m)?)?;
    m.add_function(wrap_pyfunction!(render::read_image, m)?)?;
    m.add_function(wrap_pyfunction!(render::write_image, m)?)?;
    m.add_function(wrap_pyfunction!(render::list_images, m)?)?;
    m.add_function(wrap_pyfunction!(metric::metric, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_function(wrap_pyfunction!(measure::estimate_noise, m)?)?;
    m.add_function(wrap_pyfunction!(measure::realism, m)?)?;
    m.add_function(wrap_pyfunction!(measure::analyze_frame, m)?)?;
    m.add_function(wrap_pyfunction!(measure::label_mask, m)?)?;
    m.add_function(wrap_pyfunction!(dataset::compare_dataset, m)?)?;
    m.add("METRIC_NAMES", dgmn_iqa::METRIC_NAMES.to_vec())?;
    m.add("DEFAULT_FIT_METRIC", metric::DEFAULT_FIT_METRIC)?;
    Ok(())
}
