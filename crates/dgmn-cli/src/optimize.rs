//! `dgmn optimize`.

/// Arguments of `dgmn optimize`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run `dgmn optimize`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`dgmn optimize` is not built yet")
}
