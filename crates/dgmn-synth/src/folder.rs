//! Degrading a folder of sharp images (public image sets such as DIV2K):
//! the paper's second use of the model, planned like the synthetic
//! datasets so that any sample can be regenerated from `(seed, i)`.
//!
//! With `n` source images (in the order of `dgmn_io::list_images`), sample
//! `i` of a folder dataset is
//!
//! 1. **source**: image `i mod n` (every image is used equally, in order);
//! 2. **crop**: a `size × size` window of it: [`CropMode::Random`] draws its
//!    top-left corner uniformly over the image (stream `Crop` of the sample
//!    seed), [`CropMode::Center`] takes the centred window
//!    `((rows − size) / 2, (cols − size) / 2)`;
//! 3. **parameters and noise**: exactly those of sample `i` of a synthetic
//!    dataset with the same settings ([`Planner::plan`]: the fit, the jitter
//!    in the normalised box, the noise seed), so the two kinds of dataset
//!    share one degradation distribution.
//!
//! Gray images are degraded as one plane; with per-channel degradation
//! ([`FolderGenerator::generate`] on `C` planes) channel `c` gets the same
//! blur and the noise seed [`channel_noise_seed`]`(noise_seed, c)`.
//! Sources smaller than `size` are rejected by [`FolderPlanner::new`],
//! naming the image. No file I/O here: the caller lists and decodes the
//! images (`dgmn_io::list_images`, `dgmn_io::image_size`,
//! `dgmn_io::read_gray` / `read_planes`).

use std::fmt;
use std::str::FromStr;

use dgmn_degrade::{DgmnParams, Model, NoiseModel};
use ndarray::{Array2, Array3, ArrayView3, Axis, Slice};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::SynthError;
use crate::config::SynthConfig;
use crate::manifest::csv_field;
use crate::plan::{Planner, file_name};
use crate::render::SampleRenderer;
use crate::seed::{Stream, splitmix64, stream_rng};

/// Which window of a source image a sample crops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CropMode {
    /// A window drawn uniformly per sample (seeded).
    #[default]
    Random,
    /// The centred window.
    Center,
}

impl FromStr for CropMode {
    type Err = SynthError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "random" => Ok(CropMode::Random),
            "center" | "centre" => Ok(CropMode::Center),
            other => Err(SynthError::Settings(format!(
                "unknown crop {other:?} (expected random or center)"
            ))),
        }
    }
}

impl fmt::Display for CropMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            CropMode::Random => "random",
            CropMode::Center => "center",
        })
    }
}

/// One sharp source image: its name (path relative to the folder) and size.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SourceImage {
    /// Path relative to the source folder (`/`-separated on every system).
    pub name: String,
    /// Height in pixels.
    pub rows: usize,
    /// Width in pixels.
    pub cols: usize,
}

/// Everything about one sample of a folder dataset, before rendering.
#[derive(Debug, Clone, PartialEq)]
pub struct FolderPlan {
    /// The sample's index.
    pub index: u64,
    /// `sample_seed(seed, index)`.
    pub sample_seed: u64,
    /// Which centre (fit) the parameters were drawn around.
    pub fit: usize,
    /// The parameters, physical units.
    pub params: DgmnParams,
    /// The seed of the degradation's noise (channel 0).
    pub noise_seed: u64,
    /// Index of the source image in [`FolderPlanner::sources`].
    pub source: usize,
    /// Top row of the crop window.
    pub top: usize,
    /// Left column of the crop window.
    pub left: usize,
}

/// The noise seed of channel `channel` of a sample whose noise seed is
/// `noise_seed`: `noise_seed` itself for channel 0 (so a one-plane image is
/// degraded exactly as in gray mode), `splitmix64(noise_seed XOR c)` for
/// channel `c ≥ 1`.
pub fn channel_noise_seed(noise_seed: u64, channel: usize) -> u64 {
    if channel == 0 {
        noise_seed
    } else {
        splitmix64(noise_seed ^ channel as u64)
    }
}

