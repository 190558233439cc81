//! # dgmn-camera
//!
//! A model of a droplet camera made from its own photographs, and sharp scenes drawn from it.
//!
//! `dgmn camera --photos DIR` fits every photograph (a crop or a whole frame, `dgmn fit`'s job)
//! and turns each fit into a [`PhotoRecord`] ([`record`]): the fitted blur, the sensor noise
//! and its texture (the camera's JPEG coding), the backlight about the main drop, the drops'
//! transmission, the bright spot's model, the rim ring, the main drop's shape and the other
//! bodies around it (satellites, ligaments). A [`CameraModel`] ([`model`], `camera.toml`)
//! holds the records and draws scenes from them by a smoothed bootstrap
//! ([`CameraModel::scene`]); `dgmn synth --camera` and the Python `Pairs(camera=…)` degrade
//! them with the records' own blur and noise.
//!
//! Pure: records are made from arrays and texts, the model is TOML text; the command line
//! reads and writes the files.

/// The revision of what [`PhotoRecord::from_fit`] makes of a fit (and of what a fit's report
/// records for it). A cached record of another revision is stale: `dgmn camera` and the
/// studies refit its photograph. Bump it whenever a record's content changes for the same
/// photograph: 1 the first records, 2 the spot closed in loop, 3 the drops' transmission
/// closed in loop, 4 the profile across the outline closed in loop, 5 that profile by
/// interquartile means, 6 the interior gated by the photograph's edge width, 7 by the
/// record's blur (`core_loop::BLUR_TOLERANCE`), 8 the noise's texture closed in loop
/// (`noise_loop`), 9 the spot's flank closed in loop on the foot count the report now records
/// (`spot_loop::SHAPE_SCALES`), 10 the noise in the drop's dark interior closed in loop
/// (`dark_loop`), 11 the nozzle behind the main drop (`dgmn_droplet::nozzle`, from the
/// report's frame).
pub const RECORD_REVISION: u32 = 11;

pub mod core_loop;
pub mod dark_loop;
pub mod model;
pub mod noise_loop;
pub mod record;
pub mod rim_loop;
pub mod spot_loop;

pub use core_loop::{TransmissionCalibration, calibrate_transmission};
pub use dark_loop::{DarkNoiseCalibration, calibrate_dark_noise};
pub use model::{Bandwidths, CAMERA_FORMAT, CameraModel, CameraSummary, SceneInfo, Spread};
pub use noise_loop::{NoiseTarget, TextureCalibration, calibrate_texture};
pub use record::PhotoRecord;
pub use rim_loop::{RimCalibration, calibrate_rim};
pub use spot_loop::{SpotCalibration, calibrate_spot};

/// Errors of camera models.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    /// A fit's outputs that do not make a record.
    #[error("{name}: {reason}")]
    Record {
        /// The photograph.
        name: String,
        /// Why.
        reason: String,
    },
    /// A model without records.
    #[error("a camera model needs at least one photograph")]
    Empty,
    /// Photographs of more than one camera.
    #[error("{0}")]
    Mixed(String),
    /// A malformed or foreign `camera.toml`, or a bad request.
    #[error("{0}")]
    Format(String),
}
