//! `dgmn.degrade`, `dgmn.Renderer` and the image files (`read_image`,
//! `write_image`, `list_images`).

use std::path::PathBuf;
use std::sync::Mutex;

use dgmn_degrade::{
    DgmnParams, Model, MotionModel, ParamsFile, RenderOptions, RenderScratch, Renderer,
    planning_ranges,
};
use dgmn_io::BitDepth;
use ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::prelude::*;

use crate::arrays::gray_input;
use crate::errors::{detached, err, io_err, lock};
use crate::params::{PyParams, params_arg};

/// The render settings shared by `degrade` and `Renderer`, built exactly as
/// `dgmn degrade` builds them from its flags.
#[derive(Debug, Clone)]
pub struct RenderSettings {
    /// Model.
    pub model: Model,
    /// Options (motion kernel, wavelength, fixed σ).
    pub options: RenderOptions,
    /// Whether the model's noise is added (`noise="model"`) or not (`"none"`).
    pub noisy: bool,
}

impl RenderSettings {
    /// Build the settings as `dgmn degrade` does from its flags and the
    /// parameter file: `model` None = the file's model, else dgmn; `noise`
    /// `"model"` = the file's recorded noise model and texture (a fit's
    /// measured camera noise) else the model's paper noise, `"paper"` = the paper noise
    /// whatever the file records, `"none"` = no noise; `fixed_sigma` replaces
    /// any recorded noise by the fixed σ of M1/M2.
    ///
    /// # Errors
    /// Unknown model, noise or motion names; invalid wavelength or σ.
    pub fn new(
        file: &ParamsFile,
        model: Option<&str>,
        noise: &str,
        fixed_sigma: Option<f64>,
        motion: &str,
        wavelength_um: f64,
    ) -> PyResult<Self> {
        let model: Model = match model {
            Some(m) => m.parse().map_err(err)?,
            None => file.model.unwrap_or_default(),
        };
        let motion: MotionModel = motion.parse().map_err(|e| err(format!("motion: {e}")))?;
        let mut options = RenderOptions {
            motion,
            wavelength_um,
            ..RenderOptions::default()
        };
        options
            .validate()
            .map_err(|e| err(format!("wavelength_um: {e}")))?;
        let noisy = match noise.trim().to_ascii_lowercase().as_str() {
            "model" => {
                file.apply_recorded_noise(&mut options);
                true
            }
            "paper" => true,
            "none" => false,
            other => {
                return Err(err(format!(
                    "noise must be \"model\", \"paper\" or \"none\", got {other:?}"
                )));
            }
        };
        if let Some(s) = fixed_sigma {
            options.fixed_sigma = s;
            options.noise = None;
            options
                .validate()
                .map_err(|e| err(format!("fixed_sigma: {e}")))?;
        }
        Ok(RenderSettings {
            model,
            options,
            noisy,
        })
    }

    /// The noise seed of a render: `seed`, else the file's recorded one, else 0 (as the CLI).
    pub fn seed(&self, file: &ParamsFile, seed: Option<u64>) -> Option<u64> {
        self.noisy.then(|| seed.or(file.noise_seed).unwrap_or(0))
    }
}

/// degrade(sharp, params, model=None, seed=None, noise="model", fixed_sigma=None, motion="line", wavelength_um=0.55)
/// --
///
/// Degrade a sharp (ideal) gray image with DGMN: the result of
/// ``dgmn degrade --ideal IMG --params P [--model MODEL] [--seed SEED] --noise NOISE --out x.npy``,
/// bit for bit, as a float32 array of the same shape. As in the CLI, ``model`` and ``seed``
/// default to what the parameter file records (a fit's ``params.toml``: its model and noise
/// seed), else ``dgmn`` and 0; ``noise="model"`` uses the file's recorded noise model (a fit's
/// measured camera noise) or else the model's paper noise, ``"paper"`` the paper noise.
///
/// ``sharp`` is a 2-D array: float32 (values in [0, 1], borrowed without a copy), float64, or
/// uint8/uint16 (divided by 255/65535 like a PNG). ``params`` is a ``Params`` or a dict of its
/// fields. ``model``: ``m1``, ``m2``, ``m3`` or ``dgmn``. ``noise="none"`` gives the blur alone,
/// clipped to [0, 1]. The GIL is released while rendering.
#[pyfunction]
#[pyo3(signature = (sharp, params, model=None, seed=None, noise="model", fixed_sigma=None, motion="line", wavelength_um=dgmn_optics::DEFAULT_WAVELENGTH_UM))]
#[allow(clippy::too_many_arguments)]
pub fn degrade<'py>(
    py: Python<'py>,
    sharp: &Bound<'py, PyAny>,
    params: &Bound<'py, PyAny>,
    model: Option<&str>,
    seed: Option<&Bound<'py, PyAny>>,
    noise: &str,
    fixed_sigma: Option<f64>,
    motion: &str,
    wavelength_um: f64,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let seed = crate::errors::opt_u64_arg(seed, "seed")?;
    let file = params_arg(params)?;
    let st = RenderSettings::new(&file, model, noise, fixed_sigma, motion, wavelength_um)?;
    let input = gray_input(sharp, "sharp")?;
    let view = input.view();
    let seed = st.seed(&file, seed);
    let p = file.params;
    let recorded = file.ranges;
    let out = detached(py, || match recorded {
        // As `dgmn degrade`: a fit's file records the ranges its renderer was planned for, and
        // planning the same FFT grid reproduces its synthetic image exactly.
        Some(r) => {
            let renderer =
                Renderer::new(view, &r.including(&p), st.options.clone()).map_err(err)?;
            let mut scratch = renderer.scratch();
            let mut out = Array2::zeros(renderer.dim());
            renderer
                .render(&p, st.model, seed, &mut scratch, &mut out)
                .map_err(err)?;
            Ok(out)
        }
        None => dgmn_degrade::degrade(view, &p, st.model, &st.options, seed).map_err(err),
    })?;
    Ok(out.into_pyarray(py))
}