/// Plans the samples of a folder dataset (cheap to share between threads).
#[derive(Debug, Clone)]
pub struct FolderPlanner {
    planner: Planner,
    sources: Vec<SourceImage>,
    crop: CropMode,
}

impl FolderPlanner {
    /// Validate the settings and the sources (at least one, each at least
    /// `size` pixels in both directions).
    ///
    /// # Errors
    /// What [`Planner::new`] rejects; no sources; a source smaller than the
    /// crop (named).
    pub fn new(
        config: SynthConfig,
        sources: Vec<SourceImage>,
        crop: CropMode,
    ) -> Result<Self, SynthError> {
        let planner = Planner::new(config)?;
        let size = planner.config().size;
        if sources.is_empty() {
            return Err(SynthError::Settings(
                "no sharp images found (PNG, TIFF or JPEG files)".into(),
            ));
        }
        if let Some(s) = sources.iter().find(|s| s.rows < size || s.cols < size) {
            return Err(SynthError::Settings(format!(
                "sharp image {} is {}×{} pixels, smaller than the {size}×{size} crop \
                 (choose a smaller --size or remove the image)",
                s.name, s.rows, s.cols
            )));
        }
        Ok(FolderPlanner {
            planner,
            sources,
            crop,
        })
    }

    /// The settings (`shapes` and `droplet` are not used by folder datasets).
    pub fn config(&self) -> &SynthConfig {
        self.planner.config()
    }

    /// The source images, in sample order.
    pub fn sources(&self) -> &[SourceImage] {
        &self.sources
    }

    /// The crop mode.
    pub fn crop(&self) -> CropMode {
        self.crop
    }

    /// The largest kernels any sample can have (see [`Planner::max_kernels`]).
    pub fn max_kernels(&self) -> (usize, usize, f64) {
        self.planner.max_kernels()
    }

    /// The flight angles any sample can have ([`Planner::theta_range`]).
    pub fn theta_range(&self) -> [f64; 2] {
        self.planner.theta_range()
    }

    /// The plan of sample `index`.
    ///
    /// # Errors
    /// An index outside `0..count`; parameters the decoder rejects.
    pub fn plan(&self, index: u64) -> Result<FolderPlan, SynthError> {
        let p = self.planner.plan(index)?;
        let n = self.sources.len() as u64;
        let source = (index % n) as usize;
        let src = &self.sources[source];
        let size = self.config().size;
        let (top, left) = match self.crop {
            CropMode::Center => ((src.rows - size) / 2, (src.cols - size) / 2),
            CropMode::Random => {
                let mut rng = stream_rng(p.sample_seed, Stream::Crop);
                let top = rng.random_range(0..=src.rows - size);
                let left = rng.random_range(0..=src.cols - size);
                (top, left)
            }
        };
        Ok(FolderPlan {
            index,
            sample_seed: p.sample_seed,
            fit: p.fit,
            params: p.params,
            noise_seed: p.noise_seed,
            source,
            top,
            left,
        })
    }

    /// The manifest's header line (no newline): `index, seed, source`
    /// (the image's path relative to the folder), `top, left` (the crop's
    /// corner; its size is the dataset's `size`), `fit`, the parameters
    /// `na, kd, ks, gk, gs, kv, theta` (`kv`, `theta` empty without motion
    /// blur), `noise_seed` and the relative paths `sharp, degraded`.
    pub fn manifest_header(&self) -> String {
        [
            "index",
            "seed",
            "source",
            "top",
            "left",
            "fit",
            "na",
            "kd",
            "ks",
            "gk",
            "gs",
            "kv",
            "theta",
            "noise_seed",
            "sharp",
            "degraded",
        ]
        .join(",")
    }

