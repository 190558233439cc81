//! Rust errors as Python exceptions, and the GIL-free call wrapper.

use std::fmt::Display;
use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    _dgmn,
    DgmnError,
    PyValueError,
    "Bad input to a dgmn function (a parameter, an image, a setting): the message is the Rust library's, naming the offending value."
);

/// A library error (bad input) as `dgmn.DgmnError` with its message.
pub fn err(e: impl Display) -> PyErr {
    DgmnError::new_err(e.to_string())
}

/// A `dgmn-io` error: `FileNotFoundError` for a missing file, `OSError` for
/// an operating-system failure, `dgmn.DgmnError` for content that cannot be
/// read (corrupt, unsupported, non-finite).
pub fn io_err(e: dgmn_io::IoError) -> PyErr {
    match &e {
        dgmn_io::IoError::NotFound { .. } => PyFileNotFoundError::new_err(e.to_string()),
        dgmn_io::IoError::Io { .. } => PyOSError::new_err(e.to_string()),
        _ => err(e),
    }
}

/// An integer argument `name` in `0..=max`: a `dgmn.DgmnError` naming the argument and the
/// range for a negative or too large value (not the bare `OverflowError` of the conversion),
/// a `TypeError` naming it for something that is not an integer.
pub fn int_arg(obj: &Bound<'_, PyAny>, name: &str, max: u64) -> PyResult<u64> {
    let v: i128 = obj.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(format!(
            "{name} must be an integer, got {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".into())
        ))
    })?;
    if v < 0 || v > i128::from(max) {
        return Err(err(format!(
            "{name}={v} is out of range: it must be between 0 and {max}"
        )));
    }
    Ok(v as u64)
}

/// An optional `seed`-like argument (`None` passes) by [`int_arg`]'s rule over all of `u64`.
pub fn opt_u64_arg(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<u64>> {
    obj.filter(|o| !o.is_none())
        .map(|o| int_arg(o, name, u64::MAX))
        .transpose()
}

/// A `dgmn-synth` error, with the same rule for I/O as [`io_err`].
pub fn synth_err(e: dgmn_synth::SynthError) -> PyErr {
    err(e)
}

/// Run `f` with the GIL released; a panic in `f` (a bug, never bad input)
/// becomes a `RuntimeError` instead of unwinding into the interpreter.
pub fn detached<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    F: FnOnce() -> PyResult<T> + Send,
    T: Send,
{
    py.detach(|| match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!(
                "internal error in dgmn (a bug, please report it): {msg}"
            )))
        }
    })
}

/// Lock a mutex, recovering the data if a previous holder panicked (the
/// pools hold plans and buffers that are overwritten before every use).
pub fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}
