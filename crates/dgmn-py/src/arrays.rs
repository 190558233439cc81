//! numpy arrays in: borrowed when they are already `float32`, converted
//! once (by the CLI's rule) otherwise.

use ndarray::{Array2, ArrayView2};
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::err;

/// A gray image from Python: a borrowed `float32` array (no copy, any
/// strides) or a converted copy of another dtype.
pub enum GrayInput<'py> {
    /// A `float32` array, borrowed read-only.
    Borrowed(PyReadonlyArray2<'py, f32>),
    /// A converted copy (`float64` cast to `float32`; `uint8` / `uint16`
    /// divided by 255 / 65535 as `dgmn_io::read_gray` does for PNGs).
    Owned(Array2<f32>),
}

impl GrayInput<'_> {
    /// The image as a view.
    pub fn view(&self) -> ArrayView2<'_, f32> {
        match self {
            GrayInput::Borrowed(a) => a.as_array(),
            GrayInput::Owned(a) => a.view(),
        }
    }

    /// The image as an owned array (one copy for borrowed input): for
    /// library functions that take `&Array2<f32>`.
    pub fn to_owned_array(&self) -> Array2<f32> {
        match self {
            GrayInput::Borrowed(a) => a.as_array().to_owned(),
            GrayInput::Owned(a) => a.clone(),
        }
    }
}

fn shape_text(shape: &[usize]) -> String {
    let parts: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    if parts.len() == 1 {
        format!("({},)", parts[0])
    } else {
        format!("({})", parts.join(", "))
    }
}

/// Read `obj` (named `what` in errors) as a 2-D gray image.
///
/// # Errors
/// `dgmn.DgmnError` for something that is not a numpy array, not 2-D, empty
/// or of an unsupported dtype (the message says what to pass instead).
pub fn gray_input<'py>(obj: &Bound<'py, PyAny>, what: &str) -> PyResult<GrayInput<'py>> {
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        let ty = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_else(|_| "?".into());
        return Err(err(format!(
            "{what} must be a numpy array of shape (H, W), got {ty}; use numpy.asarray(...) \
             or dgmn.read_image(path)"
        )));
    };
    let shape = untyped.shape().to_vec();
    if shape.len() != 2 {
        let hint = if shape.len() == 3 && shape[0] == 1 {
            format!(" (a 1×H×W sample: pass {what}[0])")
        } else if shape.len() == 3 {
            " (colour: convert to gray first, e.g. dgmn.read_image(path))".to_string()
        } else {
            String::new()
        };
        return Err(err(format!(
            "{what} must be a 2-D gray image (H, W), got shape {}{hint}",
            shape_text(&shape)
        )));
    }
    if shape[0] == 0 || shape[1] == 0 {
        return Err(err(format!(
            "{what} is empty (shape {})",
            shape_text(&shape)
        )));
    }
    let ro_err = |e: numpy::BorrowError| err(format!("{what}: {e}"));
    // Float samples by `dgmn_io`'s rule: finite and within ±1e6 (`MAX_ABS_VALUE`), so that
    // no result is NaN without an error.
    let check = |values: &mut dyn Iterator<Item = f64>| {
        dgmn_io::check_values(what, values, shape[1]).map_err(err)
    };
    if let Ok(a) = obj.cast::<PyArray2<f32>>() {
        let ro = a.try_readonly().map_err(ro_err)?;
        check(&mut ro.as_array().iter().map(|&v| f64::from(v)))?;
        return Ok(GrayInput::Borrowed(ro));
    }
    if let Ok(a) = obj.cast::<PyArray2<f64>>() {
        let ro = a.try_readonly().map_err(ro_err)?;
        check(&mut ro.as_array().iter().copied())?;
        return Ok(GrayInput::Owned(ro.as_array().mapv(|x| x as f32)));
    }
    if let Ok(a) = obj.cast::<PyArray2<u16>>() {
        let ro = a.try_readonly().map_err(ro_err)?;
        return Ok(GrayInput::Owned(
            ro.as_array().mapv(|x| f32::from(x) / 65535.0),
        ));
    }
    if let Ok(a) = obj.cast::<PyArray2<u8>>() {
        let ro = a.try_readonly().map_err(ro_err)?;
        return Ok(GrayInput::Owned(
            ro.as_array().mapv(|x| f32::from(x) / 255.0),
        ));
    }
    let dtype = untyped
        .dtype()
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into());
    // The same sample types in the other byte order (`>f4` on a little-endian machine, as
    // FITS and some TIFF readers give them): converted to the native order once.
    let native = if cfg!(target_endian = "little") {
        '<'
    } else {
        '>'
    };
    if let Some(rest) = dtype.strip_prefix(['<', '>'])
        && !dtype.starts_with(native)
        && ["f4", "f8", "u2"].contains(&rest)
    {
        let converted = obj.call_method1("astype", (format!("={rest}"),))?;
        return gray_input(&converted, what);
    }
    Err(err(format!(
        "{what} has dtype {dtype}; expected float32 (values in [0, 1]), float64, uint8 or uint16"
    )))
}
