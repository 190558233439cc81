//! Generator settings and `dataset.toml`.

use dgmn_degrade::{DgmnParams, Model, NoiseModel, ParamRanges, RenderOptions};
use dgmn_droplet::{RandomDropletConfig, Shape};
use serde::{Deserialize, Serialize};

use crate::SynthError;

/// Largest accepted image side (pixels).
pub const MAX_SIZE: usize = 4096;
/// Smallest accepted image side (pixels).
pub const MIN_SIZE: usize = 16;
/// Largest accepted number of samples: ten million pairs (about 1.2 TB of
/// 230×230 16-bit PNGs, ten million files per directory). The manifest of
/// a dataset is written in one piece and merged in memory (about 250 bytes
/// per row), and the indices to do are listed before a run; far larger
/// counts are a mistake rather than a dataset (split them into datasets).
pub const MAX_COUNT: u64 = 10_000_000;

/// One centre of the parameter cloud: a fit (or a hand-written parameter file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Centre {
    /// Where it came from (the fit directory or the parameter file), for
    /// the record; not part of the sample identity.
    pub name: String,
    /// The parameters, physical units.
    pub params: DgmnParams,
    /// The fit's noise model (a camera's measured noise), if it records one; `None` = the
    /// model's paper noise (`render` options).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise: Option<NoiseModel>,
}

impl Centre {
    /// A centre with the model's paper noise.
    pub fn new(name: impl Into<String>, params: DgmnParams) -> Self {
        Self {
            name: name.into(),
            params,
            noise: None,
        }
    }
}

/// Everything that determines the samples of a dataset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthConfig {
    /// Dataset seed (stored as a string in TOML, which has no unsigned 64-bit integers).
    #[serde(with = "u64_string")]
    pub seed: u64,
    /// Number of samples, indices `0..count`.
    pub count: u64,
    /// Image side in pixels (square images).
    pub size: usize,
    /// Degradation model.
    pub model: Model,
    /// Jitter in the normalised box, as a fraction of the box width (see [`crate::jitter`]).
    pub jitter: f64,
    /// Shapes drawn uniformly.
    pub shapes: Vec<Shape>,
    /// Ranges defining the normalised box (Table 3 unless overridden).
    pub ranges: ParamRanges,
    /// The fits the samples are drawn around (each sample picks one uniformly).
    pub centres: Vec<Centre>,
    /// The droplet generator's ranges (its `height`, `width` and `shapes`
    /// are replaced by `size` and `shapes`; with motion blur its angle
    /// range is replaced per sample by the sample's θ, see [`crate::plan`]).
    pub droplet: RandomDropletConfig,
    /// Fixed settings of the degradation pipeline.
    pub render: RenderOptions,
    /// A camera model whose scenes the samples show (`dgmn synth --camera`, `--fits`): the
    /// centres are then its photographs' records ([`SynthConfig::for_camera`]), `droplet` and
    /// `shapes` are not used. `None`: the procedural droplets of `droplet` (`--scene
    /// procedural`, and `--params`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<dgmn_camera::CameraModel>,
}

impl SynthConfig {
    /// A configuration with the defaults of `dgmn synth` around `centres`.
    pub fn new(centres: Vec<Centre>) -> Self {
        SynthConfig {
            seed: 0,
            count: 1000,
            size: 230,
            model: Model::Dgmn,
            jitter: 0.1,
            shapes: Shape::ALL.to_vec(),
            ranges: ParamRanges::table3(),
            centres,
            droplet: RandomDropletConfig::default(),
            render: RenderOptions::default(),
            camera: None,
        }
    }

    /// A configuration with the defaults of `dgmn synth --camera`: the centres are the
    /// camera's records (each with its sensor noise), the ranges its hull, the texture its own,
    /// the jitter 0.05 (the records already spread the blur as the camera does).
    pub fn for_camera(camera: dgmn_camera::CameraModel) -> Self {
        let centres = camera
            .records
            .iter()
            .map(|r| Centre {
                name: r.name.clone(),
                params: r.params,
                noise: Some(r.noise),
            })
            .collect();
        let mut c = SynthConfig::new(centres);
        c.model = camera.model;
        c.ranges = camera.ranges;
        c.jitter = 0.05;
        c.render.texture = camera.texture.clone();
        c.camera = Some(camera);
        c
    }

