//! `cargo xtask fig9`: Figure 9 (ideal | BDDF manual | BDDF-MISABO | DGMN-MISABO | real).

use crate::common::with_progress;
use crate::table4::{Args as Table4Args, report};

/// Arguments: those of `table4`.
pub type Args = Table4Args;

/// Run `fig9`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (proto, set) = args.d.setup()?;
    let out = with_progress(&format!("fig9 {}", set.label), args.d.no_progress, |o| {
        dgmn_experiments::droplets::tables::fig9(&set, &proto, &args.d.out, o)
    })?;
    report(&out.files, &out.stats);
    Ok(())
}
