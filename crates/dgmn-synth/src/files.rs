//! Reading the directories a dataset is drawn from: a camera model's (`dgmn camera --out`) and
//! fits' (`dgmn fit --out`). The command line and the Python package both read them here.

use std::path::{Path, PathBuf};

use dgmn_camera::{CameraModel, PhotoRecord};

use crate::SynthError;

/// The camera model in `dir` (its `camera.toml`).
///
/// # Errors
/// A missing or unreadable `camera.toml` (saying that `dir` should be a `dgmn camera --out`),
/// a file of another format (saying how to rebuild it), an invalid model.
pub fn load_camera(dir: &Path) -> Result<CameraModel, SynthError> {
    let path = dir.join("camera.toml");
    let text = dgmn_io::read_text(&path).map_err(|e| {
        SynthError::Settings(format!(
            "cannot read {}: {e} (is {} the --out of `dgmn camera`?)",
            path.display(),
            dir.display()
        ))
    })?;
    CameraModel::from_toml(&text, &dir.display().to_string())
        .map_err(|e| SynthError::Settings(e.to_string()))
}

/// The name and the group of a fit: the file name and the stem of the photograph its
/// `report.json` names (the fit directory's own name when it names none), so that a fit
/// moved elsewhere describes the same camera.
fn names_of(report: &str, dir: &Path) -> (String, String) {
    let photo = serde_json::from_str::<serde_json::Value>(report)
        .ok()
        .and_then(|v| v["real"].as_str().map(str::to_string));
    let fallback = dir
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    match photo {
        Some(p) => {
            let p = Path::new(&p);
            (
                p.file_name()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| fallback.clone()),
                p.file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or(fallback),
            )
        }
        None => (fallback.clone(), fallback),
    }
}

/// The camera model of fit directories: one record per fit, named by its photograph.
///
/// # Errors
/// A directory that is not a fit's output, outputs that describe no scene (saying that
/// `--scene procedural` draws the paper's droplets around the fit's parameters instead),
/// fits of different cameras.
pub fn camera_of_fits(dirs: &[PathBuf]) -> Result<CameraModel, SynthError> {
    let mut records = Vec::new();
    for dir in dirs {
        let files = dgmn_io::read_fit_dir(dir)
            .map_err(|e| SynthError::Settings(format!("fit directory {}: {e}", dir.display())))?;
        let (name, group) = names_of(&files.report, dir);
        let record = PhotoRecord::from_fit(
            &name,
            &group,
            &files.ideal,
            &files.params,
            &files.report,
        )
        .map_err(|e| {
            SynthError::Settings(format!(
                "fit {}: its outputs do not describe a camera scene ({e}); --scene procedural \
                 (Python: scene=\"procedural\") draws the paper's droplets around its parameters \
                 instead",
                dir.display()
            ))
        })?;
        records.push(record);
    }
    CameraModel::from_records(records).map_err(|e| SynthError::Settings(e.to_string()))
}
