//! The parameter file (`params.toml`): the seven DGMN parameters plus what
//! a render needs to be reproduced — the model, the noise model and the
//! noise seed — and, for the record, the ranges they were fitted in.
//!
//! ```toml
//! na = 0.1            # the DGMN parameters (required, Table 3 units)
//! kd = 31
//! ks = 0.5
//! gk = 21
//! gs = 2.0
//! kv = 10.0           # optional, default 0
//! theta = 0.0         # optional, default 90
//! model = "dgmn"      # optional: m1, m2, m3, dgmn
//! noise_seed = 0      # optional: the seed that rendered the fit's synthetic.png
//!
//! [noise]             # optional: replaces the model's paper noise
//! kind = "poisson_gaussian"
//! a = 1.5e-4
//! b = 2.0e-5
//!
//! [texture]           # optional: the noise's spatial texture (default white)
//! kind = "jpeg"       # or "kernel" (size, taps)
//! table = [8, 6, 5, …]  # the camera's 64 luminance quantisation steps
//!
//! [ranges]            # optional, informational: the ranges of the fit
//! na = [0.02, 0.3]
//! ```
//!
//! A file with only the seven parameters (the format before fits recorded
//! their noise) is read as before. Unknown keys are rejected, naming them.

use crate::error::{DegradeError, Result};
use crate::model::Model;
use crate::noise::NoiseModel;
use crate::params::{DgmnParams, ParamRanges};
use crate::texture::NoiseTexture;
use serde::{Deserialize, Serialize};

/// A parsed parameter file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParamsFile {
    /// The DGMN parameters.
    pub params: DgmnParams,
    /// The model the parameters were fitted for, if recorded.
    pub model: Option<Model>,
    /// The noise model, if recorded (`None` = the model's paper noise).
    pub noise: Option<NoiseModel>,
    /// The noise seed of the recorded render, if any.
    pub noise_seed: Option<u64>,
    /// The ranges of the fit, if recorded.
    pub ranges: Option<ParamRanges>,
    /// The noise's texture, if recorded (`None` = white).
    pub texture: Option<NoiseTexture>,
}

#[derive(Serialize)]
struct Extras<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    model: Option<Model>,
    #[serde(skip_serializing_if = "Option::is_none")]
    noise_seed: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    noise: Option<&'a NoiseModel>,
    #[serde(skip_serializing_if = "Option::is_none")]
    texture: Option<&'a NoiseTexture>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ranges: Option<&'a ParamRanges>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Loose {
    #[serde(default)]
    model: Option<Model>,
    #[serde(default)]
    noise_seed: Option<u64>,
    #[serde(default)]
    noise: Option<NoiseModel>,
    #[serde(default)]
    ranges: Option<ParamRanges>,
    #[serde(default)]
    texture: Option<NoiseTexture>,
}

impl ParamsFile {
    /// Render with the noise the file records: its noise model (`None` leaves the model's
    /// paper noise) and its noise texture (a fit's camera coding or correlation kernel; none
    /// recorded leaves the options' texture). What `dgmn degrade --noise model` and the Python
    /// `degrade(noise="model")` do, so that a fit's `params.toml` reproduces its
    /// `synthetic.png`.
    pub fn apply_recorded_noise(&self, options: &mut crate::RenderOptions) {
        options.noise = self.noise;
        if let Some(t) = &self.texture {
            options.texture = t.clone();
        }
    }

    /// A file holding only `params`.
    pub fn from_params(params: DgmnParams) -> Self {
        Self {
            params,
            ..Self::default()
        }
    }

    /// Parse and validate (the parameters physically, the noise model's σ,
    /// the ranges).
    ///
    /// # Errors
    /// TOML errors naming the key, unknown keys, and what
    /// [`DgmnParams::validate`], [`NoiseModel::validate`] and
    /// [`ParamRanges::validate`] reject.
    pub fn from_toml_str(s: &str) -> Result<Self> {
        let mut table: toml::Table = s
            .parse()
            .map_err(|e: toml::de::Error| DegradeError::Toml(e.to_string()))?;
        let mut extras = toml::Table::new();
        for key in ["model", "noise_seed", "noise", "ranges", "texture"] {
            if let Some(v) = table.remove(key) {
                extras.insert(key.to_string(), v);
            }
        }
        let params = DgmnParams::from_toml_str(&table.to_string())?;
        let loose: Loose = extras
            .try_into()
            .map_err(|e: toml::de::Error| DegradeError::Toml(e.to_string()))?;
        if let Some(n) = &loose.noise {
            n.validate()?;
        }
        if let Some(r) = &loose.ranges {
            r.validate()?;
        }
        if let Some(t) = &loose.texture {
            t.validate()?;
        }
        Ok(Self {
            params,
            model: loose.model,
            noise: loose.noise,
            noise_seed: loose.noise_seed,
            ranges: loose.ranges,
            texture: loose.texture.filter(|t| !t.is_white()),
        })
    }

    /// TOML text that [`ParamsFile::from_toml_str`] reads back exactly.
    pub fn to_toml_string(&self) -> String {
        let mut text = self.params.to_toml_string();
        let extras = Extras {
            model: self.model,
            noise_seed: self.noise_seed,
            noise: self.noise.as_ref(),
            texture: self.texture.as_ref().filter(|t| !t.is_white()),
            ranges: self.ranges.as_ref(),
        };
        if let Ok(t) = toml::to_string(&extras)
            && !t.trim().is_empty()
        {
            text.push_str(&t);
        }
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_parameter_files_still_read() {
        let p = DgmnParams::default();
        let f = ParamsFile::from_toml_str(&p.to_toml_string()).unwrap();
        assert_eq!(f, ParamsFile::from_params(p));
    }

    #[test]
    fn round_trip_with_everything() {
        let f = ParamsFile {
            params: DgmnParams {
                kv: 3.5,
                theta: 12.0,
                ..DgmnParams::default()
            },
            model: Some(Model::Dgmn),
            noise: Some(NoiseModel::PoissonGaussian { a: 1.5e-4, b: 2e-5 }),
            noise_seed: Some(7),
            ranges: Some(ParamRanges::table3()),
            texture: Some(NoiseTexture::Jpeg {
                table: crate::texture::ijg_luma_table(75).to_vec(),
                grid_offset: [3, 1],
                pre_kernel: Vec::new(),
            }),
        };
        let text = f.to_toml_string();
        assert_eq!(ParamsFile::from_toml_str(&text).unwrap(), f, "{text}");
    }

    #[test]
    fn unknown_keys_and_bad_noise_are_named() {
        let base = DgmnParams::default().to_toml_string();
        let e = ParamsFile::from_toml_str(&format!("{base}\nfoo = 1\n")).unwrap_err();
        assert!(e.to_string().contains("foo"), "{e}");
        let e = ParamsFile::from_toml_str(&format!(
            "{base}\n[noise]\nkind = \"poisson_gaussian\"\na = -1.0\nb = 0.0\n"
        ))
        .unwrap_err();
        assert!(e.to_string().contains("poisson_gaussian"), "{e}");
        let e =
            ParamsFile::from_toml_str(&format!("{base}\n[noise]\nkind = \"loud\"\n")).unwrap_err();
        assert!(e.to_string().contains("loud"), "{e}");
    }
}