struct Slot {
    renderer: Renderer,
    scratch: RenderScratch,
}

/// Renderer(params, shape, model=None, noise="model", fixed_sigma=None, motion="line", wavelength_um=0.55)
/// --
///
/// A renderer planned once for ``params`` and images of ``shape = (H, W)``, for degrading many
/// sharp images: ``r.render(sharp, seed)`` equals ``dgmn.degrade(sharp, params, ..., seed=seed)``
/// bit for bit without re-planning the FFTs. Safe to share between threads (each call takes a
/// plan from an internal pool; concurrent calls render in parallel with the GIL released).
#[pyclass(frozen, module = "dgmn._dgmn", name = "Renderer")]
pub struct PyRenderer {
    file: ParamsFile,
    params: DgmnParams,
    shape: (usize, usize),
    settings: RenderSettings,
    pool: Mutex<Vec<Slot>>,
}

impl PyRenderer {
    fn new_slot(&self) -> Result<Slot, dgmn_degrade::DegradeError> {
        // The grid `degrade` plans (the file's recorded ranges, else exactly these kernels).
        let ranges = match &self.file.ranges {
            Some(r) => r.including(&self.params),
            None => planning_ranges(&self.params, self.settings.model),
        };
        let renderer = Renderer::planned(
            self.shape.0,
            self.shape.1,
            &ranges,
            self.settings.options.clone(),
        )?;
        let scratch = renderer.scratch();
        Ok(Slot { renderer, scratch })
    }
}

#[pymethods]
impl PyRenderer {
    #[new]
    #[pyo3(signature = (params, shape, model=None, noise="model", fixed_sigma=None, motion="line", wavelength_um=dgmn_optics::DEFAULT_WAVELENGTH_UM))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        params: &Bound<'_, PyAny>,
        shape: &Bound<'_, PyAny>,
        model: Option<&str>,
        noise: &str,
        fixed_sigma: Option<f64>,
        motion: &str,
        wavelength_um: f64,
    ) -> PyResult<Self> {
        // Any integers, so that `(-5, 10)` is refused by the range below, naming `shape`.
        let (h, w): (i128, i128) = shape.extract().map_err(|_| {
            err(format!(
                "shape must be a pair (H, W) of integers, got {}",
                shape.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })?;
        if !(1..=1 << 15).contains(&h) || !(1..=1 << 15).contains(&w) {
            return Err(err(format!(
                "shape ({h}, {w}) must be (H, W) with 1 ≤ H, W ≤ 32768"
            )));
        }
        let shape = (h as usize, w as usize);
        let file = params_arg(params)?;
        let settings =
            RenderSettings::new(&file, model, noise, fixed_sigma, motion, wavelength_um)?;
        let params = file.params;
        if shape.0 == 0 || shape.1 == 0 || shape.0 > 1 << 15 || shape.1 > 1 << 15 {
            return Err(err(format!(
                "shape {shape:?} must be (H, W) with 1 ≤ H, W ≤ 32768"
            )));
        }
        params.validate().map_err(err)?;
        let r = PyRenderer {
            file,
            params,
            shape,
            settings,
            pool: Mutex::new(Vec::new()),
        };
        // Plan once now, so that bad settings fail here and the first render is fast.
        let slot = detached(py, || r.new_slot().map_err(err))?;
        lock(&r.pool).push(slot);
        Ok(r)
    }

    /// render(sharp, seed=None)
    /// --
    ///
    /// Degrade ``sharp`` (an (H, W) array of the renderer's shape) with noise seed ``seed``
    /// (default: the parameter file's recorded seed, else 0); returns a new float32 array.
    #[pyo3(signature = (sharp, seed=None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        sharp: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let seed = crate::errors::opt_u64_arg(seed, "seed")?;
        let input = gray_input(sharp, "sharp")?;
        let view = input.view();
        if view.dim() != self.shape {
            return Err(err(format!(
                "sharp is {}×{}, this renderer was made for {}×{} images",
                view.nrows(),
                view.ncols(),
                self.shape.0,
                self.shape.1
            )));
        }
        let noise_seed = self.settings.seed(&self.file, seed);
        let out = detached(py, || {
            let taken = lock(&self.pool).pop();
            let mut slot = match taken {
                Some(s) => s,
                None => self.new_slot().map_err(err)?,
            };
            let mut out = Array2::zeros(self.shape);
            let r = slot
                .renderer
                .set_ideal(view, &mut slot.scratch)
                .and_then(|()| {
                    slot.renderer.render(
                        &self.params,
                        self.settings.model,
                        noise_seed,
                        &mut slot.scratch,
                        &mut out,
                    )
                });
            lock(&self.pool).push(slot);
            r.map_err(err)?;
            Ok(out)
        })?;
        Ok(out.into_pyarray(py))
    }

    /// The parameters.
    #[getter]
    fn params(&self) -> PyParams {
        PyParams {
            file: self.file.clone(),
        }
    }

    /// ``(H, W)`` of the images.
    #[getter]
    fn shape(&self) -> (usize, usize) {
        self.shape
    }

    /// The model name.
    #[getter]
    fn model(&self) -> String {
        self.settings.model.to_string()
    }

    fn __repr__(&self) -> String {
        format!(
            "Renderer(model={}, shape={:?}, noise={}, params={:?})",
            self.settings.model,
            self.shape,
            if self.settings.noisy { "model" } else { "none" },
            self.params
        )
    }
}

