//! The camera model (`camera.toml`): the records of a camera's photographs and how scenes are
//! drawn from them.
//!
//! # Drawing a scene ([`CameraModel::scene`])
//!
//! The model is the empirical distribution of its records, smoothed (a *smoothed bootstrap*:
//! every continuous quantity of a drawn record is moved by a Gaussian kernel whose bandwidth is
//! Silverman's rule `1.06 · sd · n^(−1/5)` over the records, so the samples spread as the
//! photographs do and grow more varied as more photographs are given). For scene `i`, from
//! its own seed:
//!
//! 1. **The camera state** is record `k` (chosen by the caller, the dataset planner, which also
//!    jitters `k`'s fitted blur): its backlight (scaled by `exp(h_level · z)`), drop
//!    transmission, spot model (its size scaled by `exp(h_spot_size · z)`, its exponent β by
//!    `exp(h_spot_shape · z)` and its height `level − τ_d` by `exp(h_spot_level · z)`), rim
//!    profile, noise and texture.
//! 2. **The geometry** is record `g` (uniform, independent of `k`): its main drop, scaled by
//!    `exp(h_size · z)` with its axis ratio moved by `exp(h_aspect · z)` at the same area, and
//!    its other bodies (satellites, ligaments) at their places relative to the main drop,
//!    scaled alike; the whole arrangement turned by `h_turn · z` degrees about the main drop.
//! 3. **The window**: the main drop's centre at the image's centre moved by up to ±1/8 of
//!    the side in each direction (uniform), the rule the photographs' crops follow
//!    (`dgmn_droplet::window_around`).
//!
//! The drawn scene holds no photograph pixel: every value is the backlight polynomial times a
//! modelled transmission.

use dgmn_degrade::{Model, NoiseTexture, ParamRanges};
use dgmn_droplet::spot::Ellipse;
use dgmn_droplet::{Body, SharpScene, SpotModel};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::CameraError;
use crate::record::PhotoRecord;

/// The format of `camera.toml` this crate writes and reads.
pub const CAMERA_FORMAT: u32 = 1;

/// p5, median and p95 of a quantity over the records.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// 5th percentile.
    pub p5: f64,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
}

impl Spread {
    /// The spread of `v` (linear interpolation between order statistics); `None` when empty.
    pub fn of(v: &[f64]) -> Option<Spread> {
        let mut v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let x = p * (v.len() - 1) as f64;
            let (i, f) = (x.floor() as usize, x - x.floor());
            if i + 1 < v.len() {
                v[i] * (1.0 - f) + v[i + 1] * f
            } else {
                v[i]
            }
        };
        Some(Spread {
            p5: q(0.05),
            median: q(0.5),
            p95: q(0.95),
        })
    }
}

/// The camera's distributions over its photographs, for people (sampling uses the records).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraSummary {
    /// Photographs.
    pub photos: usize,
    /// Motion length `kv`, px.
    pub kv: Option<Spread>,
    /// Defocus σ `gs`, px.
    pub gs: Option<Spread>,
    /// Airy kernel size `kd`, px.
    pub kd: Option<Spread>,
    /// Noise σ at the backlight level (the sensor's, before a JPEG coding).
    pub noise_sigma: Option<Spread>,
    /// Backlight level at the main drop.
    pub backlight_level: Option<Spread>,
    /// Backlight gradient over 100 px, relative (the first-order coefficients' norm).
    pub backlight_gradient: Option<Spread>,
    /// Drop transmission `τ_d`.
    pub transmission: Option<Spread>,
    /// Main drop diameter, px.
    pub drop_diameter: Option<Spread>,
    /// Main drop axis ratio.
    pub aspect: Option<Spread>,
    /// Main drop orientation, degrees.
    pub orientation_deg: Option<Spread>,
    /// Spot semi-axis over the drop's (mean of both axes).
    pub spot_ratio: Option<Spread>,
    /// Spot level (transmission).
    pub spot_level: Option<Spread>,
    /// Rim peak excess.
    pub rim_peak: Option<Spread>,
    /// Satellites per photograph.
    pub satellites: Option<Spread>,
    /// Ligaments per photograph.
    pub ligaments: Option<Spread>,
    /// Flight direction, degrees.
    pub flight_deg: Option<Spread>,
    /// Photographs with a spot / a rim.
    pub with_spot: usize,
    /// Photographs with a rim ring.
    pub with_rim: usize,
    /// Records with a nozzle (whole frames whose main drop was fitted).
    #[serde(default)]
    pub with_nozzle: usize,
    /// The nozzle's distance behind the main drop, px.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nozzle_distance: Option<Spread>,
}

