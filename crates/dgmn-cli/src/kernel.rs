//! `dgmn kernel`.

/// Arguments of `dgmn kernel`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run `dgmn kernel`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`dgmn kernel` is not built yet")
}
