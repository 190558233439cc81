//! The cores of `dgmn.synth.Pairs` and `dgmn.synth.DegradeFolder`: the
//! planners and generators of `dgmn-synth` (the same code as `dgmn synth`),
//! with a pool of per-thread generators. The Python classes around them
//! hold only picklable settings and rebuild a core per process.

use std::path::PathBuf;
use std::sync::Mutex;

use dgmn_degrade::ParamRanges;
use dgmn_synth::{
    Centre, CropMode, DatasetInfo, FolderGenerator, FolderPlanner, Generator, Planner, SourceImage,
    SynthConfig,
};
use ndarray::{Array3, Axis};
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{detached, err, io_err, lock, synth_err};
use crate::params::{params_arg, ranges_arg};
use crate::render::rel_name;

/// Manifest columns read back as integers (the others that are not text are floats).
const INT_COLUMNS: [&str; 9] = [
    "index",
    "seed",
    "fit",
    "kd",
    "gk",
    "noise_seed",
    "satellites",
    "top",
    "left",
];
/// Manifest columns that are text.
const TEXT_COLUMNS: [&str; 5] = ["shape", "source", "sharp", "degraded", "name"];

/// A manifest row as a dict (ints, floats, text; empty fields are None).
fn row_dict<'py>(py: Python<'py>, header: &str, row: &str) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in header.split(',').zip(dgmn_synth::manifest::split_csv(row)) {
        if v.is_empty() {
            d.set_item(k, py.None())?;
        } else if TEXT_COLUMNS.contains(&k) {
            d.set_item(k, v)?;
        } else if INT_COLUMNS.contains(&k) {
            let n: u64 = v
                .parse()
                .map_err(|_| err(format!("manifest column {k}: {v:?} is not an integer")))?;
            d.set_item(k, n)?;
        } else {
            let x: f64 = v
                .parse()
                .map_err(|_| err(format!("manifest column {k}: {v:?} is not a number")))?;
            d.set_item(k, x)?;
        }
    }
    Ok(d)
}

