//! `cargo xtask fig5`: redraw Figure 5 from the recorded runs, running
//! whatever is missing first. Takes the same options as `table2`.

use crate::common::with_progress;
use crate::table2::{Args as Table2Args, study};
use dgmn_experiments::fig5::write_fig5;

/// Arguments: those of `table2`.
pub type Args = Table2Args;

/// Redraw the figure.
pub fn run(args: Args) -> anyhow::Result<()> {
    args.study.init_threads()?;
    let study = study(&args)?;
    let out = &args.study.out;
    let (res, stats) = with_progress(&study.study(), args.study.no_progress, |o| {
        study.run(out, o)
    })?;
    if stats.executed > 0 {
        eprintln!(
            "{} missing runs executed in {:.1} s",
            stats.executed, stats.wall_s
        );
    }
    for p in write_fig5(&study, &res, out)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}