    /// Check the settings (not the centres against the ranges: see
    /// [`crate::Planner::new`]).
    ///
    /// # Errors
    /// [`SynthError::Settings`] naming the setting.
    pub fn validate(&self) -> Result<(), SynthError> {
        let bad = |s: String| Err(SynthError::Settings(s));
        if self.count == 0 {
            return bad("--count must be at least 1 (got 0)".into());
        }
        if self.count > MAX_COUNT {
            return bad(format!(
                "--count {} is above the limit of {MAX_COUNT} samples per dataset (ten million \
                 pairs, about 1.2 TB at 230×230 16-bit); split it into several datasets",
                self.count
            ));
        }
        if !(MIN_SIZE..=MAX_SIZE).contains(&self.size) {
            return bad(format!(
                "--size {} must be between {MIN_SIZE} and {MAX_SIZE} pixels",
                self.size
            ));
        }
        if !(self.jitter.is_finite() && (0.0..=crate::jitter::MAX_JITTER).contains(&self.jitter)) {
            return bad(format!(
                "--jitter {} must be between 0 and {} (a fraction of each parameter's range)",
                self.jitter,
                crate::jitter::MAX_JITTER
            ));
        }
        if self.shapes.is_empty() {
            return bad("--shapes is empty (choose from round, tail, satellites)".into());
        }
        if self.centres.is_empty() {
            return bad("no fits given (use --fits DIR... or --params FILE)".into());
        }
        if let Some(cam) = &self.camera
            && cam.records.len() != self.centres.len()
        {
            return bad(format!(
                "the camera model has {} photographs but the settings {} centres (a camera's                  centres are its photographs: build the settings with SynthConfig::for_camera)",
                cam.records.len(),
                self.centres.len()
            ));
        }
        self.ranges
            .validate()
            .map_err(|e| SynthError::Settings(format!("parameter ranges: {e}")))?;
        self.render
            .validate()
            .map_err(|e| SynthError::Settings(format!("render options: {e}")))?;
        dgmn_degrade::check_ranges_resolvable(&self.ranges, &self.render)
            .map_err(|e| SynthError::Settings(format!("parameter ranges: {e}")))?;
        for c in &self.centres {
            c.params
                .validate()
                .map_err(|e| SynthError::Settings(format!("fit {}: {e}", c.name)))?;
        }
        Ok(())
    }
}

/// Parse a comma-separated list of shape names (`round,tail,satellites`).
///
/// # Errors
/// An unknown name (quoted in the message) or an empty list.
pub fn parse_shapes<S: AsRef<str>>(names: &[S]) -> Result<Vec<Shape>, SynthError> {
    let mut out: Vec<Shape> = Vec::new();
    for n in names {
        let n = n.as_ref().trim();
        if n.is_empty() {
            continue;
        }
        let s: Shape = n.parse().map_err(|_| {
            SynthError::Settings(format!(
                "unknown shape {n:?} in --shapes (expected round, tail or satellites)"
            ))
        })?;
        if !out.contains(&s) {
            out.push(s);
        }
    }
    if out.is_empty() {
        return Err(SynthError::Settings(
            "--shapes is empty (choose from round, tail, satellites)".into(),
        ));
    }
    Ok(out)
}

/// Parse a parameter file (physical units, the TOML of `dgmn degrade --params`; a fit's
/// `params.toml` also records its noise model and ranges).
///
/// # Errors
/// What [`dgmn_degrade::ParamsFile::from_toml_str`] rejects.
pub fn parse_params(text: &str) -> Result<dgmn_degrade::ParamsFile, SynthError> {
    dgmn_degrade::ParamsFile::from_toml_str(text).map_err(|e| SynthError::Settings(e.to_string()))
}