fn centres_arg(
    centres: Vec<(String, Bound<'_, PyAny>)>,
) -> PyResult<(Vec<Centre>, Vec<Option<ParamRanges>>)> {
    let mut out = Vec::new();
    let mut recorded = Vec::new();
    for (name, p) in centres {
        let file = params_arg(&p)?;
        recorded.push(file.ranges);
        out.push(Centre {
            name,
            params: file.params,
            noise: file.noise,
        });
    }
    Ok((out, recorded))
}

#[allow(clippy::too_many_arguments)]
fn build_config(
    centres: Vec<(String, Bound<'_, PyAny>)>,
    count: u64,
    seed: u64,
    size: usize,
    model: &str,
    jitter: f64,
    shapes: Vec<String>,
    ranges: Option<&Bound<'_, PyAny>>,
    px_per_um: Option<f64>,
) -> PyResult<SynthConfig> {
    // The same assembly as `dgmn synth`'s (crates/dgmn-cli/src/synth.rs, build_config):
    // each centre keeps its recorded noise; without ranges, the hull of the ranges the fits
    // record (Table 3 for those that record none), else Table 3.
    let (centres, recorded) = centres_arg(centres)?;
    let ranges = match ranges.filter(|r| !r.is_none()) {
        Some(r) => ranges_arg(Some(r))?,
        None if recorded.iter().any(Option::is_some) => recorded
            .iter()
            .map(|r| r.unwrap_or_else(ParamRanges::table3))
            .reduce(|a, b| a.hull(&b))
            .unwrap_or_else(ParamRanges::table3),
        None => ParamRanges::table3(),
    };
    let mut config = SynthConfig::new(centres);
    config.seed = seed;
    config.count = count;
    config.size = size;
    config.model = model.parse().map_err(err)?;
    config.jitter = jitter;
    config.shapes = dgmn_synth::parse_shapes(&shapes).map_err(synth_err)?;
    config.ranges = ranges;
    if let Some(px) = px_per_um {
        config.droplet.px_per_um = px;
    }
    Ok(config)
}

/// `(degraded, sharp)` as numpy arrays.
type PairOut<'py> = (Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<f32>>);

fn to_chw(a: &ndarray::Array2<f32>) -> Array3<f32> {
    a.clone().insert_axis(Axis(0))
}

/// The Rust core of ``dgmn.synth.Pairs`` (use that class).
#[pyclass(frozen, module = "dgmn._dgmn", name = "_SynthCore")]
pub struct SynthCore {
    planner: Planner,
    pool: Mutex<Vec<Generator>>,
}

impl SynthCore {
    fn from_config(py: Python<'_>, config: SynthConfig) -> PyResult<Self> {
        let planner = Planner::new(config).map_err(synth_err)?;
        // One generator now: bad settings fail at construction, the first item is fast.
        let g = detached(py, || Generator::new(&planner).map_err(synth_err))?;
        Ok(SynthCore {
            planner,
            pool: Mutex::new(vec![g]),
        })
    }
}

#[pymethods]
impl SynthCore {
    #[new]
    #[pyo3(signature = (centres, count, seed, size, model, jitter, shapes, ranges=None, px_per_um=None, camera=None, fit_dirs=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        centres: Vec<(String, Bound<'_, PyAny>)>,
        count: u64,
        seed: u64,
        size: usize,
        model: &str,
        jitter: Option<f64>,
        shapes: Vec<String>,
        ranges: Option<&Bound<'_, PyAny>>,
        px_per_um: Option<f64>,
        camera: Option<String>,
        fit_dirs: Option<Vec<String>>,
    ) -> PyResult<Self> {
        // Camera scenes: the same assembly as `dgmn synth --camera` / `--fits` (scene camera).
        let cam = match (camera, fit_dirs) {
            (Some(dir), _) => Some(detached(py, || {
                dgmn_synth::load_camera(std::path::Path::new(&dir)).map_err(synth_err)
            })?),
            (None, Some(dirs)) => {
                let dirs: Vec<std::path::PathBuf> = dirs.into_iter().map(Into::into).collect();
                Some(detached(py, || {
                    dgmn_synth::camera_of_fits(&dirs).map_err(synth_err)
                })?)
            }
            (None, None) => None,
        };
        let config = match cam {
            Some(cam) => {
                let mut config = SynthConfig::for_camera(cam);
                if let Some(r) = ranges.filter(|r| !r.is_none()) {
                    config.ranges = ranges_arg(Some(r))?;
                }
                config.seed = seed;
                config.count = count;
                config.size = size;
                let m: dgmn_degrade::Model = model.parse().map_err(err)?;
                if m != config.model {
                    return Err(crate::errors::DgmnError::new_err(format!(
                        "model={model}: the camera's photographs were fitted with {}",
                        config.model
                    )));
                }
                if let Some(j) = jitter {
                    config.jitter = j;
                }
                config
            }
            None => build_config(
                centres,
                count,
                seed,
                size,
                model,
                jitter.unwrap_or(0.1),
                shapes,
                ranges,
                px_per_um,
            )?,
        };
        Self::from_config(py, config)
    }

    /// The core of the dataset described by the text of a ``dataset.toml``.
    #[staticmethod]
    fn from_dataset_toml(py: Python<'_>, text: &str) -> PyResult<Self> {
        let info = DatasetInfo::from_toml(text).map_err(synth_err)?;
        Self::from_config(py, info.config)
    }

    fn __len__(&self) -> usize {
        self.planner.config().count as usize
    }

    /// ``(degraded, sharp)`` of sample ``index``, each a new 1×H×W float32 array.
    fn sample<'py>(&self, py: Python<'py>, index: u64) -> PyResult<PairOut<'py>> {
        let (sharp, degraded) = detached(py, || {
            let plan = self.planner.plan(index).map_err(synth_err)?;
            let taken = lock(&self.pool).pop();
            let mut g = match taken {
                Some(g) => g,
                None => Generator::new(&self.planner).map_err(synth_err)?,
            };
            let r = g.generate(&plan).map(|(s, d)| (to_chw(s), to_chw(d)));
            lock(&self.pool).push(g);
            r.map_err(synth_err)
        })?;
        Ok((degraded.into_pyarray(py), sharp.into_pyarray(py)))
    }

    /// For the benchmark (python/bench/bench_pairs.py): seconds the Rust
    /// generator alone spends on plan + generate of ``indices`` (no numpy
    /// arrays, no Python), the peer of ``sample`` measured in the same process.
    fn _rust_seconds(&self, py: Python<'_>, indices: Vec<u64>) -> PyResult<f64> {
        detached(py, || {
            let mut g = Generator::new(&self.planner).map_err(synth_err)?;
            let t0 = std::time::Instant::now();
            for &i in &indices {
                let plan = self.planner.plan(i).map_err(synth_err)?;
                let (s, d) = g.generate(&plan).map_err(synth_err)?;
                std::hint::black_box((s[[0, 0]], d[[0, 0]]));
            }
            Ok(t0.elapsed().as_secs_f64())
        })
    }

    /// The noise-free degraded image of sample ``index`` (the blur alone), a new 1×H×W array.
    fn noise_free<'py>(&self, py: Python<'py>, index: u64) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let img = detached(py, || {
            let plan = self.planner.plan(index).map_err(synth_err)?;
            let taken = lock(&self.pool).pop();
            let mut g = match taken {
                Some(g) => g,
                None => Generator::new(&self.planner).map_err(synth_err)?,
            };
            let r = g.generate_noise_free(&plan).map(|(_, d)| to_chw(d));
            lock(&self.pool).push(g);
            r.map_err(synth_err)
        })?;
        Ok(img.into_pyarray(py))
    }

    /// The drop mask of sample ``index``'s sharp scene, a new H×W bool array.
    fn mask<'py>(&self, py: Python<'py>, index: u64) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let m = detached(py, || {
            let plan = self.planner.plan(index).map_err(synth_err)?;
            plan.mask().map_err(synth_err)
        })?;
        Ok(m.into_pyarray(py))
    }

    /// The pixels of sample ``index`` whose segmentation label is undefined (a camera
    /// scene's nozzle), a new H×W bool array.
    fn dont_care<'py>(&self, py: Python<'py>, index: u64) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let m = detached(py, || {
            let plan = self.planner.plan(index).map_err(synth_err)?;
            Ok::<_, PyErr>(plan.dont_care())
        })?;
        Ok(m.into_pyarray(py))
    }

    /// Sample ``index``'s row of ``manifest.csv`` as a dict.
    fn plan<'py>(&self, py: Python<'py>, index: u64) -> PyResult<Bound<'py, PyDict>> {
        let plan = self.planner.plan(index).map_err(synth_err)?;
        row_dict(
            py,
            &self.planner.manifest_header(),
            &self.planner.manifest_row(&plan),
        )
    }

    /// The ``dataset.toml`` that ``dgmn synth`` writes for these settings.
    #[pyo3(signature = (bit_depth=16))]
    fn dataset_toml(&self, bit_depth: u8) -> PyResult<String> {
        DatasetInfo::new(self.planner.config().clone(), bit_depth)
            .to_toml()
            .map_err(synth_err)
    }

    /// Image side in pixels.
    #[getter]
    fn size(&self) -> usize {
        self.planner.config().size
    }

    /// Write this dataset to `out` as `dgmn synth --out OUT` does (the same writer:
    /// `dgmn_synth::writer::write`), with the GIL released; returns the summary as a dict.
    /// Ctrl-C stops it as it stops `dgmn synth`: what is finished is kept, `KeyboardInterrupt`
    /// says what, and calling it again resumes.
    #[pyo3(signature = (out, bit_depth=16, png_compression="auto", format="png", shard_size=1000, shard=None, threads=None))]
    #[allow(clippy::too_many_arguments)]
    fn write<'py>(
        &self,
        py: Python<'py>,
        out: PathBuf,
        bit_depth: u8,
        png_compression: &str,
        format: &str,
        shard_size: u64,
        shard: Option<(u32, u32)>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        use dgmn_synth::writer::{Format, Png, WriteOptions};
        let depth = match bit_depth {
            8 => dgmn_io::BitDepth::Eight,
            16 => dgmn_io::BitDepth::Sixteen,
            b => return Err(err(format!("bit_depth={b}: only 8 and 16 are supported"))),
        };
        let compression = match png_compression {
            "auto" => dgmn_io::PngCompression::Auto,
            "fast" => dgmn_io::PngCompression::Fast,
            "stored" => dgmn_io::PngCompression::Stored,
            "best" => dgmn_io::PngCompression::Best,
            other => {
                return Err(err(format!(
                    "png_compression={other:?}: auto, fast, stored or best"
                )));
            }
        };
        let format = match format {
            "png" => Format::Png,
            "webdataset" | "wds" => Format::WebDataset { shard_size },
            other => return Err(err(format!("format={other:?}: png or webdataset"))),
        };
        let mut options = WriteOptions::new(out, self.planner.config().clone());
        options.format = format;
        options.png = Png { depth, compression };
        options.threads = threads;
        if let Some((k, m)) = shard {
            options.shard = dgmn_synth::Shard::new(k, m).map_err(synth_err)?;
        }
        let summary = write_interruptible(py, &options)?;
        let d = PyDict::new(py);
        d.set_item("samples", summary.samples)?;
        d.set_item("written", summary.written)?;
        d.set_item("skipped", summary.skipped)?;
        d.set_item("unit", summary.unit.to_string())?;
        d.set_item("elapsed", summary.elapsed)?;
        d.set_item(
            "manifest",
            summary.manifest.map(|p| p.display().to_string()),
        )?;
        Ok(d)
    }
}

