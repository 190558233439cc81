//! `dgmn fit`.

/// Arguments of `dgmn fit`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run `dgmn fit`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`dgmn fit` is not built yet")
}
