//! `cargo xtask fig8`: Figure 8 (convergence per image, all algorithms),
//! drawn from the Table 4 runs (running what is missing).

use crate::common::with_progress;
use crate::table4::{Args as Table4Args, report};

/// Arguments: those of `table4`.
pub type Args = Table4Args;

/// Run `fig8`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (proto, set) = args.d.setup()?;
    let out = with_progress(&format!("fig8 {}", set.label), args.d.no_progress, |o| {
        dgmn_experiments::droplets::tables::table4(&set, &proto, &args.d.out, o)
    })?;
    let figs: Vec<_> = out
        .files
        .into_iter()
        .filter(|f| f.to_string_lossy().contains("fig8"))
        .collect();
    report(&figs, &out.stats);
    Ok(())
}
