//! The dataset realism test of `dgmn-measure` (`dgmn compare --dataset`): photos (a folder or
//! arrays) against a dataset (a folder, a `dgmn synth` directory or arrays).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dgmn_measure::dataset::{
    DatasetOptions, ImageSource, LabelledImage, compare_datasets_with, group_of, parse_groups,
};
use ndarray::Array2;
use pyo3::exceptions::PyFileNotFoundError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use crate::arrays::gray_input;
use crate::errors::{detached, err};
use crate::json;
use crate::measure::options;
use crate::render::rel_name;

/// A folder of images read on demand, as the CLI's (`crates/dgmn-cli/src/compare/dataset.rs`).
struct Folder {
    root: PathBuf,
    files: Vec<PathBuf>,
    groups: Option<BTreeMap<String, String>>,
}

impl Folder {
    fn list(root: &Path, what: &str) -> PyResult<Self> {
        if !root.exists() {
            return Err(PyFileNotFoundError::new_err(format!(
                "the {what} folder {} does not exist",
                root.display()
            )));
        }
        if !root.is_dir() {
            return Err(err(format!(
                "{what} {} is not a folder: pass a folder of images or a list of arrays",
                root.display()
            )));
        }
        let files = dgmn_io::list_images(root).map_err(crate::errors::io_err)?;
        if files.is_empty() {
            return Err(err(format!(
                "the {what} folder {} holds no image (PNG, TIFF or JPEG)",
                root.display()
            )));
        }
        Ok(Folder {
            root: root.to_path_buf(),
            files,
            groups: None,
        })
    }
}

impl ImageSource for Folder {
    fn len(&self) -> usize {
        self.files.len()
    }
    fn name(&self, i: usize) -> String {
        rel_name(&self.files[i])
    }
    fn group(&self, i: usize) -> Option<String> {
        self.groups
            .as_ref()
            .and_then(|g| group_of(g, &self.name(i)))
    }
    fn size(&self, i: usize) -> Result<(usize, usize), String> {
        dgmn_io::image_size(self.root.join(&self.files[i])).map_err(|e| e.to_string())
    }
    fn load(&self, i: usize) -> Result<Array2<f32>, String> {
        dgmn_io::read_gray(self.root.join(&self.files[i])).map_err(|e| e.to_string())
    }
}

/// One side: a folder, or images in memory.
enum Side {
    Folder(Folder),
    Images(Vec<LabelledImage>),
}

impl Side {
    fn read(obj: &Bound<'_, PyAny>, what: &str, dataset: bool) -> PyResult<Side> {
        if obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__")? {
            let mut path: PathBuf = obj.extract()?;
            if dataset && path.join("degraded").is_dir() {
                path = path.join("degraded");
            }
            return Ok(Side::Folder(Folder::list(&path, what)?));
        }
        if !(obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>()) {
            return Err(err(format!(
                "{what} must be a folder (str or os.PathLike) or a list of 2-D arrays"
            )));
        }
        let mut images = Vec::new();
        for (i, item) in obj.try_iter()?.enumerate() {
            let name = format!("{what}[{i}]");
            let image = gray_input(&item?, &name)?.to_owned_array();
            images.push(LabelledImage {
                name,
                image,
                group: None,
            });
        }
        if images.is_empty() {
            return Err(err(format!("{what} is an empty list")));
        }
        Ok(Side::Images(images))
    }

    fn set_groups(&mut self, map: &BTreeMap<String, String>) {
        match self {
            Side::Folder(f) => f.groups = Some(map.clone()),
            Side::Images(v) => {
                for im in v {
                    im.group = group_of(map, &im.name);
                }
            }
        }
    }
}

