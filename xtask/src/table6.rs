//! `cargo xtask table6`: Table 6 (optimizer ablation V1–V4 on DGMN).

use crate::common::with_progress;
use crate::table4::{Args as Table4Args, report};

/// Arguments: those of `table4`.
pub type Args = Table4Args;

/// Run `table6`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (proto, set) = args.d.setup()?;
    let out = with_progress(&format!("table6 {}", set.label), args.d.no_progress, |o| {
        dgmn_experiments::droplets::tables::table6(&set, &proto, &args.d.out, o)
    })?;
    report(&out.files, &out.stats);
    Ok(())
}
