//! `cargo xtask table4`: Table 4 (every image × every algorithm and the
//! manual baseline, several seeds per cell) and Figure 8 from the same runs.
//! Also the shared options of the droplet tasks.

use crate::common::{default_config, repo, with_progress};
use anyhow::Context;
use dgmn_experiments::droplets::study::{DropletProtocol, ImageSet, raw_path};
use std::path::PathBuf;

/// Options shared by the droplet studies (table4, fig8, table5, table6, fig9, recovery).
#[derive(clap::Args, Debug, Clone)]
pub struct DropletArgs {
    /// Folder of images: the synthetic fixtures (default) or photographs,
    /// e.g. `../shared/droplets` (x1–x9, DropletDynamics/InkJetDroplet, EUPL-1.2).
    #[arg(long)]
    pub images: Option<PathBuf>,
    /// Parameter ranges (TOML); default Table 3 for the fixtures and
    /// `configs/ranges_real_photos.toml` for a folder of photographs.
    #[arg(long)]
    pub ranges: Option<PathBuf>,
    /// Set every image up as `dgmn fit` does by default (camera ranges from the image's blur,
    /// measured noise, the photo ideal) instead of the paper's protocol.
    #[arg(long, conflicts_with = "ranges")]
    pub camera: bool,
    /// Protocol file (default `configs/droplets.toml`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output directory (tables and figures in OUT/droplets/).
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Runs (seeds) per cell.
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Search agents.
    #[arg(long)]
    pub agents: Option<usize>,
    /// Iterations.
    #[arg(long)]
    pub iters: Option<usize>,
    /// Metric (sdists, ssim, ms-ssim).
    #[arg(long)]
    pub metric: Option<String>,
    /// Algorithms, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub algos: Option<Vec<String>>,
    /// At most this many images.
    #[arg(long)]
    pub max_images: Option<usize>,
    /// Base seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Small grid for smoke tests (3 images, 2 seeds, 6 agents × 4 iterations).
    #[arg(long)]
    pub quick: bool,
    /// Delete the recorded runs of this image set first.
    #[arg(long)]
    pub fresh: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

impl DropletArgs {
    /// The protocol with the overrides applied.
    pub fn protocol(&self) -> anyhow::Result<DropletProtocol> {
        let cfg = self
            .config
            .clone()
            .unwrap_or_else(|| default_config("droplets.toml"));
        let mut p = if cfg.exists() {
            DropletProtocol::load(&cfg)?
        } else {
            DropletProtocol::default()
        };
        if self.quick {
            p = p.quick();
        }
        if let Some(v) = self.seeds {
            p.seeds = v;
            p.recovery_seeds = v;
        }
        if let Some(v) = self.agents {
            p.agents = v;
        }
        if let Some(v) = self.iters {
            p.iters = v;
        }
        if let Some(v) = &self.metric {
            p.metric = v.clone();
        }
        if let Some(v) = &self.algos {
            p.algos = v.clone();
            p.recovery_algos = v.clone();
        }
        if let Some(v) = self.max_images {
            p.max_images = v;
        }
        if let Some(v) = self.seed {
            p.base_seed = v;
        }
        p.validate()?;
        Ok(p)
    }

    /// The image set.
    pub fn image_set(&self, proto: &DropletProtocol) -> anyhow::Result<ImageSet> {
        let dir = self
            .images
            .clone()
            .unwrap_or_else(|| repo().join("fixtures/droplets"));
        if !dir.is_dir() {
            anyhow::bail!(
                "image folder {} not found (the real photos live in ../shared/droplets relative to the repository)",
                dir.display()
            );
        }
        if self.camera {
            return ImageSet::load_camera(&dir, proto.max_images)
                .with_context(|| format!("setting up the images of {}", dir.display()));
        }
        let ranges = match &self.ranges {
            Some(r) => Some(r.clone()),
            None if !dir.join("hidden_params.toml").is_file() => {
                Some(default_config("ranges_real_photos.toml"))
            }
            None => None,
        };
        let set = ImageSet::load(&dir, ranges.as_deref(), proto.max_images)
            .with_context(|| format!("loading images from {}", dir.display()))?;
        Ok(set)
    }

    /// Thread pool, `--fresh`, and the set.
    pub fn setup(&self) -> anyhow::Result<(DropletProtocol, ImageSet)> {
        if let Some(n) = self.threads {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build_global()
                .context("setting up the thread pool")?;
        }
        let proto = self.protocol()?;
        let set = self.image_set(&proto)?;
        if self.fresh {
            let raw = raw_path(&self.out, &set);
            if raw.exists() {
                std::fs::remove_file(&raw)
                    .with_context(|| format!("removing {}", raw.display()))?;
                eprintln!("--fresh: removed {}", raw.display());
            }
        }
        if let Some(c) = &set.citation {
            eprintln!("{c}");
        }
        Ok((proto, set))
    }
}

/// Arguments of `table4`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Shared droplet-study options.
    #[command(flatten)]
    pub d: DropletArgs,
}

/// Print what a study wrote.
pub fn report(files: &[PathBuf], stats: &dgmn_experiments::runner::RunStats) {
    eprintln!(
        "{} runs ({} reused, {} executed in {:.1} s)",
        stats.total, stats.reused, stats.executed, stats.wall_s
    );
    for f in files {
        println!("wrote {}", f.display());
    }
}

/// Run `table4`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (proto, set) = args.d.setup()?;
    let out = with_progress(&format!("table4 {}", set.label), args.d.no_progress, |o| {
        dgmn_experiments::droplets::tables::table4(&set, &proto, &args.d.out, o)
    })?;
    report(&out.files, &out.stats);
    Ok(())
}
