//! `cargo xtask table5`: Table 5 (degradation-model ablation M1–M4 fitted with MISABO).

use crate::common::with_progress;
use crate::table4::{Args as Table4Args, report};

/// Arguments: those of `table4`.
pub type Args = Table4Args;

/// Run `table5`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (proto, set) = args.d.setup()?;
    let out = with_progress(&format!("table5 {}", set.label), args.d.no_progress, |o| {
        dgmn_experiments::droplets::tables::table5(&set, &proto, &args.d.out, o)
    })?;
    report(&out.files, &out.stats);
    Ok(())
}