/// compare_dataset(photos, dataset, *, groups=None, **options)
/// --
///
/// The dataset realism test of ``dgmn compare --dataset`` (``dgmn_measure::dataset``): could the
/// ``dataset``'s images be told apart from the camera's ``photos``? Returns the dict of
/// ``dataset_realism.json``: per scene statistic the photos' and samples' p5 / median / p95, the
/// KS test and whether the samples' median is in the photos' range (``statistics``); per feature
/// set × classifier the out-of-fold AUC with cross-validation grouped by source frame, its
/// permutation p-value, the real-vs-real floor and ``auc − floor`` (``tests``); what was left out
/// (``skipped``). ``photos``: a folder (crops of the samples' size, or whole frames cut into
/// ``crops_per_frame`` crops around their main drop) or a list of 2-D arrays; ``dataset``: a
/// folder, a ``dgmn synth`` directory (its ``degraded/`` images) or a list of arrays of one size.
/// ``groups``: a TSV file (``file<TAB>group``, or the InkJetDroplet ``MANIFEST.tsv``), a dict
/// ``name -> group`` (array names are ``photos[i]`` / ``dataset[i]``) or a list of one group per
/// photo array. ``options`` are the fields of ``DatasetOptions``: ``crop_size``,
/// ``crops_per_frame``, ``crop_placement`` (``"centred"``, ``"clear_of_nozzle"``),
/// ``samples``, ``seed``, ``folds``, ``auc_pooling`` (``"within_fold"``, ``"pooled"``),
/// ``repeats``, ``permutations``, ``trees``,
/// ``floor_splits``, ``logistic_c``, ``feature_sets``, ``classifiers`` and
/// ``return_features`` (add ``features``: every feature vector with labels and groups, for
/// :func:`dgmn.realism.sklearn_classifier_test`). Runs with the GIL released.
#[pyfunction]
#[pyo3(signature = (photos, dataset, *, groups=None, **options_kw))]
pub fn compare_dataset<'py>(
    py: Python<'py>,
    photos: &Bound<'py, PyAny>,
    dataset: &Bound<'py, PyAny>,
    groups: Option<&Bound<'py, PyAny>>,
    options_kw: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let opts: DatasetOptions = options("dataset", options_kw)?;
    let mut photos = Side::read(photos, "photos", false)?;
    let mut samples = Side::read(dataset, "dataset", true)?;
    if let Some(g) = groups.filter(|g| !g.is_none()) {
        if g.is_instance_of::<PyString>() || g.hasattr("__fspath__")? {
            let path: PathBuf = g.extract()?;
            let text = std::fs::read_to_string(&path).map_err(|e| match e.kind() {
                std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(format!(
                    "the groups file {} does not exist",
                    path.display()
                )),
                _ => err(format!(
                    "cannot read the groups file {}: {e}",
                    path.display()
                )),
            })?;
            let map = parse_groups(&text).map_err(|e| err(format!("{}: {e}", path.display())))?;
            photos.set_groups(&map);
            samples.set_groups(&map);
        } else if let Ok(d) = g.cast::<PyDict>() {
            let map: BTreeMap<String, String> = d.extract()?;
            photos.set_groups(&map);
            samples.set_groups(&map);
        } else {
            let list: Vec<Option<String>> = g.extract().map_err(|_| {
                err("groups must be a path, a dict name -> group or a list of one group per photo")
            })?;
            let Side::Images(v) = &mut photos else {
                return Err(err(
                    "a list of groups needs photos given as arrays; for a folder pass a TSV file",
                ));
            };
            if list.len() != v.len() {
                return Err(err(format!(
                    "groups has {} entries for {} photos",
                    list.len(),
                    v.len()
                )));
            }
            for (im, g) in v.iter_mut().zip(list) {
                im.group = g;
            }
        }
    }
    let report = detached(py, || {
        match (&photos, &samples) {
            (Side::Folder(p), Side::Folder(s)) => compare_datasets_with(p, s, &opts, &|_| {}),
            (Side::Folder(p), Side::Images(s)) => {
                compare_datasets_with(p, s.as_slice(), &opts, &|_| {})
            }
            (Side::Images(p), Side::Folder(s)) => {
                compare_datasets_with(p.as_slice(), s, &opts, &|_| {})
            }
            (Side::Images(p), Side::Images(s)) => {
                compare_datasets_with(p.as_slice(), s.as_slice(), &opts, &|_| {})
            }
        }
        .map_err(err)
    })?;
    json::to_py(py, &json::value(&report)?)
}