/// The smoothing bandwidths of [`CameraModel::scene`] (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bandwidths {
    /// Of the log main-drop diameter.
    pub log_size: f64,
    /// Of the log axis ratio.
    pub log_aspect: f64,
    /// Of the arrangement's rotation, degrees.
    pub turn_deg: f64,
    /// Of the log backlight level.
    pub log_level: f64,
    /// Of the log spot size (both semi-axis ratios; 0 in camera models before it).
    #[serde(default)]
    pub log_spot_size: f64,
    /// Of the log spot profile exponent β (0 in camera models before it).
    #[serde(default)]
    pub log_spot_shape: f64,
    /// Of the log spot height `level − τ_d` (0 in camera models before it).
    #[serde(default)]
    pub log_spot_level: f64,
}

impl Bandwidths {
    /// No smoothing: every drawn scene is one of the records' own (the loops' renders).
    pub const NONE: Bandwidths = Bandwidths {
        log_size: 0.0,
        log_aspect: 0.0,
        turn_deg: 0.0,
        log_level: 0.0,
        log_spot_size: 0.0,
        log_spot_shape: 0.0,
        log_spot_level: 0.0,
    };
}

/// A camera model (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// [`CAMERA_FORMAT`].
    pub format: u32,
    /// `"dgmn camera"`.
    pub generator: String,
    /// The version of dgmn that made it.
    pub version: String,
    /// The degradation model of every record.
    pub model: Model,
    /// The hull of the records' ranges (the box the dataset's jitter acts in).
    pub ranges: ParamRanges,
    /// The camera's noise texture (every record's; see [`CameraModel::from_records`]).
    #[serde(default, skip_serializing_if = "NoiseTexture::is_white")]
    pub texture: NoiseTexture,
    /// The smoothing bandwidths.
    pub bandwidths: Bandwidths,
    /// The distributions, for people.
    pub summary: CameraSummary,
    /// The records.
    pub records: Vec<PhotoRecord>,
}

