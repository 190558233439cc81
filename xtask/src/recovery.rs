//! `cargo xtask recovery`: how well each metric and algorithm recovers the
//! hidden parameters of the fixtures; and `cargo xtask droplet-fixtures`,
//! which regenerates those fixtures.

use crate::common::with_progress;
use crate::table4::{Args as Table4Args, report};
use std::path::{Path, PathBuf};

/// Arguments of `recovery`: those of `table4` (the images must be the fixtures).
pub type Args = Table4Args;

/// Run `recovery`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (proto, set) = args.d.setup()?;
    let out = with_progress("recovery", args.d.no_progress, |o| {
        dgmn_experiments::droplets::recovery::recovery(&set, &proto, &args.d.out, o)
    })?;
    report(&out.files, &out.stats);
    println!(
        "verdict: best recovery with metric {} (algorithm {})",
        out.best_metric, out.best_algo
    );
    Ok(())
}

/// Arguments of `droplet-fixtures`.
#[derive(clap::Args, Debug)]
pub struct FixturesArgs {
    /// Output folder (default: the repository's fixtures/droplets).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Regenerate the synthetic droplet fixtures X1–X9.
pub fn run_fixtures(args: FixturesArgs) -> anyhow::Result<()> {
    let dir = args
        .out
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/droplets"));
    let specs = dgmn_experiments::droplets::fixtures::write_fixtures(&dir)?;
    for s in &specs {
        println!("{} ({}): {:?}", s.name, s.region, s.params);
    }
    println!("wrote {} fixtures to {}", specs.len(), dir.display());
    Ok(())
}