/// Parse a ranges file (the TOML of [`ParamRanges`]).
///
/// # Errors
/// What [`ParamRanges::from_toml_str`] rejects.
pub fn parse_ranges(text: &str) -> Result<ParamRanges, SynthError> {
    ParamRanges::from_toml_str(text).map_err(|e| SynthError::Settings(e.to_string()))
}

/// The contents of `DATASET/dataset.toml`: the generator, its version,
/// the file format and the settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetInfo {
    /// `"dgmn-synth"`.
    pub generator: String,
    /// The crate version that generated the samples.
    pub version: String,
    /// [`dgmn_degrade::RENDER_REVISION`] of the renders (1 when absent: datasets written
    /// before it was recorded). A dataset of another revision is not resumed.
    #[serde(default = "revision_one")]
    pub render_revision: u32,
    /// PNG bit depth (8 or 16) of both images.
    pub bit_depth: u8,
    /// The settings.
    pub config: SynthConfig,
}

fn revision_one() -> u32 {
    1
}

impl DatasetInfo {
    /// The record of a dataset generated now with `config`.
    pub fn new(config: SynthConfig, bit_depth: u8) -> Self {
        DatasetInfo {
            generator: "dgmn-synth".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            render_revision: dgmn_degrade::RENDER_REVISION,
            bit_depth,
            config,
        }
    }

    /// TOML text.
    ///
    /// # Errors
    /// Serialisation failures (not expected for valid settings).
    pub fn to_toml(&self) -> Result<String, SynthError> {
        toml::to_string(self).map_err(|e| SynthError::Settings(format!("dataset.toml: {e}")))
    }

    /// Parse TOML text.
    ///
    /// # Errors
    /// Syntax errors, unknown or missing keys.
    pub fn from_toml(text: &str) -> Result<Self, SynthError> {
        toml::from_str(text).map_err(|e| SynthError::Settings(format!("dataset.toml: {e}")))
    }

    /// The settings in which `self` and `other` differ (dotted keys), or
    /// `None` when they would generate the same samples. The centres'
    /// names are not compared (a fit directory may be given by another
    /// path), their parameters are.
    pub fn differences(&self, other: &DatasetInfo) -> Option<String> {
        let norm = |i: &DatasetInfo| -> Option<toml::Value> {
            let mut v = toml::Value::try_from(i).ok()?;
            if let Some(cs) = v
                .get_mut("config")
                .and_then(|c| c.get_mut("centres"))
                .and_then(|c| c.as_array_mut())
            {
                for c in cs {
                    if let Some(t) = c.as_table_mut() {
                        t.remove("name");
                    }
                }
            }
            Some(v)
        };
        let (Some(a), Some(b)) = (norm(self), norm(other)) else {
            return Some("unreadable settings".into());
        };
        let mut diffs = Vec::new();
        diff_values("", &a, &b, &mut diffs);
        (!diffs.is_empty()).then(|| diffs.join(", "))
    }
}

/// What to do with a dataset directory's `dataset.toml` before a run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Identity {
    /// No `dataset.toml` and no samples: a new dataset; write ours.
    New,
    /// The existing `dataset.toml` describes the same samples: resume.
    Same,
}

impl DatasetInfo {
    /// Decide whether a run with `self` may use a directory that holds
    /// `existing` (the text of its `dataset.toml`, if there is one) and
    /// `sample_files` sample images. Samples without a `dataset.toml` are
    /// refused: nothing tells which settings made them, and keeping them
    /// would mix datasets silently.
    ///
    /// # Errors
    /// [`SynthError::Identity`]: other settings (naming them), a malformed
    /// `dataset.toml`, or samples without one (saying what to do).
    pub fn check_identity(
        &self,
        dir: &str,
        existing: Option<&str>,
        sample_files: u64,
    ) -> Result<Identity, SynthError> {
        match existing {
            Some(text) => {
                let theirs = DatasetInfo::from_toml(text).map_err(|e| {
                    SynthError::Identity(format!(
                        "{dir}/dataset.toml is malformed ({e}); restore it, or use a new --out"
                    ))
                })?;
                match self.differences(&theirs) {
                    Some(_) if theirs.render_revision != self.render_revision => {
                        Err(SynthError::Identity(format!(
                            "{dir} was rendered by a dgmn of render revision {} (this one renders \
                             revision {}, and renders of different revisions differ), so its \
                             samples and ours would not be one dataset: use a new --out directory, \
                             or finish it with the binary that began it",
                            theirs.render_revision, self.render_revision
                        )))
                    }
                    Some(diff) => Err(SynthError::Identity(format!(
                        "{dir} was generated with other settings ({diff}); use a new --out \
                         directory or the same settings"
                    ))),
                    None => Ok(Identity::Same),
                }
            }
            None if sample_files > 0 => Err(SynthError::Identity(format!(
                "{dir} holds {sample_files} dataset files (sample images, manifests) but no \
                 dataset.toml, so nothing tells which settings made them (a rerun would keep \
                 them as if they were ours). \
                 Restore {dir}/dataset.toml, or use a new --out directory"
            ))),
            None => Ok(Identity::New),
        }
    }
}

