//! `dgmn metric`.

/// Arguments of `dgmn metric`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run `dgmn metric`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`dgmn metric` is not built yet")
}