    /// The manifest row of a sample (no newline), matching [`FolderPlanner::manifest_header`].
    pub fn manifest_row(&self, p: &FolderPlan) -> String {
        let q = &p.params;
        let motion = self.config().model.has_motion();
        let opt = |v: f64| if motion { v.to_string() } else { String::new() };
        let name = file_name(p.index);
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},sharp/{name},degraded/{name}",
            p.index,
            p.sample_seed,
            csv_field(&self.sources[p.source].name),
            p.top,
            p.left,
            p.fit,
            q.na,
            q.kd,
            q.ks,
            q.gk,
            q.gs,
            opt(q.kv),
            opt(q.theta),
            p.noise_seed,
        )
    }
}

/// The `n × n` window at `(top, left)` of every plane of `image`.
fn window(image: ArrayView3<'_, f32>, top: usize, left: usize, n: usize) -> ArrayView3<'_, f32> {
    image
        .slice_axis_move(Axis(1), Slice::from(top..top + n))
        .slice_axis_move(Axis(2), Slice::from(left..left + n))
}

/// One worker's renderer for a folder dataset: make one per thread.
#[derive(Debug)]
pub struct FolderGenerator {
    renderer: SampleRenderer,
    model: Model,
    noise: Vec<Option<NoiseModel>>,
    size: usize,
    buf: Array2<f32>,
}

impl FolderGenerator {
    /// Plans for `planner`'s crop size and largest kernels.
    ///
    /// # Errors
    /// Invalid render options or kernel sizes.
    pub fn new(planner: &FolderPlanner) -> Result<Self, SynthError> {
        let c = planner.config();
        let renderer = SampleRenderer::for_planner(&planner.planner)?;
        Ok(FolderGenerator {
            renderer,
            model: c.model,
            noise: c.centres.iter().map(|c| c.noise).collect(),
            size: c.size,
            buf: Array2::zeros((c.size, c.size)),
        })
    }

    /// Crop `image` (the decoded source of `plan`, `C × rows × cols`: one
    /// plane for gray, three for per-channel colour) and degrade every
    /// plane; returns `(sharp, degraded)`, each `C × size × size`.
    ///
    /// # Errors
    /// An image whose size is not the one the plan was made for (the
    /// folder changed since it was listed), non-finite pixels, renderer
    /// failures.
    pub fn generate(
        &mut self,
        planner: &FolderPlanner,
        plan: &FolderPlan,
        image: ArrayView3<'_, f32>,
    ) -> Result<(Array3<f32>, Array3<f32>), SynthError> {
        let src = &planner.sources()[plan.source];
        let (c, rows, cols) = image.dim();
        if (rows, cols) != (src.rows, src.cols) || c == 0 {
            return Err(SynthError::Generate(format!(
                "sample {}: sharp image {} is now {rows}×{cols} with {c} channel(s), \
                 it was listed as {}×{} (did the folder change?)",
                plan.index, src.name, src.rows, src.cols
            )));
        }
        let n = self.size;
        let sharp = window(image, plan.top, plan.left, n).to_owned();
        let mut degraded = Array3::zeros((c, n, n));
        for ch in 0..c {
            self.renderer
                .render_with_noise(
                    sharp.index_axis(Axis(0), ch),
                    &plan.params,
                    self.model,
                    self.noise.get(plan.fit).copied().flatten(),
                    channel_noise_seed(plan.noise_seed, ch),
                    &mut self.buf,
                )
                .map_err(|e| {
                    SynthError::Generate(format!("sample {} ({}): {e}", plan.index, src.name))
                })?;
            degraded.index_axis_mut(Axis(0), ch).assign(&self.buf);
        }
        Ok((sharp, degraded))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Centre;

    fn planner(count: u64, size: usize, crop: CropMode) -> FolderPlanner {
        let mut cfg = SynthConfig::new(vec![Centre::new("p", DgmnParams::default())]);
        cfg.count = count;
        cfg.size = size;
        let sources = vec![
            SourceImage {
                name: "a.png".into(),
                rows: 40,
                cols: 50,
            },
            SourceImage {
                name: "dir/b,c.jpg".into(),
                rows: 32,
                cols: 32,
            },
        ];
        FolderPlanner::new(cfg, sources, crop).unwrap()
    }

    #[test]
    fn crops_stay_inside_cycle_sources_and_follow_the_seed() {
        let p = planner(200, 32, CropMode::Random);
        let mut corners = std::collections::HashSet::new();
        for i in 0..200 {
            let a = p.plan(i).unwrap();
            assert_eq!(a, p.plan(i).unwrap());
            assert_eq!(a.source, (i % 2) as usize);
            let src = &p.sources()[a.source];
            assert!(a.top + 32 <= src.rows && a.left + 32 <= src.cols);
            if a.source == 0 {
                corners.insert((a.top, a.left));
            } else {
                assert_eq!((a.top, a.left), (0, 0));
            }
        }
        assert!(
            corners.len() > 40,
            "only {} distinct windows",
            corners.len()
        );
        let c = planner(4, 32, CropMode::Center);
        assert_eq!((c.plan(0).unwrap().top, c.plan(0).unwrap().left), (4, 9));
        // The degradation of sample i is that of the synthetic sample i.
        let synth = Planner::new(c.config().clone()).unwrap().plan(3).unwrap();
        let f = c.plan(3).unwrap();
        assert_eq!(
            (f.params, f.noise_seed, f.fit),
            (synth.params, synth.noise_seed, synth.fit)
        );
        assert!(p.plan(200).is_err());
    }

    #[test]
    fn rejects_small_or_missing_sources_and_quotes_names() {
        let mut cfg = SynthConfig::new(vec![Centre::new("p", DgmnParams::default())]);
        cfg.size = 64;
        let small = vec![SourceImage {
            name: "tiny.png".into(),
            rows: 63,
            cols: 100,
        }];
        let e = FolderPlanner::new(cfg.clone(), small, CropMode::Random)
            .unwrap_err()
            .to_string();
        assert!(e.contains("tiny.png") && e.contains("63×100"), "{e}");
        assert!(FolderPlanner::new(cfg, vec![], CropMode::Center).is_err());
        let p = planner(3, 32, CropMode::Center);
        let row = p.manifest_row(&p.plan(1).unwrap());
        assert!(row.contains(",\"dir/b,c.jpg\","), "{row}");
        assert!(
            row.ends_with("sharp/000001.png,degraded/000001.png"),
            "{row}"
        );
        assert_eq!(
            p.manifest_header().split(',').count(),
            row.replace("\"dir/b,c.jpg\"", "x").split(',').count()
        );
        assert_eq!("centre".parse::<CropMode>().unwrap(), CropMode::Center);
        assert!("middle".parse::<CropMode>().is_err());
    }

    #[test]
    fn generate_crops_and_degrades_every_channel() {
        let p = planner(2, 32, CropMode::Random);
        let mut g = FolderGenerator::new(&p).unwrap();
        let img = Array3::from_shape_fn((3, 40, 50), |(c, r, col)| {
            0.2 + 0.6 * (((r / 8 + col / 8 + c) % 2) as f32)
        });
        let plan = p.plan(0).unwrap();
        let (sharp, deg) = g.generate(&p, &plan, img.view()).unwrap();
        assert_eq!(sharp.dim(), (3, 32, 32));
        assert_eq!(sharp, window(img.view(), plan.top, plan.left, 32));
        assert!(deg.iter().all(|v| (0.0..=1.0).contains(v)));
        // Channel 0 of a colour sample equals the same plane degraded alone.
        let one = img.slice_axis(Axis(0), Slice::from(0..1));
        let (_, deg0) = g.generate(&p, &plan, one).unwrap();
        assert_eq!(deg0.index_axis(Axis(0), 0), deg.index_axis(Axis(0), 0));
        assert_ne!(deg.index_axis(Axis(0), 1), deg.index_axis(Axis(0), 2));
        // The wrong image for the plan is refused with a message.
        let e = g
            .generate(&p, &plan, Array3::zeros((1, 33, 50)).view())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.png") && e.contains("did the folder change"),
            "{e}"
        );
    }
}