/// read_image(path, channels="gray")
/// --
///
/// Read an image as the CLI does: PNG, TIFF, JPEG (8/16-bit; integer samples divided by 255 or
/// 65535) or a 2-D ``.npy``. ``channels="gray"`` gives an (H, W) float32 array, colour converted
/// by the Rec. 709 luma weights (the rule of ``dgmn fit``/``dgmn degrade``); ``channels="all"``
/// gives (C, H, W) with the colour channels kept (C = 1 for gray, alpha dropped).
#[pyfunction]
#[pyo3(signature = (path, channels="gray"))]
pub fn read_image<'py>(
    py: Python<'py>,
    path: PathBuf,
    channels: &str,
) -> PyResult<Bound<'py, PyAny>> {
    match channels {
        "gray" => {
            let a = detached(py, || dgmn_io::read_gray(&path).map_err(io_err))?;
            Ok(a.into_pyarray(py).into_any())
        }
        "all" => {
            let a = detached(py, || dgmn_io::read_planes(&path).map_err(io_err))?;
            let a: Bound<'py, PyArray3<f32>> = a.into_pyarray(py);
            Ok(a.into_any())
        }
        other => Err(err(format!(
            "channels must be \"gray\" or \"all\", got {other:?}"
        ))),
    }
}

/// write_image(path, image, bits=16)
/// --
///
/// Write a gray float image as the CLI does (atomically): ``.png``/``.tif`` clamped to [0, 1] and
/// rounded to ``bits`` (8 or 16), ``.npy`` as float32 values.
#[pyfunction]
#[pyo3(signature = (path, image, bits=16))]
pub fn write_image(
    py: Python<'_>,
    path: PathBuf,
    image: &Bound<'_, PyAny>,
    bits: u8,
) -> PyResult<()> {
    let depth = match bits {
        8 => BitDepth::Eight,
        16 => BitDepth::Sixteen,
        b => return Err(err(format!("bits must be 8 or 16, got {b}"))),
    };
    let input = gray_input(image, "image")?;
    let owned = input.to_owned_array();
    detached(py, || {
        dgmn_io::write_gray(&path, &owned, depth).map_err(io_err)
    })
}

/// list_images(root)
/// --
///
/// The image files (PNG, TIFF, JPEG) under ``root``, sub-folders included, hidden files skipped,
/// as ``/``-separated paths relative to ``root`` in a fixed (sorted) order: the order in which
/// ``dgmn.synth.DegradeFolder`` and ``dgmn synth --sharp-dir`` use them.
#[pyfunction]
pub fn list_images(py: Python<'_>, root: PathBuf) -> PyResult<Vec<String>> {
    let list = detached(py, || dgmn_io::list_images(&root).map_err(io_err))?;
    Ok(list.iter().map(|p| rel_name(p)).collect())
}

/// A relative path as `/`-separated text.
pub fn rel_name(p: &std::path::Path) -> String {
    p.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}
