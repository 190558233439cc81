//! Ideal (sharp) in-flight droplet images, the `I_s` of the DGMN model.
//!
//! Two sources of ideal images:
//!
//! * **Generated silhouettes** ([`DropletSpec`], [`render_ideal`]): a dark droplet on a bright
//!   backlit background as a shadowgraph camera sees it — a round main drop, optionally with a
//!   tapered tail pointing opposite the flight direction ([`Shape::Tail`]) or with satellite
//!   drops behind it ([`Shape::Satellites`]). Edges are anti-aliased over exactly one pixel
//!   (sharp, not jagged). [`DropletSpec::random`] draws a droplet deterministically from
//!   `(seed, index)` for dataset generation.
//! * **Ideals derived from real photographs** ([`ideal_from_real`]): segment the droplet(s)
//!   (Otsu threshold on a lightly smoothed image), fill holes such as the bright central spot of
//!   a backlit transparent drop, keep components above an area threshold, and paint the mask with
//!   the photograph's own background and droplet levels.
//!
//! Conventions (shared by the whole toolkit): images are `Array2<f32>` indexed `[row, col]` =
//! `[y, x]`, values in `[0, 1]`, 1 = bright background. Pixel `(row, col)` has its centre at
//! `x = col`, `y = row`. Angles are in degrees, θ = 0° along +x (columns), 90° along +y (rows,
//! downward). The paper's droplets fly vertically (80°–100°).
//!
//! This crate is pure: no file I/O, no printing.

pub mod backlight;
pub mod edge;
pub mod frame;
pub mod linalg;
mod morph;
pub mod nozzle;
mod random;
mod render;
pub mod scene;
mod segment;
pub mod sharp;
mod spec;
pub mod spot;

pub use backlight::{Backlight, BacklightField, fit_backlight};
pub use edge::{EdgeProfile, edge_profile};
pub use frame::{
    FrameAnalysis, FrameObject, FrameOptions, ObjectKind, analyze_frame, fit_window,
    frame_backlight,
};
pub use morph::{distance_to as distance_to_mask, label_components};
pub use nozzle::{Nozzle, NozzleEdge, measure_nozzle};
pub use random::{RandomDropletConfig, sample_seed, splitmix64};
pub use render::{render_ideal, render_ideal_into};
pub use scene::{RimInfo, RimMode, SpotInfo, SpotMode};
pub use segment::{
    Component, IdealFromReal, SegmentOptions, gaussian_smooth, ideal_from_real, otsu_threshold,
};
pub use sharp::{BacklightSpec, Body, FoundBody, SharpScene, describe_mask, rim_at};
pub use spec::{BrightSpot, DropletSpec, Satellite, Shape};
pub use spot::{
    CoreLevel, Ellipse, SpotMeasurement, SpotModel, core_level, drop_bodies, measure_spot,
};

/// Errors of this crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DropletError {
    /// A parameter of a droplet specification or option set is invalid.
    #[error("invalid {name}: {detail}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// Why it is invalid (with the value).
        detail: String,
    },
    /// An input image with zero rows or columns.
    #[error("empty image ({rows}×{cols})")]
    EmptyImage {
        /// Rows.
        rows: usize,
        /// Columns.
        cols: usize,
    },
    /// An input image containing NaN or infinity.
    #[error("image has a non-finite value {value} at [{row}, {col}]")]
    NonFiniteImage {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
        /// The value.
        value: f32,
    },
    /// No droplet could be segmented.
    #[error("no droplet found: {0}")]
    NoDroplet(String),
    /// An output buffer of the wrong shape.
    #[error("output buffer is {got:?}, the specification needs {expected:?}")]
    ShapeMismatch {
        /// Shape of the buffer.
        got: (usize, usize),
        /// Shape required.
        expected: (usize, usize),
    },
}

/// Result alias of this crate.
pub type Result<T, E = DropletError> = std::result::Result<T, E>;