/// Run the writer on a thread of its own while this (the calling, usually the main) thread,
/// with the GIL released, wakes every 50 ms to let Python check its signals: Ctrl-C (or any
/// signal whose handler raises) raises the writer's stop flag, the writer finishes or removes
/// what it was writing, and the exception is raised with the writer's account of what it kept
/// (a rerun resumes). Signals are only delivered to Python's main thread, which is why the
/// writer does not run on it.
fn write_interruptible(
    py: Python<'_>,
    options: &dgmn_synth::writer::WriteOptions,
) -> PyResult<dgmn_synth::writer::WriteSummary> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::{Duration, Instant};
    let stop = AtomicBool::new(false);
    std::thread::scope(|s| {
        let handle = s.spawn(|| dgmn_synth::write(options, &stop, &dgmn_synth::writer::Silent));
        let mut interrupt: Option<PyErr> = None;
        while !handle.is_finished() {
            py.detach(|| {
                let t = Instant::now();
                while !handle.is_finished() && t.elapsed() < Duration::from_millis(50) {
                    std::thread::sleep(Duration::from_millis(2));
                }
            });
            if interrupt.is_none()
                && let Err(e) = py.check_signals()
            {
                stop.store(true, Ordering::SeqCst);
                interrupt = Some(e);
            }
        }
        let result = handle.join().map_err(|_| {
            pyo3::exceptions::PyRuntimeError::new_err(
                "internal error in dgmn (a bug, please report it): the dataset writer panicked",
            )
        })?;
        match (interrupt, result) {
            (Some(e), Err(w)) if e.is_instance_of::<pyo3::exceptions::PyKeyboardInterrupt>(py) => {
                Err(pyo3::exceptions::PyKeyboardInterrupt::new_err(
                    w.chain_message(),
                ))
            }
            (Some(e), _) => Err(e),
            (None, r) => r.map_err(write_err),
        }
    })
}

