//! The four degradation models of the paper's ablation (Table 5).

use crate::error::DegradeError;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// A degradation model.
///
/// | model | diffraction + Gaussian mixture | motion blur | noise |
/// |---|---|---|---|
/// | `M1` (BDDF) | yes | no | fixed σ |
/// | `M2` | yes | yes | fixed σ |
/// | `M3` | yes | no | intensity-dependent (eq. 1) |
/// | `Dgmn` (M4) | yes | yes | intensity-dependent (eq. 1) |
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// BDDF: diffraction + Gaussian mixture + fixed-σ Gaussian noise.
    M1,
    /// M1 + motion blur.
    M2,
    /// M1 with intensity-dependent noise.
    M3,
    /// The full DGMN model (M4): motion blur and intensity-dependent noise.
    #[default]
    #[serde(alias = "m4")]
    Dgmn,
}

impl Model {
    /// All four, in the paper's order.
    pub const ALL: [Model; 4] = [Model::M1, Model::M2, Model::M3, Model::Dgmn];

    /// Whether the model includes motion blur (and so `k_v`, θ).
    pub fn has_motion(self) -> bool {
        matches!(self, Model::M2 | Model::Dgmn)
    }

    /// Whether the noise is intensity dependent (eq. 1) rather than fixed.
    pub fn has_adaptive_noise(self) -> bool {
        matches!(self, Model::M3 | Model::Dgmn)
    }
}

impl FromStr for Model {
    type Err = DegradeError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "m1" | "bddf" => Ok(Model::M1),
            "m2" => Ok(Model::M2),
            "m3" => Ok(Model::M3),
            "dgmn" | "m4" => Ok(Model::Dgmn),
            _ => Err(DegradeError::UnknownModel(s.to_string())),
        }
    }
}

impl fmt::Display for Model {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Model::M1 => "m1",
            Model::M2 => "m2",
            Model::M3 => "m3",
            Model::Dgmn => "dgmn",
        })
    }
}
