//! `cargo xtask table2`: the benchmark study (Table 2, Figure 5, timing).

use crate::common::{StudyArgs, default_config, paper_table2, with_progress};
use anyhow::Context;
use dgmn_experiments::protocol::{Table2Protocol, load_toml};
use dgmn_experiments::report::PaperTable;
use dgmn_experiments::table2::{Table2Study, write_outputs};
use std::path::PathBuf;

/// Arguments of `table2` (and `fig5`).
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Protocol file (default: configs/table2.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Iterations per run.
    #[arg(long)]
    pub iters: Option<usize>,
    /// Same evaluation budget for every algorithm (default budget: what
    /// SABO spends in the protocol's iterations; or --max-evals).
    #[arg(long)]
    pub equal_evals: bool,
    /// The shifted variants of F1-F8.
    #[arg(long)]
    pub shifted: bool,
    /// Shared study settings.
    #[command(flatten)]
    pub study: StudyArgs,
}

/// Load the protocol and apply the overrides.
pub fn study(args: &Args) -> anyhow::Result<Table2Study> {
    let path = args
        .config
        .clone()
        .unwrap_or_else(|| default_config("table2.toml"));
    let base: Table2Protocol = load_toml(&path)?;
    let mut o = args.study.overrides();
    o.iters = args.iters;
    o.equal_evals = args.equal_evals;
    o.shifted = args.shifted;
    Ok(Table2Study::new(o.apply_table2(base))?)
}

/// Run the study and write everything.
pub fn run(args: Args) -> anyhow::Result<()> {
    args.study.init_threads()?;
    let study = study(&args)?;
    let out = &args.study.out;
    args.study.maybe_fresh(&study.raw_path(out))?;
    eprintln!(
        "{}: {} runs ({} algorithms x {} functions x {}), D = {}, {}",
        study.study(),
        study.jobs().len(),
        study.algos.len(),
        study.fns.len(),
        study.protocol.runs,
        study.protocol.dim,
        study.budget_text()
    );
    let (res, stats) = with_progress(&study.study(), args.study.no_progress, |o| {
        study.run(out, o)
    })?;
    let paper = PaperTable::load(&paper_table2()).context("reading the paper's Table 2")?;
    let paths = write_outputs(&study, &res, &stats, Some(&paper), out)?;
    eprintln!(
        "{} runs executed in {:.1} s ({} reused{}), {} threads",
        stats.executed,
        stats.wall_s,
        stats.reused,
        if stats.repaired_tail {
            "; a half-written last line of the raw file was cut off and redone"
        } else {
            ""
        },
        rayon::current_num_threads()
    );
    for p in [&paths.markdown, &paths.csv, &paths.timing]
        .into_iter()
        .chain(&paths.figures)
    {
        println!("wrote {}", p.display());
    }
    Ok(())
}
