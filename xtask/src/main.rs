//! `cargo xtask <task>`: reproduces the paper's tables and figures.
//! This file only dispatches; the experiment logic lives in `dgmn-experiments`.

fn main() -> anyhow::Result<()> {
    anyhow::bail!("no task is implemented yet")
}
