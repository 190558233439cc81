//! Sample planning: what sample `i` is, from `(seed, i)` alone.
//!
//! For sample `i` with `s = sample_seed(seed, i)` ([`crate::seed`]):
//!
//! 1. **fit**: one of the centres, uniformly (stream `Fit`; always 0 with one fit);
//! 2. **parameters**: the fit's point in the normalised box, jittered
//!    ([`crate::jitter`], stream `Jitter`) and decoded by
//!    [`dgmn_degrade::ParamSpace`] (odd kernel sizes by its bins);
//! 3. **droplet**: [`DropletSpec::random`] with seed `stream_seed(s, Droplet)`
//!    over the configured shapes and ranges. With a motion-blur model the
//!    droplet flies along the sample's θ (the blur direction), so its tail
//!    and satellites trail behind it consistently; without motion blur the
//!    flight angle is drawn from the droplet configuration's range;
//! 4. **noise**: seed `stream_seed(s, Noise)` for the degradation's noise.
//!
//! With a camera model ([`SynthConfig::camera`]) the centres are the camera's photographs:
//! step 1 picks the camera state (a photograph's record: its blur, noise, backlight, levels,
//! spot and rim), and step 3 draws the sharp scene from the model instead
//! ([`dgmn_camera::CameraModel::scene`], with the same `Droplet` stream seed).
//!
//! Planning renders nothing; it costs microseconds, so the manifest of a
//! whole dataset is rebuilt from the plan rather than stored during a run.

use std::fmt::Write as _;

use dgmn_camera::SceneInfo;
use dgmn_degrade::{BOX_HI, BOX_LO, DgmnParams, ParamSpace};
use dgmn_droplet::{DropletSpec, RandomDropletConfig, Shape, SharpScene};
use ndarray::Array2;
use rand::Rng;

use crate::SynthError;
use crate::config::SynthConfig;
use crate::jitter::jitter_into;
use crate::manifest::csv_field;
use crate::seed::{Stream, sample_seed, stream_rng, stream_seed};

/// Everything about one sample, before rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct SamplePlan {
    /// The sample's index.
    pub index: u64,
    /// `sample_seed(seed, index)`.
    pub sample_seed: u64,
    /// Which centre (fit) it was drawn around (index into the config's centres).
    pub fit: usize,
    /// Its point in the normalised box.
    pub x: Vec<f64>,
    /// Its parameters, physical units.
    pub params: DgmnParams,
    /// The sharp scene.
    pub scene: PlanScene,
    /// The seed of the degradation's noise.
    pub noise_seed: u64,
}

/// The sharp scene of a sample.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanScene {
    /// A procedural droplet (the paper's scenes).
    Droplet(DropletSpec),
    /// A scene drawn from a camera model.
    Camera {
        /// The scene.
        scene: SharpScene,
        /// Where its main drop is.
        info: SceneInfo,
    },
}

impl SamplePlan {
    /// The procedural droplet, when the scene is one.
    pub fn droplet(&self) -> Option<&DropletSpec> {
        match &self.scene {
            PlanScene::Droplet(d) => Some(d),
            PlanScene::Camera { .. } => None,
        }
    }

    /// The shape's name: `round`, `tail`, `satellites`, or `camera` for a camera's scene.
    pub fn shape_name(&self) -> &'static str {
        match &self.scene {
            PlanScene::Droplet(d) => d.shape.name(),
            PlanScene::Camera { .. } => "camera",
        }
    }

    /// The procedural droplet's shape (`None` for a camera's scene).
    pub fn shape(&self) -> Option<Shape> {
        self.droplet().map(|d| d.shape)
    }

    /// The pixels whose segmentation label is undefined: a camera scene's nozzle
    /// ([`SharpScene::nozzle_mask`]); none for procedural droplets.
    pub fn dont_care(&self) -> Array2<bool> {
        match &self.scene {
            PlanScene::Camera { scene, .. } => scene.nozzle_mask(),
            PlanScene::Droplet(d) => Array2::from_elem((d.height, d.width), false),
        }
    }

    /// The sharp scene's drop mask (segmentation labels for training): every drop, ligament,
    /// satellite and tail pixel, the bright spot included. A camera scene's bodies at coverage
    /// ≥ ½ ([`SharpScene::mask`]); a procedural droplet rendered as pure shape (background 1,
    /// droplet 0, no spot) and taken below ½.
    ///
    /// # Errors
    /// A procedural droplet that does not render.
    pub fn mask(&self) -> Result<Array2<bool>, SynthError> {
        match &self.scene {
            PlanScene::Camera { scene, .. } => Ok(scene.mask()),
            PlanScene::Droplet(d) => {
                let mut shape = d.clone();
                shape.background = 1.0;
                shape.droplet = 0.0;
                shape.spot = None;
                let img = dgmn_droplet::render_ideal(&shape).map_err(|e| {
                    SynthError::Generate(format!("sample {}: mask: {e}", self.index))
                })?;
                Ok(img.mapv(|v| v < 0.5))
            }
        }
    }
}