/// A writer error: `OSError` for an operating-system failure (a full disk), `FileNotFoundError`
/// for a missing file, `dgmn.DgmnError` for the rest (bad settings, a directory of another
/// dataset, another writer), with the whole chain of the message.
fn write_err(e: dgmn_synth::WriteError) -> PyErr {
    match e {
        dgmn_synth::WriteError::File(e) => io_err(e),
        e if e.os_error().is_some() => pyo3::exceptions::PyOSError::new_err(e.chain_message()),
        e => err(e.chain_message()),
    }
}

/// Whether a folder dataset converts colour to gray or keeps the channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Channels {
    Gray,
    All,
}

/// The Rust core of ``dgmn.synth.DegradeFolder`` (use that class).
#[pyclass(frozen, module = "dgmn._dgmn", name = "_FolderCore")]
pub struct FolderCore {
    root: PathBuf,
    planner: FolderPlanner,
    channels: Channels,
    pool: Mutex<Vec<FolderGenerator>>,
}

#[pymethods]
impl FolderCore {
    #[new]
    #[pyo3(signature = (root, centres, count, seed, size, model, jitter, crop, channels, ranges=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        root: PathBuf,
        centres: Vec<(String, Bound<'_, PyAny>)>,
        count: Option<u64>,
        seed: u64,
        size: usize,
        model: &str,
        jitter: f64,
        crop: &str,
        channels: &str,
        ranges: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let crop: CropMode = crop.parse().map_err(synth_err)?;
        let channels = match channels {
            "gray" => Channels::Gray,
            "all" | "rgb" => Channels::All,
            other => {
                return Err(err(format!(
                    "channels must be \"gray\" (colour converted like the CLI) or \"all\" \
                     (each channel degraded), got {other:?}"
                )));
            }
        };
        let sources = detached(py, || {
            let list = dgmn_io::list_images(&root).map_err(io_err)?;
            list.iter()
                .map(|rel| {
                    let (rows, cols) = dgmn_io::image_size(root.join(rel)).map_err(io_err)?;
                    Ok(SourceImage {
                        name: rel_name(rel),
                        rows,
                        cols,
                    })
                })
                .collect::<PyResult<Vec<_>>>()
        })?;
        if sources.is_empty() {
            return Err(err(format!(
                "no PNG, TIFF or JPEG images under {}",
                root.display()
            )));
        }
        let count = count.unwrap_or(sources.len() as u64);
        let config = build_config(
            centres,
            count,
            seed,
            size,
            model,
            jitter,
            vec!["round".into()],
            ranges,
            None,
        )?;
        let planner = FolderPlanner::new(config, sources, crop).map_err(synth_err)?;
        let g = detached(py, || FolderGenerator::new(&planner).map_err(synth_err))?;
        Ok(FolderCore {
            root,
            planner,
            channels,
            pool: Mutex::new(vec![g]),
        })
    }

