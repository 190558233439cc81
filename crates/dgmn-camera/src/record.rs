//! What one fitted photograph tells of its camera: a [`PhotoRecord`].
//!
//! A record is made from a fit's outputs ([`PhotoRecord::from_fit`]): its ideal image (the
//! sharp scene `B · τ`, painted from models only), its `params.toml` (the fitted blur, the
//! sensor noise, the noise texture, the ranges) and its `report.json` (the window in the
//! photograph, the frame's flight direction, the drop transmission, the spot model, the rim
//! profile). The ideal is segmented again (a clean image: Otsu separates it exactly) and the
//! mask described by bodies (`dgmn_droplet::describe_mask`): the largest drop body away from
//! the window's border is the main drop, and every other body is kept relative to it. The
//! backlight is the ideal's own polynomial field, re-expressed about the main drop's centre.

use dgmn_degrade::{DgmnParams, Model, NoiseModel, NoiseTexture, ParamRanges, ParamsFile};
use dgmn_droplet::spot::Ellipse;
use dgmn_droplet::{
    Backlight, BacklightSpec, Body, RimMode, SegmentOptions, SpotMode, SpotModel, describe_mask,
    ideal_from_real,
};
use ndarray::Array2;
use serde::{Deserialize, Serialize};

use crate::CameraError;

/// One photograph's camera state and scene (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhotoRecord {
    /// The photograph (as named to the fit).
    pub name: String,
    /// Its source, for splits that keep one source's crops together (the file's stem for a
    /// whole frame).
    pub group: String,
    /// The photograph's size `[width, height]`.
    pub photo_size: [usize; 2],
    /// The fitted window `[x0, y0, width, height]`.
    pub roi: [usize; 4],
    /// The fitted blur.
    pub params: DgmnParams,
    /// The model the blur was fitted for.
    pub model: Model,
    /// The ranges of the fit.
    pub ranges: ParamRanges,
    /// The sensor noise (before a JPEG coding, when the texture is one).
    pub noise: NoiseModel,
    /// The noise texture.
    #[serde(default, skip_serializing_if = "NoiseTexture::is_white")]
    pub texture: NoiseTexture,
    /// The backlight about the main drop's centre (origin `(0, 0)`).
    pub backlight: BacklightSpec,
    /// The drops' transmission `τ_d`.
    pub transmission: f32,
    /// The bright spot, if the photograph shows one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spot: Option<SpotModel>,
    /// The rim ring's profile (empty when it shows none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rim: Vec<(f32, f32)>,
    /// The inner rim's profile (`dgmn_droplet::SharpScene::inner_rim`; empty: none, as in
    /// records made before [`crate::rim_loop`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inner_rim: Vec<(f32, f32)>,
    /// The flight direction, degrees, when the frame told it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flight_deg: Option<f64>,
    /// The main drop, centred at `(0, 0)`.
    pub main: Ellipse,
    /// Whether the main drop shows the spot.
    pub main_spot: bool,
    /// The other bodies (satellites, second drops, ligaments), in pixels relative to the main
    /// drop's centre.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub others: Vec<Body>,
    /// How the spot was closed in loop on renders of this record
    /// ([`crate::spot_loop::calibrate_spot`]); absent when it was not (no spot, a fit report
    /// of an older version, or a record made before the loop existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spot_calibration: Option<crate::spot_loop::SpotCalibration>,
    /// How the drops' transmission was closed in loop on renders of this record
    /// ([`crate::core_loop::calibrate_transmission`]); absent when it was not (a drop without
    /// an interior, a fit report of an older version).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transmission_calibration: Option<crate::core_loop::TransmissionCalibration>,
    /// How the profile across the outline was closed in loop
    /// ([`crate::rim_loop::calibrate_rim`]); absent when it was not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rim_calibration: Option<crate::rim_loop::RimCalibration>,
    /// How the noise's texture was closed in loop
    /// ([`crate::noise_loop::calibrate_texture`]); absent when it was not (a texture that is
    /// not JPEG coding, a fit report of an older version).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture_calibration: Option<crate::noise_loop::TextureCalibration>,
    /// How the noise in the drop's dark interior was closed in loop
    /// ([`crate::dark_loop::calibrate_dark_noise`]); absent when it was not (noise that is not
    /// Poisson–Gaussian, a photograph without an interior bin, a record of an older version).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dark_noise_calibration: Option<crate::dark_loop::DarkNoiseCalibration>,
    /// The nozzle behind the main drop, its distance from the main drop's centre
    /// (`dgmn_droplet::nozzle`); absent when the photograph is not a whole frame whose main
    /// drop was fitted, or when the frame showed no straight nozzle boundary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nozzle: Option<dgmn_droplet::NozzleEdge>,
}

