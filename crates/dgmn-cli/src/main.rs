//! `dgmn`: the command line of the DGMN droplet-image toolkit.
//!
//! `main` only parses and dispatches; each subcommand lives in its own module.

use clap::{Parser, Subcommand};

mod optimize;

/// Realistic synthetic droplet images for inkjet printing (DGMN-MISABO).
#[derive(Debug, Parser)]
#[command(name = "dgmn", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Minimise a benchmark function (F1–F8) with one of the optimizers; prints JSON.
    Optimize(optimize::Args),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Optimize(a) => optimize::run(a),
    }
}