    fn __len__(&self) -> usize {
        self.planner.config().count as usize
    }

    /// ``(degraded, sharp)`` of sample ``index``, each a new C×size×size float32 array.
    fn sample<'py>(&self, py: Python<'py>, index: u64) -> PyResult<PairOut<'py>> {
        let (sharp, degraded) = detached(py, || {
            let plan = self.planner.plan(index).map_err(synth_err)?;
            let path = self.root.join(&self.planner.sources()[plan.source].name);
            let image = match self.channels {
                Channels::Gray => dgmn_io::read_gray(&path)
                    .map_err(io_err)?
                    .insert_axis(Axis(0)),
                Channels::All => dgmn_io::read_planes(&path).map_err(io_err)?,
            };
            let taken = lock(&self.pool).pop();
            let mut g = match taken {
                Some(g) => g,
                None => FolderGenerator::new(&self.planner).map_err(synth_err)?,
            };
            let r = g.generate(&self.planner, &plan, image.view());
            lock(&self.pool).push(g);
            r.map_err(synth_err)
        })?;
        Ok((degraded.into_pyarray(py), sharp.into_pyarray(py)))
    }

    /// Sample ``index``'s manifest row (source image, crop corner, parameters) as a dict.
    fn plan<'py>(&self, py: Python<'py>, index: u64) -> PyResult<Bound<'py, PyDict>> {
        let plan = self.planner.plan(index).map_err(synth_err)?;
        row_dict(
            py,
            &self.planner.manifest_header(),
            &self.planner.manifest_row(&plan),
        )
    }

    /// The source images, in sample order (paths relative to the root).
    fn sources(&self) -> Vec<String> {
        self.planner
            .sources()
            .iter()
            .map(|s| s.name.clone())
            .collect()
    }
}