impl PhotoRecord {
    /// The main drop's equivalent diameter `2 √(a b)`, px.
    pub fn drop_diameter(&self) -> f64 {
        2.0 * self.main.mean_radius()
    }

    /// The main drop's axis ratio `a / b`.
    pub fn aspect(&self) -> f64 {
        self.main.a / self.main.b.max(1e-9)
    }

    /// Satellites and second drops (ellipses other than the main drop).
    pub fn satellites(&self) -> usize {
        self.others
            .iter()
            .filter(|b| matches!(b, Body::Ellipse { .. }))
            .count()
    }

    /// Ligaments and necks.
    pub fn ligaments(&self) -> usize {
        self.others
            .iter()
            .filter(|b| matches!(b, Body::Chain { .. }))
            .count()
    }

    /// Check what a record must hold.
    ///
    /// # Errors
    /// Invalid parameters, noise, texture, backlight, spot; a transmission outside `[0, 1]`.
    pub fn validate(&self) -> Result<(), CameraError> {
        let bad = |what: &str, e: String| CameraError::Record {
            name: self.name.clone(),
            reason: format!("{what}: {e}"),
        };
        self.params
            .validate()
            .map_err(|e| bad("parameters", e.to_string()))?;
        self.ranges
            .validate()
            .map_err(|e| bad("ranges", e.to_string()))?;
        self.noise
            .validate()
            .map_err(|e| bad("noise", e.to_string()))?;
        self.texture
            .validate()
            .map_err(|e| bad("texture", e.to_string()))?;
        self.backlight
            .validate()
            .map_err(|e| bad("backlight", e.to_string()))?;
        if let Some(s) = &self.spot {
            s.validate().map_err(|e| bad("spot", e.to_string()))?;
        }
        if !(self.transmission.is_finite() && (0.0..=1.0).contains(&self.transmission)) {
            return Err(bad("transmission", format!("{}", self.transmission)));
        }
        if !(self.main.a > 0.0 && self.main.b > 0.0 && self.main.a.is_finite()) {
            return Err(bad("main drop", format!("{:?}", self.main)));
        }
        if let Some(n) = &self.nozzle {
            n.validate().map_err(|e| bad("nozzle", e.to_string()))?;
        }
        Ok(())
    }