/// Plans samples for one configuration (cheap to share between threads).
#[derive(Debug, Clone)]
pub struct Planner {
    config: SynthConfig,
    space: ParamSpace,
    centres_x: Vec<Vec<f64>>,
    droplet: RandomDropletConfig,
    max_kernels: (usize, usize, f64),
    theta_range: [f64; 2],
}

impl Planner {
    /// Validate `config` and encode its centres into the normalised box.
    ///
    /// # Errors
    /// Invalid settings; a centre outside the ranges (names the fit and the
    /// parameter: pass the ranges the fit was made with).
    pub fn new(config: SynthConfig) -> Result<Self, SynthError> {
        config.validate()?;
        let space = ParamSpace::new(config.model, config.ranges)
            .map_err(|e| SynthError::Settings(format!("parameter ranges: {e}")))?;
        let mut centres_x = Vec::with_capacity(config.centres.len());
        for c in &config.centres {
            let x = space.try_encode(&c.params).map_err(|e| {
                SynthError::Settings(format!(
                    "fit {}: {e}; pass the parameter ranges the fit was made with (--ranges)",
                    c.name
                ))
            })?;
            centres_x.push(x);
        }
        let mut droplet = config.droplet.clone();
        droplet.height = config.size;
        droplet.width = config.size;
        droplet.shapes = config.shapes.clone();
        droplet
            .validate()
            .map_err(|e| SynthError::Settings(format!("droplet generator: {e}")))?;
        // The largest kernels and the flight angles any sample can have: decoding is
        // monotone in every coordinate, so the corners of the jitter envelope.
        let half = config.jitter * (BOX_HI - BOX_LO);
        let corner = |side: f64| {
            let mut c = vec![if side > 0.0 { BOX_LO } else { BOX_HI }; space.dim()];
            for x in &centres_x {
                for (c, &v) in c.iter_mut().zip(x) {
                    let moved = (v + side * half).clamp(BOX_LO, BOX_HI);
                    *c = if side > 0.0 {
                        c.max(moved)
                    } else {
                        c.min(moved)
                    };
                }
            }
            space
                .decode(&c)
                .map_err(|e| SynthError::Settings(format!("parameter box: {e}")))
        };
        let (top, bottom) = (corner(1.0)?, corner(-1.0)?);
        let max_kernels = (top.kd, top.gk, top.kv);
        let theta_range = [bottom.theta.min(top.theta), bottom.theta.max(top.theta)];
        Ok(Planner {
            config,
            space,
            centres_x,
            droplet,
            max_kernels,
            theta_range,
        })
    }

    /// The settings.
    pub fn config(&self) -> &SynthConfig {
        &self.config
    }

    /// The parameter space (model and ranges).
    pub fn space(&self) -> &ParamSpace {
        &self.space
    }

    /// The largest `(kd, gk, kv)` any sample of this dataset can have (the
    /// renderers are planned for these, not for the whole ranges, which
    /// keeps the FFT grid as small as the dataset allows).
    pub fn max_kernels(&self) -> (usize, usize, f64) {
        self.max_kernels
    }

    /// The flight angles, degrees, any sample of this dataset can have (the lower and upper
    /// corners of the jitter envelope): the renderers plan each axis of the FFT grid for the
    /// motion kernels of these directions.
    pub fn theta_range(&self) -> [f64; 2] {
        self.theta_range
    }

