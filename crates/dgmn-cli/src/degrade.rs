//! `dgmn degrade`.

/// Arguments of `dgmn degrade`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run `dgmn degrade`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`dgmn degrade` is not built yet")
}
