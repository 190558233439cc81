//! `dgmn synth`.

/// Arguments of `dgmn synth`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Run `dgmn synth`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`dgmn synth` is not built yet")
}
