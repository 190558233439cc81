//! `dgmn ideal`.

/// Arguments of `dgmn ideal`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run `dgmn ideal`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`dgmn ideal` is not built yet")
}