fn silverman(v: &[f64], floor: f64, cap: f64) -> f64 {
    let n = v.len();
    if n < 2 {
        return floor;
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    (1.06 * sd * (n as f64).powf(-0.2)).clamp(floor, cap)
}

fn normal(rng: &mut Pcg64Mcg) -> f64 {
    // Box–Muller with u1 in (0, 1].
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Where a drawn scene's main drop is and what it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SceneInfo {
    /// The record of the geometry.
    pub geometry: usize,
    /// The main drop's centre column.
    pub cx: f64,
    /// The main drop's centre row.
    pub cy: f64,
    /// Its equivalent diameter, px.
    pub diameter: f64,
    /// The direction of its major axis, degrees.
    pub angle_deg: f64,
    /// Satellites and second drops.
    pub satellites: usize,
    /// Ligaments.
    pub ligaments: usize,
    /// The backlight level at the main drop.
    pub background: f32,
    /// Whether the nozzle reaches into the window.
    #[serde(default)]
    pub nozzle: bool,
}

impl CameraModel {
    /// The model of `records` (at least one). Every record must share the degradation model
    /// and the noise texture's coding (one camera codes its images one way,
    /// [`NoiseTexture::same_codec`]); records whose coding differs are refused, naming them.
    /// A JPEG camera's correlation before coding is one sensor's: the model's kernel is the
    /// separable kernel of the records' median neighbour weights
    /// ([`crate::noise_loop::pooled_pre_kernel`]).
    ///
    /// # Errors
    /// No records, an invalid record, records of different models or textures.
    pub fn from_records(records: Vec<PhotoRecord>) -> Result<CameraModel, CameraError> {
        let Some(first) = records.first() else {
            return Err(CameraError::Empty);
        };
        for r in &records {
            r.validate()?;
        }
        let (model, mut texture) = (first.model, first.texture.at_grid_origin());
        let odd: Vec<&str> = records
            .iter()
            .filter(|r| r.model != model || !r.texture.same_codec(&texture))
            .map(|r| r.name.as_str())
            .collect();
        if !odd.is_empty() {
            return Err(CameraError::Mixed(format!(
                "{} of {} photographs have another degradation model or noise texture than {} \
                 ({}): their files are coded differently, so they are not one camera's; build one \
                 model per camera",
                odd.len(),
                records.len(),
                first.name,
                odd.join(", ")
            )));
        }
        if let NoiseTexture::Jpeg { pre_kernel, .. } = &mut texture {
            *pre_kernel = crate::noise_loop::pooled_pre_kernel(&records);
        }
        let ranges = records
            .iter()
            .map(|r| r.ranges)
            .reduce(|a, b| a.hull(&b))
            .unwrap_or_else(ParamRanges::table3);
        let col = |f: &dyn Fn(&PhotoRecord) -> Option<f64>| -> Vec<f64> {
            records.iter().filter_map(f).collect()
        };
        let log_d = col(&|r| Some(r.drop_diameter().ln()));
        let log_asp = col(&|r| Some(r.aspect().ln()));
        let flights = col(&|r| r.flight_deg);
        let log_lvl = col(&|r| Some(f64::from(r.backlight.level).ln()));
        let spots: Vec<(f64, SpotModel)> = records
            .iter()
            .filter_map(|r| r.spot.map(|s| (f64::from(r.transmission), s)))
            .collect();
        let log_spot_size: Vec<f64> = spots
            .iter()
            .map(|(_, s)| (0.5 * (s.ratio_major + s.ratio_minor)).ln())
            .collect();
        let log_spot_shape: Vec<f64> = spots.iter().map(|(_, s)| s.shape.ln()).collect();
        let log_spot_level: Vec<f64> = spots
            .iter()
            .map(|(td, s)| (f64::from(s.level) - td).max(1e-3).ln())
            .collect();
        let bandwidths = Bandwidths {
            log_size: silverman(&log_d, 0.03, 0.3),
            log_aspect: silverman(&log_asp, 0.02, 0.2),
            turn_deg: silverman(&flights, 2.0, 20.0),
            log_level: silverman(&log_lvl, 0.01, 0.2),
            log_spot_size: silverman(&log_spot_size, 0.03, 0.3),
            log_spot_shape: silverman(&log_spot_shape, 0.03, 0.4),
            log_spot_level: silverman(&log_spot_level, 0.02, 0.3),
        };
        let sigma_at = |r: &PhotoRecord| {
            let i = f64::from(r.backlight.level);
            match r.noise {
                dgmn_degrade::NoiseModel::PoissonGaussian { a, b } => (a * i + b).max(0.0).sqrt(),
                dgmn_degrade::NoiseModel::Fixed { sigma } => sigma,
                dgmn_degrade::NoiseModel::IntensityDependent { sigma_max, .. } => sigma_max,
                dgmn_degrade::NoiseModel::None => 0.0,
            }
        };
        let summary = CameraSummary {
            photos: records.len(),
            kv: Spread::of(&col(&|r| Some(r.params.kv))),
            gs: Spread::of(&col(&|r| Some(r.params.gs))),
            kd: Spread::of(&col(&|r| Some(r.params.kd as f64))),
            noise_sigma: Spread::of(&col(&|r| Some(sigma_at(r)))),
            backlight_level: Spread::of(&col(&|r| Some(f64::from(r.backlight.level)))),
            backlight_gradient: Spread::of(&col(&|r| {
                let c = &r.backlight.coefficients;
                (c.len() >= 3).then(|| (c[1] * c[1] + c[2] * c[2]).sqrt())
            })),
            transmission: Spread::of(&col(&|r| Some(f64::from(r.transmission)))),
            drop_diameter: Spread::of(&col(&|r| Some(r.drop_diameter()))),
            aspect: Spread::of(&col(&|r| Some(r.aspect()))),
            orientation_deg: Spread::of(&col(&|r| Some(r.main.angle_deg))),
            spot_ratio: Spread::of(&col(&|r| {
                r.spot.map(|s| 0.5 * (s.ratio_major + s.ratio_minor))
            })),
            spot_level: Spread::of(&col(&|r| r.spot.map(|s| f64::from(s.level)))),
            rim_peak: Spread::of(&col(&|r| {
                r.rim.iter().map(|p| f64::from(p.1)).reduce(f64::max)
            })),
            satellites: Spread::of(&col(&|r| Some(r.satellites() as f64))),
            ligaments: Spread::of(&col(&|r| Some(r.ligaments() as f64))),
            flight_deg: Spread::of(&flights),
            with_spot: records.iter().filter(|r| r.spot.is_some()).count(),
            with_rim: records.iter().filter(|r| !r.rim.is_empty()).count(),
            with_nozzle: records.iter().filter(|r| r.nozzle.is_some()).count(),
            nozzle_distance: Spread::of(&col(&|r| r.nozzle.as_ref().map(|n| n.distance_px))),
        };
        Ok(CameraModel {
            format: CAMERA_FORMAT,
            generator: "dgmn camera".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            model,
            ranges,
            texture,
            bandwidths,
            summary,
            records,
        })
    }

    /// TOML text (`camera.toml`).
    ///
    /// # Errors
    /// Serialisation failures (not expected for a valid model).
    pub fn to_toml(&self) -> Result<String, CameraError> {
        let body = toml::to_string(self).map_err(|e| CameraError::Format(e.to_string()))?;
        Ok(format!(
            "# A camera model made by `dgmn camera` from {} photographs; `dgmn synth --camera DIR` \
             draws training pairs from it.\n{body}",
            self.records.len()
        ))
    }

    /// Parse `camera.toml`; `dir` names it in errors.
    ///
    /// # Errors
    /// A file of another format (saying what to do), malformed TOML, an invalid record.
    pub fn from_toml(text: &str, dir: &str) -> Result<CameraModel, CameraError> {
        let table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| CameraError::Format(format!("{dir}/camera.toml: {e}")))?;
        match table.get("format").and_then(toml::Value::as_integer) {
            Some(f) if f == i64::from(CAMERA_FORMAT) => {}
            Some(f) => {
                return Err(CameraError::Format(format!(
                    "{dir}/camera.toml is of camera-model format {f}, written by dgmn {}; this \
                     dgmn reads format {CAMERA_FORMAT}: rebuild it with `dgmn camera --photos \
                     PHOTOS --out {dir}` (its fits are reused where they are still valid)",
                    table
                        .get("version")
                        .and_then(toml::Value::as_str)
                        .unwrap_or("of unknown version")
                )));
            }
            None => {
                return Err(CameraError::Format(format!(
                    "{dir}/camera.toml has no `format` key: it was not written by `dgmn camera`"
                )));
            }
        }
        let m: CameraModel = table
            .try_into()
            .map_err(|e: toml::de::Error| CameraError::Format(format!("{dir}/camera.toml: {e}")))?;
        if m.records.is_empty() {
            return Err(CameraError::Empty);
        }
        for r in &m.records {
            r.validate()?;
        }
        Ok(m)
    }

    /// Draw the sharp scene of a sample (see the module docs): camera state `state` (a record
    /// index), geometry and window from `seed`, image side `size`.
    ///
    /// # Errors
    /// A state outside the records; a size below 16; an invalid result (not expected).
    pub fn scene(
        &self,
        state: usize,
        seed: u64,
        size: usize,
    ) -> Result<(SharpScene, SceneInfo), CameraError> {
        let rec = self.records.get(state).ok_or_else(|| {
            CameraError::Format(format!(
                "camera state {state} is outside the model's {} records",
                self.records.len()
            ))
        })?;
        if size < 16 {
            return Err(CameraError::Format(format!(
                "image size {size} (at least 16)"
            )));
        }
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let g = rng.random_range(0..self.records.len());
        let geo = &self.records[g];
        let bw = &self.bandwidths;
        let (z_size, z_asp, z_turn, z_lvl) = (
            normal(&mut rng),
            normal(&mut rng),
            normal(&mut rng),
            normal(&mut rng),
        );
        let (ux, uy) = (rng.random::<f64>(), rng.random::<f64>());
        // Drawn after the others, so that models without spot bandwidths draw what they did.
        let (z_ssize, z_sshape, z_slevel) = (normal(&mut rng), normal(&mut rng), normal(&mut rng));
        let spot = rec.spot.map(|s| {
            let td = f64::from(rec.transmission);
            let k = (bw.log_spot_size * z_ssize).exp();
            SpotModel {
                ratio_major: (s.ratio_major * k).clamp(0.01, 0.99),
                ratio_minor: (s.ratio_minor * k).clamp(0.01, 0.99),
                shape: (s.shape * (bw.log_spot_shape * z_sshape).exp()).clamp(0.5, 20.0),
                level: (td + (f64::from(s.level) - td) * (bw.log_spot_level * z_slevel).exp())
                    .clamp(0.0, 20.0) as f32,
                ..s
            }
        });
        let k = (bw.log_size * z_size).exp();
        let asp = (bw.log_aspect * z_asp).exp();
        let turn = bw.turn_deg * z_turn;
        let level = (f64::from(rec.backlight.level) * (bw.log_level * z_lvl).exp()).min(1.0);
        let s = size as f64;
        let (cx, cy) = (
            (s - 1.0) / 2.0 + (ux - 0.5) * s / 4.0,
            (s - 1.0) / 2.0 + (uy - 0.5) * s / 4.0,
        );
        let (sin, cos) = turn.to_radians().sin_cos();
        let place = |x: f64, y: f64| -> (f64, f64) {
            let (x, y) = (x * k, y * k);
            (cx + x * cos - y * sin, cy + x * sin + y * cos)
        };
        let m = geo.main;
        let (a, b) = (m.a * k * asp.sqrt(), m.b * k / asp.sqrt());
        let main = Ellipse {
            cx,
            cy,
            a: a.max(b),
            b: b.min(a),
            angle_deg: m.angle_deg + turn + if b > a { 90.0 } else { 0.0 },
        };
        let mut bodies = vec![Body::Ellipse {
            ellipse: main,
            spot: geo.main_spot,
        }];
        for o in &geo.others {
            bodies.push(match o {
                Body::Ellipse { ellipse, spot } => {
                    let (x, y) = place(ellipse.cx, ellipse.cy);
                    Body::Ellipse {
                        ellipse: Ellipse {
                            cx: x,
                            cy: y,
                            a: ellipse.a * k,
                            b: ellipse.b * k,
                            angle_deg: ellipse.angle_deg + turn,
                        },
                        spot: *spot,
                    }
                }
                Body::Chain { points } => Body::Chain {
                    points: points
                        .iter()
                        .map(|p| {
                            let (x, y) = place(p.0, p.1);
                            (x, y, p.2 * k)
                        })
                        .collect(),
                },
            });
        }
        let backlight = dgmn_droplet::BacklightSpec {
            level: level as f32,
            origin: (cx, cy),
            ..rec.backlight.clone()
        };
        // The geometry's nozzle, where its profile reaches into the window. Its distance is
        // the frame's timing, not the drop's size (not scaled), and it is fixed to the camera:
        // the arrangement's turn is the flight's, not the nozzle's (not turned).
        let nozzle = geo
            .nozzle
            .as_ref()
            .map(|n| n.placed(cx, cy, 0.0))
            .filter(|n| {
                let (sn, cn) = n.normal_deg.to_radians().sin_cos();
                let reach = n.profile.last().map_or(0.0, |p| f64::from(p.0));
                let corner = [
                    (0.0, 0.0),
                    (s - 1.0, 0.0),
                    (0.0, s - 1.0),
                    (s - 1.0, s - 1.0),
                ]
                .iter()
                .map(|&(x, y)| (x - n.x) * cn + (y - n.y) * sn)
                .fold(f64::INFINITY, f64::min);
                corner < reach
            });
        let scene = SharpScene {
            height: size,
            width: size,
            backlight,
            transmission: rec.transmission,
            bodies,
            spot,
            rim: rec.rim.clone(),
            inner_rim: rec.inner_rim.clone(),
            nozzle,
        };
        scene
            .validate()
            .map_err(|e| CameraError::Format(format!("drawn scene: {e}")))?;
        let info = SceneInfo {
            geometry: g,
            cx,
            cy,
            diameter: 2.0 * main.mean_radius(),
            angle_deg: main.angle_deg,
            satellites: geo.satellites(),
            ligaments: geo.ligaments(),
            background: level as f32,
            nozzle: scene.nozzle.is_some(),
        };
        Ok((scene, info))
    }
}
