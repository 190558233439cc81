//! `cargo xtask bias`: the centre-bias audit (centred vs shifted optima at
//! a fixed evaluation budget).

use crate::common::{StudyArgs, default_config, with_progress};
use dgmn_experiments::bias::{BiasStudy, write_bias};
use dgmn_experiments::protocol::{BiasProtocol, load_toml};
use std::path::PathBuf;

/// Arguments of `bias`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Protocol file (default: configs/bias.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Shared study settings.
    #[command(flatten)]
    pub study: StudyArgs,
}

/// Run the audit and write bias.md and bias.csv.
pub fn run(args: Args) -> anyhow::Result<()> {
    args.study.init_threads()?;
    let path = args
        .config
        .clone()
        .unwrap_or_else(|| default_config("bias.toml"));
    let base: BiasProtocol = load_toml(&path)?;
    let study = BiasStudy::new(args.study.overrides().apply_bias(base))?;
    let out = &args.study.out;
    args.study.maybe_fresh(&study.raw_path(out))?;
    eprintln!(
        "bias: {} runs ({} algorithms x {} functions x 2 variants x {}), D = {}, {} evaluations per run",
        study.jobs().len(),
        study.algos.len(),
        study.fns.len(),
        study.protocol.runs,
        study.protocol.dim,
        study.protocol.max_evals
    );
    let (rows, stats) = with_progress("bias", args.study.no_progress, |o| study.run(out, o))?;
    let (md, csv) = write_bias(&study, &rows, out)?;
    eprintln!(
        "{} runs executed in {:.1} s ({} reused), {} threads",
        stats.executed,
        stats.wall_s,
        stats.reused,
        rayon::current_num_threads()
    );
    println!("wrote {}\nwrote {}", md.display(), csv.display());
    Ok(())
}
