//! # dgmn-synth
//!
//! The sample generator behind `dgmn synth`: paired (sharp, degraded)
//! droplet images for training restoration networks, with degradations drawn
//! around DGMN parameters fitted to real images.
//!
//! Everything about sample `i` follows from `(seed, i)` alone ([`seed`]): its
//! shape, which fit it is drawn around, its jittered parameters
//! ([`jitter`]), its droplet geometry and its noise. Samples therefore do not
//! depend on the number of threads, on sharding ([`shard`]) or on the order
//! of generation, and any one can be regenerated bit-identically.
//!
//! File I/O lives in two modules: [`files`] reads the camera and fit directories a dataset
//! is drawn from, and [`writer`] writes datasets (the PNG folders or WebDataset tar shards,
//! `dataset.toml` and `layout.toml`, one writer per dataset or shard, resume, manifests and
//! their merge), for the CLI (`dgmn synth`) and Python alike; the CLI only parses and prints.
//! The rules the writer applies are here too: which samples a rerun may keep ([`verify`]),
//! whether a directory holds this dataset ([`DatasetInfo::check_identity`]), how manifests
//! are joined ([`manifest`]) and how a parallel run stops and counts what it finished
//! ([`run`]).

pub mod cluster;
pub mod config;
pub mod files;
pub mod folder;
pub mod generate;
pub mod jitter;
pub mod manifest;
pub mod plan;
pub mod render;
pub mod run;
pub mod seed;
pub mod shard;
pub mod verify;
pub mod writer;

pub use config::{
    Centre, DatasetInfo, Identity, MAX_COUNT, SynthConfig, parse_params, parse_ranges, parse_shapes,
};
pub use files::{camera_of_fits, load_camera};
pub use folder::{CropMode, FolderGenerator, FolderPlan, FolderPlanner, SourceImage};
pub use generate::Generator;
pub use plan::{PlanScene, Planner, SamplePlan, file_name};
pub use render::SampleRenderer;
pub use run::{RunFailure, RunReport, run_samples};
pub use shard::Shard;
pub use writer::{
    Format, MergeSummary, Observer, SampleSource, WriteError, WriteOptions, WriteSummary, merge,
    write,
};

/// Errors of dataset planning and generation.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A `--shard K/M` that is not `1 ≤ K ≤ M`.
    #[error("bad shard {0}")]
    BadShard(String),
    /// A bad generator setting (count 0, unknown shape, jitter outside [0, 1], …).
    #[error("{0}")]
    Settings(String),
    /// A sample that cannot be generated.
    #[error("{0}")]
    Generate(String),
    /// Manifest parts that cannot be joined.
    #[error("cannot merge manifests: {0}")]
    Merge(String),
    /// A dataset directory that holds another dataset, or samples of
    /// unknown settings.
    #[error("{0}")]
    Identity(String),
}
