//! `cargo xtask camera-pairs`: can `dgmn synth --camera` samples be told from the camera's
//! own photographs? Leave-sources-out on the InkJetDroplet frames and on the fixtures X1–X9
//! (`dgmn_experiments::droplets::camera_pairs`).

use crate::common::repo;
use dgmn_experiments::droplets::camera_pairs::{SetsOptions, run_sets};
use std::path::PathBuf;

/// Arguments of `camera-pairs`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Whole frames of one camera (default ../shared/droplets/frames); each frame is a source.
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// Crops of another camera, each its own source (default fixtures/droplets, X1–X9).
    #[arg(long)]
    pub crops: Option<PathBuf>,
    /// Splits of the sources into train and test halves.
    #[arg(long, default_value_t = 4)]
    pub splits: usize,
    /// Samples per split and set.
    #[arg(long, default_value_t = 48)]
    pub samples: usize,
    /// Group-label permutations of the p-values.
    #[arg(long, default_value_t = 50)]
    pub permutations: usize,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Results folder.
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
}

/// Run `camera-pairs`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let md = run_sets(
        &SetsOptions {
            frames: args
                .frames
                .unwrap_or_else(|| repo().join("../shared/droplets/frames")),
            crops: args
                .crops
                .unwrap_or_else(|| repo().join("fixtures/droplets")),
            splits: args.splits,
            samples: args.samples,
            permutations: args.permutations,
            seed: args.seed,
            out: args.out.clone(),
        },
        &|l| eprintln!("{l}"),
    )?;
    println!("{md}");
    println!(
        "wrote {}",
        args.out.join("camera_pairs/camera_pairs.md").display()
    );
    Ok(())
}