    /// The plan of sample `index`.
    ///
    /// # Errors
    /// An index outside `0..count`; a droplet or parameter the generators reject.
    pub fn plan(&self, index: u64) -> Result<SamplePlan, SynthError> {
        if index >= self.config.count {
            return Err(SynthError::Settings(format!(
                "index {index} is outside the dataset (count {})",
                self.config.count
            )));
        }
        let s = sample_seed(self.config.seed, index);
        let fit = if self.centres_x.len() == 1 {
            0
        } else {
            stream_rng(s, Stream::Fit).random_range(0..self.centres_x.len())
        };
        let mut x = vec![0.0; self.space.dim()];
        jitter_into(
            &self.centres_x[fit],
            self.config.jitter,
            BOX_LO,
            BOX_HI,
            &mut stream_rng(s, Stream::Jitter),
            &mut x,
        );
        let params = self
            .space
            .decode(&x)
            .map_err(|e| SynthError::Generate(format!("sample {index}: {e}")))?;
        let scene = if let Some(cam) = &self.config.camera {
            let (scene, info) = cam
                .scene(fit, stream_seed(s, Stream::Droplet), self.config.size)
                .map_err(|e| SynthError::Generate(format!("sample {index}: scene: {e}")))?;
            PlanScene::Camera { scene, info }
        } else {
            PlanScene::Droplet(
                if self.config.model.has_motion() {
                    let mut cfg = self.droplet.clone();
                    cfg.angle_deg = (params.theta, params.theta);
                    DropletSpec::random(stream_seed(s, Stream::Droplet), 0, &cfg)
                } else {
                    DropletSpec::random(stream_seed(s, Stream::Droplet), 0, &self.droplet)
                }
                .map_err(|e| SynthError::Generate(format!("sample {index}: droplet: {e}")))?,
            )
        };
        Ok(SamplePlan {
            index,
            sample_seed: s,
            fit,
            x,
            params,
            scene,
            noise_seed: stream_seed(s, Stream::Noise),
        })
    }

    /// The manifest's header line (no newline). Columns:
    ///
    /// `index, seed` (the sample seed), `shape, fit` (index of the centre in
    /// `dataset.toml`), `na, kd, ks, gk, gs, kv, theta` (physical units;
    /// `kv`, `theta` empty for models without motion blur), `noise_seed`,
    /// the droplet geometry `diameter_px, cx, cy, angle_deg` (centre in
    /// pixels, x = column, y = row), `satellites` (count), `tail_length`
    /// (in droplet diameters, empty unless the shape is a tail),
    /// `background, droplet_level` (the ideal's gray levels), `nozzle` (1 when a
    /// camera scene's window reaches the nozzle, 0 when not, empty for procedural
    /// droplets), and the relative paths `sharp, degraded`.
    pub fn manifest_header(&self) -> String {
        [
            "index",
            "seed",
            "shape",
            "fit",
            "na",
            "kd",
            "ks",
            "gk",
            "gs",
            "kv",
            "theta",
            "noise_seed",
            "diameter_px",
            "cx",
            "cy",
            "angle_deg",
            "satellites",
            "tail_length",
            "background",
            "droplet_level",
            "nozzle",
            "sharp",
            "degraded",
        ]
        .join(",")
    }

    /// The manifest row of a sample (no newline), matching [`Planner::manifest_header`].
    pub fn manifest_row(&self, p: &SamplePlan) -> String {
        let q = &p.params;
        let motion = self.config.model.has_motion();
        let opt = |v: f64, on: bool| if on { v.to_string() } else { String::new() };
        let name = file_name(p.index);
        // The scene's columns: procedural droplet or camera scene.
        let (diameter, cx, cy, angle, sats, tail, bg, dk, nozzle) = match &p.scene {
            PlanScene::Droplet(d) => (
                d.diameter,
                d.cx,
                d.cy,
                d.angle_deg,
                d.satellites.len(),
                opt(d.tail_length, d.shape == Shape::Tail),
                d.background,
                d.droplet,
                "",
            ),
            PlanScene::Camera { scene, info } => (
                info.diameter,
                info.cx,
                info.cy,
                info.angle_deg,
                info.satellites,
                String::new(),
                info.background,
                info.background * scene.transmission,
                if info.nozzle { "1" } else { "0" },
            ),
        };
        let mut row = String::with_capacity(256);
        let _ = write!(
            row,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.index,
            p.sample_seed,
            csv_field(p.shape_name()),
            p.fit,
            q.na,
            q.kd,
            q.ks,
            q.gk,
            q.gs,
            opt(q.kv, motion),
            opt(q.theta, motion),
            p.noise_seed,
            diameter,
            cx,
            cy,
            angle,
            sats,
            tail,
            bg,
            dk,
            nozzle,
            format_args!("sharp/{name}"),
            format_args!("degraded/{name}"),
        );
        row
    }
}

/// The file name of sample `index` in `sharp/` and `degraded/`: six digits
/// at least (`000123.png`), more when the index needs them.
pub fn file_name(index: u64) -> String {
    format!("{index:06}.png")
}