fn diff_values(prefix: &str, a: &toml::Value, b: &toml::Value, out: &mut Vec<String>) {
    match (a.as_table(), b.as_table()) {
        (Some(ta), Some(tb)) => {
            let mut keys: Vec<&String> = ta.keys().chain(tb.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                match (ta.get(k), tb.get(k)) {
                    (Some(x), Some(y)) => diff_values(&name, x, y, out),
                    _ => out.push(name),
                }
            }
        }
        _ => {
            if a != b {
                out.push(format!("{prefix}: {a} here, {b} in the dataset"));
            }
        }
    }
}

mod u64_string {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &u64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&v.to_string())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> SynthConfig {
        SynthConfig::new(vec![Centre::new("a", DgmnParams::default())])
    }

    #[test]
    fn dataset_toml_round_trips_and_diffs() {
        let mut c = cfg();
        c.seed = u64::MAX;
        let info = DatasetInfo::new(c, 16);
        let text = info.to_toml().unwrap();
        let back = DatasetInfo::from_toml(&text).unwrap();
        assert_eq!(back, info);
        assert_eq!(info.differences(&back), None);
        let mut other = back.clone();
        other.config.centres[0].name = "elsewhere/a".into();
        assert_eq!(info.differences(&other), None);
        other.config.jitter = 0.2;
        other.bit_depth = 8;
        let d = info.differences(&other).unwrap();
        assert!(
            d.contains("config.jitter") && d.contains("bit_depth"),
            "{d}"
        );
    }

    #[test]
    fn a_dataset_of_another_render_revision_is_not_resumed() {
        let info = DatasetInfo::new(cfg(), 16);
        let text = info.to_toml().unwrap();
        assert!(text.contains(&format!(
            "render_revision = {}",
            dgmn_degrade::RENDER_REVISION
        )));
        // Written before the revision was recorded: revision 1.
        let old: String = text
            .lines()
            .filter(|l| !l.starts_with("render_revision"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(DatasetInfo::from_toml(&old).unwrap().render_revision, 1);
        let e = info
            .check_identity("ds", Some(&old), 10)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("render revision 1") && e.contains("new --out"),
            "{e}"
        );
        assert_eq!(
            info.check_identity("ds", Some(&text), 10).unwrap(),
            Identity::Same
        );
    }

    #[test]
    fn validation_messages() {
        let mut c = cfg();
        c.count = 0;
        assert!(c.validate().unwrap_err().to_string().contains("count"));
        let mut c = cfg();
        c.jitter = f64::NAN;
        assert!(c.validate().unwrap_err().to_string().contains("jitter"));
        let mut c = cfg();
        c.size = 3;
        assert!(c.validate().unwrap_err().to_string().contains("size"));
        assert!(cfg().validate().is_ok());
        let e = parse_shapes(&["round", "blob"]).unwrap_err().to_string();
        assert!(e.contains("blob"), "{e}");
        assert_eq!(
            parse_shapes(&["Tail", "round", "tail"]).unwrap(),
            vec![Shape::Tail, Shape::Round]
        );
        assert!(parse_shapes::<&str>(&[]).is_err());
        assert!(parse_params("na = \"x\"").is_err());
    }
}