    /// The record of a fit from its outputs: `ideal` (the fit's `ideal.png`), the text of its
    /// `params.toml` and of its `report.json`; `name` and `group` name the photograph and its
    /// source.
    ///
    /// # Errors
    /// Unreadable parameter or report text, an ideal in which no drop away from the window's
    /// border can be found, a parameter file without a noise model (a fit of the camera always
    /// records one; a hand-written file needs `[noise]`).
    pub fn from_fit(
        name: &str,
        group: &str,
        ideal: &Array2<f32>,
        params_toml: &str,
        report_json: &str,
    ) -> Result<PhotoRecord, CameraError> {
        let err = |reason: String| CameraError::Record {
            name: name.to_string(),
            reason,
        };
        let pf =
            ParamsFile::from_toml_str(params_toml).map_err(|e| err(format!("params.toml: {e}")))?;
        let report: serde_json::Value =
            serde_json::from_str(report_json).map_err(|e| err(format!("report.json: {e}")))?;
        let (h, w) = ideal.dim();
        let get_usizes = |v: &serde_json::Value| -> Option<Vec<usize>> {
            v.as_array()?
                .iter()
                .map(|x| x.as_u64().map(|u| u as usize))
                .collect()
        };
        let roi = get_usizes(&report["roi"])
            .and_then(|v| <[usize; 4]>::try_from(v).ok())
            .unwrap_or([0, 0, w, h]);
        let photo_size = get_usizes(&report["photo_size"])
            .and_then(|v| <[usize; 2]>::try_from(v).ok())
            .unwrap_or([w, h]);
        let flight_deg = report["frame"]["flight_deg"].as_f64();
        // The nozzle is measured from the frame's main drop: kept when that drop was fitted.
        let frame = &report["frame"];
        let main_object = frame["objects"]
            .as_array()
            .and_then(|v| v.iter().find(|o| o["kind"] == "main_drop"));
        let nozzle: Option<(dgmn_droplet::NozzleEdge, f64, f64)> = main_object
            .filter(|o| o["number"].as_u64().is_some() && o["number"] == frame["fitted"])
            .and_then(|o| {
                let n: dgmn_droplet::NozzleEdge =
                    serde_json::from_value::<Option<_>>(frame["nozzle"].clone()).ok()??;
                Some((n, o["cx"].as_f64()?, o["cy"].as_f64()?))
            });
        let spot: Option<SpotModel> =
            serde_json::from_value(report["scene"]["spot"]["model"]["model"].clone()).ok();
        let rim: Vec<(f32, f32)> =
            serde_json::from_value(report["scene"]["rim"]["profile"].clone()).unwrap_or_default();
        let noise = pf.noise.ok_or_else(|| {
            err(
                "params.toml records no noise model (a fit of the camera records its measured \
                 noise; add a [noise] table to a hand-written file)"
                    .into(),
            )
        })?;
        // Segment the clean ideal: its backlight, its mask.
        let opts = SegmentOptions {
            smooth_sigma: 0.0,
            backlight: Backlight::Polynomial { degree: 2 },
            spot: SpotMode::None,
            rim: RimMode::None,
            droplet_quantile: 0.5,
            ..SegmentOptions::default()
        };
        let seg = ideal_from_real(ideal, &opts).map_err(|e| err(format!("ideal.png: {e}")))?;
        let transmission = report["scene"]["transmission"]
            .as_f64()
            .map_or(seg.transmission, |t| t as f32);
        // Spot pixels: above a quarter of the way from τ_d to the spot's level.
        let spot_px = spot.map(|m| {
            let t = transmission + 0.25 * (m.level - transmission);
            ndarray::Zip::from(ideal)
                .and(&seg.backlight.field)
                .and(&seg.mask)
                .map_collect(|&v, &b, &m| m && v / b.max(1e-6) > t.min(0.999 / b.max(1e-6)))
        });
        let found = describe_mask(&seg.mask, 30, spot_px.as_ref());
        let main_i = found
            .iter()
            .position(|f| !f.touches_border && matches!(f.body, Body::Ellipse { .. }))
            .ok_or_else(|| err("no drop body away from the window's border in ideal.png".into()))?;
        let Body::Ellipse {
            ellipse: main_abs,
            spot: main_spot,
        } = found[main_i].body.clone()
        else {
            unreachable!("an ellipse was found")
        };
        let (ox, oy) = (main_abs.cx, main_abs.cy);
        // Re-expressed about the ideal's main-drop centre (in the frame's pixels).
        let nozzle = nozzle.map(|(n, fx, fy)| {
            let (s, c) = n.normal_deg.to_radians().sin_cos();
            let (dx, dy) = (ox + roi[0] as f64 - fx, oy + roi[1] as f64 - fy);
            dgmn_droplet::NozzleEdge {
                distance_px: (n.distance_px + dx * c + dy * s).max(0.0),
                ..n
            }
        });
        let others: Vec<Body> = found
            .iter()
            .enumerate()
            .filter(|(i, f)| *i != main_i && !f.touches_border)
            .map(|(_, f)| match &f.body {
                Body::Ellipse { ellipse, spot } => Body::Ellipse {
                    ellipse: Ellipse {
                        cx: ellipse.cx - ox,
                        cy: ellipse.cy - oy,
                        ..*ellipse
                    },
                    spot: *spot,
                },
                Body::Chain { points } => Body::Chain {
                    points: points.iter().map(|p| (p.0 - ox, p.1 - oy, p.2)).collect(),
                },
            })
            .collect();
        let backlight =
            BacklightSpec::from_field(&seg.backlight.field, (ox, oy), seg.backlight.degree)
                .map_err(|e| err(format!("backlight: {e}")))?;
        let backlight = BacklightSpec {
            origin: (0.0, 0.0),
            ..backlight
        };
        let record = PhotoRecord {
            name: name.to_string(),
            group: group.to_string(),
            photo_size,
            roi,
            params: pf.params,
            model: pf.model.unwrap_or(Model::Dgmn),
            ranges: pf.ranges.unwrap_or_else(ParamRanges::table3),
            noise,
            texture: pf.texture.unwrap_or_default(),
            backlight,
            transmission,
            spot,
            rim,
            flight_deg,
            main: Ellipse {
                cx: 0.0,
                cy: 0.0,
                ..main_abs
            },
            main_spot,
            others,
            spot_calibration: None,
            transmission_calibration: None,
            rim_calibration: None,
            texture_calibration: None,
            dark_noise_calibration: None,
            inner_rim: Vec::new(),
            nozzle,
        };
        record.validate()?;
        let mut record = record;
        // The noise's texture first: the scene's loops measure renders with the camera's noise.
        let noise: Option<dgmn_measure::BackgroundNoise> =
            serde_json::from_value(report["scene"]["noise"].clone()).ok();
        if let Some(n) = &noise {
            record.texture_calibration = crate::noise_loop::calibrate_texture(
                &mut record,
                &crate::noise_loop::NoiseTarget::of(n),
            )?;
        }
        // The interior next: the spot loop scales the spot on `level − τ_d`.
        let core: Option<dgmn_droplet::CoreLevel> =
            serde_json::from_value(report["scene"]["core"].clone()).ok();
        if let Some(c) = core {
            record.transmission_calibration =
                crate::core_loop::calibrate_transmission(&mut record, &c)?;
        }
        // The noise in that interior, at the interior's calibrated level, the background's held.
        let nlf: Option<dgmn_measure::NoiseEstimate> =
            serde_json::from_value(report["camera"]["noise"].clone()).ok();
        if let (Some(n), Some(nlf)) = (&noise, nlf) {
            record.dark_noise_calibration = crate::dark_loop::calibrate_dark_noise(
                &mut record,
                &nlf,
                &crate::noise_loop::NoiseTarget::of(n),
            )?;
        }
        // Then the outline: its inner rim and the rim ring near it.
        let edge: Option<dgmn_droplet::EdgeProfile> =
            serde_json::from_value(report["scene"]["edge"].clone()).ok();
        if let Some(e) = edge {
            record.rim_calibration = crate::rim_loop::calibrate_rim(&mut record, &e)?;
        }
        let bright: Option<dgmn_droplet::spot::BrightCounts> =
            serde_json::from_value(report["scene"]["spot"]["model"]["bright"].clone()).ok();
        if let Some(b) = bright {
            record.spot_calibration = crate::spot_loop::calibrate_spot(&mut record, &b)?;
        }
        Ok(record)
    }
}
